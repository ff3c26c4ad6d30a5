#pragma once
// Files are never left half-written: an AtomicFile writes to "<path>.tmp-<pid>" beside the target
// and renames it over the target on commit(); if it is destroyed uncommitted (an exception, a
// kill), only the temporary remains and the target keeps its old content or stays absent.
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace bv {

class AtomicFile {
 public:
  explicit AtomicFile(std::string path);
  ~AtomicFile();
  AtomicFile(AtomicFile&& other) noexcept;
  AtomicFile& operator=(AtomicFile&&) = delete;
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  // Where to write (for libraries that open files by name: libsndfile, OpenEXR, assimp).
  const std::string& tempPath() const { return tempPath_; }
  const std::string& path() const { return path_; }
  // fsyncs the temporary and renames it onto the target; throws IoError on failure.
  void commit();

 private:
  std::string path_;
  std::string tempPath_;
  bool committed_ = false;
};

// Whole-file helpers; IoError names the file and the OS error.
void writeFileAtomic(const std::string& path, std::string_view bytes);
// Several files as one: every (path, bytes) is written to its temporary first, and only when all
// are written are they renamed into place, in the order given (put a completion marker last). A
// failed write (a full disk) removes the temporaries and changes none of the targets.
void writeFilesAtomic(const std::vector<std::pair<std::string, std::string>>& files);
std::string readFile(const std::string& path);
bool fileExists(const std::string& path);
// Creates the directory and its parents (like mkdir -p).
void makeDirectories(const std::string& path);

// FNV-1a 64 over the bytes of a file, as 16 hex digits (cheap checksums for dataset manifests).
std::string fileChecksum(const std::string& path);

// One writer per output folder: holds an exclusive flock on `<dir>/.lock` (created) for its
// lifetime. A second holder, in this process or another, gets an InputError naming the folder.
// The kernel drops the lock when the process dies, so a killed run never leaves it stale.
class DirectoryLock {
 public:
  explicit DirectoryLock(const std::string& dir);
  ~DirectoryLock();
  DirectoryLock(const DirectoryLock&) = delete;
  DirectoryLock& operator=(const DirectoryLock&) = delete;

 private:
  int fd_ = -1;
};
std::string bytesChecksum(std::string_view bytes);

// Removes the temporaries "<name>.tmp-<pid>" that AtomicFile left in `dir` (not below) when its
// process was killed: those of another pid that no longer runs on this machine. For a folder with
// one writer on one machine (held under DirectoryLock); returns how many it removed.
int removeStaleTemporaries(const std::string& dir);

}  // namespace bv

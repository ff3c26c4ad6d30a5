#include "bv/core/fs.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "bv/core/error.h"

namespace bv {
namespace {

[[noreturn]] void throwErrno(const std::string& what, const std::string& path) {
  throw IoError(what + ": " + std::strerror(errno), {path, "", "", -1});
}

}  // namespace

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)) {
  tempPath_ = path_ + ".tmp-" + std::to_string(::getpid());
}

AtomicFile::~AtomicFile() {
  if (!committed_ && !tempPath_.empty()) std::remove(tempPath_.c_str());
}

AtomicFile::AtomicFile(AtomicFile&& other) noexcept
    : path_(std::move(other.path_)), tempPath_(std::move(other.tempPath_)), committed_(other.committed_) {
  other.tempPath_.clear();
  other.committed_ = true;
}

void AtomicFile::commit() {
  const int fd = ::open(tempPath_.c_str(), O_RDONLY);
  if (fd < 0) throwErrno("cannot open the temporary file written for it", path_);
  ::fsync(fd);
  ::close(fd);
  if (std::rename(tempPath_.c_str(), path_.c_str()) != 0) throwErrno("cannot rename the temporary file onto it", path_);
  committed_ = true;
}

namespace {

void writeTemporary(const AtomicFile& file, std::string_view bytes) {
  std::ofstream out(file.tempPath(), std::ios::binary | std::ios::trunc);
  if (!out) throwErrno("cannot create file", file.tempPath());
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.flush();
  if (!out) throwErrno("cannot write file", file.tempPath());
}

}  // namespace

void writeFileAtomic(const std::string& path, std::string_view bytes) {
  AtomicFile file(path);
  writeTemporary(file, bytes);
  file.commit();
}

void writeFilesAtomic(const std::vector<std::pair<std::string, std::string>>& files) {
  std::vector<AtomicFile> staged;
  staged.reserve(files.size());
  for (const auto& [path, bytes] : files) {
    staged.emplace_back(path);
    writeTemporary(staged.back(), bytes);
  }
  for (AtomicFile& f : staged) f.commit();
}

std::string readFile(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw IoError("is a folder, not a file", {path});
  std::ifstream in(path, std::ios::binary);
  if (!in) throwErrno("cannot open file", path);
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throwErrno("cannot read file", path);
  return ss.str();
}

bool fileExists(const std::string& path) {
  std::error_code ec;
  return std::filesystem::is_regular_file(path, ec);
}

void makeDirectories(const std::string& path) {
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  if (ec) throw IoError("cannot create directory: " + ec.message(), {path, "", "", -1});
}

std::string bytesChecksum(std::string_view bytes) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

std::string fileChecksum(const std::string& path) {
  return bytesChecksum(readFile(path));
}

DirectoryLock::DirectoryLock(const std::string& dir) {
  makeDirectories(dir);
  const std::string path = dir + "/.lock";
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw IoError(std::string("cannot create the lock file: ") + std::strerror(errno), {path});
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd_);
    fd_ = -1;
    throw InputError("another process is writing to this folder (it holds " + path + ")",
                     {dir, "", "an output folder with one writer at a time"});
  }
}

DirectoryLock::~DirectoryLock() {
  if (fd_ >= 0) ::close(fd_);  // closing drops the flock
}

int removeStaleTemporaries(const std::string& dir) {
  int removed = 0;
  std::error_code ec;
  for (auto it = std::filesystem::directory_iterator(dir, ec); !ec && it != std::filesystem::directory_iterator();
       it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const auto at = name.rfind(".tmp-");
    if (at == std::string::npos || !it->is_regular_file(ec)) continue;
    char* end = nullptr;
    const long pid = std::strtol(name.c_str() + at + 5, &end, 10);
    if (pid <= 0 || *end != '\0' || pid == ::getpid()) continue;
    if (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;  // still running (or not ours to judge)
    std::error_code rm;
    if (std::filesystem::remove(it->path(), rm)) ++removed;
  }
  return removed;
}

}  // namespace bv

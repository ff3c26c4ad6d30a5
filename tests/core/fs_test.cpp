#include "bv/core/fs.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "bv/core/error.h"

namespace bv {
namespace {

class FsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("bv_fs_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    makeDirectories(dir_.string());
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
};

TEST_F(FsTest, UncommittedFileLeavesNoTarget) {
  const std::string path = (dir_ / "out.bin").string();
  {
    AtomicFile f(path);
    std::ofstream(f.tempPath()) << "partial";
    EXPECT_TRUE(fileExists(f.tempPath()));
  }
  EXPECT_FALSE(fileExists(path));
  EXPECT_TRUE(std::filesystem::is_empty(dir_));
}

TEST_F(FsTest, FilesWrittenAsOneChangeNothingWhenOneCannotBeWritten) {
  const std::string a = (dir_ / "a.csv").string(), b = (dir_ / "b.csv").string(),
                    marker = (dir_ / "done.json").string();
  writeFileAtomic(a, "old a");
  // A full disk (here a file-size limit, in a child process): the third file cannot be written,
  // so none of the three changes and no temporary is left.
  auto child = [&] {
    std::signal(SIGXFSZ, SIG_IGN);
    const rlimit limit{4096, 4096};
    setrlimit(RLIMIT_FSIZE, &limit);
    try {
      writeFilesAtomic({{a, "new a"}, {b, "new b"}, {marker, std::string(100000, 'x')}});
    } catch (const IoError& e) {
      const bool named = std::string(e.what()).find("done.json") != std::string::npos;
      const bool unchanged = readFile(a) == "old a" && !fileExists(b) && !fileExists(marker) &&
                             std::distance(std::filesystem::directory_iterator(dir_), {}) == 1;
      std::exit(named && unchanged ? 0 : 2);
    }
    std::exit(3);
  };
  EXPECT_EXIT(child(), ::testing::ExitedWithCode(0), "");
  writeFilesAtomic({{a, "new a"}, {b, "new b"}, {marker, "{}"}});
  EXPECT_EQ(readFile(a), "new a");
  EXPECT_EQ(readFile(b), "new b");
  EXPECT_EQ(readFile(marker), "{}");
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir_), {}), 3);
}

TEST_F(FsTest, StaleTemporariesOfDeadProcessesAreRemoved) {
  // A process killed in the middle of an AtomicFile write leaves "<name>.tmp-<pid>": removed once
  // that process is gone; this process's own, a live one's and other files stay.
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ASSERT_GT(child, 0);
  ::waitpid(child, nullptr, 0);
  const std::string dead = (dir_ / ("last.ckpt.tmp-" + std::to_string(child))).string();
  const std::string own = (dir_ / ("best.ckpt.tmp-" + std::to_string(::getpid()))).string();
  const std::string live = (dir_ / ("a.tmp-" + std::to_string(::getppid()))).string();
  const std::string other = (dir_ / "notes.tmp-x").string(), plain = (dir_ / "last.ckpt").string();
  for (const std::string& p : {dead, own, live, other, plain}) std::ofstream(p) << "x";
  EXPECT_EQ(removeStaleTemporaries(dir_.string()), 1);
  EXPECT_FALSE(fileExists(dead));
  for (const std::string& p : {own, live, other, plain}) EXPECT_TRUE(fileExists(p)) << p;
}

TEST_F(FsTest, UncommittedRewriteKeepsOldContent) {
  const std::string path = (dir_ / "out.txt").string();
  writeFileAtomic(path, "old");
  {
    AtomicFile f(path);
    std::ofstream(f.tempPath()) << "new";
  }
  EXPECT_EQ(readFile(path), "old");
}

TEST_F(FsTest, CommitReplacesTarget) {
  const std::string path = (dir_ / "out.txt").string();
  writeFileAtomic(path, "one");
  writeFileAtomic(path, "two");
  EXPECT_EQ(readFile(path), "two");
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir_), {}), 1);
}

TEST_F(FsTest, ChecksumDetectsChange) {
  EXPECT_EQ(bytesChecksum(""), "cbf29ce484222325");   // FNV-1a 64 offset basis
  EXPECT_EQ(bytesChecksum("a"), "af63dc4c8601ec8c");  // published FNV-1a test vector
  const std::string path = (dir_ / "c.bin").string();
  writeFileAtomic(path, "abc");
  EXPECT_EQ(fileChecksum(path), bytesChecksum("abc"));
}

TEST_F(FsTest, MissingFileNamesPath) {
  try {
    readFile((dir_ / "nope").string());
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("nope"), std::string::npos);
  }
}

TEST_F(FsTest, FolderIsNotAFile) {
  // An ifstream opens a folder on Linux and reads nothing: readFile must not return "".
  try {
    readFile(dir_.string());
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(dir_.string() + ": is a folder, not a file"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace bv

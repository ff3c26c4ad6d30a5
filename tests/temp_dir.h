#pragma once
// A fresh temporary directory per test, removed afterwards (tests never write into the source or
// shared trees).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

namespace bv::testing {

class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string("bv_dataset_") +
                       (info ? std::string(info->test_suite_name()) + "_" + info->name() : "x") + "_" +
                       std::to_string(::getpid());
    path_ = std::filesystem::temp_directory_path() / name;
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  std::string path() const { return path_.string(); }
  std::string file(const std::string& relative) const { return (path_ / relative).string(); }

 private:
  std::filesystem::path path_;
};

}  // namespace bv::testing

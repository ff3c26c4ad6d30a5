#pragma once
// What every fuzz target shares: the bytes as a file (for readers that take a path), and the rule
// that a reader may only fail with batvision's own errors (bv::Error: a message naming the file
// and what is wrong). Any other exception - std::bad_alloc, nlohmann's, std::out_of_range - is a
// finding: the target aborts, and libFuzzer saves the input.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>

#include "bv/core/error.h"

namespace bv::fuzz {

// A private file per process (libFuzzer's -fork and -jobs run several).
inline std::string inputFile(const std::string& extension) {
  static const std::string dir = [] {
    const auto d = std::filesystem::temp_directory_path() / ("bv_fuzz_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d.string();
  }();
  return dir + "/input" + extension;
}

inline std::string writeInput(const std::uint8_t* data, std::size_t size, const std::string& extension) {
  const std::string path = inputFile(extension);
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}

template <typename F>
int guarded(F&& f) {
  try {
    f();
  } catch (const bv::Error&) {
    // A clear error: what bad input must give.
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz: an exception that is not a bv::Error escaped: %s\n", e.what());
    std::abort();
  }
  return 0;
}

}  // namespace bv::fuzz

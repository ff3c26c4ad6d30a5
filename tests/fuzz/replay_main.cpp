// A driver for the fuzz targets without libFuzzer (any compiler; what CI runs in the main build):
// every file given (or every file in a folder given) is run as an input, then `--mutations N`
// mutants of each (byte flips, truncations, duplicated and deleted runs, interesting integers),
// drawn from a fixed seed so a failure reproduces. Coverage-guided fuzzing is scripts/fuzz.sh's.
//   fuzz_<target>_replay [--mutations N] [--seed S] FILE|DIR ...
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace {

std::vector<std::uint8_t> readBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::vector<std::uint8_t> mutate(std::vector<std::uint8_t> b, std::mt19937_64& rng) {
  auto below = [&](std::size_t n) { return n ? static_cast<std::size_t>(rng() % n) : 0; };
  const int edits = 1 + static_cast<int>(below(4));
  for (int e = 0; e < edits; ++e) {
    switch (below(6)) {
      case 0:  // flip a bit
        if (!b.empty()) b[below(b.size())] ^= static_cast<std::uint8_t>(1u << below(8));
        break;
      case 1:  // truncate
        b.resize(below(b.size() + 1));
        break;
      case 2: {  // duplicate a run
        if (b.empty()) break;
        const std::size_t at = below(b.size()), len = 1 + below(std::min<std::size_t>(64, b.size() - at));
        b.insert(b.begin() + static_cast<long>(at), b.begin() + static_cast<long>(at),
                 b.begin() + static_cast<long>(at + len));
        break;
      }
      case 3: {  // delete a run
        if (b.empty()) break;
        const std::size_t at = below(b.size()), len = 1 + below(std::min<std::size_t>(64, b.size() - at));
        b.erase(b.begin() + static_cast<long>(at), b.begin() + static_cast<long>(at + len));
        break;
      }
      case 4: {  // an interesting integer over 4 bytes
        static const std::uint32_t values[] = {0,      1,      0x7f,       0x80,        0xff,
                                               0x7fff, 0xffff, 0x7fffffff, 0x80000000u, 0xffffffffu};
        if (b.size() < 4) break;
        const std::uint32_t v = values[below(std::size(values))];
        std::memcpy(b.data() + below(b.size() - 3), &v, 4);
        break;
      }
      default: {  // an interesting text token
        static const char* tokens[] = {"1e999",  "-1", "NaN", "null", "[[[[[[[[", "\"",
                                       "../../", "\n", ",",   "0x",   "inf"};
        const char* t = tokens[below(std::size(tokens))];
        b.insert(b.begin() + static_cast<long>(below(b.size() + 1)), t, t + std::strlen(t));
        break;
      }
    }
  }
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  long mutations = 0;
  std::uint64_t seed = 1;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--mutations" && i + 1 < argc)
      mutations = std::atol(argv[++i]);
    else if (a == "--seed" && i + 1 < argc)
      seed = std::strtoull(argv[++i], nullptr, 10);
    else if (std::filesystem::is_directory(a))
      for (const auto& e : std::filesystem::directory_iterator(a)) files.push_back(e.path().string());
    else
      files.push_back(a);
  }
  if (files.empty()) {
    std::fprintf(stderr, "usage: %s [--mutations N] [--seed S] FILE|DIR ...\n", argv[0]);
    return 2;
  }
  std::mt19937_64 rng(seed);
  long runs = 0;
  // BV_FUZZ_SAVE=FILE: every input is written there before it runs, so the one a crash stops at
  // can be replayed alone (as libFuzzer saves its crash-* files).
  const char* save = std::getenv("BV_FUZZ_SAVE");
  auto run = [&](const std::vector<std::uint8_t>& b) {
    if (save)
      std::ofstream(save, std::ios::binary | std::ios::trunc)
          .write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
    LLVMFuzzerTestOneInput(b.data(), b.size());
  };
  for (const std::string& f : files) {
    const std::vector<std::uint8_t> bytes = readBytes(f);
    run(bytes);
    ++runs;
    for (long m = 0; m < mutations; ++m, ++runs) run(mutate(bytes, rng));
  }
  std::printf("%ld inputs from %zu seed file(s), no crash\n", runs, files.size());
  return 0;
}

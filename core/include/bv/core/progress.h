#pragma once
// Progress of a long job on stderr: "simulate: 120/1000 (12.0 %) 8.3/s, elapsed 14 s, ETA 1 min 46 s".
// On a terminal the line is redrawn in place; otherwise (a log file, CI) one line is printed per
// interval; silent under -q (a log level above info). advance() is thread-safe and cheap; it never
// blocks on printing.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <mutex>
#include <string>

namespace bv {

class Progress {
 public:
  struct Options {
    double intervalSeconds = -1.0;  // < 0: 0.2 s on a terminal, 5 s otherwise
    std::FILE* out = stderr;        // nullptr: silent
    bool redrawInPlace = false;     // set automatically when `out` is a terminal
  };

  Progress(std::string label, std::uint64_t total);
  Progress(std::string label, std::uint64_t total, Options options);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void advance(std::uint64_t n = 1);
  // Prints the final line (once); called by the destructor too.
  void finish();
  std::uint64_t done() const { return done_.load(std::memory_order_relaxed); }

  // The text of one progress line; exposed for tests.
  static std::string formatLine(const std::string& label, std::uint64_t done, std::uint64_t total,
                                double elapsedSeconds);
  static std::string formatDuration(double seconds);

 private:
  void print(bool final);

  std::string label_;
  std::uint64_t total_;
  Options options_;
  std::chrono::steady_clock::time_point start_;
  std::atomic<std::uint64_t> done_{0};
  std::atomic<std::int64_t> nextPrintNs_{0};
  std::mutex printMutex_;
  bool finished_ = false;
};

}  // namespace bv

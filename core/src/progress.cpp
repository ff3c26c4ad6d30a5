#include "bv/core/progress.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cmath>

namespace bv {

namespace {

// The default: stderr, silent under -q (the log level above info) like every info line.
Progress::Options defaultOptions() {
  Progress::Options o;
  if (!spdlog::default_logger_raw()->should_log(spdlog::level::info)) o.out = nullptr;
  return o;
}

}  // namespace

Progress::Progress(std::string label, std::uint64_t total) : Progress(std::move(label), total, defaultOptions()) {}

Progress::Progress(std::string label, std::uint64_t total, Options options)
    : label_(std::move(label)), total_(total), options_(options), start_(std::chrono::steady_clock::now()) {
  if (options_.out && isatty(fileno(options_.out))) options_.redrawInPlace = true;
  if (options_.intervalSeconds < 0) options_.intervalSeconds = options_.redrawInPlace ? 0.2 : 5.0;
  nextPrintNs_ = static_cast<std::int64_t>(options_.intervalSeconds * 1e9);
}

Progress::~Progress() {
  finish();
}

std::string Progress::formatDuration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const auto s = static_cast<long long>(std::llround(seconds));
  char buf[64];
  if (s < 60)
    std::snprintf(buf, sizeof buf, "%lld s", s);
  else if (s < 3600)
    std::snprintf(buf, sizeof buf, "%lld min %lld s", s / 60, s % 60);
  else
    std::snprintf(buf, sizeof buf, "%lld h %lld min", s / 3600, (s % 3600) / 60);
  return buf;
}

std::string Progress::formatLine(const std::string& label, std::uint64_t done, std::uint64_t total,
                                 double elapsedSeconds) {
  const double rate = elapsedSeconds > 0 ? static_cast<double>(done) / elapsedSeconds : 0.0;
  char buf[256];
  std::string line = label + ": " + std::to_string(done) + "/" + std::to_string(total);
  if (total > 0) {
    std::snprintf(buf, sizeof buf, " (%.1f %%)", 100.0 * static_cast<double>(done) / static_cast<double>(total));
    line += buf;
  }
  std::snprintf(buf, sizeof buf, " %.3g/s, elapsed %s", rate, formatDuration(elapsedSeconds).c_str());
  line += buf;
  if (done < total) {
    const double eta = rate > 0 ? static_cast<double>(total - done) / rate : -1.0;
    line += ", ETA " + formatDuration(eta);
  }
  return line;
}

void Progress::advance(std::uint64_t n) {
  done_.fetch_add(n, std::memory_order_relaxed);
  if (!options_.out) return;
  const auto nowNs =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - start_).count();
  if (nowNs < nextPrintNs_.load(std::memory_order_relaxed)) return;
  std::unique_lock<std::mutex> lock(printMutex_, std::try_to_lock);
  if (!lock.owns_lock() || finished_) return;
  nextPrintNs_.store(nowNs + static_cast<std::int64_t>(options_.intervalSeconds * 1e9), std::memory_order_relaxed);
  print(false);
}

void Progress::finish() {
  std::lock_guard<std::mutex> lock(printMutex_);
  if (finished_) return;
  finished_ = true;
  if (options_.out) print(true);
}

void Progress::print(bool final) {
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const std::string line = formatLine(label_, done(), total_, elapsed);
  if (options_.redrawInPlace)
    std::fprintf(options_.out, "\r\033[K%s%s", line.c_str(), final ? "\n" : "");
  else
    std::fprintf(options_.out, "%s\n", line.c_str());
  std::fflush(options_.out);
}

}  // namespace bv

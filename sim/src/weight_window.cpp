#include "weight_window.h"

#include <algorithm>
#include <cmath>

namespace bv::sim::detail {

constexpr int kBands = scenes::kNumBands;

WeightWindow::WeightWindow(double durationSeconds)
    : bins_(std::max(1, static_cast<int>(std::ceil(durationSeconds / kBinSeconds)))), total_(size(), 0.0) {}

void WeightWindow::addPilot(std::vector<double>& tallies, double seconds, const Bands& energy) const {
  if (!(seconds >= 0.0)) return;
  const int bin = static_cast<int>(seconds / kBinSeconds);
  if (bin >= bins_) return;
  double* t = &tallies[static_cast<std::size_t>(bin) * (kBands + 1)];
  for (int b = 0; b < kBands; ++b) t[b] += energy[b];
  t[kBands] += 1.0;
}

void WeightWindow::reduce(const std::vector<double>& tallies) {
  for (std::size_t i = 0; i < total_.size(); ++i) total_[i] += tallies[i];
}

void WeightWindow::finish() {
  inverseMean_.assign(static_cast<std::size_t>(bins_) * kBands, 0.0);
  for (int i = 0; i < bins_; ++i) {
    const double* t = &total_[static_cast<std::size_t>(i) * (kBands + 1)];
    if (t[kBands] < kMinPilotHits) continue;
    for (int b = 0; b < kBands; ++b)
      if (t[b] > 0.0) inverseMean_[static_cast<std::size_t>(i) * kBands + b] = t[kBands] / t[b];
  }
}

double WeightWindow::ratio(double seconds, const Bands& energy) const {
  if (inverseMean_.empty() || !(seconds >= 0.0)) return 0.0;
  const int bin = static_cast<int>(seconds / kBinSeconds);
  if (bin >= bins_) return 0.0;
  const double* inv = &inverseMean_[static_cast<std::size_t>(bin) * kBands];
  double r = 0.0;
  for (int b = 0; b < kBands; ++b) {
    if (inv[b] == 0.0) return 0.0;  // a band without a mean: no judgement
    r = std::max(r, energy[b] * inv[b]);
  }
  return r;
}

}  // namespace bv::sim::detail

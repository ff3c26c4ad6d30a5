#include "secondary_calibration.h"

#include <algorithm>
#include <cmath>

namespace bv::sim::detail {

SecondaryCalibration::SecondaryCalibration(double durationSeconds)
    : bins_(std::max(1, static_cast<int>(std::ceil(durationSeconds / kBinSeconds)))), total_(size(), 0.0) {}

void SecondaryCalibration::add(std::vector<double>& tallies, Tally which, double delaySeconds,
                               const std::array<double, scenes::kNumBands>& energy) const {
  if (!(delaySeconds >= 0.0)) return;
  const int bin = static_cast<int>(delaySeconds / kBinSeconds);
  if (bin >= bins_) return;
  for (int b = 0; b < scenes::kNumBands; ++b) tallies[index(which, b, bin)] += energy[b];
}

void SecondaryCalibration::reduce(const std::vector<double>& tallies) {
  for (std::size_t i = 0; i < total_.size(); ++i) total_[i] += tallies[i];
}

void SecondaryCalibration::finish() {
  factors_.assign(static_cast<std::size_t>(scenes::kNumBands) * bins_, 1.0);
  std::vector<double> sphere(bins_ + 1), secondary(bins_ + 1);  // prefix sums of D + S and D + Q
  for (int b = 0; b < scenes::kNumBands; ++b) {
    for (int i = 0; i < bins_; ++i) {
      const double rain = total_[index(kRain, b, i)];
      sphere[i + 1] = sphere[i] + rain + total_[index(kSphere, b, i)];
      secondary[i + 1] = secondary[i] + rain + total_[index(kSecondary, b, i)];
    }
    for (int i = 0; i < bins_; ++i) {
      const double t = (i + 0.5) * kBinSeconds;
      const int h = std::max(1, static_cast<int>(kWindowFraction * t / kBinSeconds));
      const int lo = std::max(0, i - h), hi = std::min(bins_, i + h + 1);
      const double q = secondary[hi] - secondary[lo], s = sphere[hi] - sphere[lo];
      if (q > 0.0) factors_[static_cast<std::size_t>(b) * bins_ + i] = s / q;
    }
  }
}

double SecondaryCalibration::factor(int band, double seconds) const {
  if (factors_.empty() || !(seconds >= 0.0)) return 1.0;
  const int bin = std::min(bins_ - 1, static_cast<int>(seconds / kBinSeconds));
  return factors_[static_cast<std::size_t>(band) * bins_ + bin];
}

}  // namespace bv::sim::detail

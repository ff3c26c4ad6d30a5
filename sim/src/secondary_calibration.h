#pragma once
// The level calibration of the secondary-source estimator (PropagationConfig::LateEstimator).
//
// Secondary sources assume that the field a reflection radiates into is diffuse; where it is not
// (the office: an absorbing ceiling and carpet, long-lived horizontal paths) their level is off by
// up to 2 dB per band (bench/bench_time_to_error.cpp). The receiver sphere is unbiased but noisy.
// Both are tallied from the same rays, per band in 1 ms bins, with the diffuse rain that both
// share:
//   D  the diffuse rain ((1 - a) s, every ray),
//   Q  the secondary sources' remainder ((1 - a) (1 - s), the reflections no image source carries),
//   S  the sphere's estimate of that remainder.
// The statistical response (D + Q, what was deposited) is then scaled per band and time by
//   k(t) = sum_w (D + S) / sum_w (D + Q),  w = the bins within +-kWindowFraction t of t,
// a ratio estimator (Cochran, Sampling Techniques, ch. 6): consistent, its level the sphere's over
// the window, its shape within the window the secondary sources'.
#include <array>
#include <cstddef>
#include <vector>

#include "bv/scenes/scene.h"

namespace bv::sim::detail {

class SecondaryCalibration {
 public:
  static constexpr double kBinSeconds = 0.001;
  static constexpr double kWindowFraction = 0.5;
  enum Tally { kRain = 0, kSecondary = 1, kSphere = 2, kTallies = 3 };

  explicit SecondaryCalibration(double durationSeconds);

  // The layout of one batch's tallies (zeros), and one deposit into them.
  std::vector<double> emptyTallies() const { return std::vector<double>(size(), 0.0); }
  void add(std::vector<double>& tallies, Tally which, double delaySeconds,
           const std::array<double, scenes::kNumBands>& energy) const;
  // Adds a batch's tallies to the total (call in batch order: the sums' bytes follow it).
  void reduce(const std::vector<double>& tallies);
  // After every batch: the factors per band and bin.
  void finish();
  // The factor of band `band` at `seconds` (1 where nothing was tallied).
  double factor(int band, double seconds) const;

 private:
  std::size_t size() const { return static_cast<std::size_t>(kTallies) * scenes::kNumBands * bins_; }
  std::size_t index(Tally which, int band, int bin) const {
    return (static_cast<std::size_t>(which) * scenes::kNumBands + band) * bins_ + bin;
  }
  int bins_;
  std::vector<double> total_;
  std::vector<double> factors_;  // [band][bin]
};

}  // namespace bv::sim::detail

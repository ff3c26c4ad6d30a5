#pragma once
// A weight window in time for the rays that no image source carries (PropagationConfig::
// weightWindow): importance splitting and Russian roulette against the mean ray energy at the
// ray's time, per band (T. E. Booth, "A weight (importance) window for Monte Carlo", MCNP's
// weight windows, LA-UR-06-3719; in room acoustics the same idea as Vorlaender's "ray splitting").
//
// The late field's noise is the number of rays that reach its long-lived paths (in the office:
// those that miss the absorbing ceiling and carpet), not the noise of each deposit. A ray whose
// energy in some band is kSplitAbove x the mean of the rays at its time is split, at a reflection
// that scatters, into copies of equal share that choose their continuations independently; a ray
// below the mean in every band survives with probability ratio (its largest energy / the mean)
// and then carries the mean. Both keep every band's expected energy exact. The copies never take
// a batch's rays in flight past its own count: the work per bounce stays that of the rays asked
// for. The means come from a pilot, the first eighth of the batches in batch order, traced without
// the window, so the bytes follow the config alone (any thread count).
//
// What it gains (the seed spread and the tail level error per band) and what it costs are measured
// by bench/bench_time_to_error.cpp --spread against the same estimator without it (numbers in
// docs/results/README.md).
#include <array>
#include <cstddef>
#include <vector>

#include "bv/scenes/scene.h"

namespace bv::sim::detail {

class WeightWindow {
 public:
  using Bands = std::array<double, scenes::kNumBands>;
  static constexpr double kBinSeconds = 0.005;
  static constexpr double kSplitAbove = 4.0;
  static constexpr double kSplitShare = 2.0;  // a copy's energy, as a multiple of the mean
  static constexpr double kRouletteBelow = 1.0;
  static constexpr int kMaxCopies = 8;
  static constexpr int kMinPilotHits = 32;  // a bin's mean needs this many pilot hits

  explicit WeightWindow(double durationSeconds);

  // A batch's pilot tallies (zeros), one hit's incident energy into them, their sum in batch order.
  std::vector<double> emptyTallies() const { return std::vector<double>(size(), 0.0); }
  void addPilot(std::vector<double>& tallies, double seconds, const Bands& energy) const;
  void reduce(const std::vector<double>& tallies);
  void finish();

  // max over bands of energy / mean at `seconds`; 0 where the pilot has no mean (no action).
  double ratio(double seconds, const Bands& energy) const;

 private:
  std::size_t size() const { return static_cast<std::size_t>(bins_) * (scenes::kNumBands + 1); }
  int bins_;
  std::vector<double> total_;        // per bin: kNumBands energy sums, then the hit count
  std::vector<double> inverseMean_;  // per bin and band: 1 / mean (0: unknown)
};

}  // namespace bv::sim::detail

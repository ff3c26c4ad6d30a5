// The late field's direction bins and its smoothing in time.
#include <algorithm>
#include <cmath>
#include <vector>

#include "bv/sim/propagation.h"

namespace bv::sim {

constexpr int kBands = scenes::kNumBands;

int LateField::directionBin(const Vec3& d) {
  int axis = 0;
  if (std::abs(d.y()) > std::abs(d[axis])) axis = 1;
  if (std::abs(d.z()) > std::abs(d[axis])) axis = 2;
  return 2 * axis + (d[axis] < 0 ? 1 : 0);
}

Vec3 LateField::binDirection(int bin) {
  Vec3 d = Vec3::Zero();
  d[bin / 2] = (bin % 2) ? -1.0 : 1.0;
  return d;
}

double LateField::totalEnergy(int band) const {
  double sum = 0;
  for (int i = 0; i < binCount; ++i)
    for (int d = 0; d < kDirectionBins; ++d) sum += at(i, d, band);
  return sum;
}

// For E_j = E_i exp(-d (j - i)) the halves' sums are L = E_i sum_{k=1..h} exp(d k) and
// R = E_i sum_{k=1..h} exp(-d k), so L / R = exp(d (h + 1)), and the window's sum over
// sum_{k=-h..h} exp(-d k) is E_i, whatever d.
void smoothLateField(LateField& late, double fraction) {
  const int n = late.binCount;
  if (n < 3 || !(fraction > 0)) return;
  constexpr int D = LateField::kDirectionBins;
  const std::vector<double> raw = late.energy;
  auto rawAt = [&](int i, int d, int b) { return raw[(static_cast<std::size_t>(i) * D + d) * kBands + b]; };
  std::vector<int> half(n);
  for (int i = 0; i < n; ++i) {
    const double t = late.startSeconds + (i + 0.5) * late.binSeconds;
    half[i] = std::min({static_cast<int>(fraction * t / late.binSeconds), i, n - 1 - i});
  }
  // Window sums added directly, not as differences of running sums: a tail 100 dB below the
  // field's start keeps its precision.
  std::vector<double> total(n);
  for (int b = 0; b < kBands; ++b) {
    for (int i = 0; i < n; ++i) {
      double t = 0;
      for (int d = 0; d < D; ++d) t += rawAt(i, d, b);
      total[i] = t;
    }
    for (int i = 0; i < n; ++i) {
      const int h = half[i];
      if (h == 0) continue;
      // The decay from halves of twice the window (where the field allows): less noise in d,
      // whose spread would bias the quotient low (the weight is convex in d).
      const int hd = std::min({2 * h, i, n - 1 - i});
      double left = 0, right = 0;
      for (int k = 1; k <= hd; ++k) left += total[i - k], right += total[i + k];
      // |d h| <= 20: a window spanning at most e^40 in level.
      const double d = left > 0 && right > 0 ? std::clamp(std::log(left / right) / (hd + 1), -20.0 / h, 20.0 / h) : 0.0;
      // sum_{k=-h..h} exp(-d k) = exp(d h) (1 - exp(-d (2h + 1))) / (1 - exp(-d)).
      const double weight =
          std::abs(d) < 1e-12 ? 2.0 * h + 1.0 : std::exp(d * h) * (std::expm1(-d * (2.0 * h + 1.0)) / std::expm1(-d));
      for (int dir = 0; dir < D; ++dir) {
        double sum = 0;
        for (int k = -h; k <= h; ++k) sum += rawAt(i + k, dir, b);
        late.at(i, dir, b) = sum / weight;
      }
    }
    // Each direction keeps its energy in the band exactly: the smoothing moves energy in time
    // (it would lose about 1 %: the weight is convex in the noisy d).
    for (int dir = 0; dir < D; ++dir) {
      double before = 0, after = 0;
      for (int i = 0; i < n; ++i) before += rawAt(i, dir, b), after += late.at(i, dir, b);
      if (!(after > 0)) continue;
      const double scale = before / after;
      for (int i = 0; i < n; ++i) late.at(i, dir, b) *= scale;
    }
  }
}

}  // namespace bv::sim

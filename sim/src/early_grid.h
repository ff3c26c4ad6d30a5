#pragma once
#include <algorithm>
#include <cstdint>
#include <vector>

#include "bv/core/rng.h"

#include "propagation_detail.h"

namespace bv::sim::detail {

// The early statistical arrivals merged per cell (PropagationConfig::earlyBinSeconds and
// earlyDirectionCells), filled batch by batch in batch order: the sums, hence the bytes, do not
// depend on the thread count.
class EarlyGrid {
 public:
  EarlyGrid(double binSeconds, int directionCells, double splitSeconds)
      : bin_(binSeconds),
        m_(directionCells),
        directions_(6ull * directionCells * directionCells),
        index_((static_cast<std::size_t>(splitSeconds / binSeconds) + 1) * directions_, 0) {}

  // Arrivals are added in their order (so are the sums, bit for bit). The index and the cells
  // are far larger than the caches and are hit at random: the keys and weights come first, and
  // each add prefetches the index slot kIndexAhead arrivals ahead and the cell kCellAhead ahead.
  void add(const Arrivals& arrivals) {
    constexpr std::size_t kIndexAhead = 16, kCellAhead = 4;
    constexpr std::uint64_t kSkip = ~std::uint64_t{0};  // an arrival without energy
    keyed_.resize(arrivals.size());
    for (std::size_t i = 0; i < arrivals.size(); ++i) {
      const Arrival& a = arrivals[i];
      double w = 0;
      for (int b = 0; b < kBands; ++b) w += a.energy[b];
      keyed_[i] = {w > 0 ? timeBin(a.delaySeconds) * directions_ + directionCell(a.directionWorld) : kSkip, w};
    }
    for (std::size_t i = 0; i < arrivals.size(); ++i) {
      if (i + kIndexAhead < keyed_.size() && keyed_[i + kIndexAhead].key != kSkip)
        __builtin_prefetch(&index_[keyed_[i + kIndexAhead].key]);
      if (i + kCellAhead < keyed_.size() && keyed_[i + kCellAhead].key != kSkip) {
        const std::uint32_t ahead = index_[keyed_[i + kCellAhead].key];
        if (ahead != 0) __builtin_prefetch(&cells_[ahead - 1], 1);
      }
      const auto [key, w] = keyed_[i];
      if (key == kSkip) continue;
      const Arrival& a = arrivals[i];
      std::uint32_t& slot = index_[key];  // the cell's position in cells_ plus one, 0: none yet
      if (slot == 0) {
        cells_.push_back(Cell{key, {}, 0.0, 0.0, Vec3::Zero(), a.order});
        slot = static_cast<std::uint32_t>(cells_.size());
      }
      Cell& c = cells_[slot - 1];
      for (int b = 0; b < kBands; ++b) c.energy[b] += a.energy[b];
      c.weight += w;
      c.weightedDelay += w * a.delaySeconds;
      c.weightedDirection += w * a.directionWorld;
      c.order = std::min(c.order, a.order);
    }
  }

  // One arrival per cell, sorted by delay (ties in the cells' order of first arrival, itself
  // fixed by the batch order).
  Arrivals arrivals(std::uint64_t seed) const {
    Arrivals out;
    out.reserve(cells_.size());
    for (const Cell& c : cells_) {
      Arrival& a = out.emplace_back();
      a.delaySeconds = c.weightedDelay / c.weight;
      for (int b = 0; b < kBands; ++b) a.energy[b] = static_cast<float>(c.energy[b]);
      // Arrivals within one cube-map cell (at most 90 degrees apart): the weighted sum of unit
      // vectors does not vanish.
      a.directionWorld = c.weightedDirection.normalized();
      Rng rng = Rng::keyed(seed, kEarlyCellStream, c.key);
      a.sign = (rng.nextU32() & 1u) ? 1.0f : -1.0f;
      a.kind = ArrivalKind::Diffuse;
      a.order = c.order;
    }
    // The order of a stable sort by delay, in linear time: a stable counting sort by the delay's
    // time bin (a monotone function of the delay, so equal delays share a bin), then a stable
    // sort by delay inside each bin (a few arrivals: at most one per direction cell).
    const std::size_t bins = index_.size() / directions_;
    std::vector<std::size_t> start(bins + 1, 0);
    for (const Arrival& a : out) ++start[timeBin(a.delaySeconds) + 1];
    for (std::size_t b = 0; b < bins; ++b) start[b + 1] += start[b];
    Arrivals sorted(out.size());
    std::vector<std::size_t> next(start.begin(), start.end() - 1);
    for (const Arrival& a : out) sorted[next[timeBin(a.delaySeconds)]++] = a;
    for (std::size_t b = 0; b < bins; ++b)
      if (start[b + 1] - start[b] > 1)
        std::stable_sort(sorted.begin() + static_cast<std::ptrdiff_t>(start[b]),
                         sorted.begin() + static_cast<std::ptrdiff_t>(start[b + 1]),
                         [](const Arrival& x, const Arrival& y) { return x.delaySeconds < y.delaySeconds; });
    return sorted;
  }

 private:
  struct Cell {
    std::uint64_t key;
    Bands energy;
    double weight, weightedDelay;
    Vec3 weightedDirection;
    std::uint8_t order;
  };
  // The time bin of a delay, clamped to the grid in double before the cast (non-decreasing in the
  // delay).
  std::uint64_t timeBin(double delaySeconds) const {
    const double last = static_cast<double>(index_.size() / directions_ - 1);
    return static_cast<std::uint64_t>(std::clamp(delaySeconds / bin_, 0.0, last));
  }
  // Cube face by the largest component, then an m x m grid on the face.
  std::uint64_t directionCell(const Vec3& d) const {
    const int face = LateField::directionBin(d);
    const int axis = face / 2;
    const double inv = 1.0 / std::abs(d[axis]);
    const double u = d[(axis + 1) % 3] * inv, v = d[(axis + 2) % 3] * inv;  // in [-1, 1]
    auto cell = [&](double x) { return std::clamp(static_cast<int>((x + 1.0) * 0.5 * m_), 0, m_ - 1); };
    return static_cast<std::uint64_t>((face * m_ + cell(u)) * m_ + cell(v));
  }
  double bin_;
  int m_;
  std::uint64_t directions_;
  std::vector<std::uint32_t> index_;  // per (time bin, direction cell)
  std::vector<Cell> cells_;
  struct Keyed {
    std::uint64_t key;  // cell, or kSkip
    double weight;      // the arrival's energy summed over bands
  };
  std::vector<Keyed> keyed_;  // add()'s scratch
};

}  // namespace bv::sim::detail

// First-order edge diffraction in propagate(): every wedge of the scene that both the source and
// the receiver see, its BTM response (bv/sim/diffraction.h) as arrivals.
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "propagation_detail.h"

namespace bv::sim::detail {
namespace {

// Visibility along an edge is tested at the middles of this many equal pieces at most, each at
// most kVisibilityStep long: a piece whose middle the source or the receiver does not see
// contributes nothing.
constexpr int kMaxVisibilityPieces = 8;
constexpr double kVisibilityStep = 0.25;  // metres
// The points tested stand this far off the edge, along the wedge's bisector, in the air.
constexpr double kEdgeStandOff = 1e-3;  // metres

Arrivals wedgeArrivals(const Context& ctx, const Wedge& w, std::uint64_t& rays) {
  const Vec3& s = ctx.source->positionWorld;
  const Vec3& r = ctx.receiver;
  const Wedge::Cylindrical cs = w.cylindrical(s), cr = w.cylindrical(r);
  if (cs.theta > w.exteriorAngle || cr.theta > w.exteriorAngle) return {};  // behind a face
  const int pieces = std::clamp(static_cast<int>(std::ceil(w.length / kVisibilityStep)), 1, kMaxVisibilityPieces);
  std::array<bool, kMaxVisibilityPieces> seen{};
  bool any = false;
  const Vec3 off = kEdgeStandOff * w.bisector();
  for (int j = 0; j < pieces; ++j) {
    const Vec3 p = w.point((j + 0.5) * w.length / pieces) + off;
    rays += 1;
    seen[j] = segmentClear(ctx, p, s);
    if (seen[j]) {
      rays += 1;
      seen[j] = segmentClear(ctx, p, r);
    }
    any = any || seen[j];
  }
  if (!any) return {};
  EdgeResponseConfig cfg;
  cfg.binSeconds = ctx.config->diffractionBinSeconds;
  cfg.maxSeconds = ctx.config->durationSeconds;
  cfg.relativeFloor = kDiffractionFloor;
  Arrivals out;
  for (const EdgeResponseBin& bin : edgeResponse(w, s, r, ctx.c, cfg)) {
    const int j = std::min(pieces - 1, static_cast<int>(bin.z / w.length * pieces));
    if (!seen[j] || bin.amplitude == 0.0) continue;  // bin.z lies on the edge, [0, length]
    const Vec3 p = w.point(bin.z);
    const Vec3 toEdge = p - s;
    const double m = toEdge.norm(), l = (r - p).norm();
    const double gain = ctx.source->directivity.energyGain(ctx.source->forwardWorld, toEdge / m);
    Bands e;
    for (int b = 0; b < kBands; ++b) e[b] = gain * bin.amplitude * bin.amplitude;
    applyAir(ctx, m + l, e);
    Arrival a;
    a.delaySeconds = bin.delaySeconds;
    for (int b = 0; b < kBands; ++b) a.energy[b] = static_cast<float>(e[b]);
    a.sign = bin.amplitude < 0 ? -1.0f : 1.0f;
    a.directionWorld = (p - r).normalized();
    a.kind = ArrivalKind::Diffracted;
    out.push_back(a);
  }
  return out;
}

}  // namespace

Arrivals diffractedArrivals(const Context& ctx, PropagationStats& stats) {
  const std::vector<Wedge>& wedges = ctx.scene->wedges();
  std::vector<Arrivals> per(wedges.size());
  std::vector<std::uint64_t> rays(wedges.size(), 0);
  tbb::parallel_for(std::size_t{0}, wedges.size(),
                    [&](std::size_t i) { per[i] = wedgeArrivals(ctx, wedges[i], rays[i]); });
  Arrivals all;
  for (std::size_t i = 0; i < wedges.size(); ++i) {
    stats.diffractionRays += rays[i];
    if (!per[i].empty()) ++stats.diffractingEdges;
    all.insert(all.end(), per[i].begin(), per[i].end());
  }
  std::stable_sort(all.begin(), all.end(),
                   [](const Arrival& a, const Arrival& b) { return a.delaySeconds < b.delaySeconds; });
  return all;
}

}  // namespace bv::sim::detail

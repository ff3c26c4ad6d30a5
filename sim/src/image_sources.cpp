// Exact specular paths: a plane sequence rebuilt by mirroring the source (validateSpecular), and
// the exhaustive enumeration up to the complete order.
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <optional>

#include "propagation_detail.h"

namespace bv::sim::detail {
namespace {

bool insideTriangle(const scenes::Scene& scene, std::uint32_t t, const Vec3& p) {
  const auto& tri = scene.triangles[t];
  const Vec3 a = scene.vertex(tri[0]), b = scene.vertex(tri[1]), c = scene.vertex(tri[2]);
  const Vec3 e0 = b - a, e1 = c - a, w = p - a;
  const double d00 = e0.dot(e0), d01 = e0.dot(e1), d11 = e1.dot(e1);
  const double d20 = w.dot(e0), d21 = w.dot(e1);
  const double det = d00 * d11 - d01 * d01;
  if (det <= 0) return false;
  const double v = (d11 * d20 - d01 * d21) / det;
  const double u = (d00 * d21 - d01 * d20) / det;
  return v >= -kBaryEps && u >= -kBaryEps && u + v <= 1.0 + kBaryEps;
}

}  // namespace

// Each plane sequence once, sorted (equal sequences are the same validated path).
void uniqueBySequence(std::vector<SpecularPath>& paths) {
  std::sort(paths.begin(), paths.end(),
            [](const SpecularPath& a, const SpecularPath& b) { return a.sequence < b.sequence; });
  paths.erase(std::unique(paths.begin(), paths.end(),
                          [](const SpecularPath& a, const SpecularPath& b) { return a.sequence == b.sequence; }),
              paths.end());
}

// Rebuilds the exact image-source path of `seq`; returns false when it is not a valid path.
bool validateSpecular(const Context& ctx, const PlaneSequence& seq, SpecularPath& path, PropagationStats& stats) {
  const AcousticScene& as = *ctx.scene;
  const scenes::Scene& scene = as.scene();
  const auto& planes = as.planes();
  std::array<Vec3, PropagationConfig::kMaxSpecularOrder + 1> images;
  images[0] = ctx.source->positionWorld;
  for (int j = 0; j < seq.order; ++j) images[j + 1] = mirror(images[j], planes[seq.planes[j]]);

  std::array<Vec3, PropagationConfig::kMaxSpecularOrder> points;
  std::array<std::uint32_t, PropagationConfig::kMaxSpecularOrder> triangles{};
  Vec3 x = ctx.receiver;
  for (int j = seq.order; j >= 1; --j) {
    const AcousticScene::Plane& plane = planes[seq.planes[j - 1]];
    const Vec3& target = images[j];
    const double sx = plane.normal.dot(x) - plane.offset;
    const double st = plane.normal.dot(target) - plane.offset;
    Vec3 p;
    if (std::abs(sx) >= kSurfaceEps) {
      // The segment towards the image must cross the plane strictly between its ends.
      if (!(sx * st < 0.0)) return false;
      p = x + (sx / (sx - st)) * (target - x);
    } else {
      // x lies on this plane too: a reflection at an edge or a corner, where consecutive
      // reflection points coincide. Valid when the last path point off this plane and the image
      // lie on opposite sides (the same image is also reached by the other plane order; the
      // duplicates are merged by image position).
      if (j == seq.order) return false;  // the receiver on a reflecting plane
      double side = 0;
      for (int i = j; i < seq.order && std::abs(side) < kSurfaceEps; ++i)
        side = plane.normal.dot(points[i]) - plane.offset;
      if (std::abs(side) < kSurfaceEps) side = plane.normal.dot(ctx.receiver) - plane.offset;
      if (!(side * st < 0.0)) return false;
      p = x;
    }
    std::uint32_t found = TraceHit::kNoHit;
    for (std::uint32_t t : plane.triangles)
      if (insideTriangle(scene, t, p)) {
        found = t;
        break;
      }
    if (found == TraceHit::kNoHit) return false;
    ++stats.validationRays;
    if (!segmentClear(ctx, x, p)) return false;
    points[j - 1] = p;
    triangles[j - 1] = found;
    x = p;
  }
  ++stats.validationRays;
  if (!segmentClear(ctx, x, ctx.source->positionWorld)) return false;

  const Vec3 toImage = images[seq.order] - ctx.receiver;
  const double length = toImage.norm();
  const Vec3 firstLeg = (seq.order > 0 ? points[0] : ctx.receiver) - ctx.source->positionWorld;
  const double gain = ctx.source->directivity.energyGain(ctx.source->forwardWorld, firstLeg.normalized());
  Bands energy;
  for (int b = 0; b < kBands; ++b) energy[b] = gain * std::exp(-ctx.air[b] * length) / (length * length);
  for (int j = 0; j < seq.order; ++j) {
    const scenes::Material& m = scene.materials[scene.triangleMaterial[triangles[j]]];
    for (int b = 0; b < kBands; ++b)
      energy[b] *= (1.0 - static_cast<double>(m.absorption[b])) * (1.0 - static_cast<double>(m.scattering[b]));
  }
  // A path that reflects only diffusely (scattering 1) or into a full absorber carries nothing.
  if (std::all_of(energy.begin(), energy.end(), [](double e) { return e <= 0.0; })) return false;
  path.sequence = seq;
  path.image = images[seq.order];
  Arrival& a = path.arrival;
  a.delaySeconds = length / ctx.c;
  for (int b = 0; b < kBands; ++b) a.energy[b] = static_cast<float>(energy[b]);
  a.sign = 1.0f;
  a.directionWorld = toImage / length;
  a.kind = ArrivalKind::Specular;
  a.order = static_cast<std::uint8_t>(seq.order);
  return true;
}

// ---------------------------------------------------------------------------------------------
// Exhaustive image-source enumeration up to the complete order.

// The highest order k <= specularOrder whose unpruned enumeration, sum over j <= k of
// P (P - 1)^(j - 1) sequences, fits the budget.
int completeOrderFor(std::size_t planeCount, const PropagationConfig& cfg) {
  const double p = static_cast<double>(planeCount);
  double level = p, total = 0;
  int k = 0;
  while (k < cfg.specularOrder && p > 0) {
    total += level;
    if (total > static_cast<double>(cfg.specularCompleteBudget)) break;
    ++k;
    level *= std::max(0.0, p - 1);
  }
  return k;
}

// For planes p, q: the range of the signed distances to p of q's vertices. A reflection on p
// followed by one on q needs q's reflection point on the side of p the sound arrived from, and p's
// on the side of q it arrives at q from (the backward extension of the leg p -> q stays on that
// side of q, and ends at the image that was mirrored in q). Points within kSurfaceEps of a plane
// count as on both sides, so an edge or a corner path is never pruned.
class PlaneReach {
 public:
  explicit PlaneReach(const AcousticScene& as) : count_(as.planes().size()), range_(count_ * count_) {
    const scenes::Scene& scene = as.scene();
    const auto& planes = as.planes();
    std::vector<std::vector<Vec3>> vertices(count_);
    for (std::size_t q = 0; q < count_; ++q) {
      std::vector<std::uint32_t> ids;
      for (std::uint32_t t : planes[q].triangles)
        for (int k = 0; k < 3; ++k) ids.push_back(scene.triangles[t][k]);
      std::sort(ids.begin(), ids.end());
      ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
      for (std::uint32_t v : ids) vertices[q].push_back(scene.vertex(v));
    }
    tbb::parallel_for(std::size_t{0}, count_, [&](std::size_t p) {
      const AcousticScene::Plane& plane = planes[p];
      for (std::size_t q = 0; q < count_; ++q) {
        double lo = std::numeric_limits<double>::infinity(), hi = -lo;
        for (const Vec3& v : vertices[q]) {
          const double d = plane.normal.dot(v) - plane.offset;
          lo = std::min(lo, d);
          hi = std::max(hi, d);
        }
        range_[p * count_ + q] = {static_cast<float>(lo), static_cast<float>(hi)};
      }
    });
  }
  // Whether some vertex of q lies on side `sign` of p, or on p.
  bool reaches(std::size_t p, std::size_t q, double sign) const {
    const auto& [lo, hi] = range_[p * count_ + q];
    return sign > 0 ? hi > -kSurfaceEps : lo < kSurfaceEps;
  }

 private:
  std::size_t count_;
  std::vector<std::pair<float, float>> range_;  // P^2 pairs: floats (1e-6 m at 10 m, far below kSurfaceEps)
};

struct Enumeration {
  const Context* ctx;
  const PlaneReach* reach;
  std::vector<SpecularPath>* out;
  PropagationStats* stats;
  PlaneSequence sequence;
  std::array<Vec3, PropagationConfig::kMaxSpecularOrder + 1> images;

  // Extends sequence (order j, last image images[j]) by every plane that can follow.
  void extend(int j) {
    const auto& planes = ctx->scene->planes();
    for (std::uint32_t q = 0; q < planes.size(); ++q) {
      if (j > 0 && q == sequence.planes[j - 1]) continue;
      const AcousticScene::Plane& plane = planes[q];
      const double side = plane.normal.dot(images[j]) - plane.offset;
      if (std::abs(side) < kSurfaceEps) continue;  // the image on the plane: no reflection
      if (j > 0) {
        const std::uint32_t p = sequence.planes[j - 1];
        const AcousticScene::Plane& prev = planes[p];
        const double arrivedFrom = prev.normal.dot(images[j - 1]) - prev.offset;
        if (!reach->reaches(p, q, arrivedFrom) || !reach->reaches(q, p, side)) continue;
      }
      sequence.planes[j] = q;
      sequence.order = j + 1;
      images[j + 1] = mirror(images[j], plane);
      ++stats->candidatesTested;
      SpecularPath path;
      if (validateSpecular(*ctx, sequence, path, *stats)) out->push_back(path);
      if (j + 1 < ctx->completeOrder) extend(j + 1);
    }
    sequence.order = j;
  }
};

// Every valid image-source path up to ctx.completeOrder, in a fixed order whatever the threads.
std::vector<SpecularPath> enumerateSpecular(const Context& ctx, PropagationStats& stats) {
  const std::size_t count = ctx.scene->planes().size();
  if (ctx.completeOrder < 1 || count == 0) return {};
  std::optional<PlaneReach> reach;
  if (ctx.completeOrder >= 2) reach.emplace(*ctx.scene);
  std::vector<std::vector<SpecularPath>> byFirst(count);
  std::vector<PropagationStats> statsByFirst(count);
  tbb::parallel_for(std::size_t{0}, count, [&](std::size_t first) {
    const AcousticScene::Plane& plane = ctx.scene->planes()[first];
    const Vec3& source = ctx.source->positionWorld;
    if (std::abs(plane.normal.dot(source) - plane.offset) < kSurfaceEps) return;
    Enumeration e{&ctx, reach ? &*reach : nullptr, &byFirst[first], &statsByFirst[first], {}, {}};
    e.images[0] = source;
    e.images[1] = mirror(source, plane);
    e.sequence.planes[0] = static_cast<std::uint32_t>(first);
    e.sequence.order = 1;
    ++e.stats->candidatesTested;
    SpecularPath path;
    if (validateSpecular(ctx, e.sequence, path, *e.stats)) e.out->push_back(path);
    if (ctx.completeOrder >= 2) e.extend(1);
  });
  std::vector<SpecularPath> all;
  for (std::size_t i = 0; i < count; ++i) {
    all.insert(all.end(), byFirst[i].begin(), byFirst[i].end());
    stats.candidatesTested += statsByFirst[i].candidatesTested;
    stats.validationRays += statsByFirst[i].validationRays;
  }
  return all;
}

}  // namespace bv::sim::detail

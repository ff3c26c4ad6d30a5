#pragma once
// What the parts of propagate() share (sim/src: propagation.cpp runs the stages, ray_batch.cpp
// traces the rays, image_sources.cpp finds the exact specular paths, acoustic_scene.cpp holds the
// scene's planes, late_field.cpp the late histogram): constants, the per-call context, the
// per-batch results.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "bv/sim/diffraction.h"
#include "bv/sim/propagation.h"

#include "secondary_calibration.h"
#include "weight_window.h"

namespace bv::sim::detail {

constexpr int kBands = scenes::kNumBands;
using Bands = std::array<double, kBands>;

// Stream ids of the keyed RNG (the first id after the seed).
constexpr std::uint64_t kRayStream = 0x7261790000000001ull;
constexpr std::uint64_t kEarlyCellStream = 0x6561726c79000001ull;  // the signs of merged early cells
constexpr std::uint64_t kSplitStream = 0x73706c6974000001ull;      // the copies of split rays

// Offsets of ray origins from surfaces and of segment ends in occlusion tests, metres: far above
// float rounding at room scale (1e-6 m at 10 m), far below any geometric feature.
constexpr double kSurfaceEps = 1e-4;
// Barycentric tolerance of the inside-triangle test of a reflection point: inclusive, so a
// reflection exactly on an edge is inside both triangles (and deduplicated afterwards).
constexpr double kBaryEps = 1e-7;

inline Vec3 mirror(const Vec3& p, const AcousticScene::Plane& plane) {
  return p - 2.0 * (plane.normal.dot(p) - plane.offset) * plane.normal;
}

struct PlaneSequence {
  std::array<std::uint32_t, PropagationConfig::kMaxSpecularOrder> planes{};
  int order = 0;
  bool operator==(const PlaneSequence& o) const {
    return order == o.order && std::equal(planes.begin(), planes.begin() + order, o.planes.begin());
  }
  bool operator<(const PlaneSequence& o) const {
    if (order != o.order) return order < o.order;
    return std::lexicographical_compare(planes.begin(), planes.begin() + order, o.planes.begin(),
                                        o.planes.begin() + order);
  }
};
struct PlaneSequenceHash {
  std::size_t operator()(const PlaneSequence& s) const {
    std::uint64_t h = 1469598103934665603ull ^ static_cast<std::uint64_t>(s.order);
    for (int i = 0; i < s.order; ++i) h = (h ^ s.planes[i]) * 1099511628211ull;
    return static_cast<std::size_t>(h);
  }
};

struct SpecularPath {
  PlaneSequence sequence;
  Vec3 image;
  Arrival arrival;
};

// Each plane sequence once, sorted (equal sequences are the same validated path).
void uniqueBySequence(std::vector<SpecularPath>& paths);

// Per-material factors of the bounce loop, computed once per propagate() call (in double, from
// the scene's float tables).
struct MaterialTerms {
  Bands rain{};          // (1 - a) s: the diffuse rain's share of the incident energy
  Bands reflected{};     // 1 - a: a secondary source's share (PropagationConfig::LateEstimator)
  Bands diffuseKeep{};   // (1 - a) s / sBar: energy factor of a diffuse continuation
  Bands specularKeep{};  // (1 - a) (1 - s) / (1 - sBar): of a specular one
  double sBar = 0.0;     // band-averaged scattering, the probability of a diffuse continuation
};

struct BatchResult {
  Arrivals early;
  std::vector<SpecularPath> specular;
  std::vector<double> late;     // LateField::energy layout
  std::vector<double> tallies;  // detail::SecondaryCalibration's, with secondary sources
  std::vector<double> pilot;    // detail::WeightWindow's, in the pilot batches
  PropagationStats stats;
};

// Air attenuation without an exp per deposit: exp(-a L) = exp(-a k step) exp(-a delta), the first
// factor from a table (k = floor(L / step)), the second by its Taylor polynomial to x^4, x = a
// delta < 0.01 (the step is chosen so): relative error below x^5 / 120 < 1e-12, far below the
// arrivals' float storage (6e-8). Empty (std::exp instead) when the table would be too large.
struct AirTable {
  double step = 0.0, inverseStep = 0.0;  // metres, 1 / metres
  std::vector<Bands> attenuation;        // [k][b] = exp(-air_b k step)

  static constexpr double kMaxExponent = 0.01;         // air_b x step, at most
  static constexpr std::size_t kMaxEntries = 1 << 16;  // 4 MB

  AirTable(const Bands& air, double maxMetres) {
    const double largest = *std::max_element(air.begin(), air.end());
    if (!(largest > 0.0) || !(maxMetres > 0.0)) return;
    step = kMaxExponent / largest;
    const double entries = std::floor(maxMetres / step) + 2;  // lengths up to maxMetres and a margin
    if (!(entries <= static_cast<double>(kMaxEntries))) return;
    inverseStep = 1.0 / step;
    attenuation.resize(static_cast<std::size_t>(entries));
    for (std::size_t k = 0; k < attenuation.size(); ++k)
      for (int b = 0; b < kBands; ++b) attenuation[k][b] = std::exp(-air[b] * (static_cast<double>(k) * step));
  }
};

// The smallest receiver sphere, metres: a receiver closer than this to a surface keeps it.
constexpr double kMinReceiverRadius = 0.01;

// Everything fixed during one propagate() call.
struct Context {
  const AcousticScene* scene;
  const Source* source;
  Vec3 receiver;
  const PropagationConfig* config;
  double c;
  Bands air{};  // energy attenuation per metre
  double minAir = 0.0;
  LateField* lateShape;
  double receiverRadius;  // the receiver sphere's, metres: the config's, or less where a surface is nearer
  double receiverVolume;
  const std::vector<MaterialTerms>* materials;  // per Scene::materials entry
  int completeOrder = 0;         // image-source sequences up to this order are enumerated, not proposed by rays
  bool convexInside = false;     // a convex room with source and receiver inside: nothing is ever occluded
  bool noAir = true;             // air absorption off: every attenuation is exp(-0) = 1, skipped
  bool secondarySources = true;  // PropagationConfig::LateEstimator::SecondarySources (else the sphere)
  const detail::SecondaryCalibration* calibration = nullptr;  // set with secondary sources
  const detail::WeightWindow* window = nullptr;               // set with the weight window (its pilot, then its means)
  const AirTable* airTable = nullptr;                         // set when !noAir
};

// energy[b] *= the air attenuation of band b over `metres`, exp(-air_b metres); nothing without
// air absorption.
inline void applyAir(const Context& ctx, double metres, Bands& energy) {
  if (ctx.noAir) return;
  const AirTable& t = *ctx.airTable;
  if (t.attenuation.empty() || !(metres >= 0.0)) {
    for (int b = 0; b < kBands; ++b) energy[b] *= std::exp(-ctx.air[b] * metres);
    return;
  }
  const auto k = std::min(static_cast<std::size_t>(metres * t.inverseStep), t.attenuation.size() - 1);
  const double delta = metres - static_cast<double>(k) * t.step;
  const Bands& base = t.attenuation[k];
  for (int b = 0; b < kBands; ++b) {
    const double x = ctx.air[b] * delta;
    energy[b] *= base[b] * (1.0 - x * (1.0 - x * (0.5 - x * (1.0 / 6.0 - x * (1.0 / 24.0)))));
  }
}

// Whether the segment is clear: always, between points of a convex room with both ends inside.
inline bool segmentClear(const Context& ctx, const Vec3& a, const Vec3& b) {
  return ctx.convexInside || ctx.scene->tracer().segmentClear(a, b, kSurfaceEps);
}

// Rebuilds the exact image-source path of `seq`; returns false when it is not a valid path.
bool validateSpecular(const Context& ctx, const PlaneSequence& seq, SpecularPath& path, PropagationStats& stats);

// The highest order k <= specularOrder whose unpruned enumeration, sum over j <= k of
// P (P - 1)^(j - 1) sequences, fits the budget.
int completeOrderFor(std::size_t planeCount, const PropagationConfig& cfg);
// Every valid image-source path up to ctx.completeOrder, in a fixed order whatever the threads.
std::vector<SpecularPath> enumerateSpecular(const Context& ctx, PropagationStats& stats);

// Every triangle side keyed by its ends' positions (ordered), sorted by them (then by triangle):
// the uses of one mesh edge are neighbours. sameEdgeRun(sides, i) is the end of the run of sides
// that share side i's edge.
struct MeshSide {
  using Point = std::array<float, 3>;
  Point lo, hi;
  std::uint32_t triangle;
  int corner;  // the side runs from corner to corner + 1 of the triangle
};
std::vector<MeshSide> sortedSides(const scenes::Scene& scene);
std::size_t sameEdgeRun(const std::vector<MeshSide>& sides, std::size_t i);

// The scene's diffracting edges (scene_edges.cpp): a mesh edge shared by two triangles of two
// planes, turning by more than kMinEdgeTurnDegrees to a convex wedge (exterior angle above
// 180 + that), at least kMinEdgeLength long, with no third surface along its middle (the air
// 2 mm about it probed with two short segments): a box's edge, a door frame, a pillar's corner;
// not where a box stands on the floor or a desk against a wall (those corners are concave, the
// image sources' part), nor the shallow turns of a tessellated curve. O(T log T) for T triangles.
constexpr double kMinEdgeTurnDegrees = 20.0;
constexpr double kMinEdgeLength = 1e-3;  // metres
std::vector<Wedge> findWedges(const scenes::Scene& scene, const RayTracer& tracer,
                              const std::vector<std::uint32_t>& planeOf);

// An edge's response ends where its bins fall below this fraction of its largest (amplitude; -60 dB).
constexpr double kDiffractionFloor = 1e-3;
// The first-order diffracted arrivals of every wedge that the source and the receiver see
// (diffraction_paths.cpp), sorted by delay; in a fixed order whatever the threads.
Arrivals diffractedArrivals(const Context& ctx, PropagationStats& stats);

}  // namespace bv::sim::detail

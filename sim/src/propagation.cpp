#include "bv/sim/propagation.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <limits>
#include <numeric>
#include <optional>
#include <unordered_map>
#include <unordered_set>

#include "bv/core/check.h"
#include "bv/core/error.h"
#include "bv/core/rng.h"

#include "secondary_calibration.h"
#include "weight_window.h"

namespace bv::sim {
namespace {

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

Vec3 canonicalSign(const Vec3& n) {
  for (int i = 0; i < 3; ++i)
    if (std::abs(n[i]) > 1e-12) return n[i] > 0 ? n : Vec3(-n);
  return n;
}

Vec3 uniformSphere(Rng& rng) {
  const double z = 1.0 - 2.0 * rng.uniform();
  const double phi = 2.0 * kPi * rng.uniform();
  const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
  return {r * std::cos(phi), r * std::sin(phi), z};
}

// A uniform number in (0, 1) from 32 random bits: enough for a direction (2^-32 rad) or a
// probability, and half the draws of Rng::uniform's 53 bits.
double uniform32(Rng& rng) { return (static_cast<double>(rng.nextU32()) + 0.5) * 0x1.0p-32; }

// Cosine-weighted direction about the unit normal n (Malley's method): a point (x, y) uniform in
// the unit disk, by rejection from the square (no trigonometry; 1.27 tries on average), lifted
// to the hemisphere, in the orthonormal basis of Duff et al., "Building an Orthonormal Basis,
// Revisited" (JCGT 2017): no branch on a helper axis and no normalisation (every term is unit
// length to rounding).
Vec3 cosineHemisphere(const Vec3& n, Rng& rng) {
  double x, y, r2;
  do {
    x = 2.0 * uniform32(rng) - 1.0;
    y = 2.0 * uniform32(rng) - 1.0;
    r2 = x * x + y * y;
  } while (r2 >= 1.0);
  const double sign = std::copysign(1.0, n.z());
  const double a = -1.0 / (sign + n.z());
  const double b = n.x() * n.y() * a;
  const Vec3 t(1.0 + sign * n.x() * n.x() * a, sign * b, -sign * n.x());
  const Vec3 bt(b, sign + n.y() * n.y() * a, -n.y());
  return x * t + y * bt + std::sqrt(1.0 - r2) * n;
}

Vec3 mirror(const Vec3& p, const AcousticScene::Plane& plane) {
  return p - 2.0 * (plane.normal.dot(p) - plane.offset) * plane.normal;
}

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

// Whether every edge of the mesh, by its ends' positions, is shared by exactly two triangles: a
// closed surface without holes, T-junctions or dangling faces.
bool closedMesh(const scenes::Scene& scene) {
  using Point = std::array<float, 3>;
  std::map<std::pair<Point, Point>, int> edges;
  for (const scenes::Triangle& t : scene.triangles)
    for (int k = 0; k < 3; ++k) {
      const scenes::Vertex& a = scene.vertices[t[k]];
      const scenes::Vertex& b = scene.vertices[t[(k + 1) % 3]];
      Point pa{a.x, a.y, a.z}, pb{b.x, b.y, b.z};
      if (pb < pa) std::swap(pa, pb);
      ++edges[{pa, pb}];
    }
  return std::all_of(edges.begin(), edges.end(), [](const auto& e) { return e.second == 2; });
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
void uniqueBySequence(std::vector<SpecularPath>& paths) {
  std::sort(paths.begin(), paths.end(), [](const SpecularPath& a, const SpecularPath& b) { return a.sequence < b.sequence; });
  paths.erase(std::unique(paths.begin(), paths.end(),
                          [](const SpecularPath& a, const SpecularPath& b) { return a.sequence == b.sequence; }),
              paths.end());
}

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
  std::vector<double> late;  // LateField::energy layout
  std::vector<double> tallies;  // detail::SecondaryCalibration's, with secondary sources
  std::vector<double> pilot;    // detail::WeightWindow's, in the pilot batches
  PropagationStats stats;
};

// The early statistical arrivals merged per cell (PropagationConfig::earlyBinSeconds and
// earlyDirectionCells), filled batch by batch in batch order: the sums, hence the bytes, do not
// depend on the thread count.
class EarlyGrid {
 public:
  EarlyGrid(double binSeconds, int directionCells, double splitSeconds)
      : bin_(binSeconds), m_(directionCells), directions_(6ull * directionCells * directionCells),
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
        std::stable_sort(sorted.begin() + static_cast<std::ptrdiff_t>(start[b]), sorted.begin() + static_cast<std::ptrdiff_t>(start[b + 1]),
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

// Air attenuation without an exp per deposit: exp(-a L) = exp(-a k step) exp(-a delta), the first
// factor from a table (k = floor(L / step)), the second by its Taylor polynomial to x^4, x = a
// delta < 0.01 (the step is chosen so): relative error below x^5 / 120 < 1e-12, far below the
// arrivals' float storage (6e-8). Empty (std::exp instead) when the table would be too large.
struct AirTable {
  double step = 0.0, inverseStep = 0.0;  // metres, 1 / metres
  std::vector<Bands> attenuation;        // [k][b] = exp(-air_b k step)

  static constexpr double kMaxExponent = 0.01;     // air_b x step, at most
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
  int completeOrder = 0;  // image-source sequences up to this order are enumerated, not proposed by rays
  bool convexInside = false;  // a convex room with source and receiver inside: nothing is ever occluded
  bool noAir = true;          // air absorption off: every attenuation is exp(-0) = 1, skipped
  bool secondarySources = true;  // PropagationConfig::LateEstimator::SecondarySources (else the sphere)
  const detail::SecondaryCalibration* calibration = nullptr;  // set with secondary sources
  const detail::WeightWindow* window = nullptr;  // set with the weight window (its pilot, then its means)
  const AirTable* airTable = nullptr;  // set when !noAir
};

// energy[b] *= the air attenuation of band b over `metres`, exp(-air_b metres); nothing without
// air absorption.
void applyAir(const Context& ctx, double metres, Bands& energy) {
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
bool segmentClear(const Context& ctx, const Vec3& a, const Vec3& b) {
  return ctx.convexInside || ctx.scene->tracer().segmentClear(a, b, kSurfaceEps);
}

void deposit(const Context& ctx, BatchResult& out, double delaySeconds, const Bands& energy, const Vec3& direction,
             float sign, int order) {
  const PropagationConfig& cfg = *ctx.config;
  if (delaySeconds >= cfg.durationSeconds) return;
  if (delaySeconds < cfg.splitTimeSeconds) {
    Arrival& a = out.early.emplace_back();
    a.delaySeconds = delaySeconds;
    for (int b = 0; b < kBands; ++b) a.energy[b] = static_cast<float>(energy[b]);
    a.sign = sign;
    a.directionWorld = direction;
    a.kind = ArrivalKind::Diffuse;
    a.order = static_cast<std::uint8_t>(std::min(order, 255));
    return;
  }
  const LateField& shape = *ctx.lateShape;
  const int bin = static_cast<int>((delaySeconds - shape.startSeconds) / shape.binSeconds);
  if (bin < 0 || bin >= shape.binCount) return;
  const int dir = LateField::directionBin(direction);
  double* e = &out.late[(static_cast<std::size_t>(bin) * LateField::kDirectionBins + dir) * kBands];
  for (int b = 0; b < kBands; ++b) e[b] += energy[b];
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
      for (int i = j; i < seq.order && std::abs(side) < kSurfaceEps; ++i) side = plane.normal.dot(points[i]) - plane.offset;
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

struct RayState {
  Vec3 origin;
  Vec3 direction;
  double length = 0.0;  // path length travelled so far, metres
  Bands energy{};       // power carried (source total 4 pi), before air absorption (applied by path length at deposit)
  double energyFloor = 0.0;
  double rouletteLevel = 0.0;  // energy below which the ray plays Russian roulette (0: never)
  int order = 0;
  bool pureSpecular = true;
  bool sphereSegment = false;  // the current segment is counted by the receiver sphere
  PlaneSequence sequence;
  Rng rng{0};
};

// Fluence estimator: energy of the ray's segment [0, tEnd] inside the receiver sphere.
void sphereDeposit(const Context& ctx, const RayState& ray, double tEnd, BatchResult& out) {
  const double r = ctx.receiverRadius;
  const Vec3 w = ctx.receiver - ray.origin;
  const double tc = w.dot(ray.direction);
  const double d2 = w.squaredNorm() - tc * tc;
  if (d2 >= r * r) return;
  const double half = std::sqrt(r * r - d2);
  const double t0 = std::max(0.0, tc - half), t1 = std::min(tEnd, tc + half);
  if (t1 <= t0) return;
  const double tMid = std::clamp(tc, t0, t1);
  const double chord = t1 - t0;
  Bands e;
  const double f = chord / ctx.receiverVolume;
  for (int b = 0; b < kBands; ++b) e[b] = ray.energy[b] * f;
  applyAir(ctx, ray.length + tMid, e);
  if (ctx.calibration) {  // the secondary sources' reference level, not an arrival
    ctx.calibration->add(out.tallies, detail::SecondaryCalibration::kSphere, (ray.length + tMid) / ctx.c, e);
    return;
  }
  Rng signRng = Rng(ray.rng.key() ^ 0x5bd1e995ull, static_cast<std::uint64_t>(ray.order));
  const float sign = (signRng.nextU32() & 1u) ? 1.0f : -1.0f;
  deposit(ctx, out, (ray.length + tMid) / ctx.c, e, -ray.direction, sign, ray.order);
}

// maxEnergy * exp(-minAir * length) < floor (the least absorbed band bounds air absorption, which
// is a function of the path length only), decided without the exponential where exp(-x) <= 1 or
// exp(-x) >= 1 - x (x >= 0) settles it with a margin far above rounding; otherwise evaluated as is.
bool belowFloor(const Context& ctx, double maxEnergy, const RayState& ray) {
  const double x = ctx.minAir * ray.length;
  if (x >= 0.0) {
    if (maxEnergy < ray.energyFloor) return true;
    if (x < 0.5 && maxEnergy * (1.0 - x) * (1.0 - 1e-12) >= ray.energyFloor) return false;
  }
  return maxEnergy * std::exp(-x) < ray.energyFloor;
}

// A diffuse-rain contribution waiting for its occlusion test.
struct Shadow {
  Vec3 direction;   // from the receiver towards the reflection point (unit)
  Bands energy;     // ray energy x (1 - a) x s x cos / (pi rho^2), before air absorption
  Bands remainder;  // per band, the share of `energy` that a secondary source radiates for the specular part
  float sign;
  int order;
  double length;  // total path length, metres
};

// An unblocked rain contribution into the batch's arrivals or late field.
void depositRain(const Context& ctx, BatchResult& out, Shadow& s) {
  applyAir(ctx, s.length, s.energy);
  if (ctx.calibration) {
    Bands rain, secondary;
    for (int b = 0; b < kBands; ++b) {
      secondary[b] = s.energy[b] * s.remainder[b];
      rain[b] = s.energy[b] - secondary[b];
    }
    const double delay = s.length / ctx.c;
    ctx.calibration->add(out.tallies, detail::SecondaryCalibration::kRain, delay, rain);
    ctx.calibration->add(out.tallies, detail::SecondaryCalibration::kSecondary, delay, secondary);
  }
  deposit(ctx, out, s.length / ctx.c, s.energy, s.direction, s.sign, s.order);
}

// A ray's weight times f: its energy and the levels it is judged by (the cut-off and the roulette
// level are relative to the ray's own start).
void scaleRay(RayState& r, double f) {
  for (double& e : r.energy) e *= f;
  r.energyFloor *= f;
  r.rouletteLevel *= f;
}

// Per-thread buffers of traceBatch, reused across batches so the loop does not allocate once they
// have grown (each batch resets everything it reads).
struct Scratch {
  std::vector<RayState> rays;
  std::vector<std::uint32_t> active;
  std::vector<TraceRay> traceRays;
  std::vector<TraceHit> hits;
  std::vector<Shadow> shadows;
  std::vector<TraceRay> shadowRays;
  std::vector<std::uint8_t> blocked;
  std::vector<RayState> born;  // the copies of this bounce's split rays
  std::unordered_set<PlaneSequence, PlaneSequenceHash> seen;
  std::size_t earlyHint = 0;  // early arrivals of the last batch
};

void traceBatch(const Context& ctx, std::uint64_t begin, std::uint64_t end, Scratch& scratch, BatchResult& out) {
  const PropagationConfig& cfg = *ctx.config;
  const AcousticScene& as = *ctx.scene;
  const scenes::Scene& scene = as.scene();
  const std::vector<MaterialTerms>& materials = *ctx.materials;
  const double rayPower = 4.0 * kPi / static_cast<double>(cfg.rays);
  const double threshold = std::pow(10.0, cfg.energyThresholdDb / 10.0);
  const double roulette = std::pow(10.0, cfg.rouletteDb / 10.0);
  const double maxLength = cfg.durationSeconds * ctx.c;

  std::vector<RayState>& rays = scratch.rays;
  rays.resize(end - begin);
  for (std::uint64_t i = begin; i < end; ++i) {
    RayState& r = rays[i - begin];
    r = RayState{};
    r.rng = Rng::keyed(cfg.seed, kRayStream, i);
    r.origin = ctx.source->positionWorld;
    r.direction = uniformSphere(r.rng);
    const double g = rayPower * ctx.source->directivity.energyGain(ctx.source->forwardWorld, r.direction);
    r.energy.fill(g);
    r.energyFloor = g * threshold;
    r.rouletteLevel = cfg.rouletteDb < 0.0 ? g * roulette : 0.0;
  }
  std::vector<std::uint32_t>& active = scratch.active;
  active.resize(rays.size());
  std::iota(active.begin(), active.end(), std::uint32_t{0});
  std::vector<TraceRay>& traceRays = scratch.traceRays;
  std::vector<TraceHit>& hits = scratch.hits;
  std::vector<Shadow>& shadows = scratch.shadows;
  std::vector<TraceRay>& shadowRays = scratch.shadowRays;
  std::vector<std::uint8_t>& blocked = scratch.blocked;
  std::vector<RayState>& born = scratch.born;
  // With the weight window, the rays in flight stay at most the batch's own (the work per bounce is
  // bounded by the rays asked for), and a batch holds at most 16 x its rays, live or ended.
  const std::size_t populationCap = rays.size(), rayCap = 16 * rays.size();
  const bool pilot = !out.pilot.empty();
  std::unordered_set<PlaneSequence, PlaneSequenceHash>& seen = scratch.seen;
  seen.clear();
  // Capacity only (the previous batch's count on this thread), so the vector rarely regrows.
  out.early.reserve(scratch.earlyHint);

  // A ray's continuation from its hit at x (normal n facing it, material m): diffuse with the
  // band-averaged scattering probability, weights per band; false when the ray ends there.
  auto continueRay = [&](RayState& r, const MaterialTerms& m, const Vec3& n, const Vec3& x) {
    const bool diffuse = m.sBar >= 1.0 || (m.sBar > 0.0 && uniform32(r.rng) < m.sBar);
    const Bands& keep = diffuse ? m.diffuseKeep : m.specularKeep;
    double maxEnergy = 0;
    for (int b = 0; b < kBands; ++b) {
      r.energy[b] *= keep[b];
      maxEnergy = std::max(maxEnergy, r.energy[b]);
    }
    if (diffuse) {
      r.direction = cosineHemisphere(n, r.rng);
    } else {
      r.direction = (r.direction - 2.0 * r.direction.dot(n) * n).normalized();
    }
    r.pureSpecular = r.pureSpecular && !diffuse;
    // (With secondary sources the sphere only calibrates their level.)
    r.sphereSegment = !diffuse && (!r.pureSpecular || r.order > cfg.specularOrder);
    r.origin = x + kSurfaceEps * n;
    if (maxEnergy < r.rouletteLevel) {  // survives with q = energy / level, then carries the level
      const double q = maxEnergy / r.rouletteLevel;
      if (!(uniform32(r.rng) < q)) return false;
      for (int b = 0; b < kBands; ++b) r.energy[b] /= q;
      maxEnergy /= q;
    }
    return !((cfg.maxOrder > 0 && r.order >= cfg.maxOrder) || r.length >= maxLength || belowFloor(ctx, maxEnergy, r));
  };

  while (!active.empty()) {
    born.clear();
    traceRays.resize(active.size());
    hits.resize(active.size());
    auto traceRayOf = [&](const RayState& r, TraceRay& t) {
      t.origin = r.origin.cast<float>();
      t.direction = r.direction.cast<float>();
      t.tNear = 0.0f;
      t.tFar = static_cast<float>(std::max(0.0, maxLength - r.length));
    };
    if (ctx.convexInside) {
      // The walls' planes, straight from the rays' double states; Embree only for a ray the
      // planes cannot place (a hole in a wall).
      for (std::size_t k = 0; k < active.size(); ++k) {
        const RayState& r = rays[active[k]];
        if (as.convexClosestHit(r.origin, r.direction, 0.0, std::max(0.0, maxLength - r.length), hits[k])) continue;
        traceRayOf(r, traceRays[k]);
        as.tracer().closestHits(&traceRays[k], &hits[k], 1);
      }
    } else {
      for (std::size_t k = 0; k < active.size(); ++k) traceRayOf(rays[active[k]], traceRays[k]);
      as.tracer().closestHits(traceRays.data(), hits.data(), active.size());
    }
    out.stats.closestHitRays += active.size();
    shadows.clear();
    shadowRays.clear();
    std::size_t kept = 0;
    for (std::size_t k = 0; k < active.size(); ++k) {
      RayState& r = rays[active[k]];
      const TraceHit& h = hits[k];
      if (r.sphereSegment) sphereDeposit(ctx, r, h.hit() ? h.t : maxLength - r.length, out);
      if (!h.hit()) continue;
      const double t = h.t;
      const Vec3 x = r.origin + t * r.direction;
      r.length += t;
      r.order += 1;
      const std::uint32_t tri = h.triangle;
      const MaterialTerms& m = materials[scene.triangleMaterial[tri]];
      const std::uint32_t plane = as.planeOf(tri);
      // The plane's unit normal (exact, from the scene's vertices), facing the incoming ray.
      Vec3 n = as.planes()[plane].normal;
      if (n.dot(r.direction) > 0) n = -n;

      // Image-source candidate: the sequence of planes this ray has reflected from.
      if (r.order <= cfg.specularOrder) {
        r.sequence.planes[r.order - 1] = plane;
        r.sequence.order = r.order;
        const bool repeated = r.order > 1 && r.sequence.planes[r.order - 2] == plane;
        if (r.order > ctx.completeOrder && !repeated && seen.insert(r.sequence).second) {
          ++out.stats.candidatesTested;
          SpecularPath path;
          if (validateSpecular(ctx, r.sequence, path, out.stats)) out.specular.push_back(path);
        }
      }

      // Diffuse rain towards the receiver: energy x (1 - absorption) x scattering x cos / (pi rho^2).
      // With secondary sources, a reflection whose specular part no image source carries (the ray
      // was scattered before, or its order is past specularOrder) radiates its whole reflected
      // energy, (1 - absorption) in place of (1 - absorption) x scattering.
      const bool imageSourceCarries = r.pureSpecular && r.order <= cfg.specularOrder;
      const bool secondary = ctx.secondarySources && !imageSourceCarries;
      const Bands& radiated = secondary ? m.reflected : m.rain;
      const Vec3 toReceiver = ctx.receiver - x;
      const double rho2 = toReceiver.squaredNorm();
      const double rho = std::sqrt(rho2);
      const double along = n.dot(toReceiver);  // rho cos
      if (along > 0 && rho > 2 * kSurfaceEps && r.length + rho < maxLength) {
        const double lambert = along / (rho * kPi * rho2);
        Shadow s;
        double largest = 0;
        for (int b = 0; b < kBands; ++b) {
          s.energy[b] = r.energy[b] * radiated[b] * lambert;
          s.remainder[b] = secondary && m.reflected[b] > 0.0 ? (m.reflected[b] - m.rain[b]) / m.reflected[b] : 0.0;
          largest = std::max(largest, s.energy[b]);
        }
        s.sign = (r.rng.nextU32() & 1u) ? 1.0f : -1.0f;
        if (largest > 0) {  // some band carries energy
          const Vec3 towards = toReceiver / rho;
          s.direction = -towards;
          s.order = r.order;
          s.length = r.length + rho;
          if (ctx.convexInside) {  // nothing can block it
            depositRain(ctx, out, s);
            ++out.stats.shadowRays;
          } else {
            shadows.push_back(s);
            TraceRay& ray = shadowRays.emplace_back();
            ray.origin = x.cast<float>();
            ray.direction = towards.cast<float>();
            ray.tNear = static_cast<float>(kSurfaceEps);
            ray.tFar = static_cast<float>(rho - kSurfaceEps);
          }
        }
      }

      // The weight window (weight_window.h), for rays no image source carries: the pilot's means,
      // then splitting into copies that continue independently, or roulette.
      int copies = 1;
      if (ctx.window && !imageSourceCarries) {
        const double seconds = r.length / ctx.c;
        if (pilot) {
          ctx.window->addPilot(out.pilot, seconds, r.energy);
        } else if (const double ratio = ctx.window->ratio(seconds, r.energy); ratio > 0.0) {
          using W = detail::WeightWindow;
          if (ratio > W::kSplitAbove && m.sBar > 0.0 && active.size() + born.size() < populationCap &&
              rays.size() + born.size() < rayCap) {
            const auto room = static_cast<int>(populationCap - active.size() - born.size());
            copies = std::min({W::kMaxCopies, static_cast<int>(std::ceil(ratio / W::kSplitShare)), room + 1});
          } else if (ratio < W::kRouletteBelow) {  // survives with q = ratio, then carries the mean
            if (!(uniform32(r.rng) < ratio)) continue;
            scaleRay(r, 1.0 / ratio);
          }
        }
      }
      if (copies > 1) {
        scaleRay(r, 1.0 / copies);
        const std::uint64_t splitKey = r.rng.nextU64();
        out.stats.splitRays += static_cast<std::uint64_t>(copies - 1);
        for (int j = 1; j < copies; ++j) {
          RayState copy = r;
          copy.rng = Rng::keyed(cfg.seed, kSplitStream, splitKey, j);
          if (continueRay(copy, m, n, x)) born.push_back(copy);
        }
      }
      if (!continueRay(r, m, n, x)) continue;
      active[kept++] = active[k];
    }
    active.resize(kept);
    for (const RayState& copy : born) {
      active.push_back(static_cast<std::uint32_t>(rays.size()));
      rays.push_back(copy);
    }

    if (shadows.empty()) continue;
    blocked.assign(shadows.size(), 0);
    as.tracer().occluded(shadowRays.data(), blocked.data(), shadows.size());
    out.stats.shadowRays += shadows.size();
    for (std::size_t k = 0; k < shadows.size(); ++k)
      if (!blocked[k]) depositRain(ctx, out, shadows[k]);
  }
  scratch.earlyHint = out.early.size() + out.early.size() / 8;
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

}  // namespace

double Directivity::energyGain(const Vec3& forward, const Vec3& direction) const {
  const double a = omniFraction;
  const double p = a + (1.0 - a) * forward.dot(direction);
  // Mean of (a + (1 - a) mu)^2 over mu uniform in [-1, 1].
  const double mean = a * a + (1.0 - a) * (1.0 - a) / 3.0;
  return p * p / mean;
}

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

AcousticScene::AcousticScene(const EmbreeDevice& device, const scenes::Scene& scene) : tracer_(device, scene) {
  // Sound through partitions is not modelled: a material that would pass some is refused, never
  // rendered as if opaque (the sidecar and material readers refuse it first, naming their file).
  for (const scenes::Material& m : scene.materials)
    for (int b = 0; b < scenes::kNumBands; ++b)
      if (m.transmission[b] != 0.0f)
        throw InputError("material '" + m.name + "' transmits " + std::to_string(m.transmission[b]) + " of the energy in band " +
                             std::to_string(b) + ": the renderer does not model transmission through surfaces",
                         {scene.name, "materials." + m.name + ".transmission", "0 in every band (an opaque surface)"});
  // Coplanar triangles share one plane: quantised (normal, offset) cells, matched with a tolerance
  // across neighbouring cells so rounding at a cell border cannot split a wall.
  constexpr double kNormalTol = 1e-5, kOffsetTol = 1e-5;  // unit normal components; metres
  constexpr double kCell = 1e-3;
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> cells;
  auto cellKey = [](const std::array<long long, 4>& q) {
    std::uint64_t h = 0x9e3779b97f4a7c15ull;
    for (long long v : q) h = (h ^ static_cast<std::uint64_t>(v)) * 0x100000001b3ull;
    return h;
  };
  planeOfTriangle_.resize(scene.triangleCount());
  for (std::size_t t = 0; t < scene.triangleCount(); ++t) {
    const Vec3 n = canonicalSign(scene.normal(t));
    const double d = n.dot(scene.vertex(scene.triangles[t][0]));
    std::array<long long, 4> q = {std::llround(n.x() / kCell), std::llround(n.y() / kCell), std::llround(n.z() / kCell),
                                  std::llround(d / kCell)};
    std::uint32_t found = 0xffffffffu;
    for (int i = 0; i < 81 && found == 0xffffffffu; ++i) {
      std::array<long long, 4> nq = q;
      int c = i;
      for (int k = 0; k < 4; ++k, c /= 3) nq[k] += c % 3 - 1;
      auto it = cells.find(cellKey(nq));
      if (it == cells.end()) continue;
      for (std::uint32_t p : it->second) {
        const Plane& pl = planes_[p];
        if ((pl.normal - n).cwiseAbs().maxCoeff() < kNormalTol && std::abs(pl.offset - d) < kOffsetTol) {
          found = p;
          break;
        }
      }
    }
    if (found == 0xffffffffu) {
      found = static_cast<std::uint32_t>(planes_.size());
      planes_.push_back({n, d, {}});
      cells[cellKey(q)].push_back(found);
    }
    planes_[found].triangles.push_back(static_cast<std::uint32_t>(t));
    planeOfTriangle_[t] = found;
  }

  // Convex: every vertex on one side of every plane (stops at the first plane that is not).
  constexpr double kConvexTol = 1e-6;  // metres
  convex_ = !planes_.empty() && planes_.size() <= 64;  // the fast path scans every plane per ray
  innerSign_.assign(planes_.size(), 0.0);
  for (std::size_t p = 0; convex_ && p < planes_.size(); ++p) {
    double lo = 0, hi = 0;
    for (const scenes::Vertex& v : scene.vertices) {
      const double d = planes_[p].normal.dot(Vec3(v.x, v.y, v.z)) - planes_[p].offset;
      lo = std::min(lo, d);
      hi = std::max(hi, d);
    }
    if (lo < -kConvexTol && hi > kConvexTol) convex_ = false;
    innerSign_[p] = hi > kConvexTol ? 1.0 : -1.0;
    if (hi <= kConvexTol && lo >= -kConvexTol) convex_ = false;  // a flat scene: no inside
  }
  if (convex_) {
    for (std::size_t p = 0; p < planes_.size(); ++p)
      inward_.push_back({innerSign_[p] * planes_[p].normal, innerSign_[p] * planes_[p].offset});
    planeTriangles_.resize(planes_.size());
    for (std::size_t p = 0; p < planes_.size(); ++p)
      for (std::uint32_t t : planes_[p].triangles) {
        const auto& tri = scene.triangles[t];
        FastTriangle f;
        f.a = scene.vertex(tri[0]);
        f.e0 = scene.vertex(tri[1]) - f.a;
        f.e1 = scene.vertex(tri[2]) - f.a;
        f.d00 = f.e0.dot(f.e0);
        f.d01 = f.e0.dot(f.e1);
        f.d11 = f.e1.dot(f.e1);
        const double det = f.d00 * f.d11 - f.d01 * f.d01;
        if (det <= 0) continue;  // degenerate: never hit
        f.invDet = 1.0 / det;
        f.normal = scene.normal(t).cast<float>();
        f.id = t;
        planeTriangles_[p].push_back(f);
      }
    // A closed convex room: the triangles of a plane tile the room's whole face on it, so a ray
    // from inside leaving through that plane hits one of them; where they also share a material,
    // which one does not matter (the acoustics read the material and the plane only).
    const bool closed = closedMesh(scene);
    wholeFace_.assign(planes_.size(), 0);
    for (std::size_t p = 0; closed && p < planes_.size(); ++p) {
      const auto& tris = planeTriangles_[p];
      wholeFace_[p] = !tris.empty() && std::all_of(tris.begin(), tris.end(), [&](const FastTriangle& f) {
        return scene.triangleMaterial[f.id] == scene.triangleMaterial[tris.front().id];
      });
    }
  }
}

bool AcousticScene::insideConvex(const Vec3& p, double margin) const {
  if (!convex_) return false;
  for (std::size_t i = 0; i < planes_.size(); ++i)
    if (innerSign_[i] * (planes_[i].normal.dot(p) - planes_[i].offset) <= margin) return false;
  return true;
}

bool AcousticScene::convexClosestHit(const Vec3& o, const Vec3& d, double tNear, double tFar, TraceHit& h) const {
  // The nearest plane the ray leaves through (the room lies on the inner side of each): the least
  // t = depth / speed, compared as depth_i speed_best < depth_best speed_i (speeds > 0), one
  // division for the plane found.
  double bestDepth = 1.0, bestSpeed = 0.0;  // t = +infinity
  std::size_t plane = inward_.size();
  for (std::size_t i = 0; i < inward_.size(); ++i) {
    const double speed = -inward_[i].normal.dot(d);
    if (speed <= 0) continue;  // moving away from this wall
    const double depth = inward_[i].normal.dot(o) - inward_[i].offset;
    if (depth * bestSpeed < bestDepth * speed) {
      bestDepth = depth;
      bestSpeed = speed;
      plane = i;
    }
  }
  h = TraceHit{};
  if (plane == inward_.size()) return false;
  const double best = bestDepth / bestSpeed;
  if (!(best >= tNear)) return false;
  if (best > tFar) return true;  // no hit within the segment
  if (wholeFace_[plane]) {
    const FastTriangle& f = planeTriangles_[plane].front();
    h.t = static_cast<float>(best);
    h.triangle = f.id;
    h.geometricNormal = f.normal;
    return true;
  }
  const Vec3 x = o + best * d;
  for (const FastTriangle& f : planeTriangles_[plane]) {
    const Vec3 w = x - f.a;
    const double d20 = w.dot(f.e0), d21 = w.dot(f.e1);
    const double v = (f.d11 * d20 - f.d01 * d21) * f.invDet;
    const double u = (f.d00 * d21 - f.d01 * d20) * f.invDet;
    if (v >= -kBaryEps && u >= -kBaryEps && u + v <= 1.0 + kBaryEps) {
      h.t = static_cast<float>(best);
      h.triangle = f.id;
      h.geometricNormal = f.normal;
      return true;
    }
  }
  return false;  // a hole in the wall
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
      const double weight = std::abs(d) < 1e-12 ? 2.0 * h + 1.0 : std::exp(d * h) * (std::expm1(-d * (2.0 * h + 1.0)) / std::expm1(-d));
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

// Every key's range, physical or practical: values outside them describe no room, air or rig (or
// ask for a request no machine finishes), so they are errors, not outputs. The message names the
// value and the range.
void validate(const PropagationConfig& c) {
  auto fail = [](const std::string& field, const std::string& expected) {
    throw InputError("invalid simulation setting", {"", field, expected});
  };
  auto within = [](const std::string& field, double v, double lo, double hi, const std::string& expected) {
    if (!(v >= lo && v <= hi)) {
      char text[96];
      std::snprintf(text, sizeof text, "is %.6g, out of range", v);
      throw InputError(text, {"", field, expected});
    }
  };
  if (c.rays < 1) fail("rays", "at least 1");
  if (c.batchRays < 1) fail("batch_rays", "at least 1");
  if (c.maxOrder < 0) fail("max_order", ">= 0 (0: no limit)");
  if (c.specularOrder < 0 || c.specularOrder > PropagationConfig::kMaxSpecularOrder)
    fail("specular_order", "0 ... " + std::to_string(PropagationConfig::kMaxSpecularOrder));
  // The enumeration keeps a P x P table (8 bytes a pair): 1e7 bounds it at 80 MB.
  if (c.specularCompleteBudget > 10'000'000) fail("specular_complete_budget", "0 ... 1e7 plane sequences");
  // 1 ms (a few dozen samples) to 30 s (three times a cathedral's reverberation time).
  within("duration_s", c.durationSeconds, 1e-3, 30.0, "1e-3 ... 30 s");
  within("split_time_s", c.splitTimeSeconds, 0.0, 30.0, "0 ... 30 s (at or past duration_s: no late field)");
  // From below one sample at 96 kHz to 0.1 s (coarser bins would blur the decay they carry).
  within("late_bin_s", c.lateBinSeconds, 1e-5, 0.1, "1e-5 ... 0.1 s");
  if (!(c.lateSmoothing >= 0 && c.lateSmoothing <= 1)) fail("late_smoothing", "0 (off) ... 1");
  within("early_bin_s", c.earlyBinSeconds, 0.0, 0.01, "0 (every early arrival kept) ... 0.01 s");
  if (c.earlyDirectionCells < 1 || c.earlyDirectionCells > 64) fail("early_direction_cells", "1 ... 64");
  // The grid's cells bound its memory (4 bytes of index each, 100 bytes where occupied): at most 1e7.
  if (c.earlyBinSeconds > 0 &&
      std::min(c.splitTimeSeconds, c.durationSeconds) / c.earlyBinSeconds * 6.0 * c.earlyDirectionCells * c.earlyDirectionCells > 1e7)
    fail("early_bin_s", "min(split_time_s, duration_s) / early_bin_s x 6 early_direction_cells^2 at most 1e7 cells");
  // A sphere around the head: it shrinks to the nearest surface anyway; 2 m is past any rig.
  if (!(c.receiverRadiusMetres > 0)) fail("receiver_radius_m", "> 0");
  within("receiver_radius_m", c.receiverRadiusMetres, 0.0, 2.0, "(0, 2] m");
  // 300 dB is past the dynamic range of doubles' use here (and of any recording by 150 dB).
  within("energy_threshold_db", c.energyThresholdDb, -300.0, 0.0, "-300 ... 0 dB, below 0");
  if (!(c.energyThresholdDb < 0)) fail("energy_threshold_db", "< 0");
  if (!(c.rouletteDb <= 0 && c.rouletteDb > -300)) fail("roulette_db", "0 (off) or in (-300, 0)");
  if (!(c.air.relativeHumidity >= 0 && c.air.relativeHumidity <= 100)) fail("air.humidity_percent", "0 ... 100");
  // Air a rig can drive in: indoor and outdoor temperatures, pressures from sea level to 5 km up.
  within("air.temperature_c", c.air.temperatureC, -50.0, 60.0, "-50 ... 60 C");
  within("air.pressure_kpa", c.air.pressureKPa, 50.0, 120.0, "50 ... 120 kPa");
  if (c.threads < 0 || c.threads > 4096) fail("threads", "0 (all) ... 4096");
}

Propagation propagate(const AcousticScene& scene, const Source& source, const Vec3& receiverWorld,
                      const PropagationConfig& config) {
  validate(config);
  const auto start = std::chrono::steady_clock::now();
  Propagation result;
  result.speedOfSound = speedOfSound(config.air.temperatureC);

  LateField& late = result.late;
  late.startSeconds = std::min(config.splitTimeSeconds, config.durationSeconds);
  late.binSeconds = config.lateBinSeconds;
  late.binCount = static_cast<int>(std::ceil((config.durationSeconds - late.startSeconds) / late.binSeconds));
  late.energy.assign(static_cast<std::size_t>(late.binCount) * LateField::kDirectionBins * kBands, 0.0);

  Context ctx{};
  ctx.scene = &scene;
  ctx.source = &source;
  ctx.receiver = receiverWorld;
  ctx.config = &config;
  ctx.c = result.speedOfSound;
  ctx.secondarySources = config.lateEstimator == PropagationConfig::LateEstimator::SecondarySources;
  std::optional<detail::WeightWindow> window;
  if (config.weightWindow) {
    window.emplace(config.durationSeconds);
    ctx.window = &*window;
  }
  std::optional<detail::SecondaryCalibration> calibration;
  if (ctx.secondarySources) {
    calibration.emplace(config.durationSeconds);
    ctx.calibration = &*calibration;
  }
  ctx.convexInside = scene.insideConvex(source.positionWorld, kSurfaceEps) && scene.insideConvex(receiverWorld, kSurfaceEps);
  if (config.airAbsorption) {
    const scenes::BandArray m = airAbsorptionPerMetre(config.air);
    for (int b = 0; b < kBands; ++b) ctx.air[b] = m[b];
    ctx.minAir = *std::min_element(ctx.air.begin(), ctx.air.end());
    ctx.noAir = std::all_of(ctx.air.begin(), ctx.air.end(), [](double a) { return a == 0.0; });
  }
  // Statistical deposits have path lengths below the duration's (the ray loop stops there).
  const AirTable airTable(ctx.air, config.durationSeconds * result.speedOfSound);
  ctx.airTable = &airTable;
  ctx.lateShape = &late;

  // The sphere stays in free air: a part behind a surface would see no rays and bias the
  // fluence estimate low by the volume it loses.
  ctx.receiverRadius = std::max(kMinReceiverRadius, scene.tracer().nearestSurfaceDistance(receiverWorld, config.receiverRadiusMetres));
  ctx.receiverVolume = 4.0 / 3.0 * kPi * std::pow(ctx.receiverRadius, 3);
  result.stats.receiverRadiusMetres = ctx.receiverRadius;

  // Direct path.
  if (config.direct) {
    const Vec3 d = receiverWorld - source.positionWorld;
    const double r = d.norm();
    if (r > 0 && r / ctx.c < config.durationSeconds && segmentClear(ctx, source.positionWorld, receiverWorld)) {
      Arrival a;
      a.delaySeconds = r / ctx.c;
      const double g = source.directivity.energyGain(source.forwardWorld, d / r);
      for (int b = 0; b < kBands; ++b) a.energy[b] = static_cast<float>(g * std::exp(-ctx.air[b] * r) / (r * r));
      a.directionWorld = -d / r;
      a.kind = ArrivalKind::Direct;
      result.arrivals.push_back(a);
    }
  }

  std::vector<MaterialTerms> materials(scene.scene().materials.size());
  for (std::size_t i = 0; i < materials.size(); ++i) {
    const scenes::Material& m = scene.scene().materials[i];
    MaterialTerms& mt = materials[i];
    for (int b = 0; b < kBands; ++b) mt.sBar += m.scattering[b];
    mt.sBar /= kBands;
    for (int b = 0; b < kBands; ++b) {
      const double reflected = 1.0 - m.absorption[b];
      mt.rain[b] = reflected * m.scattering[b];
      mt.reflected[b] = reflected;
      // Each only where that continuation can happen (sBar > 0, resp. sBar < 1).
      if (mt.sBar > 0.0) mt.diffuseKeep[b] = reflected * (m.scattering[b] / mt.sBar);
      if (mt.sBar < 1.0) mt.specularKeep[b] = reflected * ((1.0 - m.scattering[b]) / (1.0 - mt.sBar));
    }
  }
  ctx.materials = &materials;
  ctx.completeOrder = completeOrderFor(scene.planes().size(), config);
  result.stats.specularCompleteOrder = ctx.completeOrder;

  const std::uint64_t batchSize = static_cast<std::uint64_t>(config.batchRays);
  const std::size_t batchCount = static_cast<std::size_t>((config.rays + batchSize - 1) / batchSize);
  std::vector<BatchResult> batches(batchCount);
  std::optional<tbb::task_arena> arena;
  if (config.threads > 0) arena.emplace(config.threads);
  auto inArena = [&](const auto& f) {
    if (arena)
      arena->execute(f);
    else
      f();
  };
  tbb::enumerable_thread_specific<Scratch> scratch;
  std::optional<EarlyGrid> grid;
  if (config.earlyBinSeconds > 0) grid.emplace(config.earlyBinSeconds, config.earlyDirectionCells, std::min(config.splitTimeSeconds, config.durationSeconds));
  std::vector<SpecularPath> proposed;  // the rays' image-source proposals, compacted as they come
  std::size_t proposedDistinct = 0;
  // The batches run as a pipeline: traced in parallel, then one at a time, in batch order, their
  // early arrivals added to the grid, their image-source proposals to the reduction's list and
  // their late field to the total, and their buffers released. At most `live` batches are in
  // flight, so memory follows the thread count, not the rays; batch i uses late-field buffer
  // i mod live (the last stage is in order, so batch i has left before batch i + live enters),
  // reused without fresh pages. The sums run in batch order, as one pass over all batches would:
  // the bytes do not depend on the thread count. No thread waits at a barrier between groups of
  // batches, and the in-order work overlaps the tracing.
  auto traceRange = [&](std::size_t first, std::size_t last, bool pilotPhase) {
    const std::size_t live = std::min<std::size_t>(
        last - first, 4 * static_cast<std::size_t>(std::max(1, tbb::this_task_arena::max_concurrency())));
    if (live == 0) return;
    std::vector<std::vector<double>> lateBuffers(live), tallyBuffers(live);
    std::size_t next = first;
    tbb::parallel_pipeline(
        live,
        tbb::make_filter<void, std::size_t>(tbb::filter_mode::serial_in_order,
                                            [&](tbb::flow_control& control) -> std::size_t {
                                              if (next == last) {
                                                control.stop();
                                                return 0;
                                              }
                                              return next++;
                                            }) &
            tbb::make_filter<std::size_t, std::size_t>(
                tbb::filter_mode::parallel,
                [&](std::size_t i) {
                  BatchResult& out = batches[i];
                  out.late.swap(lateBuffers[i % live]);
                  out.late.assign(late.energy.size(), 0.0);
                  if (calibration) {
                    out.tallies.swap(tallyBuffers[i % live]);
                    out.tallies.assign(calibration->emptyTallies().size(), 0.0);
                  }
                  if (pilotPhase) out.pilot = window->emptyTallies();
                  traceBatch(ctx, i * batchSize, std::min<std::uint64_t>(config.rays, (i + 1) * batchSize), scratch.local(), out);
                  // Sorted here, in parallel, so that the reduction only merges.
                  if (!grid)
                    std::stable_sort(out.early.begin(), out.early.end(),
                                     [](const Arrival& a, const Arrival& b) { return a.delaySeconds < b.delaySeconds; });
                  return i;
                }) &
            tbb::make_filter<std::size_t, void>(tbb::filter_mode::serial_in_order, [&](std::size_t i) {
              BatchResult& out = batches[i];
              if (grid) {
                grid->add(out.early);
                Arrivals().swap(out.early);
              }
              proposed.insert(proposed.end(), out.specular.begin(), out.specular.end());
              std::vector<SpecularPath>().swap(out.specular);
              if (proposed.size() > 2 * proposedDistinct + 4096) {
                uniqueBySequence(proposed);
                proposedDistinct = proposed.size();
              }
              for (std::size_t k = 0; k < late.energy.size(); ++k) late.energy[k] += out.late[k];
              out.late.swap(lateBuffers[i % live]);
              if (calibration) {
                calibration->reduce(out.tallies);
                out.tallies.swap(tallyBuffers[i % live]);
              }
              if (pilotPhase) {
                window->reduce(out.pilot);
                std::vector<double>().swap(out.pilot);
              }
            }));
  };
  std::vector<SpecularPath> specular;
  inArena([&] {
    if (window) {  // the pilot batches first, then the rest with the window's means
      const std::size_t pilotBatches = std::min(batchCount, std::max<std::size_t>(1, batchCount / 8));
      traceRange(0, pilotBatches, true);
      window->finish();
      traceRange(pilotBatches, batchCount, false);
    } else {
      traceRange(0, batchCount, false);
    }
    specular = enumerateSpecular(ctx, result.stats);
  });

  // Fixed-order reduction.
  specular.insert(specular.end(), proposed.begin(), proposed.end());
  std::vector<SpecularPath>().swap(proposed);
  for (BatchResult& b : batches) {
    PropagationStats& s = result.stats;
    s.closestHitRays += b.stats.closestHitRays;
    s.shadowRays += b.stats.shadowRays;
    s.validationRays += b.stats.validationRays;
    s.candidatesTested += b.stats.candidatesTested;
    s.splitRays += b.stats.splitRays;
  }
  // Each plane sequence once (canonical order), then each image once: sequences through an edge
  // or a corner ((x, y) and (y, x)) give the same image and the same physical path.
  uniqueBySequence(specular);
  std::vector<std::size_t> byLength(specular.size());
  std::iota(byLength.begin(), byLength.end(), std::size_t{0});
  std::stable_sort(byLength.begin(), byLength.end(), [&](std::size_t a, std::size_t b) {
    return specular[a].arrival.delaySeconds < specular[b].arrival.delaySeconds;
  });
  const double imageTol = 1e-6;  // metres
  std::vector<char> duplicate(specular.size(), 0);
  for (std::size_t i = 0; i < byLength.size(); ++i) {
    const SpecularPath& a = specular[byLength[i]];
    for (std::size_t j = i + 1; j < byLength.size(); ++j) {
      const SpecularPath& b = specular[byLength[j]];
      if ((b.arrival.delaySeconds - a.arrival.delaySeconds) * ctx.c > imageTol) break;
      if ((a.image - b.image).norm() > imageTol) continue;
      // Keep the canonical (smaller) sequence.
      duplicate[b.sequence < a.sequence ? byLength[i] : byLength[j]] = 1;
    }
  }
  Arrivals specularArrivals;
  for (std::size_t i = 0; i < specular.size(); ++i) {
    if (duplicate[i] || specular[i].arrival.delaySeconds >= config.durationSeconds) continue;
    specularArrivals.push_back(specular[i].arrival);
    ++result.stats.specularPaths;
  }
  std::stable_sort(specularArrivals.begin(), specularArrivals.end(),
                   [](const Arrival& a, const Arrival& b) { return a.delaySeconds < b.delaySeconds; });

  // All arrivals sorted by delay, stably over the order direct, batches in batch order, image
  // sources: a merge of those sorted runs. The merge is cut into pieces at delays taken from the
  // quantiles of the largest run; a piece holds every arrival with delay in [edge p, edge p+1), so
  // equal delays never straddle pieces and each piece is sorted on its own (stably, its part of
  // every run copied in run order), in parallel.
  std::vector<const Arrivals*> runs;
  runs.push_back(&result.arrivals);  // the direct path (sorted: at most one)
  Arrivals merged;
  // The secondary sources' level, per band and time, calibrated to the sphere's.
  auto calibrate = [&](Arrivals& arrivals) {
    for (Arrival& a : arrivals)
      for (int b = 0; b < kBands; ++b) a.energy[b] = static_cast<float>(a.energy[b] * calibration->factor(b, a.delaySeconds));
  };
  if (calibration) {
    calibration->finish();
    for (int i = 0; i < late.binCount; ++i) {
      const double t = late.startSeconds + (i + 0.5) * late.binSeconds;
      for (int d = 0; d < LateField::kDirectionBins; ++d)
        for (int b = 0; b < kBands; ++b) late.at(i, d, b) *= calibration->factor(b, t);
    }
  }
  if (grid) {
    merged = grid->arrivals(config.seed);
    grid.reset();
    if (calibration) calibrate(merged);
    runs.push_back(&merged);
  } else {
    for (BatchResult& b : batches) {
      if (calibration) calibrate(b.early);
      runs.push_back(&b.early);
    }
  }
  runs.push_back(&specularArrivals);
  std::size_t total = 0;
  const Arrivals* largest = runs[0];
  for (const Arrivals* r : runs) {
    total += r->size();
    if (r->size() > largest->size()) largest = r;
  }
  const std::size_t pieces = std::clamp<std::size_t>(total / 1024, 1, 4096);
  std::vector<double> edges(pieces + 1);
  edges.front() = -std::numeric_limits<double>::infinity();
  edges.back() = std::numeric_limits<double>::infinity();
  for (std::size_t p = 1; p < pieces; ++p) edges[p] = (*largest)[p * largest->size() / pieces].delaySeconds;
  auto startOf = [](const Arrivals& run, double edge) {
    return static_cast<std::size_t>(
        std::lower_bound(run.begin(), run.end(), edge, [](const Arrival& a, double d) { return a.delaySeconds < d; }) -
        run.begin());
  };
  Arrivals all(total);
  inArena([&] {
    tbb::parallel_for(std::size_t{0}, pieces, [&](std::size_t p) {
      std::size_t offset = 0;
      for (const Arrivals* r : runs) offset += startOf(*r, edges[p]);
      const auto first = all.begin() + static_cast<std::ptrdiff_t>(offset);
      auto out = first;
      for (const Arrivals* r : runs)
        out = std::copy(r->begin() + static_cast<std::ptrdiff_t>(startOf(*r, edges[p])),
                        r->begin() + static_cast<std::ptrdiff_t>(startOf(*r, edges[p + 1])), out);
      std::stable_sort(first, out, [](const Arrival& a, const Arrival& b) { return a.delaySeconds < b.delaySeconds; });
    });
  });
  result.arrivals = std::move(all);
  smoothLateField(late, config.lateSmoothing);
  result.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace bv::sim

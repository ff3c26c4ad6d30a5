#include "ray_batch.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace bv::sim::detail {
namespace {

Vec3 uniformSphere(Rng& rng) {
  const double z = 1.0 - 2.0 * rng.uniform();
  const double phi = 2.0 * kPi * rng.uniform();
  const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
  return {r * std::cos(phi), r * std::sin(phi), z};
}

// A uniform number in (0, 1) from 32 random bits: enough for a direction (2^-32 rad) or a
// probability, and half the draws of Rng::uniform's 53 bits.
double uniform32(Rng& rng) {
  return (static_cast<double>(rng.nextU32()) + 0.5) * 0x1.0p-32;
}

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

// One batch's rays, bounce by bounce: every live ray's next hit in one query, then per hit its
// deposits (the sphere on the way, an image-source proposal, the diffuse rain or secondary source
// at the hit), the weight window and the continuation; the rain's occlusion tests last, in one
// query.
class BatchTracer {
 public:
  BatchTracer(const Context& ctx, Scratch& scratch, BatchResult& out)
      : ctx_(ctx),
        cfg_(*ctx.config),
        scene_(*ctx.scene),
        materials_(*ctx.materials),
        scratch_(scratch),
        out_(out),
        rays_(scratch.rays),
        active_(scratch.active),
        born_(scratch.born),
        maxLength_(cfg_.durationSeconds * ctx.c),
        pilot_(!out.pilot.empty()) {}

  void run(std::uint64_t begin, std::uint64_t end) {
    launch(begin, end);
    scratch_.seen.clear();
    // Capacity only (the previous batch's count on this thread), so the vector rarely regrows.
    out_.early.reserve(scratch_.earlyHint);
    while (!active_.empty()) {
      born_.clear();
      findHits();
      scratch_.shadows.clear();
      scratch_.shadowRays.clear();
      std::size_t kept = 0;
      for (std::size_t k = 0; k < active_.size(); ++k)
        if (bounce(rays_[active_[k]], scratch_.hits[k])) active_[kept++] = active_[k];
      active_.resize(kept);
      for (const RayState& copy : born_) {
        active_.push_back(static_cast<std::uint32_t>(rays_.size()));
        rays_.push_back(copy);
      }
      resolveShadows();
    }
    scratch_.earlyHint = out_.early.size() + out_.early.size() / 8;
  }

 private:
  // Rays [begin, end) of the call from the source, uniform over the sphere.
  void launch(std::uint64_t begin, std::uint64_t end) {
    const double rayPower = 4.0 * kPi / static_cast<double>(cfg_.rays);
    const double threshold = std::pow(10.0, cfg_.energyThresholdDb / 10.0);
    const double roulette = std::pow(10.0, cfg_.rouletteDb / 10.0);
    rays_.resize(end - begin);
    for (std::uint64_t i = begin; i < end; ++i) {
      RayState& r = rays_[i - begin];
      r = RayState{};
      r.rng = Rng::keyed(cfg_.seed, kRayStream, i);
      r.origin = ctx_.source->positionWorld;
      r.direction = uniformSphere(r.rng);
      const double g = rayPower * ctx_.source->directivity.energyGain(ctx_.source->forwardWorld, r.direction);
      r.energy.fill(g);
      r.energyFloor = g * threshold;
      r.rouletteLevel = cfg_.rouletteDb < 0.0 ? g * roulette : 0.0;
    }
    active_.resize(rays_.size());
    std::iota(active_.begin(), active_.end(), std::uint32_t{0});
    // With the weight window, the rays in flight stay at most the batch's own (the work per bounce
    // is bounded by the rays asked for), and a batch holds at most 16 x its rays, live or ended.
    populationCap_ = rays_.size();
    rayCap_ = 16 * rays_.size();
  }

  // The next hit of every live ray (no hit: beyond its remaining length).
  void findHits() {
    std::vector<TraceRay>& traceRays = scratch_.traceRays;
    std::vector<TraceHit>& hits = scratch_.hits;
    traceRays.resize(active_.size());
    hits.resize(active_.size());
    auto traceRayOf = [&](const RayState& r, TraceRay& t) {
      t.origin = r.origin.cast<float>();
      t.direction = r.direction.cast<float>();
      t.tNear = 0.0f;
      t.tFar = static_cast<float>(std::max(0.0, maxLength_ - r.length));
    };
    if (ctx_.convexInside) {
      // The walls' planes, straight from the rays' double states; Embree only for a ray the
      // planes cannot place (a hole in a wall).
      for (std::size_t k = 0; k < active_.size(); ++k) {
        const RayState& r = rays_[active_[k]];
        if (scene_.convexClosestHit(r.origin, r.direction, 0.0, std::max(0.0, maxLength_ - r.length), hits[k]))
          continue;
        traceRayOf(r, traceRays[k]);
        scene_.tracer().closestHits(&traceRays[k], &hits[k], 1);
      }
    } else {
      for (std::size_t k = 0; k < active_.size(); ++k) traceRayOf(rays_[active_[k]], traceRays[k]);
      scene_.tracer().closestHits(traceRays.data(), hits.data(), active_.size());
    }
    out_.stats.closestHitRays += active_.size();
  }

  // Ray r's segment to hit h and its reflection there; false when the ray ends.
  bool bounce(RayState& r, const TraceHit& h) {
    if (r.sphereSegment) sphereDeposit(ctx_, r, h.hit() ? h.t : maxLength_ - r.length, out_);
    if (!h.hit()) return false;
    const Vec3 x = r.origin + h.t * r.direction;
    r.length += h.t;
    r.order += 1;
    const MaterialTerms& m = materials_[scene_.scene().triangleMaterial[h.triangle]];
    const std::uint32_t plane = scene_.planeOf(h.triangle);
    // The plane's unit normal (exact, from the scene's vertices), facing the incoming ray.
    Vec3 n = scene_.planes()[plane].normal;
    if (n.dot(r.direction) > 0) n = -n;
    if (r.order <= cfg_.specularOrder) proposeImageSource(r, plane);
    const bool imageSourceCarries = r.pureSpecular && r.order <= cfg_.specularOrder;
    rain(r, x, n, m, ctx_.secondarySources && !imageSourceCarries);
    int copies = 1;
    if (ctx_.window && !imageSourceCarries && !applyWindow(r, m, copies)) return false;
    if (copies > 1) split(r, m, n, x, copies);
    return continueRay(r, m, n, x);
  }

  // Image-source candidate: the sequence of planes this ray has reflected from.
  void proposeImageSource(RayState& r, std::uint32_t plane) {
    r.sequence.planes[r.order - 1] = plane;
    r.sequence.order = r.order;
    const bool repeated = r.order > 1 && r.sequence.planes[r.order - 2] == plane;
    if (r.order > ctx_.completeOrder && !repeated && scratch_.seen.insert(r.sequence).second) {
      ++out_.stats.candidatesTested;
      SpecularPath path;
      if (validateSpecular(ctx_, r.sequence, path, out_.stats)) out_.specular.push_back(path);
    }
  }

  // Diffuse rain towards the receiver: energy x (1 - absorption) x scattering x cos / (pi rho^2).
  // As a secondary source (a reflection whose specular part no image source carries: the ray was
  // scattered before, or its order is past specularOrder) the hit radiates its whole reflected
  // energy, (1 - absorption) in place of (1 - absorption) x scattering.
  void rain(RayState& r, const Vec3& x, const Vec3& n, const MaterialTerms& m, bool secondary) {
    const Bands& radiated = secondary ? m.reflected : m.rain;
    const Vec3 toReceiver = ctx_.receiver - x;
    const double rho2 = toReceiver.squaredNorm();
    const double rho = std::sqrt(rho2);
    const double along = n.dot(toReceiver);  // rho cos
    if (!(along > 0 && rho > 2 * kSurfaceEps && r.length + rho < maxLength_)) return;
    const double lambert = along / (rho * kPi * rho2);
    Shadow s;
    double largest = 0;
    for (int b = 0; b < kBands; ++b) {
      s.energy[b] = r.energy[b] * radiated[b] * lambert;
      s.remainder[b] = secondary && m.reflected[b] > 0.0 ? (m.reflected[b] - m.rain[b]) / m.reflected[b] : 0.0;
      largest = std::max(largest, s.energy[b]);
    }
    s.sign = (r.rng.nextU32() & 1u) ? 1.0f : -1.0f;
    if (!(largest > 0)) return;  // no band carries energy
    const Vec3 towards = toReceiver / rho;
    s.direction = -towards;
    s.order = r.order;
    s.length = r.length + rho;
    if (ctx_.convexInside) {  // nothing can block it
      depositRain(ctx_, out_, s);
      ++out_.stats.shadowRays;
      return;
    }
    scratch_.shadows.push_back(s);
    TraceRay& ray = scratch_.shadowRays.emplace_back();
    ray.origin = x.cast<float>();
    ray.direction = towards.cast<float>();
    ray.tNear = static_cast<float>(kSurfaceEps);
    ray.tFar = static_cast<float>(rho - kSurfaceEps);
  }

  // The weight window (weight_window.h) for a ray no image source carries: the pilot's tallies, or
  // against its means the number of copies to split into, or roulette; false when the ray ends.
  bool applyWindow(RayState& r, const MaterialTerms& m, int& copies) {
    const double seconds = r.length / ctx_.c;
    if (pilot_) {
      ctx_.window->addPilot(out_.pilot, seconds, r.energy);
      return true;
    }
    const double ratio = ctx_.window->ratio(seconds, r.energy);
    if (!(ratio > 0.0)) return true;
    using W = detail::WeightWindow;
    const std::size_t inFlight = active_.size() + born_.size();
    if (ratio > W::kSplitAbove && m.sBar > 0.0 && inFlight < populationCap_ && rays_.size() + born_.size() < rayCap_) {
      const auto room = static_cast<int>(populationCap_ - inFlight);
      copies = std::min({W::kMaxCopies, static_cast<int>(std::ceil(ratio / W::kSplitShare)), room + 1});
    } else if (ratio < W::kRouletteBelow) {  // survives with q = ratio, then carries the mean
      if (!(uniform32(r.rng) < ratio)) return false;
      scaleRay(r, 1.0 / ratio);
    }
    return true;
  }

  // r split into `copies` of equal share; the copies besides r continue now, each on its own stream.
  void split(RayState& r, const MaterialTerms& m, const Vec3& n, const Vec3& x, int copies) {
    scaleRay(r, 1.0 / copies);
    const std::uint64_t splitKey = r.rng.nextU64();
    out_.stats.splitRays += static_cast<std::uint64_t>(copies - 1);
    for (int j = 1; j < copies; ++j) {
      RayState copy = r;
      copy.rng = Rng::keyed(cfg_.seed, kSplitStream, splitKey, j);
      if (continueRay(copy, m, n, x)) born_.push_back(copy);
    }
  }

  // A ray's continuation from its hit at x (normal n facing it, material m): diffuse with the
  // band-averaged scattering probability, weights per band; false when the ray ends there.
  bool continueRay(RayState& r, const MaterialTerms& m, const Vec3& n, const Vec3& x) const {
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
    r.sphereSegment = !diffuse && (!r.pureSpecular || r.order > cfg_.specularOrder);
    r.origin = x + kSurfaceEps * n;
    if (maxEnergy < r.rouletteLevel) {  // survives with q = energy / level, then carries the level
      const double q = maxEnergy / r.rouletteLevel;
      if (!(uniform32(r.rng) < q)) return false;
      for (int b = 0; b < kBands; ++b) r.energy[b] /= q;
      maxEnergy /= q;
    }
    return !((cfg_.maxOrder > 0 && r.order >= cfg_.maxOrder) || r.length >= maxLength_ ||
             belowFloor(ctx_, maxEnergy, r));
  }

  // This bounce's rain contributions that reach the receiver, deposited.
  void resolveShadows() {
    std::vector<Shadow>& shadows = scratch_.shadows;
    if (shadows.empty()) return;
    std::vector<std::uint8_t>& blocked = scratch_.blocked;
    blocked.assign(shadows.size(), 0);
    scene_.tracer().occluded(scratch_.shadowRays.data(), blocked.data(), shadows.size());
    out_.stats.shadowRays += shadows.size();
    for (std::size_t k = 0; k < shadows.size(); ++k)
      if (!blocked[k]) depositRain(ctx_, out_, shadows[k]);
  }

  const Context& ctx_;
  const PropagationConfig& cfg_;
  const AcousticScene& scene_;
  const std::vector<MaterialTerms>& materials_;
  Scratch& scratch_;
  BatchResult& out_;
  std::vector<RayState>& rays_;
  std::vector<std::uint32_t>& active_;
  std::vector<RayState>& born_;  // the copies of this bounce's split rays
  const double maxLength_;
  const bool pilot_;
  std::size_t populationCap_ = 0, rayCap_ = 0;
};

}  // namespace

void traceBatch(const Context& ctx, std::uint64_t begin, std::uint64_t end, Scratch& scratch, BatchResult& out) {
  BatchTracer(ctx, scratch, out).run(begin, end);
}

}  // namespace bv::sim::detail

#pragma once
// The rays of one batch, traced to the end (propagation.h's header comment says what each path
// contributes).
#include <cstdint>
#include <unordered_set>
#include <vector>

#include "bv/core/rng.h"
#include "bv/sim/raytracer.h"

#include "propagation_detail.h"

namespace bv::sim::detail {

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

// A diffuse-rain contribution waiting for its occlusion test.
struct Shadow {
  Vec3 direction;   // from the receiver towards the reflection point (unit)
  Bands energy;     // ray energy x (1 - a) x s x cos / (pi rho^2), before air absorption
  Bands remainder;  // per band, the share of `energy` that a secondary source radiates for the specular part
  float sign;
  int order;
  double length;  // total path length, metres
};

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

// Traces rays [begin, end) of the call into `out` (its late buffer sized, its tallies set up).
void traceBatch(const Context& ctx, std::uint64_t begin, std::uint64_t end, Scratch& scratch, BatchResult& out);

}  // namespace bv::sim::detail

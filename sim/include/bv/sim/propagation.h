#pragma once
// Acoustic propagation: from a speaker to an omnidirectional receiver (the head centre), every
// arrival of sound through a scene, by Embree ray tracing.
//
// Energy convention (see Arrival): energies are relative to the source's energy at 1 m on its
// axis-averaged pattern, so a free-field direct path at r metres carries 1/r^2 in every band.
// Internally the source radiates a power of 4 pi in these units, split over the rays.
//
// What handles which path (each path goes to exactly one part):
//  - the direct path: one occlusion test;
//  - purely specular paths up to `specularOrder` reflections: image sources. Tracing only proposes
//    sequences of reflecting planes; each is rebuilt exactly (mirror the source across the planes,
//    intersect back from the receiver, every reflection point inside a triangle of its plane, every
//    segment unoccluded) and counted once (deduplicated by plane sequence and by image position,
//    so paths through edges and corners are not doubled);
//  - paths whose last reflection is diffuse: "diffuse rain", a shadow ray from every hit to the
//    receiver with Lambert's law (energy x (1 - absorption) x scattering x cos / (pi r^2));
//  - the rest (paths ending with specular reflections after a diffuse one, or purely specular
//    beyond `specularOrder`), by `lateEstimator`: by default secondary sources (every reflection
//    whose specular part no image source carries radiates its whole reflected energy to the
//    receiver by Lambert's law, as the diffuse rain does: the late-field method of ODEON, Naylor,
//    "ODEON - another hybrid room acoustical model", Applied Acoustics 38, 1993), a deposit at
//    every hit instead of the rare crossings of a sphere; or a receiver sphere counting ray length
//    inside it (the fluence estimator: unbiased, but its variance rests on rare hits).
// Rays continue specularly or diffusely with probability by the band-averaged scattering, the
// per-band weights keeping every band's expected energy exact.
// Statistical arrivals before `splitTimeSeconds` are merged per cell of 20 us and 11 degrees
// (`earlyBinSeconds`, `earlyDirectionCells`), keeping their energy-weighted delay and direction;
// later statistical (rain, secondary-source or sphere) energy goes into a LateField histogram, smoothed in time
// (`lateSmoothing`). Image-source arrivals are always exact.
//
// Determinism: rays are processed in fixed batches, each with its own accumulators, random numbers
// keyed by (seed, ray index), and batches reduced in batch order: results are bit-identical for
// any thread count.
#include <array>
#include <cstdint>
#include <vector>

#include "bv/core/math.h"
#include "bv/scenes/scene.h"
#include "bv/sim/acoustics.h"
#include "bv/sim/arrival.h"
#include "bv/sim/diffraction.h"
#include "bv/sim/raytracer.h"

namespace bv::sim {

// Speaker directivity in pressure, a + (1 - a) cos(theta) about `forwardWorld`, normalised so that
// its energy averaged over the sphere is 1. a = 1: omnidirectional (default), 0.5: cardioid,
// 0.7: subcardioid, 0.25: hypercardioid.
struct Directivity {
  double omniFraction = 1.0;  // a in [0, 1]
  // Energy gain towards the unit vector `direction` for a speaker facing `forward` (unit vectors).
  double energyGain(const Vec3& forward, const Vec3& direction) const;
};

struct Source {
  Vec3 positionWorld = Vec3::Zero();  // metres
  Vec3 forwardWorld = Vec3::UnitX();  // unit vector, the speaker's axis
  Directivity directivity;
};

struct PropagationConfig {
  // Rays from the source: with the 0.3 m sphere and the late field smoothed, the count whose
  // errors bench/bench_time_to_error.cpp reports against a 100 x reference (docs/results).
  std::uint64_t rays = 7000;
  int batchRays = 256;  // rays per batch (the unit of parallel work and of reduction)
  // Reflections after which a ray stops; 0 (the default): no count limit, a ray stops when it
  // outlives the duration or falls below the energy threshold (a fixed 200 cut reverberant tails
  // after about 1.5 s in a low-absorption room).
  int maxOrder = 0;
  int specularOrder = 3;  // image-source order, [0, kMaxSpecularOrder]
  // Image-source paths are complete (every valid one found, none left to the rays' luck) up to
  // the highest order k <= specularOrder whose exhaustive enumeration, sum over j <= k of
  // P (P - 1)^(j - 1) plane sequences for P planes, fits this budget (a shoebox: order 8; the
  // default office, 614 planes: order 2). Above it, the rays propose the sequences.
  std::uint64_t specularCompleteBudget = 1'000'000;
  double energyThresholdDb = -60.0;  // a ray stops when its energy falls this far below its start
  // Russian roulette, dB below a ray's start (0: off). A ray whose energy (before air absorption,
  // the largest band) falls below this level survives each further reflection with probability
  // energy / level and then carries the level: an unbiased end of its path, in place of the cut
  // at energyThresholdDb (which then never binds unless it lies above this level).
  double rouletteDb = 0.0;
  double durationSeconds = 0.5;    // arrivals after this time are dropped
  double splitTimeSeconds = 0.08;  // statistical arrivals after this go to the LateField
  // Early statistical arrivals (before splitTimeSeconds) are merged per cell of this many seconds
  // and one of 6 earlyDirectionCells^2 directions (a cube map of the world frame): one arrival per
  // cell, its energies the sum, its delay and direction the energy-weighted means, its sign keyed
  // by the cell. Memory is then bounded by the cells (a 4-byte index per cell, and at most
  // split / bin x 6 m^2 arrivals: 1.5 million at the defaults, 20 us and about 11 degrees, finer
  // than the binaural renderer's 128 clusters), not the rays. 0: every arrival kept as traced.
  double earlyBinSeconds = 2e-5;
  int earlyDirectionCells = 8;
  double lateBinSeconds = 0.001;  // LateField bin width
  // The late field's Monte Carlo noise smoothed away in time (0: off): per band and direction,
  // bin i becomes its window's energy, of half-width this fraction of the bin's time (0.1: +-10 ms
  // at 100 ms, +-50 ms at 0.5 s), divided by the window's sum of exp(-d k), d the local decay per
  // bin of the band (from the direction-summed energy of the window's two halves), which makes it
  // exact on any exponential decay. bench/bench_time_to_error.cpp measures the tail level error
  // with and without it (the family "unsmoothed").
  double lateSmoothing = 0.1;
  // How the paths that end specularly after a diffuse reflection, or purely specularly past
  // specularOrder, reach the receiver (the header's comment). Secondary sources assume the field
  // they radiate into is diffuse where those paths matter (after the first scattering, or past
  // the image sources' order); the sphere assumes nothing and is the reference the bench judges
  // them against (bench/bench_time_to_error.cpp).
  enum class LateEstimator { SecondarySources, ReceiverSphere };
  LateEstimator lateEstimator = LateEstimator::SecondarySources;
  // A weight window in time for the rays no image source carries (sim/src/weight_window.h): a ray
  // far above the mean energy of the rays at its time is split into independent copies, one far
  // below plays Russian roulette, against means from a pilot (the first eighth of the batches).
  // Unbiased; more rays on the long-lived paths that carry the late tail.
  bool weightWindow = true;
  // Receiver sphere of LateEstimator::ReceiverSphere, at most this radius: it shrinks to the
  // distance of the nearest surface, so it never reaches behind one (stats.receiverRadiusMetres).
  // 0.3 m, the rig's clearance: less tail error than a smaller sphere at the same rays
  // (bench/bench_time_to_error.cpp compares it with 0.15 m).
  double receiverRadiusMetres = 0.3;
  bool direct = true;  // include the direct path
  // First-order edge diffraction (bv/sim/diffraction.h): every convex edge of the scene
  // (AcousticScene::wedges()) that the source and the receiver see adds its BTM response as
  // Diffracted arrivals, integrated over bins of diffractionBinSeconds. The faces are taken as
  // rigid; the sound diffracted by more than one edge, or reflected before or after, is left out.
  // Its cost on the default office: bench/bench_diffraction.cpp.
  bool diffraction = true;
  double diffractionBinSeconds = 1e-5;  // 10 us: the bins' smoothing costs < 0.15 dB at 11 kHz
  AirState air;
  bool airAbsorption = true;
  int threads = 0;  // 0: all hardware threads
  std::uint64_t seed = 1;

  static constexpr int kMaxSpecularOrder = 8;
};

// Energy histogram of the statistical late part, per direction of arrival and band.
struct LateField {
  // Directions are binned by the cube face of the world frame they point to: 0 +x, 1 -x, 2 +y,
  // 3 -y, 4 +z, 5 -z (directions from the receiver towards where the sound comes from).
  static constexpr int kDirectionBins = 6;
  static int directionBin(const Vec3& directionWorld);
  static Vec3 binDirection(int bin);

  double startSeconds = 0.0;  // time of the first bin's start
  double binSeconds = 0.001;
  int binCount = 0;
  // binCount * kDirectionBins * kNumBands energies (Arrival units), index ((bin * 6) + dir) * 8 + band.
  std::vector<double> energy;

  double& at(int bin, int dir, int band) {
    return energy[(static_cast<std::size_t>(bin) * kDirectionBins + dir) * scenes::kNumBands + band];
  }
  double at(int bin, int dir, int band) const {
    return energy[(static_cast<std::size_t>(bin) * kDirectionBins + dir) * scenes::kNumBands + band];
  }
  // Total energy in `band` over all bins and directions.
  double totalEnergy(int band) const;
};

struct PropagationStats {
  std::uint64_t closestHitRays = 0;    // bounce rays traced
  std::uint64_t shadowRays = 0;        // diffuse-rain occlusion rays
  std::uint64_t validationRays = 0;    // image-source validation queries
  std::uint64_t candidatesTested = 0;  // plane sequences validated
  std::uint64_t splitRays = 0;         // copies made by the weight window
  std::uint64_t diffractionRays = 0;   // edge visibility queries
  std::uint64_t diffractingEdges = 0;  // edges that contributed diffracted arrivals
  std::uint64_t specularPaths = 0;     // distinct valid image-source paths
  int specularCompleteOrder = 0;       // image-source paths up to this order were enumerated exhaustively
  double receiverRadiusMetres =
      0.0;               // the receiver sphere used: the config's, or the distance to the nearest surface if less
  double seconds = 0.0;  // wall time of the propagation
  std::uint64_t embreeQueries() const { return closestHitRays + shadowRays + validationRays + diffractionRays; }
};

struct Propagation {
  Arrivals arrivals;  // direct, image-source and early statistical arrivals, sorted by delay
  LateField late;
  PropagationStats stats;
  // m/s: propagate() sets it from the config's air temperature; default-constructed, that of the
  // default air (speedOfSound(20 C), acoustics.h).
  double speedOfSound = ::bv::sim::speedOfSound(AirState{}.temperatureC);
};

// A scene prepared for acoustics: the Embree BVH and the table of reflecting planes (coplanar
// triangles of one wall are one plane). Build it once and simulate many poses. `scene` must
// outlive this object.
class AcousticScene {
 public:
  AcousticScene(const EmbreeDevice& device, const scenes::Scene& scene);

  const scenes::Scene& scene() const { return tracer_.scene(); }
  const RayTracer& tracer() const { return tracer_; }

  struct Plane {
    Vec3 normal;                           // unit normal, sign canonical (first non-zero component positive)
    double offset;                         // normal . x = offset on the plane, metres
    std::vector<std::uint32_t> triangles;  // ascending
  };
  const std::vector<Plane>& planes() const { return planes_; }
  std::uint32_t planeOf(std::uint32_t triangle) const { return planeOfTriangle_[triangle]; }
  // The convex edges that diffract (PropagationConfig::diffraction), in a fixed order.
  const std::vector<Wedge>& wedges() const { return wedges_; }

  // A convex room (every vertex on one side of every plane, within 1e-6 m; a shoebox), for which
  // propagate() finds a ray's next wall by intersecting the few planes (its point checked to lie
  // on one of the plane's triangles, Embree otherwise) and skips the occlusion tests between
  // points inside, which nothing can block.
  bool convex() const { return convex_; }
  // Whether `p` lies strictly inside the convex room (by more than `margin` metres).
  bool insideConvex(const Vec3& p, double margin) const;
  // The convex fast path of closest-hit queries, for a ray from inside, from a double origin and
  // unit direction, hits in [tNear, tFar]: fills `hit` (Embree's conventions; no hit: beyond
  // tFar) and returns true, or false for a ray the planes cannot place (for Embree).
  bool convexClosestHit(const Vec3& origin, const Vec3& direction, double tNear, double tFar, TraceHit& hit) const;

 private:
  RayTracer tracer_;
  std::vector<Plane> planes_;
  std::vector<std::uint32_t> planeOfTriangle_;
  std::vector<Wedge> wedges_;
  bool convex_ = false;
  std::vector<double> innerSign_;  // per plane: the side (+1 / -1) the room lies on
  struct InwardPlane {             // a convex room's plane, normal pointing into the room
    Vec3 normal;
    double offset;
  };
  std::vector<InwardPlane> inward_;
  struct FastTriangle {  // the inside-triangle test's terms, precomputed
    Vec3 a, e0, e1;
    double d00, d01, d11, invDet;
    Vec3f normal;
    std::uint32_t id;
  };
  std::vector<std::vector<FastTriangle>> planeTriangles_;  // per plane (convex rooms only)
  // Per plane (convex rooms only): its triangles tile the room's face and share one material, so
  // a ray leaving through the plane needs no inside-triangle test.
  std::vector<std::uint8_t> wholeFace_;
};

// All arrivals from `source` at `receiverWorld`. Throws bv::InputError for an invalid config.
Propagation propagate(const AcousticScene& scene, const Source& source, const Vec3& receiverWorld,
                      const PropagationConfig& config);

// The late field's Monte Carlo noise smoothed in time (propagate() applies it with
// PropagationConfig::lateSmoothing), per band and direction: bin i becomes the energy of bins
// [i - h, i + h], h = floor(fraction * t_i / binSeconds) clipped to the field (t_i the bin's
// centre), divided by sum_{k=-h..h} exp(-d k), d the band's local decay per bin from the
// direction-summed energies of the window's two halves (d = 0 where a half is empty). Exact on
// exponential decays sharing a rate across directions; fraction 0: unchanged.
void smoothLateField(LateField& late, double fraction);

// Checks the ranges of a config (InputError naming the field).
void validate(const PropagationConfig& config);

}  // namespace bv::sim

// Monte Carlo parts of the renderer judged statistically: diffuse rain against the closed-form
// integral over a Lambertian plate, reverberation against Eyring, energy bookkeeping, determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "bv/core/rng.h"
#include "bv/sim/propagation.h"
#include "bv/sim/synthesis.h"

#include "test_materials.h"

namespace bv::sim {
namespace {

constexpr int kBands = scenes::kNumBands;

using testing::material;

// Received diffuse energy from a Lambertian plate at height h below co-located source and receiver:
// dE = (1 - a) cos^2(theta) / (pi rho^4) dA, which over the annulus rho1 < rho < rho2 (inside the
// plate) integrates to (1 - a) h^2 / 2 (rho1^-4 - rho2^-4), at times 2 rho / c.
double annulusEnergy(double absorption, double h, double rho1, double rho2) {
  return (1 - absorption) * h * h / 2 * (std::pow(rho1, -4) - std::pow(rho2, -4));
}

struct PlateSetup {
  double h = 1.0, side = 20.0, absorption = 0.2;
  scenes::Scene plate = scenes::makePlate(Vec3::Zero(), Vec3::UnitZ(), side, material("lambert", absorption, 1.0));
};

PropagationConfig plateConfig(std::uint64_t rays, std::uint64_t seed) {
  PropagationConfig cfg;
  cfg.rays = rays;
  cfg.seed = seed;
  cfg.durationSeconds = 0.2;
  cfg.splitTimeSeconds = 0.2;  // every arrival exact
  cfg.airAbsorption = false;
  return cfg;
}

double energyBetween(const Propagation& p, double t0, double t1, int band) {
  double e = 0;
  for (const Arrival& a : p.arrivals)
    if (a.kind == ArrivalKind::Diffuse && a.delaySeconds >= t0 && a.delaySeconds < t1) e += a.energy[band];
  return e;
}

TEST(Diffuse, LambertPlateMatchesClosedForm) {
  const PlateSetup s;
  const EmbreeDevice device;
  const AcousticScene scene(device, s.plate);
  Source source;
  source.positionWorld = Vec3(0, 0, s.h);
  const Propagation p = propagate(scene, source, source.positionWorld, plateConfig(40000, 3));
  const double c = p.speedOfSound;
  for (auto [r1, r2] : {std::pair{1.0, 1.5}, std::pair{1.5, 3.0}, std::pair{3.0, 9.0}}) {
    const double expected = annulusEnergy(s.absorption, s.h, r1, r2);
    for (int b : {0, 4, 7})
      EXPECT_NEAR(energyBetween(p, 2 * r1 / c, 2 * r2 / c, b), expected, 0.05 * expected) << r1 << "-" << r2 << " m";
  }
  // Whole plate: midpoint quadrature of the integrand over the square.
  const int n = 800;
  const double step = s.side / n;
  double total = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double x = -s.side / 2 + (i + 0.5) * step, y = -s.side / 2 + (j + 0.5) * step;
      const double rho2 = x * x + y * y + s.h * s.h;
      total += (1 - s.absorption) * (s.h * s.h / rho2) / (kPi * rho2 * rho2) * step * step;
    }
  EXPECT_NEAR(energyBetween(p, 0, 1, 3), total, 0.05 * total);
  for (const Arrival& a : p.arrivals) EXPECT_NE(a.kind, ArrivalKind::Specular);  // scattering 1
}

// The spread over seeds of the plate's diffuse energy falls as 1 / sqrt(rays): the slope of
// log(spread) against log(rays) over four ray counts (a factor 4 apart) is -0.5 within 0.1.
// Statistical basis: a standard deviation estimated from n = 64 seeds has a relative standard error
// of about 1 / sqrt(2 (n - 1)) = 0.089 (so does its logarithm); the least-squares slope over
// x = ln(rays) at 4 points spaced ln 4 has a standard error of 0.089 / sqrt(sum (x - mean)^2)
// = 0.089 / (ln 4 sqrt(5)) = 0.029, so 0.1 is 3.5 standard errors, and an N^-0.25 law (slope
// -0.25) lies 8.6 standard errors away.
TEST(Diffuse, MonteCarloErrorFallsAsInverseSqrtRays) {
  const PlateSetup s;
  const EmbreeDevice device;
  const AcousticScene scene(device, s.plate);
  Source source;
  source.positionWorld = Vec3(0, 0, s.h);
  auto spread = [&](std::uint64_t rays) {
    const int seeds = 64;
    std::vector<double> v;
    for (int k = 0; k < seeds; ++k) {
      const Propagation p = propagate(scene, source, source.positionWorld, plateConfig(rays, 100 + k));
      v.push_back(energyBetween(p, 0, 1, 0));
    }
    double mean = 0, var = 0;
    for (double x : v) mean += x / seeds;
    for (double x : v) var += (x - mean) * (x - mean) / (seeds - 1);
    return std::sqrt(var);
  };
  std::vector<double> x, y;
  for (std::uint64_t rays : {250, 1000, 4000, 16000}) {
    x.push_back(std::log(static_cast<double>(rays)));
    y.push_back(std::log(spread(rays)));
  }
  const double n = static_cast<double>(x.size());
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < x.size(); ++i) sx += x[i], sy += y[i], sxx += x[i] * x[i], sxy += x[i] * y[i];
  const double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  EXPECT_NEAR(slope, -0.5, 0.1);
}

// ---------------------------------------------------------------------------------------------

struct Envelope {
  double binSeconds;
  std::vector<std::array<double, kBands>> energy;  // per bin
};

Envelope envelope(const Propagation& p, double duration, double binSeconds) {
  Envelope e{binSeconds,
             std::vector<std::array<double, kBands>>(static_cast<std::size_t>(std::ceil(duration / binSeconds)))};
  for (const Arrival& a : p.arrivals) {
    const auto i = static_cast<std::size_t>(a.delaySeconds / binSeconds);
    if (i < e.energy.size())
      for (int b = 0; b < kBands; ++b) e.energy[i][b] += a.energy[b];
  }
  for (int k = 0; k < p.late.binCount; ++k) {
    const double t = p.late.startSeconds + (k + 0.5) * p.late.binSeconds;
    const auto i = static_cast<std::size_t>(t / binSeconds);
    if (i >= e.energy.size()) continue;
    for (int d = 0; d < LateField::kDirectionBins; ++d)
      for (int b = 0; b < kBands; ++b) e.energy[i][b] += p.late.at(k, d, b);
  }
  return e;
}

// Decay time from the Schroeder backward integral of one band's energy per bin: line fit to its
// -5 ... -(5 + rangeDb) dB part, extrapolated to 60 dB (T20: rangeDb 20, T30: rangeDb 30).
double decayTime(const std::vector<double>& energyPerBin, double binSeconds, double rangeDb) {
  std::vector<double> schroeder(energyPerBin.size() + 1, 0.0);
  for (std::size_t i = energyPerBin.size(); i-- > 0;) schroeder[i] = schroeder[i + 1] + energyPerBin[i];
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int n = 0;
  for (std::size_t i = 0; i < energyPerBin.size(); ++i) {
    const double db = 10 * std::log10(schroeder[i] / schroeder[0]);
    if (db > -5 || db < -5 - rangeDb) continue;
    const double t = i * binSeconds;
    sx += t, sy += db, sxx += t * t, sxy += t * db, ++n;
  }
  const double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);  // dB per second
  return -60.0 / slope;
}

std::vector<double> bandOf(const Envelope& e, int band) {
  std::vector<double> v(e.energy.size());
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = e.energy[i][band];
  return v;
}

// Distance from p (inside the box [0, L]) to its wall along the unit vector d; `axis` gets the
// axis of the wall hit.
double boxExit(const Vec3& L, const Vec3& p, const Vec3& d, int& axis) {
  double best = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k) {
    if (d[k] == 0) continue;
    const double t = d[k] > 0 ? (L[k] - p[k]) / d[k] : -p[k] / d[k];
    if (t < best) best = t, axis = k;
  }
  return best;
}

Vec3 lambertDirection(const Vec3& n, Rng& rng) {
  const double u1 = rng.uniform(), u2 = rng.uniform();
  const double r = std::sqrt(u1), phi = 2 * kPi * u2;
  const Vec3 t = n.cross(std::abs(n.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY()).normalized();
  return r * std::cos(phi) * t + r * std::sin(phi) * n.cross(t) + std::sqrt(1 - u1) * n;
}

// Independent reference for the decay of a shoebox: sound particles from the source with the same
// reflection law as the renderer's (energy x (1 - alpha) per hit; a Lambert direction with
// probability s, else the mirror direction), traced analytically (no Embree), and counted as the
// energy present in the whole room at each bin centre (no receiver estimator, no image sources).
// Returns energy per bin and band (arbitrary scale).
std::vector<std::array<double, kBands>> particleDecay(const Vec3& L, double alpha, double s,
                                                      const scenes::BandArray& air, double c, const Vec3& source,
                                                      int particles, double duration, double binSeconds) {
  const auto bins = static_cast<std::size_t>(duration / binSeconds);
  std::vector<std::array<double, kBands>> airAt(bins), e(bins);
  for (std::size_t k = 0; k < bins; ++k)
    for (int b = 0; b < kBands; ++b) airAt[k][b] = std::exp(-air[b] * c * (k + 0.5) * binSeconds), e[k][b] = 0;
  for (int i = 0; i < particles; ++i) {
    Rng rng = Rng::keyed(77, static_cast<std::uint64_t>(i));
    const double z = 1 - 2 * rng.uniform(), phi = 2 * kPi * rng.uniform(), rz = std::sqrt(1 - z * z);
    Vec3 d(rz * std::cos(phi), rz * std::sin(phi), z), p = source;
    double t0 = 0, w = 1;
    while (t0 < duration && w > 1e-10) {
      int axis = 0;
      const double length = boxExit(L, p, d, axis);
      const double t1 = t0 + length / c;
      for (auto k = static_cast<std::size_t>(std::max(0.0, std::ceil(t0 / binSeconds - 0.5))); k < bins; ++k) {
        if ((k + 0.5) * binSeconds >= t1) break;
        for (int b = 0; b < kBands; ++b) e[k][b] += w * airAt[k][b];
      }
      p += length * d;
      p[axis] = d[axis] > 0 ? L[axis] : 0.0;
      Vec3 n = Vec3::Zero();
      n[axis] = d[axis] > 0 ? -1 : 1;
      t0 = t1;
      w *= 1 - alpha;
      if (rng.uniform() < s)
        d = lambertDirection(n, rng);
      else
        d[axis] = -d[axis];
    }
  }
  return e;
}

// Relative variance gamma^2 of the free path lengths between Lambert reflections in a shoebox
// (start uniform over the surface, cosine-distributed direction), by sampling; mean 4V/S.
double lambertPathVariance(const Vec3& L, int samples) {
  Rng rng = Rng::keyed(78, 0);
  const double area[3] = {L.y() * L.z(), L.x() * L.z(), L.x() * L.y()};
  double s1 = 0, s2 = 0;
  for (int i = 0; i < samples; ++i) {
    const double u = rng.uniform() * (area[0] + area[1] + area[2]);
    const int k = u < area[0] ? 0 : (u < area[0] + area[1] ? 1 : 2);
    Vec3 p(rng.uniform() * L.x(), rng.uniform() * L.y(), rng.uniform() * L.z());
    p[k] = 0;
    int axis = 0;
    const double t = boxExit(L, p, lambertDirection(Vec3::Unit(k), rng), axis);
    s1 += t, s2 += t * t;
  }
  const double mean = s1 / samples;
  return (s2 / samples - mean * mean) / (mean * mean);
}

struct RoomCase {
  Vec3 size;
  double absorption, scattering;
  std::uint64_t rays;
};

// Reverberation in closed shoeboxes (several sizes, absorptions 0.1-0.35, scattering 0.5-1), air
// absorption included, every band, T20 and T30 from the Schroeder integral at the receiver:
//  (1) against Eyring, T = 24 ln 10 V / (c (-S ln(1 - alpha) + 4 m V)), within 10 % (the issue);
//  (2) against the independent particle reference above, within 4 %;
//  (3) for s = 1 the reference itself against Kuttruff's refinement of Eyring, within 1.5 %.
// Eyring assumes every sound path has made exactly c t / (4V/S) reflections by time t. In fact
// the number of reflections fluctuates (free paths have a relative variance gamma^2 ~ 0.35 in
// these boxes), and the average of (1 - alpha)^n over that spread decays more slowly: Kuttruff
// (Room Acoustics, 5th ed., ch. 5, the reverberation formula with the variance of the path
// lengths) replaces -ln(1 - alpha) by -ln(1 - alpha) (1 + gamma^2 / 2 ln(1 - alpha)). Air
// absorption depends on the path length only, so it is exact in Eyring. Measured (16 seeds): the
// reference and the renderer decay slower than Eyring by +4.5 % (3x4x5 m, alpha 0.2, s 1),
// +6.0 % (6x4x3 m, alpha 0.35, s 0.5), +1.5 % (2.5x3x2.7 m, alpha 0.1, s 0.8), +4.6 %
// (7x5x3.2 m, alpha 0.25, s 0.7) in the low bands, less in the high bands where air dominates;
// an alpha = 0.35 room with s = 1 would be +7.8 %. This is physics, not an estimator bias: the
// late-field decay rate equals the reference's (band 0, 6x4x3 m, s 1: 51.8 /s against 51.4 /s,
// Kuttruff 51.2 /s, Eyring 55.4 /s). So Eyring's 10 % holds in every room here, with margin
// 2.5-3 standard deviations of the renderer's seed spread in the 6x4x3 m room at its ray count.
// Tolerance of (2): the renderer's per-run seed spread at these ray counts (receiver radius 0.3 m)
// is at most 1.3 % (T20, s 0.5) and its finite-ray bias about 0.5 %; the reference's spread
// (20 000 particles) is below 0.3 %: 4 % is 3 standard deviations.
TEST(Reverberation, DecayMatchesEyringAndParticleReference) {
  for (const RoomCase& room :
       {RoomCase{Vec3(3, 4, 5), 0.2, 1.0, 3000}, RoomCase{Vec3(6, 4, 3), 0.35, 0.5, 12000},
        RoomCase{Vec3(2.5, 3, 2.7), 0.1, 0.8, 6000}, RoomCase{Vec3(7, 5, 3.2), 0.25, 0.7, 6000}}) {
    const scenes::Scene box = scenes::makeShoebox(room.size, material("walls", room.absorption, room.scattering));
    const EmbreeDevice device;
    const AcousticScene scene(device, box);
    PropagationConfig cfg;
    cfg.rays = room.rays;
    cfg.durationSeconds = 0.9;
    cfg.splitTimeSeconds = 0.03;
    cfg.receiverRadiusMetres = 0.3;
    Source source;
    source.positionWorld = room.size.cwiseProduct(Vec3(0.3, 0.4, 0.45));
    const Vec3 receiver = room.size.cwiseProduct(Vec3(0.65, 0.55, 0.6));
    const Propagation p = propagate(scene, source, receiver, cfg);
    const double bin = 0.002;
    const Envelope e = envelope(p, cfg.durationSeconds, bin);
    const double V = room.size.prod();
    const double S =
        2 * (room.size.x() * room.size.y() + room.size.y() * room.size.z() + room.size.x() * room.size.z());
    const double c = p.speedOfSound;
    const scenes::BandArray m = airAbsorptionPerMetre(cfg.air);
    const auto reference = particleDecay(room.size, room.absorption, room.scattering, m, c, source.positionWorld, 20000,
                                         cfg.durationSeconds, bin);
    const double lnR = std::log(1 - room.absorption);
    const double gamma2 = room.scattering == 1.0 ? lambertPathVariance(room.size, 200000) : 0.0;
    for (int b = 0; b < kBands; ++b) {
      std::vector<double> ref(reference.size());
      for (std::size_t i = 0; i < ref.size(); ++i) ref[i] = reference[i][b];
      const double eyring = 24 * std::log(10.0) * V / (c * (-S * lnR + 4 * m[b] * V));
      for (double range : {20.0, 30.0}) {
        const double t = decayTime(bandOf(e, b), bin, range), tRef = decayTime(ref, bin, range);
        const std::string what = "room " + std::to_string(room.size.x()) + "x" + std::to_string(room.size.y()) + "x" +
                                 std::to_string(room.size.z()) + ", absorption " + std::to_string(room.absorption) +
                                 ", band " + std::to_string(b) + (range == 20 ? ", T20" : ", T30");
        EXPECT_NEAR(t, eyring, 0.10 * eyring) << what;
        EXPECT_NEAR(t, tRef, 0.04 * tRef) << what;
        if (room.scattering == 1.0) {
          const double kuttruff = 24 * std::log(10.0) * V / (c * (-S * lnR * (1 + gamma2 / 2 * lnR) + 4 * m[b] * V));
          EXPECT_NEAR(tRef, kuttruff, 0.015 * kuttruff) << what;
        }
      }
    }
  }
}

// The tail of a low-absorption room (alpha 0.03) over 1.75-2.5 s at 1 kHz, relative to 0.25-0.5 s,
// equals the particle reference within 1.5 dB with the default stopping rule (duration and energy
// threshold). A fixed reflection count of 200 (the former default) cut it by more than 6 dB.
TEST(Reverberation, LongTailsAreNotCutByAReflectionCount) {
  const Vec3 size(3, 4, 5);
  const scenes::Scene box = scenes::makeShoebox(size, material("walls", 0.03, 1.0));
  const EmbreeDevice device;
  const AcousticScene scene(device, box);
  PropagationConfig cfg;
  cfg.rays = 2000;
  cfg.durationSeconds = 2.5;
  cfg.splitTimeSeconds = 0.03;
  cfg.receiverRadiusMetres = 0.4;
  Source source;
  source.positionWorld = Vec3(0.9, 1.3, 1.7);
  const Vec3 receiver(2.1, 2.6, 3.2);
  const double bin = 0.01;
  constexpr int kBand = 3;  // 1 kHz
  auto tailDb = [&](const std::vector<double>& e) {
    double early = 0, late = 0;
    for (std::size_t i = 0; i < e.size(); ++i) {
      const double t = (i + 0.5) * bin;
      if (t >= 0.25 && t < 0.5) early += e[i];
      if (t >= 1.75 && t < 2.5) late += e[i];
    }
    return 10 * std::log10(late / early);
  };
  const Propagation p = propagate(scene, source, receiver, cfg);
  const double c = p.speedOfSound;
  const auto reference = particleDecay(size, 0.03, 1.0, airAbsorptionPerMetre(cfg.air), c, source.positionWorld, 4000,
                                       cfg.durationSeconds, bin);
  std::vector<double> ref(reference.size());
  for (std::size_t i = 0; i < ref.size(); ++i) ref[i] = reference[i][kBand];
  const double want = tailDb(ref);
  const double got = tailDb(bandOf(envelope(p, cfg.durationSeconds, bin), kBand));
  EXPECT_NEAR(got, want, 1.5);
  std::printf("tail re 0.25-0.5 s: reference %.2f dB, renderer %.2f dB\n", want, got);
  cfg.maxOrder = 200;
  const Propagation cut = propagate(scene, source, receiver, cfg);
  const double cutDb = tailDb(bandOf(envelope(cut, cfg.durationSeconds, bin), kBand));
  EXPECT_LT(cutDb, want - 6.0);
  std::printf("with max_order 200: %.2f dB\n", cutDb);
}

// Without absorption and air, the energy arriving per second in a closed room stays at the
// diffuse-field value 4 pi c / V (power 4 pi spread over the volume, swept at speed c).
TEST(Reverberation, EnergyIsConservedWithoutAbsorption) {
  const Vec3 size(3, 4, 5);
  for (double scattering : {1.0, 0.4}) {
    const scenes::Scene box = scenes::makeShoebox(size, material("rigid", 0.0, scattering));
    const EmbreeDevice device;
    const AcousticScene scene(device, box);
    PropagationConfig cfg;
    // The receiver sphere (paths ending specularly) is the noisiest estimator: more rays there.
    cfg.rays = scattering < 1 ? 12000 : 4000;
    cfg.durationSeconds = 0.35;
    cfg.splitTimeSeconds = 0.03;
    cfg.airAbsorption = false;
    cfg.maxOrder = 100000;
    cfg.receiverRadiusMetres = 0.4;
    Source source;
    source.positionWorld = Vec3(0.9, 1.3, 1.7);
    const Propagation p = propagate(scene, source, Vec3(2.1, 2.6, 3.2), cfg);
    const Envelope e = envelope(p, cfg.durationSeconds, 0.05);
    const double expected = 4 * kPi * p.speedOfSound / size.prod() * 0.05;  // per 50 ms bin
    // Each 50 ms bin within 6 % (about 3 standard deviations of its Monte Carlo error at s = 0.4,
    // measured over seeds), their mean within 2 %. Bin 0 holds the build-up and is not checked.
    for (std::size_t i = 1; i < e.energy.size(); ++i)
      EXPECT_NEAR(e.energy[i][3], expected, 0.06 * expected) << "scattering " << scattering << ", bin " << i;
    double mean = 0;
    for (std::size_t i = 1; i < e.energy.size(); ++i) mean += e.energy[i][3] / (e.energy.size() - 1);
    EXPECT_NEAR(mean, expected, 0.02 * expected) << "scattering " << scattering;
  }
}

// The same diffuse field near a surface: a receiver 0.12 m above the floor with a 0.4 m sphere
// asked for. The sphere shrinks to the free distance; were it kept, the 28 % of it below the floor
// would see no rays and the paths it counts (specular after a diffuse bounce, most of the energy
// at s = 0.4) would come out about 15 % low.
TEST(Reverberation, ReceiverSphereNearASurfaceStaysInFreeAir) {
  const Vec3 size(3, 4, 5);
  const scenes::Scene box = scenes::makeShoebox(size, material("rigid", 0.0, 0.4));
  const EmbreeDevice device;
  const AcousticScene scene(device, box);
  PropagationConfig cfg;
  cfg.rays = 60000;
  cfg.durationSeconds = 0.35;
  cfg.splitTimeSeconds = 0.03;
  cfg.airAbsorption = false;
  cfg.maxOrder = 100000;
  cfg.receiverRadiusMetres = 0.4;
  cfg.seed = 3;
  Source source;
  source.positionWorld = Vec3(0.9, 1.3, 1.7);
  const Propagation p = propagate(scene, source, Vec3(2.1, 2.6, 0.12), cfg);
  EXPECT_NEAR(p.stats.receiverRadiusMetres, 0.12, 1e-9);
  const Envelope e = envelope(p, cfg.durationSeconds, 0.05);
  const double expected = 4 * kPi * p.speedOfSound / size.prod() * 0.05;
  double mean = 0;
  for (std::size_t i = 1; i < e.energy.size(); ++i) mean += e.energy[i][3] / (e.energy.size() - 1);
  // Measured over seeds 1-5: 0.978-1.018 of the expected (sd 1.5 %); with the sphere kept at
  // 0.4 m, 0.833-0.838.
  EXPECT_NEAR(mean, expected, 0.05 * expected);
}

// ---------------------------------------------------------------------------------------------

scenes::Scene furnishedRoom() {
  scenes::Scene s = scenes::makeShoebox(Vec3(5, 4, 3), material("walls", 0.15, 0.3));
  const std::uint16_t wood = s.addMaterial(material("wood", 0.1, 0.6));
  scenes::addBox(s, Vec3(1, 1, 0), Vec3(2.2, 1.8, 0.75), wood, scenes::Label::Desk, false, 1);
  scenes::addBox(s, Vec3(3.5, 0.2, 0), Vec3(4.8, 0.6, 2.0), wood, scenes::Label::Shelf, false, 2);
  return s;
}

TEST(Determinism, BitIdenticalForOneAndTwoThreads) {
  const scenes::Scene room = furnishedRoom();
  const EmbreeDevice device;
  const AcousticScene scene(device, room);
  PropagationConfig cfg;
  cfg.rays = 3000;
  cfg.batchRays = 128;
  cfg.durationSeconds = 0.3;
  Source source;
  source.positionWorld = Vec3(2.55, 2.0, 0.25);
  const Vec3 receiver(2.5, 2.0, 0.3);
  SynthesisConfig syn;
  for (double roulette : {0.0, -20.0}) {  // without and with Russian roulette
    SCOPED_TRACE(roulette);
    cfg.rouletteDb = roulette;
    std::vector<std::vector<float>> irs;
    std::vector<Propagation> runs;
    for (int threads : {1, 2}) {
      cfg.threads = threads;
      runs.push_back(propagate(scene, source, receiver, cfg));
      irs.push_back(synthesizeImpulseResponse(runs.back(), syn, 13230, cfg.seed).channels[0]);
    }
    ASSERT_EQ(runs[0].arrivals.size(), runs[1].arrivals.size());
    for (std::size_t i = 0; i < runs[0].arrivals.size(); ++i) {
      EXPECT_EQ(runs[0].arrivals[i].delaySeconds, runs[1].arrivals[i].delaySeconds);
      EXPECT_EQ(
          std::memcmp(runs[0].arrivals[i].energy.data(), runs[1].arrivals[i].energy.data(), sizeof(float) * kBands), 0);
    }
    EXPECT_EQ(runs[0].late.energy, runs[1].late.energy);
    ASSERT_EQ(irs[0].size(), irs[1].size());
    EXPECT_EQ(std::memcmp(irs[0].data(), irs[1].data(), irs[0].size() * sizeof(float)), 0);
    EXPECT_GT(runs[0].stats.specularPaths, 10u);
  }
}

// Different seeds give different realisations that agree in energy within Monte Carlo error.
TEST(Determinism, SeedsAgreeStatistically) {
  const scenes::Scene room = furnishedRoom();
  const EmbreeDevice device;
  const AcousticScene scene(device, room);
  PropagationConfig cfg;
  cfg.rays = 12000;
  cfg.durationSeconds = 0.3;
  Source source;
  source.positionWorld = Vec3(2.55, 2.0, 0.25);
  std::vector<double> late;
  std::vector<std::size_t> specular;
  for (std::uint64_t seed : {1, 2, 3}) {
    cfg.seed = seed;
    const Propagation p = propagate(scene, source, Vec3(2.5, 2.0, 0.3), cfg);
    late.push_back(p.late.totalEnergy(3));
    specular.push_back(p.stats.specularPaths);
  }
  EXPECT_NE(late[0], late[1]);
  // The late energy's spread over seeds, measured over 24 seeds at these rays: 2.5 % (4.9 % with a
  // 0.15 m receiver sphere); 10 % is about 3 standard deviations of a difference of two seeds.
  for (double v : late) EXPECT_NEAR(v, late[0], 0.10 * late[0]);
  // Rays only propose plane sequences: a path whose beam is narrower than the ray spacing can be
  // missed by one seed (here at most a few of ~55 paths).
  for (std::size_t n : specular) EXPECT_NEAR(static_cast<double>(n), static_cast<double>(specular[0]), 3.0);
}

// The late estimators against each other in a room whose field is not diffuse (a hard-walled room
// with an absorbing floor and ceiling, and a desk: long-lived horizontal paths), 6 seeds each at
// the same rays: the secondary sources, calibrated to the sphere (secondary_calibration.h), keep
// the sphere's level (the energy from 20 ms to the end, per band, within the two estimators' Monte
// Carlo error) with less seed-to-seed spread of the 10 ms-bin level. Without the calibration their
// level in this room is low by 1-2 dB (bench/bench_time_to_error.cpp measures both in the office).
// Measured: totals 0.7763 and 0.7759 (sd over seeds 0.045 and 0.040), spread 0.56 against 1.41 dB.
scenes::Scene anisotropicRoom() {
  scenes::Scene room = scenes::makeShoebox(Vec3(5, 4, 3), material("walls", 0.05, 0.1));
  const std::uint16_t soft = room.addMaterial(material("soft", 0.6, 0.1));
  for (std::size_t t = 0; t < room.triangleCount(); ++t) {  // floor and ceiling: the horizontal faces
    const Vec3 a = room.vertex(room.triangles[t][0]), b = room.vertex(room.triangles[t][1]),
               c = room.vertex(room.triangles[t][2]);
    if (std::abs((b - a).cross(c - a).normalized().z()) > 0.99) room.triangleMaterial[t] = soft;
  }
  const std::uint16_t wood = room.addMaterial(material("wood", 0.1, 0.6));
  scenes::addBox(room, Vec3(1, 1, 0), Vec3(2.2, 1.8, 0.75), wood, scenes::Label::Desk, false, 1);
  return room;
}

TEST(Reverberation, SecondarySourcesKeepTheSpheresLevelWithLessSpread) {
  const scenes::Scene room = anisotropicRoom();
  const EmbreeDevice device;
  const AcousticScene scene(device, room);
  constexpr int kSeeds = 6, kBins = 23;  // 10 ms bins from 20 ms
  struct Result {
    std::vector<double> total;                // per seed, band 3, 20 ms to the end
    std::vector<std::vector<double>> levels;  // per seed, per bin, dB
  };
  auto run = [&](PropagationConfig::LateEstimator estimator) {
    Result r;
    for (int k = 0; k < kSeeds; ++k) {
      PropagationConfig cfg;
      cfg.rays = 3000;
      cfg.durationSeconds = 0.25;
      cfg.seed = static_cast<std::uint64_t>(k + 1);
      cfg.lateEstimator = estimator;
      cfg.weightWindow = false;  // the estimators alone
      Source source;
      source.positionWorld = Vec3(3.4, 2.9, 0.3);
      const Propagation p = propagate(scene, source, Vec3(3.2, 2.5, 0.3), cfg);
      const Envelope e = envelope(p, cfg.durationSeconds, 0.01);
      double total = 0;
      std::vector<double>& lv = r.levels.emplace_back();
      for (int i = 2; i < 2 + kBins; ++i) {
        total += e.energy[i][3];
        lv.push_back(10 * std::log10(e.energy[i][3]));
      }
      r.total.push_back(total);
    }
    return r;
  };
  const Result secondary = run(PropagationConfig::LateEstimator::SecondarySources);
  const Result sphere = run(PropagationConfig::LateEstimator::ReceiverSphere);
  auto meanSd = [](const std::vector<double>& v) {
    double m = 0, s = 0;
    for (double x : v) m += x / v.size();
    for (double x : v) s += (x - m) * (x - m) / (v.size() - 1);
    return std::pair{m, std::sqrt(s)};
  };
  const auto [mq, sq] = meanSd(secondary.total);
  const auto [ms, ss] = meanSd(sphere.total);
  // The difference of the means within 4 standard errors (the two share their rays' paths, so
  // this is conservative).
  EXPECT_NEAR(mq, ms, 4 * std::sqrt((sq * sq + ss * ss) / kSeeds)) << "secondary " << mq << ", sphere " << ms;
  EXPECT_NEAR(mq, ms, 0.1 * ms);  // and within 0.4 dB
  auto spread = [&](const Result& r) {
    double sum = 0;
    for (int i = 0; i < kBins; ++i) {
      std::vector<double> v;
      for (int k = 0; k < kSeeds; ++k) v.push_back(r.levels[k][i]);
      sum += std::pow(meanSd(v).second, 2) / kBins;
    }
    return std::sqrt(sum);
  };
  const double spreadSecondary = spread(secondary), spreadSphere = spread(sphere);
  EXPECT_LT(spreadSecondary, 0.8 * spreadSphere)
      << "seed spread " << spreadSecondary << " dB against the sphere's " << spreadSphere;
}

// The weight window (sim/src/weight_window.h) is unbiased and puts rays where the late tail is:
// in the same room, 8 seeds with and without it, the energy per band from 80 ms to the end agrees
// within 4 standard errors of the difference (Welch) in every band, the window split rays, and
// the seed-to-seed spread of the 10 ms-bin level over 100-300 ms at 4 kHz is lower with it.
// Measured: |z| at most 0.46 over the bands; spread 1.12 against 1.51 dB.
TEST(Reverberation, WeightWindowIsUnbiasedAndCutsTheTailsSpread) {
  const scenes::Scene room = anisotropicRoom();
  const EmbreeDevice device;
  const AcousticScene scene(device, room);
  constexpr int kSeeds = 8;
  struct Result {
    std::vector<std::array<double, kBands>> total;  // per seed, 80 ms to the end
    std::vector<std::vector<double>> levels;        // per seed, 10 ms bins over 100-300 ms, 4 kHz, dB
    std::uint64_t split = 0;
  };
  auto run = [&](bool window) {
    Result r;
    for (int k = 0; k < kSeeds; ++k) {
      PropagationConfig cfg;
      cfg.rays = 2000;
      cfg.durationSeconds = 0.3;
      cfg.seed = static_cast<std::uint64_t>(k + 11);
      cfg.weightWindow = window;
      Source source;
      source.positionWorld = Vec3(3.4, 2.9, 0.3);
      const Propagation p = propagate(scene, source, Vec3(3.2, 2.5, 0.3), cfg);
      r.split += p.stats.splitRays;
      const Envelope e = envelope(p, cfg.durationSeconds, 0.01);
      std::array<double, kBands>& t = r.total.emplace_back();
      t.fill(0.0);
      for (std::size_t i = 8; i < e.energy.size(); ++i)
        for (int b = 0; b < kBands; ++b) t[b] += e.energy[i][b];
      std::vector<double>& lv = r.levels.emplace_back();
      for (std::size_t i = 10; i < 30; ++i) lv.push_back(10 * std::log10(e.energy[i][5]));
    }
    return r;
  };
  const Result with = run(true), without = run(false);
  EXPECT_GT(with.split, 100u);
  EXPECT_EQ(without.split, 0u);
  auto meanVar = [](const std::vector<double>& v) {
    double m = 0, s = 0;
    for (double x : v) m += x / v.size();
    for (double x : v) s += (x - m) * (x - m) / (v.size() - 1);
    return std::pair{m, s};
  };
  for (int b = 0; b < kBands; ++b) {
    std::vector<double> a, c;
    for (int k = 0; k < kSeeds; ++k) a.push_back(with.total[k][b]), c.push_back(without.total[k][b]);
    const auto [ma, va] = meanVar(a);
    const auto [mc, vc] = meanVar(c);
    EXPECT_NEAR(ma, mc, 4 * std::sqrt((va + vc) / kSeeds)) << "band " << b << ": with " << ma << ", without " << mc;
  }
  auto spread = [&](const Result& r) {
    double sum = 0;
    for (std::size_t i = 0; i < r.levels[0].size(); ++i) {
      std::vector<double> v;
      for (int k = 0; k < kSeeds; ++k) v.push_back(r.levels[k][i]);
      sum += meanVar(v).second / r.levels[0].size();
    }
    return std::sqrt(sum);
  };
  EXPECT_LT(spread(with), spread(without))
      << "4 kHz, 100-300 ms: " << spread(with) << " dB with, " << spread(without) << " without";
}

// Russian roulette ends rays without bias: in an absorbing room (0.5 s, the plain estimate falling
// 47 dB over it, no energy cut-off in play) the late envelope with roulette from -30 dB equals the
// plain one per 50 ms bin within the Monte Carlo error of the two (measured over seeds: sd of the
// ratio 1-3 % per bin), while a hard cut at the same -30 dB loses most of the late energy.
TEST(Reverberation, RussianRouletteIsUnbiased) {
  const Vec3 size(3, 4, 5);
  const scenes::Scene box = scenes::makeShoebox(size, material("walls", 0.15, 0.7));
  const EmbreeDevice device;
  const AcousticScene scene(device, box);
  PropagationConfig cfg;
  cfg.rays = 20000;
  cfg.durationSeconds = 0.5;
  cfg.splitTimeSeconds = 0.03;
  cfg.airAbsorption = false;
  cfg.receiverRadiusMetres = 0.4;
  cfg.energyThresholdDb = -200;
  cfg.seed = 1;
  Source source;
  source.positionWorld = Vec3(0.9, 1.3, 1.7);
  const Vec3 receiver(2.1, 2.6, 3.2);
  PropagationConfig roulette = cfg, cut = cfg;
  roulette.rouletteDb = -30;
  roulette.seed = cfg.seed + 1000;
  cut.energyThresholdDb = -30;
  const Envelope plain = envelope(propagate(scene, source, receiver, cfg), cfg.durationSeconds, 0.05);
  const Envelope played = envelope(propagate(scene, source, receiver, roulette), cfg.durationSeconds, 0.05);
  const Envelope stopped = envelope(propagate(scene, source, receiver, cut), cfg.durationSeconds, 0.05);
  // Per bin within 10 % (about 4 sd), the mean ratio over the bins within 4 % (measured, seeds 1-3:
  // 0.984, 1.011, 1.006). Bin 0 holds the direct sound and the image sources, the same in both.
  double mean = 0;
  for (std::size_t i = 1; i < plain.energy.size(); ++i) {
    const double ratio = played.energy[i][3] / plain.energy[i][3];
    EXPECT_NEAR(ratio, 1.0, 0.10) << "bin " << i;
    mean += ratio / static_cast<double>(plain.energy.size() - 1);
  }
  EXPECT_NEAR(mean, 1.0, 0.04);
  // The check sees a biased end: the hard cut keeps under 20 % of the last 150 ms.
  for (std::size_t i = plain.energy.size() - 3; i < plain.energy.size(); ++i)
    EXPECT_LT(stopped.energy[i][3] / plain.energy[i][3], 0.2) << "bin " << i;
}

}  // namespace
}  // namespace bv::sim

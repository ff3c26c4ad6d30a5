// Edge diffraction (bv/sim/diffraction.h) against the exact solution of an infinite rigid wedge,
// computed here independently: the Biot-Tolstoy closed form, explicit in time (H. Medwin,
// "Shadowing by finite noise barriers", JASA 69, 1981), where the library integrates along the
// edge. Both are in units of a free-field direct path, delta(t - R / c) / R.
#include "bv/sim/diffraction.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <complex>
#include <vector>

#include "bv/scenes/scene.h"
#include "bv/sim/propagation.h"

#include "test_materials.h"

namespace bv::sim {
namespace {

constexpr double kC = 343.0;

// An edge along z through the origin, 100 m long (its ends arrive long after the windows here),
// face 1 along +x, the air towards +y.
Wedge infiniteWedge(double exteriorAngle) {
  Wedge w;
  w.start = Vec3(0, 0, -50);
  w.direction = Vec3::UnitZ();
  w.length = 100.0;
  w.face1 = Vec3::UnitX();
  w.normal1 = Vec3::UnitY();
  w.exteriorAngle = exteriorAngle;
  return w;
}

Vec3 at(double r, double thetaDeg, double z) {
  const double t = thetaDeg * kPi / 180.0;
  return Vec3(r * std::cos(t), r * std::sin(t), z);
}

struct Pulse {
  double t;
  double a;
};

// The Biot-Tolstoy impulse response h(t) of the infinite wedge,
//   h = -(c nu / 2 pi) sum_i sin(nu phi_i) / (cosh(nu eta) - cos(nu phi_i)) / (r_S r_R sinh eta),
//   cosh eta = (c^2 t^2 - (r_S^2 + r_R^2 + Z^2)) / (2 r_S r_R),
// integrated over sub-bins of `dt` from the apex time tau0 to tau0 + window: t = tau0 + s^2
// removes the 1 / sqrt(t - tau0) onset, and a midpoint rule in s of 64 points a sub-bin does the rest.
std::vector<Pulse> biotTolstoy(double exteriorAngle, const Vec3& s, const Vec3& r, double window, double dt) {
  const double rS = std::hypot(s.x(), s.y()), rR = std::hypot(r.x(), r.y()), Z = r.z() - s.z();
  auto angle = [](const Vec3& p) {
    double a = std::atan2(p.y(), p.x());
    return a < 0 ? a + 2 * kPi : a;
  };
  const double tS = angle(s), tR = angle(r), nu = kPi / exteriorAngle;
  const std::array<double, 4> phi = {kPi + tS + tR, kPi + tS - tR, kPi - tS + tR, kPi - tS - tR};
  const double tau0 = std::sqrt((rS + rR) * (rS + rR) + Z * Z) / kC;
  auto h = [&](double t) {
    const double x = (kC * kC * t * t - (rS * rS + rR * rR + Z * Z)) / (2 * rS * rR);
    const double eta = std::acosh(std::max(1.0, x));
    double beta = 0;
    for (double p : phi) beta += std::sin(nu * p) / (std::cosh(nu * eta) - std::cos(nu * p));
    return -(kC * nu / (2 * kPi)) * beta / (rS * rR * std::sinh(eta));
  };
  std::vector<Pulse> out;
  const int bins = static_cast<int>(std::round(window / dt));
  for (int k = 0; k < bins; ++k) {
    const double s0 = std::sqrt(k * dt), s1 = std::sqrt((k + 1) * dt);
    const int n = 64;
    double sum = 0, moment = 0;
    for (int j = 0; j < n; ++j) {
      const double sm = s0 + (j + 0.5) * (s1 - s0) / n;
      const double v = 2 * sm * h(tau0 + sm * sm) * (s1 - s0) / n;
      sum += v;
      moment += v * sm * sm;
    }
    out.push_back({tau0 + (sum != 0 ? moment / sum : (k + 0.5) * dt), sum});
  }
  return out;
}

std::vector<Pulse> library(double exteriorAngle, const Vec3& s, const Vec3& r, double window) {
  const Wedge w = infiniteWedge(exteriorAngle);
  EdgeResponseConfig cfg;
  const double tau0 =
      std::sqrt(std::pow(std::hypot(s.x(), s.y()) + std::hypot(r.x(), r.y()), 2) + std::pow(r.z() - s.z(), 2)) / kC;
  cfg.maxSeconds = tau0 + window - 0.5 * cfg.binSeconds;
  cfg.relativeFloor = 0;
  std::vector<Pulse> out;
  for (const EdgeResponseBin& b : edgeResponse(w, s, r, kC, cfg)) out.push_back({b.delaySeconds, b.amplitude});
  return out;
}

// Energy of the pulses' spectrum in the octave band centred at fc (mean |H|^2 over it).
double bandEnergy(const std::vector<Pulse>& pulses, double fc) {
  const int n = 160;
  double sum = 0;
  for (int i = 0; i < n; ++i) {
    const double f = fc / std::sqrt(2.0) + (i + 0.5) * (fc * std::sqrt(2.0) - fc / std::sqrt(2.0)) / n;
    std::complex<double> H = 0;
    for (const Pulse& p : pulses) H += p.a * std::polar(1.0, -2 * kPi * f * p.t);
    sum += std::norm(H);
  }
  return sum / n;
}

constexpr std::array<double, 6> kBands = {250, 500, 1000, 2000, 4000, 8000};

// Band levels of the library's response against the closed form's, 250 Hz - 8 kHz, over a 10 ms
// window from the apex (both truncated alike).
void expectBandsMatch(double exteriorAngle, const Vec3& s, const Vec3& r, double toleranceDb) {
  const double window = 0.01;
  const std::vector<Pulse> ref = biotTolstoy(exteriorAngle, s, r, window, 1e-6);
  const std::vector<Pulse> lib = library(exteriorAngle, s, r, window);
  ASSERT_GT(lib.size(), 100u);
  for (double fc : kBands) {
    const double dB = 10 * std::log10(bandEnergy(lib, fc) / bandEnergy(ref, fc));
    EXPECT_LT(std::abs(dB), toleranceDb) << fc << " Hz: library " << dB << " dB from the closed form";
  }
  // And bin by bin: the 10 us bins' integrals (the sub-bins summed) agree to 1e-5 of the peak
  // (measured: 1e-8 to 6e-7; the bands within 0.1 dB, the 10 us bins' box smoothing at 8 kHz).
  double peak = 0, worst = 0;
  const std::size_t per = ref.size() / lib.size();
  for (std::size_t k = 0; k < lib.size(); ++k) {
    double sum = 0;
    for (std::size_t j = k * per; j < (k + 1) * per && j < ref.size(); ++j) sum += ref[j].a;
    peak = std::max(peak, std::abs(sum));
    worst = std::max(worst, std::abs(sum - lib[k].a));
  }
  EXPECT_LT(worst, 1e-5 * peak);
}

TEST(EdgeDiffraction, HalfPlaneMatchesTheClosedFormInShadowAndLight) {
  const double halfPlane = 2 * kPi;
  // Source at 40 degrees from face 1: the shadow boundary at 220, the reflection boundary at 140.
  expectBandsMatch(halfPlane, at(1.0, 40, 0.0), at(1.5, 290, 0.3), 0.25);   // deep shadow
  expectBandsMatch(halfPlane, at(1.0, 40, 0.0), at(2.0, 235, -0.4), 0.25);  // shadow, near its boundary
  // (On the screen's own plane, theta = 180, the four terms cancel: no diffracted sound there.)
  expectBandsMatch(halfPlane, at(1.0, 40, 0.0), at(1.2, 165, 0.5), 0.25);  // lit, direct only
  expectBandsMatch(halfPlane, at(1.0, 40, 0.0), at(0.8, 100, 0.0), 0.25);  // lit, direct and reflection
}

TEST(EdgeDiffraction, RightAngleWedgeMatchesTheClosedFormInShadowAndLight) {
  const double box = 1.5 * kPi;  // a 90-degree wedge, a box's edge: nu = 2/3
  // Source at 30 degrees: the shadow boundary at 210, the reflection boundary at 150 (face 1; face 2 reflects nowhere
  // in the air).
  expectBandsMatch(box, at(1.0, 30, 0.0), at(1.5, 255, 0.2), 0.25);   // shadow
  expectBandsMatch(box, at(1.0, 30, 0.0), at(0.7, 200, -0.3), 0.25);  // lit, near the shadow boundary
  expectBandsMatch(box, at(1.0, 30, 0.0), at(2.0, 90, 0.6), 0.25);    // lit, direct and reflection
}

// The geometric field (the direct sound where the source is seen, and the specular reflection off
// face 1 where its image is) plus the diffracted response, as pulses over `window`.
std::vector<Pulse> field(double exteriorAngle, const Vec3& s, const Vec3& r, double window, bool withDiffraction) {
  const double tS = std::atan2(s.y(), s.x()),
               tR = std::atan2(r.y(), r.x()) < 0 ? std::atan2(r.y(), r.x()) + 2 * kPi : std::atan2(r.y(), r.x());
  std::vector<Pulse> out = withDiffraction ? library(exteriorAngle, s, r, window) : std::vector<Pulse>{};
  if (tR < tS + kPi) out.push_back({(r - s).norm() / kC, 1.0 / (r - s).norm()});  // lit
  const Vec3 image(s.x(), -s.y(), s.z());                                         // across face 1 (y = 0)
  if (tR < kPi - tS) out.push_back({(r - image).norm() / kC, 1.0 / (r - image).norm()});
  return out;
}

// Band levels of the total field at receivers stepping across a boundary, `step` degrees apart:
// the largest change between neighbours, in dB, over 250 Hz - 8 kHz.
double largestStep(double exteriorAngle, const Vec3& s, double rR, double fromDeg, double toDeg, double stepDeg,
                   bool withDiffraction) {
  double worst = 0;
  std::array<double, kBands.size()> previous{};
  for (double th = fromDeg; th <= toDeg + 1e-9; th += stepDeg) {
    const Vec3 r = at(rR, th, 0.25);
    const std::vector<Pulse> p = field(exteriorAngle, s, r, 0.01, withDiffraction);
    for (std::size_t b = 0; b < kBands.size(); ++b) {
      const double level = 10 * std::log10(bandEnergy(p, kBands[b]) + 1e-30);
      if (th > fromDeg) worst = std::max(worst, std::abs(level - previous[b]));
      previous[b] = level;
    }
  }
  return worst;
}

TEST(EdgeDiffraction, NoStepInLevelAcrossTheShadowAndReflectionBoundaries) {
  // Receivers 0.2 degrees apart (5 mm at 1.5 m) across each boundary: the geometric field alone
  // jumps there (to nothing where the direct sound vanishes, by 4 dB where the reflection does);
  // with the diffracted sound, which takes over half of the vanishing part, the level moves by
  // at most 0.2 dB between neighbours (measured: 0.20, 0.08 and 0.14 dB).
  const Vec3 s = at(1.0, 40, 0.0);
  EXPECT_GT(largestStep(2 * kPi, s, 1.5, 218, 222, 0.2, false), 5.0);
  EXPECT_LT(largestStep(2 * kPi, s, 1.5, 218, 222, 0.2, true), 0.3);  // the half-plane's shadow boundary, 220
  EXPECT_GT(largestStep(2 * kPi, s, 1.5, 138, 142, 0.2, false), 1.0);
  EXPECT_LT(largestStep(2 * kPi, s, 1.5, 138, 142, 0.2, true), 0.3);  // its reflection boundary, 140
  const Vec3 sBox = at(1.0, 30, 0.0);
  EXPECT_GT(largestStep(1.5 * kPi, sBox, 1.5, 208, 212, 0.2, false), 5.0);
  EXPECT_LT(largestStep(1.5 * kPi, sBox, 1.5, 208, 212, 0.2, true), 0.3);  // a box edge's shadow boundary, 210
}

// ---------------------------------------------------------------------------------------------
// In the renderer: the scene's convex edges, found from the mesh, diffract when
// PropagationConfig::diffraction is on.

scenes::Scene boxScene(bool onFloor) {
  scenes::Scene s;
  const std::uint16_t m = s.addMaterial(testing::material("rigid", 0.0, 0.0));
  scenes::addBox(s, Vec3(-0.5, -0.5, 0.0), Vec3(0.5, 0.5, 2.0), m, scenes::Label::Cabinet, false);
  if (onFloor) s.append(scenes::makePlate(Vec3(0, 0, 0), Vec3::UnitZ(), 12.0, testing::material("rigid", 0.0, 0.0)));
  return s;
}

TEST(EdgeDiffraction, TheScenesConvexEdgesAreItsWedges) {
  const EmbreeDevice device;
  const scenes::Scene box = boxScene(false);
  const AcousticScene free(device, box);
  ASSERT_EQ(free.wedges().size(), 12u);  // a box's twelve edges
  for (const Wedge& w : free.wedges()) {
    EXPECT_NEAR(w.exteriorAngle, 1.5 * kPi, 1e-6);
    // Face 2 lies at the exterior angle from face 1, through the air: its points have theta = angle.
    EXPECT_NEAR(w.cylindrical(w.point(0.5 * w.length) - 0.1 * w.normal1).theta, 1.5 * kPi, 1e-6);
  }
  // On a floor, the four bottom edges meet it in concave corners: not wedges.
  const scenes::Scene standing = boxScene(true);
  const AcousticScene onFloor(device, standing);
  EXPECT_EQ(onFloor.wedges().size(), 8u);
  // A closed room's edges are concave: none.
  const scenes::Scene room = scenes::makeShoebox(Vec3(4, 3, 2.5), testing::material("wall", 0.1, 0.0));
  EXPECT_TRUE(AcousticScene(device, room).wedges().empty());
}

// Band levels (250 Hz - 8 kHz) of the direct, specular and diffracted arrivals.
std::array<double, kBands.size()> renderedLevels(const Propagation& p) {
  std::array<double, kBands.size()> levels{};
  for (std::size_t b = 0; b < kBands.size(); ++b) {
    std::vector<Pulse> pulses;
    for (const Arrival& a : p.arrivals)
      if (a.kind != ArrivalKind::Diffuse)
        pulses.push_back({a.delaySeconds, a.sign * std::sqrt(double(a.energy[b + 1]))});
    levels[b] = 10 * std::log10(bandEnergy(pulses, kBands[b]) + 1e-30);
  }
  return levels;
}

// The source beside the box: it sees the vertical edge at (0.5, 0.5) and the face y = 0.5.
Source besideTheBox() {
  Source s;
  s.positionWorld = Vec3(-1.5, 1.0, 1.0);
  return s;
}

TEST(EdgeDiffraction, RenderedLevelHasNoStepBehindABox) {
  // A 1 x 1 x 2 m box; receivers 1 m beyond its vertical edge at (0.5, 0.5) step across the edge's
  // shadow boundary (at -14.04 degrees about it) half a degree apart.
  const EmbreeDevice device;
  const scenes::Scene box = boxScene(false);
  const AcousticScene scene(device, box);
  const Source source = besideTheBox();
  PropagationConfig cfg;
  cfg.rays = 1;
  cfg.durationSeconds = 0.03;
  cfg.airAbsorption = false;
  double stepWith = 0, stepWithout = 0;
  std::array<double, kBands.size()> before{}, beforeGeometric{};
  for (double deg = -18.0; deg <= -10.0 + 1e-9; deg += 0.5) {
    const Vec3 receiver = Vec3(0.5, 0.5, 1.0) + Vec3(std::cos(deg * kPi / 180), std::sin(deg * kPi / 180), 0.0);
    cfg.diffraction = true;
    const Propagation with = propagate(scene, source, receiver, cfg);
    cfg.diffraction = false;
    const auto levels = renderedLevels(with), geometric = renderedLevels(propagate(scene, source, receiver, cfg));
    if (deg > -18.0)
      for (std::size_t b = 0; b < kBands.size(); ++b) {
        stepWith = std::max(stepWith, std::abs(levels[b] - before[b]));
        stepWithout = std::max(stepWithout, std::abs(geometric[b] - beforeGeometric[b]));
      }
    before = levels;
    beforeGeometric = geometric;
    EXPECT_GT(with.stats.diffractingEdges, 0u);
  }
  EXPECT_GT(stepWithout, 5.0);  // the direct sound vanishes behind the box
  EXPECT_LT(stepWith, 0.5);
}

TEST(EdgeDiffraction, DiffractedArrivalsAreTheSameForAnyThreadCount) {
  const EmbreeDevice device;
  const scenes::Scene box = boxScene(true);
  const AcousticScene scene(device, box);
  PropagationConfig cfg;
  cfg.rays = 300;
  cfg.durationSeconds = 0.05;
  cfg.diffraction = true;
  cfg.threads = 1;
  const Propagation one = propagate(scene, besideTheBox(), Vec3(1.4, -0.6, 0.8), cfg);
  cfg.threads = 2;
  const Propagation two = propagate(scene, besideTheBox(), Vec3(1.4, -0.6, 0.8), cfg);
  ASSERT_EQ(one.arrivals.size(), two.arrivals.size());
  std::size_t diffracted = 0;
  for (std::size_t i = 0; i < one.arrivals.size(); ++i) {
    EXPECT_EQ(one.arrivals[i].delaySeconds, two.arrivals[i].delaySeconds);
    EXPECT_EQ(one.arrivals[i].energy, two.arrivals[i].energy);
    diffracted += one.arrivals[i].kind == ArrivalKind::Diffracted;
  }
  EXPECT_GT(diffracted, 100u);
}

}  // namespace
}  // namespace bv::sim

// The acoustic renderer against closed forms and an independent image-source computation.
#include "bv/sim/propagation.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include "bv/core/error.h"
#include "bv/core/rng.h"
#include "bv/scenes/load.h"
#include "bv/sim/rig.h"

#include "test_materials.h"

namespace bv::sim {
namespace {

constexpr int kBands = scenes::kNumBands;

using testing::material;

double sampleRate() {
  return 44100.0;
}

// ---------------------------------------------------------------------------------------------
// Plate echo: one large plate, source and receiver at distance d. Expected specular amplitude
// sqrt((1 - a)(1 - s)) / L exp(-m L / 2) per band (L = 2d when co-located), a = absorption,
// s = scattering (the scattered part leaves the specular path), m = air energy attenuation.

// Checks the single specular echo of `plate` (in the plane x = planeX, facing -x) for receivers
// d metres in front of it, co-located with the source, offset as the rig's speaker is, and as
// close as an early (impossible) rig had it: time within 0.05 samples, amplitude per band within 1 %.
void checkPlateEcho(const scenes::Scene& plate, double planeX) {
  ASSERT_EQ(plate.materials.size(), 1u);
  const scenes::Material& m = plate.materials[0];
  const EmbreeDevice device;
  const AcousticScene scene(device, plate);
  PropagationConfig cfg;
  cfg.rays = 2000;
  cfg.durationSeconds = 0.1;
  const scenes::BandArray air = airAbsorptionPerMetre(cfg.air);
  const double c = speedOfSound(cfg.air.temperatureC);

  for (double d : {0.5, 1.7, 4.0}) {
    for (const Vec3& offset : {Vec3(0, 0, 0), Rig{}.speakerOffsetRig, Vec3(0.05, 0, -0.05)}) {
      const Vec3 receiver(planeX - d, 0.3, -0.2);
      Source source;
      source.positionWorld = receiver + offset;
      const Propagation p = propagate(scene, source, receiver, cfg);
      std::vector<Arrival> specular;
      for (const Arrival& a : p.arrivals)
        if (a.kind == ArrivalKind::Specular) specular.push_back(a);
      ASSERT_EQ(specular.size(), 1u) << "d = " << d;
      const Arrival& echo = specular[0];
      const Vec3 image(2 * planeX - source.positionWorld.x(), source.positionWorld.y(), source.positionWorld.z());
      const double length = (image - receiver).norm();  // 2d when co-located
      if (offset.isZero()) {
        EXPECT_DOUBLE_EQ(length, 2 * d);
      }
      EXPECT_NEAR(echo.delaySeconds * sampleRate(), length / c * sampleRate(), 0.05);
      EXPECT_EQ(echo.order, 1);
      for (int b = 0; b < kBands; ++b) {
        const double expected =
            std::sqrt((1.0 - m.absorption[b]) * (1.0 - m.scattering[b])) / length * std::exp(-0.5 * air[b] * length);
        EXPECT_NEAR(std::sqrt(echo.energy[b]), expected, 0.01 * expected) << "d = " << d << ", band " << b;
      }
      EXPECT_NEAR(echo.directionWorld.x(), (image.x() - receiver.x()) / length, 1e-9);
    }
  }
}

// The acceptance check on the shipped plate scene (rigid-ish: scattering 0, absorption
// 0.01-0.05), so the amplitude is sqrt(1 - a) / (2d).
TEST(Propagation, PlateEchoTimeAndAmplitude) {
  const scenes::Scene plate = scenes::loadScene("plate");
  for (int b = 0; b < kBands; ++b) ASSERT_EQ(plate.materials.at(0).scattering[b], 0.0f);  // the scene it checks
  checkPlateEcho(plate, 2.0);
}

// A scattering plate: the specular echo keeps only (1 - s) of the reflected energy, per band.
TEST(Propagation, PlateEchoAmplitudeWithScattering) {
  scenes::Material m;
  m.name = "plate";
  m.absorption = {0.02f, 0.05f, 0.1f, 0.15f, 0.2f, 0.3f, 0.4f, 0.5f};
  m.scattering = {0.05f, 0.1f, 0.2f, 0.3f, 0.45f, 0.6f, 0.75f, 0.9f};
  checkPlateEcho(scenes::makePlate(Vec3(1.5, 0, 0), Vec3(-1, 0, 0), 40.0, m), 1.5);
}

// ---------------------------------------------------------------------------------------------
// Shoebox: every specular path up to order 3 against Allen & Berkley's image lattice.

struct Box {
  Vec3 size;
  // Absorption of the walls x = 0, x = Lx, y = 0, y = Ly, z = 0, z = Ly.
  std::array<double, 6> absorption;
};

scenes::Scene boxScene(const Box& box) {
  scenes::Scene s;
  const Vec3& L = box.size;
  std::array<std::uint16_t, 6> mat;
  for (int w = 0; w < 6; ++w) mat[w] = s.addMaterial(material("wall" + std::to_string(w), box.absorption[w], 0.0));
  auto p = [&](double x, double y, double z) { return Vec3(x * L.x(), y * L.y(), z * L.z()); };
  // Quads counter-clockwise seen from inside.
  s.addQuad(p(0, 0, 0), p(0, 0, 1), p(0, 1, 1), p(0, 1, 0), mat[0], scenes::Label::Wall);
  s.addQuad(p(1, 0, 0), p(1, 1, 0), p(1, 1, 1), p(1, 0, 1), mat[1], scenes::Label::Wall);
  s.addQuad(p(0, 0, 0), p(1, 0, 0), p(1, 0, 1), p(0, 0, 1), mat[2], scenes::Label::Wall);
  s.addQuad(p(0, 1, 0), p(0, 1, 1), p(1, 1, 1), p(1, 1, 0), mat[3], scenes::Label::Wall);
  s.addQuad(p(0, 0, 0), p(0, 1, 0), p(1, 1, 0), p(1, 0, 0), mat[4], scenes::Label::Floor);
  s.addQuad(p(0, 0, 1), p(1, 0, 1), p(1, 1, 1), p(0, 1, 1), mat[5], scenes::Label::Ceiling);
  return s;
}

struct ReferencePath {
  double length;
  double energyFactor;  // product of (1 - absorption) over the reflections
  Vec3 image;
  int order;
};

// Images x_n = n L + (n even ? x_s : L - x_s), |n| reflections along the axis; n > 0 first hits
// the far wall: ceil(n/2) reflections on it and floor(n/2) on the near one, mirrored for n < 0.
std::vector<ReferencePath> referenceImages(const Box& box, const Vec3& s, const Vec3& r, int maxOrder) {
  std::vector<ReferencePath> out;
  for (int nx = -maxOrder; nx <= maxOrder; ++nx)
    for (int ny = -maxOrder; ny <= maxOrder; ++ny)
      for (int nz = -maxOrder; nz <= maxOrder; ++nz) {
        const int n[3] = {nx, ny, nz};
        const int order = std::abs(nx) + std::abs(ny) + std::abs(nz);
        if (order < 1 || order > maxOrder) continue;
        Vec3 image;
        double factor = 1;
        for (int k = 0; k < 3; ++k) {
          const double L = box.size[k];
          image[k] = n[k] * L + (n[k] % 2 == 0 ? s[k] : L - s[k]);
          const int m = std::abs(n[k]);
          const int first = (m + 1) / 2, second = m / 2;
          const double aNear = box.absorption[2 * k], aFar = box.absorption[2 * k + 1];
          factor *= n[k] > 0 ? std::pow(1 - aFar, first) * std::pow(1 - aNear, second)
                             : std::pow(1 - aNear, first) * std::pow(1 - aFar, second);
        }
        out.push_back({(image - r).norm(), factor, image, order});
      }
  return out;
}

// The specular arrivals of a propagation.
std::vector<Arrival> specularOf(const Propagation& p) {
  std::vector<Arrival> found;
  for (const Arrival& a : p.arrivals)
    if (a.kind == ArrivalKind::Specular) found.push_back(a);
  return found;
}

// Every reference path found exactly once (delay within 0.05 samples, direction within 1e-6,
// amplitude per band within 1 %) and nothing else.
void expectSameSpecularPaths(const std::vector<Arrival>& found, const std::vector<ReferencePath>& ref, const Vec3& rcv,
                             const PropagationConfig& cfg, const std::string& what) {
  const double c = speedOfSound(cfg.air.temperatureC);
  const scenes::BandArray air = airAbsorptionPerMetre(cfg.air);
  EXPECT_EQ(found.size(), ref.size()) << what;
  std::vector<int> matched(found.size(), 0);
  for (const ReferencePath& rp : ref) {
    int hits = 0;
    for (std::size_t i = 0; i < found.size(); ++i) {
      const Arrival& a = found[i];
      if (std::abs(a.delaySeconds - rp.length / c) * sampleRate() > 0.05) continue;
      if ((a.directionWorld - (rp.image - rcv) / rp.length).norm() > 1e-6) continue;
      ++hits;
      ++matched[i];
      EXPECT_EQ(a.order, rp.order);
      for (int b = 0; b < kBands; ++b) {
        const double amp = std::sqrt(rp.energyFactor * std::exp(-air[b] * rp.length)) / rp.length;
        EXPECT_NEAR(std::sqrt(a.energy[b]), amp, 0.01 * amp);
      }
    }
    EXPECT_EQ(hits, 1) << what << ": image " << rp.image.transpose() << " (order " << rp.order << ")";
  }
  for (int m : matched) EXPECT_EQ(m, 1) << what;
}

// Paths of order 1 ... k in a box: 4 k^2 + 2 lattice images of each order.
std::size_t latticeCount(int order) {
  std::size_t n = 0;
  for (int k = 1; k <= order; ++k) n += 4 * k * k + 2;
  return n;
}

void checkShoebox(const Box& box, const Vec3& src, const Vec3& rcv, int order = 3, std::uint64_t rays = 6000) {
  const scenes::Scene room = boxScene(box);
  const EmbreeDevice device;
  const AcousticScene scene(device, room);
  EXPECT_EQ(scene.planes().size(), 6u);  // two triangles per wall, one plane
  PropagationConfig cfg;
  cfg.rays = rays;
  cfg.specularOrder = order;
  cfg.durationSeconds = 0.3;
  Source source;
  source.positionWorld = src;
  const Propagation p = propagate(scene, source, rcv, cfg);
  EXPECT_EQ(p.stats.specularCompleteOrder, order);
  const std::vector<ReferencePath> ref = referenceImages(box, src, rcv, order);
  ASSERT_EQ(ref.size(), latticeCount(order));  // every image of a convex box is visible
  std::ostringstream what;
  what << "source " << src.transpose() << ", receiver " << rcv.transpose() << ", order " << order;
  expectSameSpecularPaths(specularOf(p), ref, rcv, cfg, what.str());
}

TEST(Propagation, ShoeboxSpecularPathsMatchImageSources) {
  const Box box{Vec3(3, 4, 5), {0.1, 0.2, 0.3, 0.05, 0.4, 0.15}};
  checkShoebox(box, Vec3(1.1, 1.7, 2.3), Vec3(2.2, 2.9, 1.4));
}

// Symmetric positions put reflection points exactly on edges and corners: every such path must
// still be found once, not twice (one image, several plane orders).
TEST(Propagation, ShoeboxSymmetricPositionsCountEachPathOnce) {
  const Box box{Vec3(3, 4, 5), {0.1, 0.2, 0.3, 0.05, 0.4, 0.15}};
  const Vec3 centre(1.5, 2.0, 2.5);
  checkShoebox(box, centre, centre);                            // co-located at the centre
  checkShoebox(box, Vec3(1.5, 2.0, 1.0), Vec3(1.5, 2.0, 4.0));  // on the vertical axis
  const Box cube{Vec3(4, 4, 4), {0.1, 0.1, 0.1, 0.1, 0.1, 0.1}};
  checkShoebox(cube, Vec3(1, 1, 1), Vec3(3, 3, 3));  // on the diagonal of a cube
}

// The room: 3.2 x 2.7 x 2.4 m, six materials, order 5 at the default 20,000 rays. The
// rays alone missed 2 of the 230 paths; the enumeration makes them complete whatever the rays.
TEST(Propagation, ShoeboxOrderFivePathsAreCompleteAtTheDefaultRays) {
  const Box box{Vec3(3.2, 2.7, 2.4), {0.05, 0.12, 0.3, 0.08, 0.2, 0.6}};
  checkShoebox(box, Vec3(0.9, 1.1, 1.3), Vec3(2.3, 1.9, 0.7), 5, PropagationConfig{}.rays);
  checkShoebox(box, Vec3(0.9, 1.1, 1.3), Vec3(2.3, 1.9, 0.7), 5, 50);  // 50 rays: still all of them
}

// The check above can fail: with the enumeration off, 50 rays find only part of the paths.
TEST(Propagation, RaysAloneMissSpecularPaths) {
  const Box box{Vec3(3.2, 2.7, 2.4), {0.05, 0.12, 0.3, 0.08, 0.2, 0.6}};
  const scenes::Scene room = boxScene(box);
  const EmbreeDevice device;
  const AcousticScene scene(device, room);
  PropagationConfig cfg;
  cfg.rays = 50;
  cfg.specularOrder = 5;
  cfg.durationSeconds = 0.3;
  cfg.specularCompleteBudget = 0;
  Source source;
  source.positionWorld = Vec3(0.9, 1.1, 1.3);
  const Propagation p = propagate(scene, source, Vec3(2.3, 1.9, 0.7), cfg);
  EXPECT_EQ(p.stats.specularCompleteOrder, 0);
  EXPECT_LT(specularOf(p).size(), latticeCount(5) / 2);
}

// The complete order follows the budget: sum over j <= k of P (P - 1)^(j - 1) sequences.
TEST(Propagation, CompleteOrderFollowsTheBudget) {
  const Box box{Vec3(3, 4, 5), {0.1, 0.2, 0.3, 0.05, 0.4, 0.15}};
  const scenes::Scene room = boxScene(box);
  const EmbreeDevice device;
  const AcousticScene scene(device, room);
  Source source;
  source.positionWorld = Vec3(1.1, 1.7, 2.3);
  PropagationConfig cfg;
  cfg.rays = 100;
  cfg.specularOrder = 4;
  // 6, 36, 186, 936 sequences up to orders 1 ... 4.
  for (const auto& [budget, order] : std::vector<std::pair<std::uint64_t, int>>{
           {0, 0}, {5, 0}, {6, 1}, {185, 2}, {186, 3}, {936, 4}, {1'000'000, 4}}) {
    cfg.specularCompleteBudget = budget;
    EXPECT_EQ(propagate(scene, source, Vec3(2.2, 2.9, 1.4), cfg).stats.specularCompleteOrder, order) << budget;
  }
}

// ---------------------------------------------------------------------------------------------
// An L-shaped room: the box [0, A] x [0, B] x [0, H] without the notch (a, A) x (b, B). Not a
// lattice (the notch's walls make images a box has not and hide some a box has): the reference is
// a brute-force enumeration written here, with the faces as analytic polygons and visibility as a
// 2D segment-notch test, sharing nothing with the renderer's triangles and Embree.

struct LRoom {
  double A = 5.0, B = 4.0, H = 2.6, a = 2.2, b = 1.7;
  // Faces: 0 x = 0, 1 y = 0, 2 x = A (y < b), 3 y = b (x > a), 4 x = a (y > b), 5 y = B (x < a),
  // 6 floor, 7 ceiling.
  std::array<double, 8> absorption{0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4};

  bool insideL(double x, double y, double eps) const {
    if (x < -eps || y < -eps || x > A + eps || y > B + eps) return false;
    return !(x > a + eps && y > b + eps);
  }
  // The plane of face f: axis and coordinate.
  int axis(int f) const { return f == 0 || f == 2 || f == 4 ? 0 : f == 6 || f == 7 ? 2 : 1; }
  double coordinate(int f) const {
    const double c[8] = {0, 0, A, b, a, B, 0, H};
    return c[f];
  }
  bool onFace(int f, const Vec3& p, double eps) const {
    switch (f) {
      case 0:
        return p.y() > -eps && p.y() < B + eps;
      case 1:
        return p.x() > -eps && p.x() < A + eps;
      case 2:
        return p.y() > -eps && p.y() < b + eps;
      case 3:
        return p.x() > a - eps && p.x() < A + eps;
      case 4:
        return p.y() > b - eps && p.y() < B + eps;
      case 5:
        return p.x() > -eps && p.x() < a + eps;
      default:
        return insideL(p.x(), p.y(), eps);
    }
  }
  // A segment between two points of the room stays inside iff its plan view misses the open notch.
  bool segmentInside(const Vec3& p, const Vec3& q) const {
    double t0 = 0, t1 = 1;
    const double lo[2] = {a, b}, hi[2] = {A, B};
    for (int k = 0; k < 2; ++k) {
      const double d = q[k] - p[k];
      if (std::abs(d) < 1e-15) {
        if (p[k] <= lo[k] + 1e-9 || p[k] >= hi[k] - 1e-9) return true;
        continue;
      }
      double ta = (lo[k] - p[k]) / d, tb = (hi[k] - p[k]) / d;
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
    }
    return t1 - t0 <= 1e-9;  // no open stretch inside the notch
  }

  scenes::Scene scene() const {
    scenes::Scene s;
    std::array<std::uint16_t, 8> m;
    for (int f = 0; f < 8; ++f) m[f] = s.addMaterial(material("face" + std::to_string(f), absorption[f], 0.0));
    auto v = [](double x, double y, double z) { return Vec3(x, y, z); };
    using scenes::Label;
    s.addQuad(v(0, 0, 0), v(0, 0, H), v(0, B, H), v(0, B, 0), m[0], Label::Wall);
    s.addQuad(v(0, 0, 0), v(A, 0, 0), v(A, 0, H), v(0, 0, H), m[1], Label::Wall);
    s.addQuad(v(A, 0, 0), v(A, b, 0), v(A, b, H), v(A, 0, H), m[2], Label::Wall);
    s.addQuad(v(a, b, 0), v(a, b, H), v(A, b, H), v(A, b, 0), m[3], Label::Wall);
    s.addQuad(v(a, b, 0), v(a, B, 0), v(a, B, H), v(a, b, H), m[4], Label::Wall);
    s.addQuad(v(0, B, 0), v(0, B, H), v(a, B, H), v(a, B, 0), m[5], Label::Wall);
    for (double z : {0.0, H}) {
      const int f = z == 0 ? 6 : 7;
      const Label label = z == 0 ? Label::Floor : Label::Ceiling;
      s.addQuad(v(0, 0, z), v(a, 0, z), v(a, B, z), v(0, B, z), m[f], label);
      s.addQuad(v(a, 0, z), v(A, 0, z), v(A, b, z), v(a, b, z), m[f], label);
    }
    return s;
  }

  // Every valid specular path up to `maxOrder`, by trying every face sequence.
  std::vector<ReferencePath> reference(const Vec3& src, const Vec3& rcv, int maxOrder) const {
    std::vector<ReferencePath> out;
    std::vector<int> seq;
    std::function<void(int)> grow = [&](int order) {
      if (order > 0) {
        std::vector<Vec3> images{src};
        for (int f : seq) {
          Vec3 m = images.back();
          m[axis(f)] = 2 * coordinate(f) - m[axis(f)];
          images.push_back(m);
        }
        Vec3 x = rcv;
        bool valid = true;
        double factor = 1;
        for (int j = order; j >= 1 && valid; --j) {
          const int f = seq[j - 1], k = axis(f);
          const double sx = x[k] - coordinate(f), st = images[j][k] - coordinate(f);
          if (!(sx * st < 0)) {
            valid = false;
            break;
          }
          const Vec3 p = x + (sx / (sx - st)) * (images[j] - x);
          valid = onFace(f, p, 1e-9) && segmentInside(x, p);
          factor *= 1 - absorption[f];
          x = p;
        }
        if (valid && segmentInside(x, src)) {
          const Vec3& image = images.back();
          out.push_back({(image - rcv).norm(), factor, image, order});
        }
      }
      if (order == maxOrder) return;
      for (int f = 0; f < 8; ++f) {
        if (!seq.empty() && seq.back() == f) continue;
        seq.push_back(f);
        grow(order + 1);
        seq.pop_back();
      }
    };
    grow(0);
    return out;
  }
};

TEST(Propagation, LShapedRoomSpecularPathsMatchBruteForce) {
  const LRoom room;
  const scenes::Scene mesh = room.scene();
  const EmbreeDevice device;
  const AcousticScene scene(device, mesh);
  ASSERT_EQ(scene.planes().size(), 8u);
  // Around the notch's corner from each other (no direct path), then both in the same arm.
  const std::vector<std::pair<Vec3, Vec3>> poses = {{Vec3(0.8, 3.1, 1.2), Vec3(4.1, 0.6, 0.9)},
                                                    {Vec3(0.7, 0.5, 1.5), Vec3(1.6, 3.3, 0.4)}};
  for (const auto& [src, rcv] : poses) {
    PropagationConfig cfg;
    cfg.rays = 500;
    cfg.specularOrder = 4;
    cfg.durationSeconds = 0.3;
    Source source;
    source.positionWorld = src;
    const Propagation p = propagate(scene, source, rcv, cfg);
    EXPECT_EQ(p.stats.specularCompleteOrder, 4);
    const std::vector<ReferencePath> ref = room.reference(src, rcv, 4);
    ASSERT_GT(ref.size(), 40u);
    std::ostringstream what;
    what << "L-room, source " << src.transpose() << ", receiver " << rcv.transpose();
    expectSameSpecularPaths(specularOf(p), ref, rcv, cfg, what.str());
  }
}

// ---------------------------------------------------------------------------------------------
// The convex fast path: a convex room is found as such, its analytic wall hits agree with
// Embree's, and a propagation through it agrees with one through Embree in every statistic.

TEST(ConvexRoom, DetectedOnlyForConvexRooms) {
  const EmbreeDevice device;
  const scenes::Scene box = boxScene({Vec3(3, 4, 5), {0.1, 0.2, 0.3, 0.05, 0.4, 0.15}});
  const AcousticScene a(device, box);
  EXPECT_TRUE(a.convex());
  EXPECT_TRUE(a.insideConvex(Vec3(1, 1, 1), 1e-4));
  EXPECT_FALSE(a.insideConvex(Vec3(1, 1, 5.5), 1e-4));
  EXPECT_FALSE(a.insideConvex(Vec3(1, 1, 4.99999), 1e-4));  // within the margin of the ceiling
  const LRoom room;
  const scenes::Scene l = room.scene();
  EXPECT_FALSE(AcousticScene(device, l).convex());
  const scenes::Scene plate = scenes::loadScene("plate");
  EXPECT_FALSE(AcousticScene(device, plate).convex());  // flat: no inside
}

// A box with one triangle far outside it: the same room for every ray, but not convex, so Embree.
scenes::Scene withFarTriangle(scenes::Scene s) {
  s.addTriangle(Vec3(50, 50, 50), Vec3(51, 50, 50), Vec3(50, 51, 50), 0, scenes::Label::Wall);
  return s;
}

// The pyroomacoustics comparison's shoebox (issue 13): 6 x 4 x 3 m, absorption 0.2 and scattering
// 0.5 in every band, source and receiver 10 cm apart 0.3 m above the floor.
scenes::Scene pyroomShoebox() {
  scenes::Scene box = boxScene({Vec3(6, 4, 3), {0.2, 0.2, 0.2, 0.2, 0.2, 0.2}});
  for (scenes::Material& m : box.materials) m = material(m.name, 0.2, 0.5);
  return box;
}
Source pyroomSource() {
  Source s;
  s.positionWorld = Vec3(2.45, 1.9, 0.3);
  return s;
}
Vec3 pyroomReceiver() {
  return Vec3(2.55, 1.9, 0.3);
}

TEST(ConvexRoom, AnalyticHitsMatchEmbree) {
  const EmbreeDevice device;
  const scenes::Scene box = boxScene({Vec3(6, 4, 3), {0.2, 0.2, 0.2, 0.2, 0.2, 0.2}});
  const AcousticScene a(device, box);
  ASSERT_TRUE(a.convex());
  Rng rng = Rng::keyed(5, 1);
  std::vector<TraceRay> rays(20000);
  for (TraceRay& r : rays) {
    const Vec3 o(6 * rng.uniform(), 4 * rng.uniform(), 3 * rng.uniform());
    const Vec3 d = Vec3(rng.normal(), rng.normal(), rng.normal()).normalized();
    r.origin = o.cast<float>();
    r.direction = d.cast<float>();
    r.tNear = 0.0f;
    r.tFar = 1e30f;
  }
  std::vector<TraceHit> fast(rays.size()), embree(rays.size());
  a.tracer().closestHits(rays.data(), embree.data(), rays.size());
  for (std::size_t k = 0; k < rays.size(); ++k) {
    // A closed box: every ray placed.
    ASSERT_TRUE(a.convexClosestHit(rays[k].origin.cast<double>(), rays[k].direction.cast<double>(), rays[k].tNear,
                                   rays[k].tFar, fast[k]))
        << k;
    ASSERT_TRUE(embree[k].hit() && fast[k].hit()) << k;
    EXPECT_NEAR(fast[k].t, embree[k].t, 1e-5 * std::max(1.0f, embree[k].t)) << k;
    EXPECT_EQ(a.planeOf(fast[k].triangle), a.planeOf(embree[k].triangle)) << k;
    EXPECT_NEAR(std::abs(fast[k].geometricNormal.normalized().dot(embree[k].geometricNormal.normalized())), 1.0, 1e-6);
  }
}

TEST(ConvexRoom, PropagationAgreesWithEmbreesInEveryStatistic) {
  const EmbreeDevice device;
  const scenes::Scene box = pyroomShoebox();
  const scenes::Scene far = withFarTriangle(box);
  const AcousticScene fast(device, box), slow(device, far);
  ASSERT_TRUE(fast.convex());
  ASSERT_FALSE(slow.convex());
  PropagationConfig cfg;
  cfg.rays = 6000;
  cfg.durationSeconds = 0.6;
  const Source source = pyroomSource();
  const Vec3 rcv = pyroomReceiver();
  const Propagation a = propagate(fast, source, rcv, cfg), b = propagate(slow, source, rcv, cfg);
  // The exact parts are the same paths.
  const std::vector<Arrival> sa = specularOf(a), sb = specularOf(b);
  ASSERT_EQ(sa.size(), sb.size());
  for (std::size_t i = 0; i < sa.size(); ++i) {
    EXPECT_NEAR(sa[i].delaySeconds, sb[i].delaySeconds, 1e-12);
    EXPECT_NEAR(sa[i].energy[3], sb[i].energy[3], 1e-9 * sb[i].energy[3]);
  }
  // The Monte Carlo parts agree within 1 % (measured: 4 digits): early diffuse energy and the late
  // field per band (the rays start alike and part ways after float-rounding differences in the hits).
  for (int band = 0; band < kBands; ++band) {
    double ea = 0, eb = 0;
    for (const Arrival& x : a.arrivals)
      if (x.kind == ArrivalKind::Diffuse) ea += x.energy[band];
    for (const Arrival& x : b.arrivals)
      if (x.kind == ArrivalKind::Diffuse) eb += x.energy[band];
    EXPECT_NEAR(ea, eb, 0.01 * eb) << "early diffuse, band " << band;
    EXPECT_NEAR(a.late.totalEnergy(band), b.late.totalEnergy(band), 0.01 * b.late.totalEnergy(band))
        << "late, band " << band;
  }
}

// Air absorption of the statistical arrivals (a table and a Taylor factor in propagate()): with
// the energy cut-off out of play the rays of two runs, air on and off, are the same, so every early
// diffuse arrival's energy ratio is exp(-air_b c t) of its own delay, to float rounding. In a
// convex room (rain deposited straight away) and in the same room made non-convex (rain after the
// occlusion test). Arrivals as traced (early_bin_s 0): merged cells weigh their delay by energy.
// The receiver sphere's estimator: the secondary sources' calibration scales each band by a ratio
// over a window, which air absorption moves a little (it weighs the window's arrivals anew).
TEST(AirAbsorption, StatisticalArrivalsCarryExpOfTheirPathLength) {
  const EmbreeDevice device;
  const scenes::Scene box = pyroomShoebox();
  const scenes::Scene far = withFarTriangle(box);
  for (const scenes::Scene* room : {static_cast<const scenes::Scene*>(&box), &far}) {
    const AcousticScene scene(device, *room);
    PropagationConfig cfg;
    cfg.rays = 1500;
    cfg.durationSeconds = 0.12;
    cfg.energyThresholdDb = -300;
    cfg.earlyBinSeconds = 0.0;
    cfg.air.relativeHumidity = 20;  // more absorption at 16 kHz than the default air
    cfg.lateEstimator = PropagationConfig::LateEstimator::ReceiverSphere;
    const Source source = pyroomSource();
    const Vec3 rcv = pyroomReceiver();
    PropagationConfig dry = cfg;
    dry.airAbsorption = false;
    const Propagation wet = propagate(scene, source, rcv, cfg), ref = propagate(scene, source, rcv, dry);
    ASSERT_EQ(wet.arrivals.size(), ref.arrivals.size());
    const scenes::BandArray air = airAbsorptionPerMetre(cfg.air);
    std::size_t diffuse = 0;
    double worst = 0;
    for (std::size_t i = 0; i < wet.arrivals.size(); ++i) {
      const Arrival &a = wet.arrivals[i], &r = ref.arrivals[i];
      ASSERT_EQ(a.delaySeconds, r.delaySeconds);
      if (a.kind != ArrivalKind::Diffuse) continue;
      ++diffuse;
      for (int b = 0; b < kBands; ++b) {
        const double expected =
            static_cast<double>(r.energy[b]) * std::exp(-air[b] * wet.speedOfSound * a.delaySeconds);
        worst = std::max(worst, std::abs(a.energy[b] - expected) / expected);
      }
    }
    EXPECT_GT(diffuse, 10000u);
    EXPECT_LT(worst, 3e-7) << (room == &box ? "convex" : "non-convex");  // two float roundings
  }
}

// The early grid (early_bin_s, early_direction_cells): the same rays merged and as traced carry the
// same early diffuse energy per band (to float rounding) and per 5 ms window (a cell's energy
// moves to its weighted delay, within one 20 us bin of where it was); merged arrivals number fewer
// and their delays and directions stay inside their cells.
TEST(EarlyGrid, MergedArrivalsKeepTheEnergyOfTheArrivalsTheyReplace) {
  const EmbreeDevice device;
  const scenes::Scene box = pyroomShoebox();
  const AcousticScene scene(device, box);
  PropagationConfig cfg;
  cfg.rays = 3000;
  cfg.durationSeconds = 0.1;
  const Source source = pyroomSource();
  const Vec3 rcv = pyroomReceiver();
  const Propagation merged = propagate(scene, source, rcv, cfg);
  PropagationConfig traced = cfg;
  traced.earlyBinSeconds = 0.0;
  const Propagation each = propagate(scene, source, rcv, traced);
  constexpr int kWindows = 16;  // 5 ms windows to the split time
  auto energies = [&](const Propagation& p, std::size_t& count) {
    std::vector<std::array<double, kBands>> e(kWindows, std::array<double, kBands>{});
    count = 0;
    for (const Arrival& a : p.arrivals) {
      if (a.kind != ArrivalKind::Diffuse) continue;
      ++count;
      for (int b = 0; b < kBands; ++b)
        e[std::min(kWindows - 1, static_cast<int>(a.delaySeconds / 0.005))][b] += a.energy[b];
    }
    return e;
  };
  std::size_t nMerged = 0, nEach = 0;
  const auto a = energies(merged, nMerged), b = energies(each, nEach);
  for (int band = 0; band < kBands; ++band) {
    double ta = 0, tb = 0;
    for (int w = 0; w < kWindows; ++w) {
      ta += a[w][band], tb += b[w][band];
      EXPECT_NEAR(a[w][band], b[w][band], 0.01 * b[w][band] + 1e-12) << "window " << w << ", band " << band;
    }
    EXPECT_NEAR(ta, tb, 1e-6 * tb) << "band " << band;
  }
  EXPECT_LT(nMerged, nEach);
  EXPECT_GT(nMerged, nEach / 4);  // 3 000 rays: most cells hold one or a few arrivals
  for (std::size_t i = 1; i < merged.arrivals.size(); ++i)
    ASSERT_LE(merged.arrivals[i - 1].delaySeconds, merged.arrivals[i].delaySeconds);
  for (const Arrival& x : merged.arrivals) EXPECT_NEAR(x.directionWorld.norm(), 1.0, 1e-12);
  // Specular and direct arrivals are untouched.
  auto exact = [](const Propagation& p) {
    Arrivals out;
    for (const Arrival& x : p.arrivals)
      if (x.kind != ArrivalKind::Diffuse) out.push_back(x);
    return out;
  };
  const Arrivals ea = exact(merged), eb = exact(each);
  ASSERT_EQ(ea.size(), eb.size());
  for (std::size_t i = 0; i < ea.size(); ++i) EXPECT_EQ(ea[i].delaySeconds, eb[i].delaySeconds);
}

// Memory bounded by the cells, not the rays: with 1 ms cells and one direction cell per cube face,
// at most 80 x 6 early diffuse arrivals before the 80 ms split, for 2 000 rays as for 16 000.
TEST(EarlyGrid, ArrivalsAreBoundedByTheCellsNotTheRays) {
  const EmbreeDevice device;
  const scenes::Scene box = pyroomShoebox();
  const AcousticScene scene(device, box);
  PropagationConfig cfg;
  cfg.durationSeconds = 0.1;
  cfg.earlyBinSeconds = 0.001;
  cfg.earlyDirectionCells = 1;
  const Source source = pyroomSource();
  const Vec3 rcv = pyroomReceiver();
  for (std::uint64_t rays : {2000ull, 16000ull}) {
    cfg.rays = rays;
    const Propagation p = propagate(scene, source, rcv, cfg);
    std::size_t diffuse = 0;
    for (const Arrival& x : p.arrivals) diffuse += x.kind == ArrivalKind::Diffuse;
    EXPECT_LE(diffuse, 80u * 6u) << rays << " rays";
    EXPECT_GT(diffuse, 80u * 3u) << rays << " rays";
  }
}

// Transmission is not modelled: a scene whose material passes sound through is refused with the
// material and band named, never rendered as if it were opaque.
TEST(Propagation, ATransmittingMaterialIsRefusedNotRenderedOpaque) {
  scenes::Scene room = boxScene(Box{Vec3(4, 3, 2.5), {0.1, 0.1, 0.1, 0.1, 0.1, 0.1}});
  room.materials[0].transmission[3] = 0.1f;
  const EmbreeDevice device;
  try {
    const AcousticScene scene(device, room);
    FAIL() << "a transmitting material was rendered";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(room.materials[0].name), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("band 3"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("does not model transmission"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace bv::sim

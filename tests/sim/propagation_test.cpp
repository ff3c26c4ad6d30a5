// The acoustic renderer against closed forms and an independent image-source computation.
#include "bv/sim/propagation.h"
#include "bv/sim/rig.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "bv/scenes/load.h"
#include "test_materials.h"

namespace bv::sim {
namespace {

constexpr int kBands = scenes::kNumBands;

using testing::material;

double sampleRate() { return 44100.0; }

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
        const double expected = std::sqrt((1.0 - m.absorption[b]) * (1.0 - m.scattering[b])) / length *
                                std::exp(-0.5 * air[b] * length);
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

void checkShoebox(const Box& box, const Vec3& src, const Vec3& rcv) {
  const scenes::Scene room = boxScene(box);
  const EmbreeDevice device;
  const AcousticScene scene(device, room);
  EXPECT_EQ(scene.planes().size(), 6u);  // two triangles per wall, one plane
  PropagationConfig cfg;
  cfg.rays = 6000;
  cfg.specularOrder = 3;
  cfg.maxOrder = 3;
  cfg.durationSeconds = 0.2;
  const double c = speedOfSound(cfg.air.temperatureC);
  const scenes::BandArray air = airAbsorptionPerMetre(cfg.air);
  Source source;
  source.positionWorld = src;
  const Propagation p = propagate(scene, source, rcv, cfg);

  std::vector<Arrival> found;
  for (const Arrival& a : p.arrivals)
    if (a.kind == ArrivalKind::Specular) found.push_back(a);
  const std::vector<ReferencePath> ref = referenceImages(box, src, rcv, 3);
  ASSERT_EQ(ref.size(), 62u);  // 6 + 18 + 38: every image of a convex box is visible
  EXPECT_EQ(found.size(), ref.size()) << "source " << src.transpose() << ", receiver " << rcv.transpose();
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
    EXPECT_EQ(hits, 1) << "image " << rp.image.transpose() << " (order " << rp.order << ")";
  }
  for (int m : matched) EXPECT_EQ(m, 1);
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
  checkShoebox(box, centre, centre);                          // co-located at the centre
  checkShoebox(box, Vec3(1.5, 2.0, 1.0), Vec3(1.5, 2.0, 4.0));  // on the vertical axis
  const Box cube{Vec3(4, 4, 4), {0.1, 0.1, 0.1, 0.1, 0.1, 0.1}};
  checkShoebox(cube, Vec3(1, 1, 1), Vec3(3, 3, 3));             // on the diagonal of a cube
}

}  // namespace
}  // namespace bv::sim

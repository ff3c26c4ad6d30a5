#include <gtest/gtest.h>

#include "bv/core/config.h"
#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/scenes/load.h"
#include "bv/scenes/materials.h"
#include "bv/scenes/query.h"

namespace bv::scenes {
namespace {

TEST(Shipped, PlateFileIsTheCodePlate) {
  const Scene file = loadScene("plate");
  const Scene code = makeShippedPlate();
  ASSERT_EQ(file.triangleCount(), code.triangleCount());
  EXPECT_EQ(geometryChecksum(file), geometryChecksum(code));
  EXPECT_EQ(file.materials[0].name, "rigid_plate");
  EXPECT_EQ(file.materials[0].absorption, code.materials[0].absorption);
  EXPECT_EQ(file.materials[0].scattering, code.materials[0].scattering);
  // Rigid-ish: purely specular, small absorption (the plate-echo acceptance test's scene).
  for (int b = 0; b < kNumBands; ++b) {
    EXPECT_EQ(file.materials[0].scattering[b], 0.0f);
    EXPECT_LE(file.materials[0].absorption[b], 0.05f);
  }
  // One echo: a ray from the origin along +x meets the plate's front at 2 m.
  const SceneQuery q(file);
  const auto hit = q.closestHit(Vec3::Zero(), Vec3(1, 0, 0));
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t, 2.0, 1e-6);
  EXPECT_TRUE(hit->frontFace);
}

TEST(Shipped, ShoeboxHasOneMaterialAndTheRightVolume) {
  const LoadedScene s = loadSceneDetailed("shoebox");
  ASSERT_EQ(s.scene.materials.size(), 1u);
  double area = 0;
  for (std::size_t t = 0; t < s.scene.triangleCount(); ++t) area += s.scene.area(t);
  EXPECT_NEAR(area, 2 * (6 * 4 + 6 * 3 + 4 * 3), 1e-9);
  EXPECT_EQ(s.scene.bounds().extent(), Vec3(6, 4, 3));
}

TEST(Shipped, LOfficeIsOneConnectedFurnishedRoom) {
  const LoadedScene s = loadSceneDetailed("l-office");
  ASSERT_TRUE(s.plan);
  EXPECT_EQ(s.plan->reachableRooms().size(), 2u);
  EXPECT_GE(s.plan->items.size(), 7u);
}

TEST(Materials, LibraryValuesAreInRangeAndCited) {
  const MaterialLibrary& lib = MaterialLibrary::shipped();
  EXPECT_GE(lib.materials().size(), 15u);
  for (const Material& m : lib.materials()) {
    EXPECT_NE(m.source.find("absorption: "), std::string::npos) << m.name;
    for (int b = 0; b < kNumBands; ++b) {
      EXPECT_GE(m.absorption[b], 0.0f);
      EXPECT_LE(m.absorption[b], 1.0f);
      EXPECT_GE(m.scattering[b], 0.0f);
      EXPECT_LE(m.scattering[b], 1.0f);
    }
  }
  // Spot checks against the cited table (Vorlaender via pyroomacoustics materials.json).
  EXPECT_FLOAT_EQ(lib.get("painted_plasterboard").absorption[0], 0.15f);
  EXPECT_FLOAT_EQ(lib.get("acoustic_ceiling_tile").absorption[4], 0.92f);
  // 4 kHz-terminated table extended by repeating its last value.
  EXPECT_FLOAT_EQ(lib.get("carpet_on_concrete").absorption[7], lib.get("carpet_on_concrete").absorption[5]);
}

TEST(Materials, LibraryRejectsUnknownKeysAndBadBands) {
  const std::string dir = ::testing::TempDir();
  auto write = [&](const std::string& name, const std::string& text) {
    const std::string p = dir + "/" + name;
    writeFileAtomic(p, text);
    return p;
  };
  const std::string head =
      R"({"format": "batvision-materials", "version": 1, "band_centres_hz": [125, 250, 500, 1000, 2000, 4000, 8000, 16000], "sources": {"s": "a book"}, "materials": {"m": {)";
  const std::string good =
      R"("absorption": [0.1,0.1,0.1,0.1,0.1,0.1,0.1,0.1], "absorption_source": "s: x", "scattering": [0.1,0.1,0.1,0.1,0.1,0.1,0.1,0.1], "scattering_source": "s", "albedo": 0.5, "albedo_source": "s")";
  EXPECT_NO_THROW(MaterialLibrary::load(write("ok.json", head + good + "}}}")));
  try {
    MaterialLibrary::load(write("typo.json", head + good + R"(, "absorbtion": 1}}})"));
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("materials.m.absorbtion"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("typo.json"), std::string::npos) << e.what();
  }
  std::string seven = good;
  seven.replace(seven.find("0.1,0.1]"), 8, "0.1]");
  EXPECT_THROW(MaterialLibrary::load(write("seven.json", head + seven + "}}}")), ConfigError);
  std::string unknownSource = good;
  unknownSource.replace(unknownSource.find("\"s: x\""), 6, "\"nobody: x\"");
  EXPECT_THROW(MaterialLibrary::load(write("cite.json", head + unknownSource + "}}}")), ConfigError);
  // Transmission is not modelled: zeros are accepted, a transmitting material is refused by name.
  const std::string zeros = R"(, "transmission": [0,0,0,0,0,0,0,0], "transmission_source": "s")";
  EXPECT_NO_THROW(MaterialLibrary::load(write("opaque.json", head + good + zeros + "}}}")));
  std::string glass = zeros;
  glass.replace(glass.find("0,0]"), 4, "0,0.2]");
  try {
    MaterialLibrary::load(write("glass.json", head + good + glass + "}}}"));
    FAIL() << "a transmitting material was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("materials.m.transmission"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("does not model transmission"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("glass.json"), std::string::npos) << e.what();
  }
}

TEST(Materials, MappingFirstMatchWinsCaseInsensitive) {
  const MaterialMapping m = MaterialMapping::shipped();
  EXPECT_EQ(m.map("Office_Chair_Fabric", "", "f").material, "fabric_upholstery");
  EXPECT_EQ(m.map("Office_Chair_Fabric", "", "f").label, Label::Chair);
  // "desk_chair" matches both the chair and the desk rules; the chair rule comes first.
  EXPECT_EQ(m.map("desk_chair", "", "f").label, Label::Chair);
  EXPECT_EQ(m.map("", "WALL_north", "f").material, "painted_plasterboard");
  EXPECT_EQ(m.map("carpet_on_concrete#4", "floor_0_1", "f").material, "carpet_on_concrete");
  EXPECT_EQ(m.map("carpet_on_concrete#4", "floor_0_1", "f").label, Label::Floor);
  EXPECT_THROW(m.map("xyzzy", "thing", "f"), InputError);
  MaterialMapping d = m;
  d.setDefault(std::string("concrete_wall"));
  EXPECT_TRUE(d.map("xyzzy", "thing", "f").defaulted);
}

TEST(Load, PresetSpecsAndErrors) {
  const Scene a = loadScene("preset:office?seed=3&rooms=4");
  const Scene b = loadScene("preset:office?seed=3&rooms=4");
  EXPECT_EQ(geometryChecksum(a), geometryChecksum(b));
  EXPECT_THROW(loadScene("preset:office?sed=3"), ConfigError);
  EXPECT_THROW(loadScene("preset:palace"), ConfigError);
  // A key given twice is an error, not a silent winner.
  try {
    loadScene("preset:office?seed=1&rooms=4&seed=2");
    ADD_FAILURE() << "a scene spec with seed twice was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("seed: the key appears twice"), std::string::npos) << e.what();
  }
  EXPECT_THROW(loadScene("/no/such/scene.glb"), InputError);
  // jitter scales the randomisation bounds: 0 gives the library's materials, 2.5 spreads them
  // further than the default, above 3 is refused.
  auto spread = [](const Scene& s) {
    double lo = 1e9, hi = -1e9;
    for (const Material& m : s.materials)
      if (baseMaterialName(m.name) == "painted_plasterboard")
        lo = std::min(lo, double(m.absorption[3])), hi = std::max(hi, double(m.absorption[3]));
    return hi - lo;
  };
  const double none = spread(loadScene("preset:office?seed=3&jitter=0"));
  const double base = spread(loadScene("preset:office?seed=3"));
  const double wide = spread(loadScene("preset:office?seed=3&jitter=2.5"));
  EXPECT_EQ(none, 0.0);
  EXPECT_GT(base, 0.0);
  EXPECT_GT(wide, 1.5 * base);
  EXPECT_THROW(loadScene("preset:office?seed=3&jitter=3.5"), ConfigError);
  EXPECT_THROW(loadScene("preset:office?seed=3&jitter=-1"), ConfigError);
}

}  // namespace
}  // namespace bv::scenes

#include "bv/scenes/generator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "bv/core/config.h"
#include "bv/core/error.h"
#include "bv/core/rng.h"
#include "bv/scenes/query.h"

namespace bv::scenes {
namespace {

const char* kPresets[] = {"office", "hallway", "conference", "open-plan", "mixed"};

std::string meshBytes(const Scene& s) {
  std::string bytes;
  bytes.append(reinterpret_cast<const char*>(s.vertices.data()), s.vertices.size() * sizeof(Vertex));
  bytes.append(reinterpret_cast<const char*>(s.triangles.data()), s.triangles.size() * sizeof(Triangle));
  bytes.append(reinterpret_cast<const char*>(s.triangleMaterial.data()), s.triangleMaterial.size() * 2);
  bytes.append(reinterpret_cast<const char*>(s.triangleLabel.data()), s.triangleLabel.size());
  bytes.append(reinterpret_cast<const char*>(s.triangleObject.data()), s.triangleObject.size() * 4);
  for (const Material& m : s.materials) {
    bytes += m.name;
    bytes.append(reinterpret_cast<const char*>(m.absorption.data()), sizeof(BandArray));
    bytes.append(reinterpret_cast<const char*>(m.scattering.data()), sizeof(BandArray));
  }
  return bytes;
}

TEST(Generator, SameSeedIsByteIdenticalDifferentSeedsDiffer) {
  for (const char* preset : kPresets) {
    OfficeParams p;
    p.preset = preset;
    const std::string a = meshBytes(generateOffice(p, 7));
    const std::string b = meshBytes(generateOffice(p, 7));
    const std::string c = meshBytes(generateOffice(p, 8));
    EXPECT_EQ(a, b) << preset;
    EXPECT_NE(a, c) << preset;
    // Different plans, not only different materials: the room rectangles differ.
    const FloorPlan pa = generateFloorPlan(p, 7), pc = generateFloorPlan(p, 8);
    EXPECT_NE(pa.rooms[0].rect.hi.x(), pc.rooms[0].rect.hi.x()) << preset;
  }
}

TEST(Generator, EveryPresetGivesValidConnectedPlansWithFurniture) {
  for (const char* preset : kPresets)
    for (std::uint64_t seed = 0; seed < 12; ++seed) {
      OfficeParams p;
      p.preset = preset;
      const FloorPlan plan = generateFloorPlan(p, seed);
      SCOPED_TRACE(std::string(preset) + " seed " + std::to_string(seed));
      EXPECT_NO_THROW(plan.validate("test"));
      EXPECT_EQ(plan.reachableRooms().size(), plan.rooms.size());
      EXPECT_GE(plan.rooms.size(), 3u);
      EXPECT_GT(plan.items.size(), 3u);
      for (const Room& r : plan.rooms) {
        EXPECT_GE(r.ceilingHeightM, 2.4);
        EXPECT_LE(r.ceilingHeightM, 3.2);
      }
    }
}

// Independent of validate(): items' boxes pairwise disjoint (positive-volume overlap forbidden)
// and inside their room's free interior, so that they cannot cut walls.
TEST(Generator, FurnitureDoesNotIntersectWallsOrEachOther) {
  for (const char* preset : kPresets)
    for (std::uint64_t seed = 0; seed < 6; ++seed) {
      OfficeParams p;
      p.preset = preset;
      p.furnitureDensity = 2.0;
      const FloorPlan plan = generateFloorPlan(p, seed);
      for (std::size_t i = 0; i < plan.items.size(); ++i) {
        const Bounds3 a = plan.items[i].bounds();
        const Room& r = plan.rooms[plan.items[i].room];
        EXPECT_GE(a.lo.x(), r.rect.lo.x());
        EXPECT_GE(a.lo.y(), r.rect.lo.y());
        EXPECT_LE(a.hi.x(), r.rect.hi.x());
        EXPECT_LE(a.hi.y(), r.rect.hi.y());
        EXPECT_GE(a.lo.z(), 0.0);
        EXPECT_LE(a.hi.z(), r.ceilingHeightM);
        for (std::size_t j = 0; j < i; ++j) {
          const Bounds3 b = plan.items[j].bounds();
          const Vec3 overlap = (a.hi.cwiseMin(b.hi) - a.lo.cwiseMax(b.lo)).cwiseMax(0.0);
          EXPECT_EQ(overlap.prod(), 0.0) << preset << " seed " << seed << " items " << i << ", " << j;
        }
      }
    }
}

// Every opening is really open in the mesh: a segment through its middle from one room to the
// other (1 m above the floor) meets no triangle.
TEST(Generator, RoomsAreReachableThroughDoorsInTheMesh) {
  for (const char* preset : kPresets) {
    OfficeParams p;
    p.preset = preset;
    const FloorPlan plan = generateFloorPlan(p, 3);
    const Scene scene = buildScene(plan);
    const SceneQuery q(scene);
    for (const Opening& o : plan.openings) {
      Side sa, sb;
      double gap;
      ASSERT_TRUE(openingSides(plan, o, sa, sb, gap));
      const double um = 0.5 * (o.u0 + o.u1);
      const bool alongX = sa == Side::North || sa == Side::South;
      const Rect2& ra = plan.rooms[o.roomA].rect;
      const double ca = sa == Side::North   ? ra.hi.y()
                        : sa == Side::South ? ra.lo.y()
                        : sa == Side::East  ? ra.hi.x()
                                            : ra.lo.x();
      const double dir = (sa == Side::North || sa == Side::East) ? 1.0 : -1.0;
      const Vec3 from = alongX ? Vec3(um, ca - dir * 0.3, 1.0) : Vec3(ca - dir * 0.3, um, 1.0);
      const Vec3 d = alongX ? Vec3(0, dir, 0) : Vec3(dir, 0, 0);
      const auto hit = q.closestHit(from, d, 1e-9, 0.6 + gap);
      EXPECT_FALSE(hit.has_value()) << preset << " opening " << o.roomA << "-" << o.roomB;
    }
  }
}

// Closure: from random points inside every room (above the furniture's footprints or not), rays
// in random directions all hit the front face of some triangle.
TEST(Generator, RoomsAreClosed) {
  for (const char* preset : kPresets) {
    OfficeParams p;
    p.preset = preset;
    const FloorPlan plan = generateFloorPlan(p, 11);
    const Scene scene = buildScene(plan);
    const SceneQuery q(scene);
    Rng rng = Rng::keyed(99, 1);
    int rays = 0;
    for (const Room& r : plan.rooms)
      for (int k = 0; k < 6; ++k) {
        const Vec3 o(rng.uniform(r.rect.lo.x() + 0.05, r.rect.hi.x() - 0.05),
                     rng.uniform(r.rect.lo.y() + 0.05, r.rect.hi.y() - 0.05), r.ceilingHeightM - 0.05);
        for (int i = 0; i < 40; ++i) {
          const double z = rng.uniform(-1.0, 1.0), phi = rng.uniform(0.0, 2 * kPi);
          const double s = std::sqrt(1 - z * z);
          const Vec3 d(s * std::cos(phi), s * std::sin(phi), z);
          const auto hit = q.closestHit(o, d);
          ASSERT_TRUE(hit.has_value()) << preset;
          EXPECT_TRUE(hit->frontFace) << preset << " triangle " << hit->triangle;
          ++rays;
        }
      }
    EXPECT_GT(rays, 500);
  }
}

TEST(Generator, OpenAreasHavePillarsFromFloorToCeilingAndRoomsHaveWindows) {
  for (std::uint64_t seed = 0; seed < 6; ++seed) {
    OfficeParams p;
    p.preset = "open-plan";
    const FloorPlan plan = generateFloorPlan(p, seed);
    int pillars = 0;
    for (const Item& it : plan.items)
      if (it.label == Label::Pillar) {
        ++pillars;
        EXPECT_EQ(it.bounds().lo.z(), 0.0);
        EXPECT_EQ(it.bounds().hi.z(), plan.rooms[it.room].ceilingHeightM);
      }
    EXPECT_GE(pillars, 1) << "seed " << seed;
    int windows = 0;
    for (const WallPanel& w : plan.panels) windows += w.label == Label::Window;
    EXPECT_GE(windows, 2) << "seed " << seed;
  }
}

TEST(Generator, RejectsBadParameters) {
  OfficeParams p;
  p.preset = "castle";
  EXPECT_THROW(generateFloorPlan(p, 1), ConfigError);
  p = OfficeParams{};
  p.ceilingMinM = 2.0;
  EXPECT_THROW(generateFloorPlan(p, 1), ConfigError);
  p = OfficeParams{};
  p.furnitureDensity = 3;
  EXPECT_THROW(generateFloorPlan(p, 1), ConfigError);
}

TEST(Generator, BadConfigValuesNameTheFileAndTheFullKey) {
  auto messageOf = [](const std::string& json) {
    const ConfigNode root = ConfigNode::parseString(json, "g.json");
    try {
      (void)OfficeParams::fromConfig(root.child("office"));
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_EQ(messageOf(R"({"office": {"rooms": 300}})").rfind("g.json: office.rooms: ", 0), 0u)
      << messageOf(R"({"office": {"rooms": 300}})");
  EXPECT_EQ(messageOf(R"({"office": {"jitter": {"albedo_absolute": 0.9}}})")
                .rfind("g.json: office.jitter.albedo_absolute: ", 0),
            0u)
      << messageOf(R"({"office": {"jitter": {"albedo_absolute": 0.9}}})");
}

TEST(Generator, TwentyRoomOfficeHasTwentyOffices) {
  OfficeParams p;
  p.rooms = 20;
  const FloorPlan plan = generateFloorPlan(p, 5);
  int offices = 0;
  for (const Room& r : plan.rooms) offices += r.kind == RoomKind::Office;
  EXPECT_EQ(offices, 20);
  EXPECT_EQ(plan.reachableRooms().size(), plan.rooms.size());
}

}  // namespace
}  // namespace bv::scenes

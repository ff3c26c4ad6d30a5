#include "bv/scenes/poses.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "bv/core/error.h"
#include "bv/core/rng.h"
#include "bv/scenes/generator.h"
#include "bv/scenes/load.h"
#include "bv/scenes/preview.h"

namespace bv::scenes {
namespace {

// Brute force over all triangles: the horizontal distance from the rig axis to each triangle
// part in the rig's height band must exceed the clearance (independent of the BVH traversal).
double clearanceBruteForce(const Scene& s, const Vec2& xy, double z0, double z1) {
  double best = std::numeric_limits<double>::infinity();
  for (const Triangle& t : s.triangles)
    best = std::min(best, slabDistance2D(s.vertex(t[0]), s.vertex(t[1]), s.vertex(t[2]), xy, z0, z1));
  return best;
}

TEST(Poses, UniformPosesKeepClearanceAndRigHeight) {
  OfficeParams p;
  p.preset = "open-plan";
  const Scene scene = generateOffice(p, 5);
  const SceneQuery q(scene);
  PoseSamplerConfig c;
  c.count = 40;
  const auto poses = PoseSampler(q, c).sample(3);
  ASSERT_EQ(poses.size(), 40u);
  for (const RigPose& pose : poses) {
    // All generated floors are at z = 0: the head is at exactly 0.30 m.
    EXPECT_NEAR(pose.headWorld.z(), 0.30, 1e-9);
    const Vec2 xy = pose.headWorld.head<2>();
    EXPECT_GE(clearanceBruteForce(scene, xy, 0.03, 0.50), 0.30);
  }
  // Deterministic by seed, different for other seeds.
  const auto again = PoseSampler(q, c).sample(3);
  const auto other = PoseSampler(q, c).sample(4);
  for (std::size_t i = 0; i < poses.size(); ++i) {
    EXPECT_EQ(poses[i].headWorld, again[i].headWorld);
    EXPECT_EQ(poses[i].yawRadians, again[i].yawRadians);
  }
  EXPECT_NE(poses[0].headWorld, other[0].headWorld);
}

// A view is "a blank wall" when the rays along the heading and 20 degrees to either side all meet a
// surface within min_view_distance_m; checked here by brute force over the triangles.
double nearestAlong(const Scene& s, const Vec3& origin, const Vec3& dir) {
  double best = std::numeric_limits<double>::infinity();
  for (const Triangle& tri : s.triangles) {
    const Vec3 a = s.vertex(tri[0]), b = s.vertex(tri[1]), c = s.vertex(tri[2]);
    const Vec3 e1 = b - a, e2 = c - a, pv = dir.cross(e2);
    const double det = e1.dot(pv);
    if (std::abs(det) < 1e-12) continue;
    const Vec3 tv = origin - a;
    const double u = tv.dot(pv) / det;
    const Vec3 qv = tv.cross(e1);
    const double v = dir.dot(qv) / det, dist = e2.dot(qv) / det;
    if (u >= 0 && v >= 0 && u + v <= 1 && dist > 1e-6) best = std::min(best, dist);
  }
  return best;
}

TEST(Poses, UniformPosesDoNotFaceANearWall) {
  OfficeParams p;
  p.preset = "hallway";
  const Scene scene = generateOffice(p, 2);
  const SceneQuery q(scene);
  auto blankWalls = [&](double minView) {
    PoseSamplerConfig c;
    c.count = 120;
    c.minViewDistanceM = minView;
    int blank = 0;
    for (const RigPose& pose : PoseSampler(q, c).sample(11)) {
      bool all = true;
      for (double off : {-20.0, 0.0, 20.0}) {
        const double yaw = pose.yawRadians + degToRad(off);
        all &= nearestAlong(scene, pose.headWorld, Vec3(std::cos(yaw), std::sin(yaw), 0)) < 1.0;
      }
      blank += all;
    }
    return blank;
  };
  EXPECT_EQ(blankWalls(1.0), 0);  // the default refuses them
  EXPECT_GT(blankWalls(0.0), 5);  // without the test a hallway gives many (so the check above can fail)
}

TEST(Poses, FloorIsFoundUnderDesksNotOnThem) {
  const Scene scene = loadScene("l-office");
  const SceneQuery q(scene);
  const PoseSampler sampler(q, {});
  // Under the desk top (3.5..5.1 x 0.02..0.77, top at 0.74 m) the floor is z = 0.
  const FloorPoint f = sampler.floorAt(Vec2(4.3, 0.4));
  ASSERT_TRUE(f.found);
  EXPECT_NEAR(f.floorZ, 0.0, 1e-6);
  // Outside the building there is no floor.
  EXPECT_FALSE(sampler.floorAt(Vec2(5.0, 6.0)).found);
  // Next to the cabinet the clearance fails, in the open it holds.
  EXPECT_FALSE(sampler.valid(Vec2(5.2, 2.9)));
  EXPECT_TRUE(sampler.valid(Vec2(2.0, 2.0)));
}

// Closure on sampled points: from every pose's head, rays in all directions hit a front face.
TEST(Poses, ClosureHoldsAtSampledPoses) {
  for (const char* spec : {"preset:hallway?seed=2", "preset:mixed?seed=9", "l-office", "shoebox"}) {
    const Scene scene = loadScene(spec);
    const SceneQuery q(scene);
    PoseSamplerConfig c;
    c.count = 10;
    const auto poses = PoseSampler(q, c).sample(1);
    Rng rng = Rng::keyed(5, 2);
    for (const RigPose& pose : poses)
      for (int i = 0; i < 100; ++i) {
        const double z = rng.uniform(-1.0, 1.0), phi = rng.uniform(0.0, 2 * kPi);
        const double s = std::sqrt(1 - z * z);
        const auto hit = q.closestHit(pose.headWorld, Vec3(s * std::cos(phi), s * std::sin(phi), z));
        ASSERT_TRUE(hit.has_value()) << spec;
        EXPECT_TRUE(hit->frontFace) << spec;
      }
  }
}

TEST(Poses, TrajectoryIsSmoothAndValid) {
  OfficeParams p;
  p.preset = "office";
  const Scene scene = generateOffice(p, 12);
  const SceneQuery q(scene);
  PoseSamplerConfig c;
  c.mode = PoseSamplerConfig::Mode::Trajectory;
  c.count = 120;
  const PoseSampler sampler(q, c);
  const auto poses = sampler.sample(8);
  ASSERT_EQ(poses.size(), 120u);
  int steps = 0;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    EXPECT_TRUE(sampler.valid(poses[i].headWorld.head<2>()));
    if (i == 0) continue;
    const double d = (poses[i].headWorld - poses[i - 1].headWorld).norm();
    if (std::abs(d - c.stepM) < 1e-9) ++steps;  // otherwise a restart
  }
  EXPECT_GT(steps, 100);  // mostly continuous driving
}

TEST(Poses, WhyInvalidExplainsAGivenPose) {
  const Scene scene = loadScene("l-office");  // ceiling 2.7 m; cabinet 5.43..5.98 x 2.45..3.45 x 0..1 m
  const SceneQuery q(scene);
  const PoseSampler sampler(q, {});
  EXPECT_EQ(sampler.whyInvalid(Vec3(2.0, 2.0, 0.3)), "");
  EXPECT_EQ(sampler.whyInvalid(Vec3(2.0, 2.0, 1.5)), "");  // any height inside the room
  EXPECT_NE(sampler.whyInvalid(Vec3(5.0, 6.0, 0.3)).find("outside the scene"), std::string::npos);
  for (const Vec3& head :
       {Vec3(2.0, 2.0, -0.5), Vec3(2.0, 2.0, 3.5), Vec3(5.7, 2.9, 0.3)})  // below, above, in the cabinet
    EXPECT_NE(sampler.whyInvalid(head).find("not inside the room"), std::string::npos) << head.transpose();
  EXPECT_NE(sampler.whyInvalid(Vec3(5.2, 2.9, 0.3)).find("the rig does not fit"), std::string::npos);
}

// A free-field scene (the shipped plate): sampling says to give the pose, and a given pose is
// valid anywhere but inside a solid.
TEST(Poses, FreeFieldSceneTakesTheGivenPose) {
  const Scene plate = loadScene("plate");
  const SceneQuery q(plate);
  PoseSamplerConfig c;
  c.maxAttemptsPerPose = 50;
  const PoseSampler sampler(q, c);
  EXPECT_FALSE(sampler.hasFloor());
  try {
    sampler.sample(1);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("give the pose"), std::string::npos) << e.what();
  }
  EXPECT_EQ(sampler.whyInvalid(Vec3(0, 0, 0)), "");
  EXPECT_EQ(sampler.whyInvalid(Vec3(1, 0.5, -0.3)), "");
  // A closed box is a solid: a head inside it is refused.
  const Scene room = loadScene("shoebox");
  const SceneQuery rq(room);
  EXPECT_TRUE(PoseSampler(rq, c).hasFloor());
  EXPECT_NE(PoseSampler(rq, c).whyInvalid(Vec3(300, 0, 0.3)), "");
  c.stepM = 0.5;  // longer than the clearance
  EXPECT_THROW(PoseSampler(q, c), ConfigError);
}

TEST(Preview, DrawsWallsFurnitureAndPoses) {
  const Scene scene = loadScene("l-office");
  const RigPose pose{Vec3(2.0, 2.0, 0.3), 0.0};
  const Image img = renderPlan(scene, {pose});
  ASSERT_GT(img.width, 100);
  auto at = [&](double x, double y) {
    const Bounds3 b = scene.bounds();
    const double scale = 40.0;
    const int px = static_cast<int>((x - (b.lo.x() - 0.5)) * scale);
    const int py = img.height - 1 - static_cast<int>((y - (b.lo.y() - 0.5)) * scale);
    const std::size_t i = 3 * (static_cast<std::size_t>(py) * img.width + px);
    return std::array<int, 3>{img.rgb[i], img.rgb[i + 1], img.rgb[i + 2]};
  };
  EXPECT_EQ(at(1.0, 1.5), (std::array<int, 3>{228, 228, 228}));  // floor
  EXPECT_EQ(at(5.7, 2.9), (std::array<int, 3>{150, 150, 160}));  // cabinet top
  EXPECT_EQ(at(2.3, 2.0), (std::array<int, 3>{220, 30, 30}));    // heading arrow
  EXPECT_EQ(at(5.0, 6.0), (std::array<int, 3>{255, 255, 255}));  // outside
}

}  // namespace
}  // namespace bv::scenes

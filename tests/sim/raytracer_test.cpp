// The Embree wrapper: hits, normals, occlusion and batches against a known box.
#include "bv/sim/raytracer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "bv/core/rng.h"

namespace bv::sim {
namespace {

scenes::Material plain() {
  scenes::Material m;
  m.name = "plain";
  return m;
}

TEST(RayTracer, ClosestHitInShoebox) {
  const scenes::Scene room = scenes::makeShoebox(Vec3(3, 4, 5), plain());
  const EmbreeDevice device;
  const RayTracer tracer(device, room);
  TraceRay ray;
  ray.origin = Vec3f(1, 1, 1);
  ray.direction = Vec3f(1, 0, 0);
  TraceHit hit = tracer.closestHit(ray);
  ASSERT_TRUE(hit.hit());
  EXPECT_NEAR(hit.t, 2.0f, 1e-5f);
  ASSERT_LT(hit.triangle, room.triangleCount());
  EXPECT_NEAR(room.normal(hit.triangle).x(), -1.0, 1e-9);  // room normals point inwards
  EXPECT_NEAR(hit.geometricNormal.normalized().x(), -1.0f, 1e-6f);

  ray.tFar = 1.5f;
  EXPECT_FALSE(tracer.closestHit(ray).hit());
  EXPECT_FALSE(tracer.occluded(ray));
  ray.tFar = 2.5f;
  EXPECT_TRUE(tracer.occluded(ray));
  EXPECT_TRUE(tracer.segmentClear(Vec3(1, 1, 1), Vec3(2, 3, 4), 1e-4));
  EXPECT_FALSE(tracer.segmentClear(Vec3(1, 1, 1), Vec3(4, 1, 1), 1e-4));
}

// A batch gives exactly the single-ray answers, and the distance to an axis-aligned box from an
// interior point is the closed form; no ray leaks out of the closed room.
TEST(RayTracer, BatchMatchesClosedFormAndSingleRays) {
  const Vec3 size(3, 4, 5);
  const scenes::Scene room = scenes::makeShoebox(size, plain());
  const EmbreeDevice device;
  const RayTracer tracer(device, room);
  const Vec3 o(0.7, 2.9, 1.3);
  Rng rng = Rng::keyed(7, 1);
  std::vector<TraceRay> rays(1000);
  for (TraceRay& r : rays) {
    Vec3 d(rng.normal(), rng.normal(), rng.normal());
    r.origin = o.cast<float>();
    r.direction = d.normalized().cast<float>();
  }
  std::vector<TraceHit> hits(rays.size());
  tracer.closestHits(rays.data(), hits.data(), rays.size());
  for (std::size_t i = 0; i < rays.size(); ++i) {
    ASSERT_TRUE(hits[i].hit());
    const Vec3 d = rays[i].direction.cast<double>();
    double t = 1e9;
    for (int k = 0; k < 3; ++k) {
      if (d[k] > 0) t = std::min(t, (size[k] - o[k]) / d[k]);
      if (d[k] < 0) t = std::min(t, -o[k] / d[k]);
    }
    EXPECT_NEAR(hits[i].t, t, 1e-4 * t);
    const TraceHit single = tracer.closestHit(rays[i]);
    EXPECT_EQ(single.triangle, hits[i].triangle);
    EXPECT_EQ(single.t, hits[i].t);
  }
  std::vector<std::uint8_t> blocked(rays.size());
  tracer.occluded(rays.data(), blocked.data(), rays.size());
  for (auto b : blocked) EXPECT_EQ(b, 1);
}

TEST(RayTracer, MoveKeepsTheScene) {
  const scenes::Scene room = scenes::makeShoebox(Vec3(2, 2, 2), plain());
  const EmbreeDevice device;
  RayTracer a(device, room);
  RayTracer b(std::move(a));
  TraceRay ray;
  ray.origin = Vec3f(1, 1, 1);
  EXPECT_NEAR(b.closestHit(ray).t, 1.0f, 1e-5f);
}

// Nearest surface: inside a box it is the distance to the nearest wall (closed form), capped at
// the query radius; for one triangle, each Voronoi region (face, edge, vertex) by hand.
TEST(RayTracer, NearestSurfaceDistanceMatchesClosedForms) {
  const Vec3 size(3, 4, 5);
  const scenes::Scene room = scenes::makeShoebox(size, plain());
  const EmbreeDevice device;
  const RayTracer tracer(device, room);
  Rng rng(11);
  for (int i = 0; i < 200; ++i) {
    const Vec3 p(0.01 + 2.98 * rng.uniform(), 0.01 + 3.98 * rng.uniform(), 0.01 + 4.98 * rng.uniform());
    const double wall = std::min({p.x(), size.x() - p.x(), p.y(), size.y() - p.y(), p.z(), size.z() - p.z()});
    EXPECT_NEAR(tracer.nearestSurfaceDistance(p, 10.0), wall, 1e-9) << p.transpose();
    EXPECT_NEAR(tracer.nearestSurfaceDistance(p, 0.3), std::min(0.3, wall), 1e-9) << p.transpose();
  }

  scenes::Scene one;
  const std::uint16_t mat = one.addMaterial(plain());
  one.addTriangle(Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), mat, scenes::Label::Wall);
  const RayTracer single(device, one);
  EXPECT_NEAR(single.nearestSurfaceDistance(Vec3(0.2, 0.2, 0.5), 10), 0.5, 1e-12);         // face
  EXPECT_NEAR(single.nearestSurfaceDistance(Vec3(0.2, 0.2, -0.7), 10), 0.7, 1e-12);        // face, behind
  EXPECT_NEAR(single.nearestSurfaceDistance(Vec3(-1, -1, 0), 10), std::sqrt(2.0), 1e-12);  // vertex a
  EXPECT_NEAR(single.nearestSurfaceDistance(Vec3(2, 0, 1), 10), std::sqrt(2.0), 1e-12);    // vertex b
  EXPECT_NEAR(single.nearestSurfaceDistance(Vec3(0.5, -2, 0), 10), 2.0, 1e-12);            // edge ab
  EXPECT_NEAR(single.nearestSurfaceDistance(Vec3(-0.5, 0.3, 0), 10), 0.5, 1e-12);          // edge ac
  EXPECT_NEAR(single.nearestSurfaceDistance(Vec3(1, 1, 0), 10), std::sqrt(0.5), 1e-12);    // edge bc
  EXPECT_EQ(single.nearestSurfaceDistance(Vec3(5, 5, 5), 2.5), 2.5);                       // none within
}

}  // namespace
}  // namespace bv::sim

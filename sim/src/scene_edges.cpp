// The scene's diffracting edges: mesh edges where two faces meet at a convex angle, open to the
// air on the outside (no other surface lies along them).
#include <algorithm>
#include <array>
#include <cmath>

#include "propagation_detail.h"

namespace bv::sim::detail {
namespace {

// How far off the edge the air around it is probed, and at what angle from each face.
constexpr double kProbeMetres = 2e-3;
constexpr double kProbeAngle = 0.25;  // radians: 0.5 mm off the face at 2 mm

// Whether another surface runs along the edge's middle (a box on the floor, a desk against a wall,
// coplanar with a face or not): it closes the wedge, and the corner it makes is concave, the image
// sources' part. Two short segments in the air about the edge, from the bisector to just off each
// face (each within the exterior angle, so they cross neither face), meet such a surface.
bool closedByAnotherSurface(const RayTracer& tracer, const Wedge& w) {
  const Vec3 mid = w.point(0.5 * w.length);
  auto around = [&](double theta) {
    return Vec3(mid + kProbeMetres * (std::cos(theta) * w.face1 + std::sin(theta) * w.normal1));
  };
  const Vec3 bisector = around(0.5 * w.exteriorAngle);
  return !tracer.segmentClear(bisector, around(kProbeAngle), 1e-5) ||
         !tracer.segmentClear(bisector, around(w.exteriorAngle - kProbeAngle), 1e-5);
}

}  // namespace

std::vector<MeshSide> sortedSides(const scenes::Scene& scene) {
  std::vector<MeshSide> sides;
  sides.reserve(3 * scene.triangleCount());
  for (std::uint32_t t = 0; t < scene.triangleCount(); ++t)
    for (int k = 0; k < 3; ++k) {
      const scenes::Vertex& a = scene.vertices[scene.triangles[t][k]];
      const scenes::Vertex& b = scene.vertices[scene.triangles[t][(k + 1) % 3]];
      MeshSide::Point pa{a.x, a.y, a.z}, pb{b.x, b.y, b.z};
      if (pb < pa) std::swap(pa, pb);
      sides.push_back({pa, pb, t, k});
    }
  std::sort(sides.begin(), sides.end(), [](const MeshSide& x, const MeshSide& y) {
    return x.lo != y.lo ? x.lo < y.lo : x.hi != y.hi ? x.hi < y.hi : x.triangle < y.triangle;
  });
  return sides;
}

std::size_t sameEdgeRun(const std::vector<MeshSide>& sides, std::size_t i) {
  std::size_t j = i + 1;
  while (j < sides.size() && sides[j].lo == sides[i].lo && sides[j].hi == sides[i].hi) ++j;
  return j;
}

std::vector<Wedge> findWedges(const scenes::Scene& scene, const RayTracer& tracer,
                              const std::vector<std::uint32_t>& planeOf) {
  const std::vector<MeshSide> sides = sortedSides(scene);
  const double minTurn = kMinEdgeTurnDegrees * kPi / 180.0;
  std::vector<Wedge> wedges;
  for (std::size_t i = 0; i < sides.size();) {
    const std::size_t j = sameEdgeRun(sides, i);
    const std::size_t count = j - i;
    const MeshSide* uses = &sides[i];
    i = j;
    if (count != 2) continue;  // an open or a non-manifold edge
    const std::uint32_t t1 = uses[0].triangle, t2 = uses[1].triangle;
    if (planeOf[t1] == planeOf[t2]) continue;  // inside one flat face
    const auto& tri1 = scene.triangles[t1];
    const Vec3 a = scene.vertex(tri1[uses[0].corner]), b = scene.vertex(tri1[(uses[0].corner + 1) % 3]);
    const Vec3 third1 = scene.vertex(tri1[(uses[0].corner + 2) % 3]);
    const auto& tri2 = scene.triangles[t2];
    const Vec3 third2 = scene.vertex(tri2[(uses[1].corner + 2) % 3]);
    // A consistently oriented surface runs the shared edge in opposite directions.
    if ((scene.vertex(tri2[uses[1].corner]) - b).norm() > 1e-6) continue;
    Wedge w;
    w.start = a;
    w.length = (b - a).norm();
    if (!(w.length > kMinEdgeLength)) continue;
    w.direction = (b - a) / w.length;
    auto across = [&](const Vec3& p) {
      const Vec3 d = p - a;
      return Vec3(d - d.dot(w.direction) * w.direction);
    };
    const Vec3 u1 = across(third1), u2 = across(third2);
    if (!(u1.norm() > 1e-9 && u2.norm() > 1e-9)) continue;
    w.face1 = u1.normalized();
    w.normal1 = scene.normal(t1);
    double angle = std::atan2(u2.dot(w.normal1), u2.dot(w.face1));
    if (angle < 0) angle += 2.0 * kPi;
    if (!(angle > kPi + minTurn)) continue;  // flat, nearly flat or concave: the image sources' part
    w.exteriorAngle = angle;
    if (!closedByAnotherSurface(tracer, w)) wedges.push_back(w);
  }
  return wedges;
}

}  // namespace bv::sim::detail

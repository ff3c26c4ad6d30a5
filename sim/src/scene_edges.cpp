// The scene's diffracting edges: mesh edges where two faces meet at a convex angle, open to the
// air on the outside (no other surface lies along them).
#include <algorithm>
#include <array>
#include <cmath>
#include <map>

#include "propagation_detail.h"

namespace bv::sim::detail {
namespace {

// Whether `p` lies on a triangle of `plane` other than `t1` and `t2` (within `tol` metres of the
// plane and inside the triangle by the same margin).
bool onPlaneTriangles(const scenes::Scene& scene, const AcousticScene::Plane& plane, const Vec3& p, double tol,
                      std::uint32_t t1, std::uint32_t t2) {
  if (std::abs(plane.normal.dot(p) - plane.offset) > tol) return false;
  for (std::uint32_t t : plane.triangles) {
    if (t == t1 || t == t2) continue;
    const auto& tri = scene.triangles[t];
    const Vec3 a = scene.vertex(tri[0]), b = scene.vertex(tri[1]), c = scene.vertex(tri[2]);
    bool inside = true;
    for (int k = 0; k < 3 && inside; ++k) {
      const Vec3& u = k == 0 ? a : k == 1 ? b : c;
      const Vec3& v = k == 0 ? b : k == 1 ? c : a;
      const Vec3 side = (v - u).cross(plane.normal);  // perpendicular to the side, in the plane
      const double len = side.norm();
      if (len == 0) {
        inside = false;
        break;
      }
      const Vec3& other = k == 0 ? c : k == 1 ? a : b;
      const double sign = side.dot(other - u) >= 0 ? 1.0 : -1.0;  // the triangle's inner side
      inside = sign * side.dot(p - u) / len >= -tol;
    }
    if (inside) return true;
  }
  return false;
}

}  // namespace

std::vector<Wedge> findWedges(const scenes::Scene& scene, const std::vector<AcousticScene::Plane>& planes,
                              const std::vector<std::uint32_t>& planeOf) {
  using Point = std::array<float, 3>;
  struct Use {
    std::uint32_t triangle;
    int corner;  // the edge runs from corner to corner + 1 of the triangle
  };
  std::map<std::pair<Point, Point>, std::vector<Use>> edges;
  for (std::uint32_t t = 0; t < scene.triangleCount(); ++t)
    for (int k = 0; k < 3; ++k) {
      const scenes::Vertex& a = scene.vertices[scene.triangles[t][k]];
      const scenes::Vertex& b = scene.vertices[scene.triangles[t][(k + 1) % 3]];
      Point pa{a.x, a.y, a.z}, pb{b.x, b.y, b.z};
      if (pb < pa) std::swap(pa, pb);
      edges[{pa, pb}].push_back({t, k});
    }
  const double minTurn = kMinEdgeTurnDegrees * kPi / 180.0;
  std::vector<Wedge> wedges;
  for (const auto& [key, uses] : edges) {
    if (uses.size() != 2) continue;  // an open or a non-manifold edge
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
    // Another surface along the edge (a box on the floor, a desk against a wall; coplanar with a
    // face or not) closes the wedge: the corner it makes is concave and its sound the image sources'.
    const Vec3 mid = a + 0.5 * w.length * w.direction;
    bool touched = false;
    for (std::size_t p = 0; p < planes.size() && !touched; ++p)
      touched = onPlaneTriangles(scene, planes[p], mid, kEdgeContactMetres, t1, t2);
    if (!touched) wedges.push_back(w);
  }
  return wedges;
}

}  // namespace bv::sim::detail

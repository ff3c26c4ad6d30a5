#pragma once
// Geometric queries on a Scene that the scenes module needs itself (floor finding, pose
// clearance, closure checks, previews), on a small median-split BVH over the triangles. This is
// deliberately independent of the Embree tracer in sim/ (scenes depends only on core); it is exact
// (double precision, Moeller-Trumbore) rather than fast, and fine for thousands of queries.
#include <cstdint>
#include <optional>
#include <vector>

#include "bv/scenes/scene.h"

namespace bv::scenes {

struct RayHit {
  double t = 0.0;  // distance along the (unit) direction, metres
  std::uint32_t triangle = 0;
  bool frontFace = false;  // the ray met the side the triangle's normal points to
};

class SceneQuery {
 public:
  // Keeps a reference to `scene`: the caller keeps it alive and unchanged while the query is used.
  explicit SceneQuery(const Scene& scene);

  // Closest hit with t in (tMin, tMax] along unit direction `dir`, either face.
  std::optional<RayHit> closestHit(const Vec3& origin, const Vec3& dir, double tMin = 1e-9,
                                   double tMax = std::numeric_limits<double>::infinity()) const;
  // True when any triangle comes closer than `radiusM` (horizontally) to the vertical axis through
  // (x, y) somewhere between heights z0 < z1, i.e. intersects that vertical cylinder.
  bool cylinderBlocked(const Vec2& xy, double z0, double z1, double radiusM) const;
  // All hits along a vertical line through (x, y), sorted by height, highest first.
  std::vector<RayHit> verticalHits(const Vec2& xy) const;

  const Scene& scene() const { return scene_; }
  const Bounds3& bounds() const { return bounds_; }

 private:
  struct Node {
    Bounds3 box;
    std::uint32_t first = 0;  // leaf: first index into order_; inner: index of the right child
    std::uint32_t count = 0;  // leaf: number of triangles; 0 for inner nodes (left child = this + 1)
  };
  std::uint32_t build(std::uint32_t begin, std::uint32_t end, std::vector<Vec3>& centroids,
                      std::vector<Bounds3>& boxes);

  const Scene& scene_;
  Bounds3 bounds_;
  std::vector<Node> nodes_;
  std::vector<std::uint32_t> order_;  // triangle indices, leaf ranges
};

// Distance from the point (x, y) to the part of triangle (a, b, c) between heights z0 and z1,
// projected onto the xy plane (0 when the point lies inside the projection); +inf when the
// triangle does not reach into the slab.
double slabDistance2D(const Vec3& a, const Vec3& b, const Vec3& c, const Vec2& xy, double z0, double z1);

}  // namespace bv::scenes

#include "bv/scenes/query.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "bv/core/check.h"

namespace bv::scenes {
namespace {

constexpr std::uint32_t kLeafSize = 4;

bool rayBox(const Bounds3& b, const Vec3& o, const Vec3& invDir, double tMin, double tMax) {
  for (int k = 0; k < 3; ++k) {
    double t0 = (b.lo[k] - o[k]) * invDir[k];
    double t1 = (b.hi[k] - o[k]) * invDir[k];
    if (std::isnan(t0) || std::isnan(t1)) {  // 0 * inf: origin on the slab plane, parallel ray
      if (o[k] < b.lo[k] || o[k] > b.hi[k]) return false;
      continue;
    }
    if (t0 > t1) std::swap(t0, t1);
    tMin = std::max(tMin, t0);
    tMax = std::min(tMax, t1);
    if (tMin > tMax) return false;
  }
  return true;
}

// Moeller-Trumbore in double precision; returns t or -1.
double rayTriangle(const Vec3& o, const Vec3& d, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 e1 = b - a, e2 = c - a;
  const Vec3 p = d.cross(e2);
  const double det = e1.dot(p);
  if (std::abs(det) < 1e-18) return -1.0;
  const double inv = 1.0 / det;
  const Vec3 s = o - a;
  const double u = s.dot(p) * inv;
  if (u < 0.0 || u > 1.0) return -1.0;
  const Vec3 q = s.cross(e1);
  const double v = d.dot(q) * inv;
  if (v < 0.0 || u + v > 1.0) return -1.0;
  return e2.dot(q) * inv;
}

double pointSegment2D(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

}  // namespace

double slabDistance2D(const Vec3& a, const Vec3& b, const Vec3& c, const Vec2& xy, double z0, double z1) {
  // Sutherland-Hodgman against z >= z0 and z <= z1.
  std::array<Vec3, 8> poly{a, b, c}, next{};
  std::size_t n = 3;
  for (int side = 0; side < 2; ++side) {
    std::size_t m = 0;
    auto inside = [&](const Vec3& p) { return side == 0 ? p.z() >= z0 : p.z() <= z1; };
    const double plane = side == 0 ? z0 : z1;
    for (std::size_t i = 0; i < n; ++i) {
      const Vec3& p = poly[i];
      const Vec3& q = poly[(i + 1) % n];
      const bool pin = inside(p), qin = inside(q);
      if (pin) next[m++] = p;
      if (pin != qin) {
        const double t = (plane - p.z()) / (q.z() - p.z());
        next[m++] = p + t * (q - p);
      }
    }
    poly = next;
    n = m;
    if (n == 0) return std::numeric_limits<double>::infinity();
  }
  // Inside test by winding (the projection may be degenerate for vertical triangles: then only
  // the edge distances count, which is exact for a segment).
  bool inside = false;
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    const Vec2 pi(poly[i].x(), poly[i].y()), pj(poly[j].x(), poly[j].y());
    if ((pi.y() > xy.y()) != (pj.y() > xy.y()) &&
        xy.x() < (pj.x() - pi.x()) * (xy.y() - pi.y()) / (pj.y() - pi.y()) + pi.x())
      inside = !inside;
    best = std::min(best, pointSegment2D(xy, pi, pj));
  }
  return inside ? 0.0 : best;
}

SceneQuery::SceneQuery(const Scene& scene) : scene_(scene), bounds_(scene.bounds()) {
  const auto n = static_cast<std::uint32_t>(scene.triangleCount());
  order_.resize(n);
  std::vector<Vec3> centroids(n);
  std::vector<Bounds3> boxes(n);
  for (std::uint32_t t = 0; t < n; ++t) {
    order_[t] = t;
    Bounds3 b;
    for (std::uint32_t v : scene.triangles[t]) b.extend(scene.vertex(v));
    boxes[t] = b;
    centroids[t] = b.centre();
  }
  nodes_.reserve(2 * (n / kLeafSize + 1));
  if (n > 0) build(0, n, centroids, boxes);
}

std::uint32_t SceneQuery::build(std::uint32_t begin, std::uint32_t end, std::vector<Vec3>& centroids,
                                std::vector<Bounds3>& boxes) {
  const auto index = static_cast<std::uint32_t>(nodes_.size());
  nodes_.emplace_back();
  Bounds3 box, cbox;
  for (std::uint32_t i = begin; i < end; ++i) {
    box.extend(boxes[order_[i]]);
    cbox.extend(centroids[order_[i]]);
  }
  nodes_[index].box = box;
  if (end - begin <= kLeafSize) {
    nodes_[index].first = begin;
    nodes_[index].count = end - begin;
    return index;
  }
  int axis = 0;
  const Vec3 e = cbox.extent();
  if (e.y() > e[axis]) axis = 1;
  if (e.z() > e[axis]) axis = 2;
  const std::uint32_t mid = begin + (end - begin) / 2;
  std::nth_element(
      order_.begin() + begin, order_.begin() + mid, order_.begin() + end, [&](std::uint32_t a, std::uint32_t b) {
        return centroids[a][axis] < centroids[b][axis] || (centroids[a][axis] == centroids[b][axis] && a < b);
      });
  build(begin, mid, centroids, boxes);
  const std::uint32_t right = build(mid, end, centroids, boxes);
  nodes_[index].first = right;
  nodes_[index].count = 0;
  return index;
}

std::optional<RayHit> SceneQuery::closestHit(const Vec3& origin, const Vec3& dir, double tMin, double tMax) const {
  if (nodes_.empty()) return std::nullopt;
  const Vec3 invDir(1.0 / dir.x(), 1.0 / dir.y(), 1.0 / dir.z());
  std::optional<RayHit> best;
  std::uint32_t stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    if (!rayBox(node.box, origin, invDir, tMin, best ? best->t : tMax)) continue;
    if (node.count == 0) {
      BV_CHECK_LT(top + 2, 128);
      const auto self = static_cast<std::uint32_t>(&node - nodes_.data());
      stack[top++] = node.first;
      stack[top++] = self + 1;
      continue;
    }
    for (std::uint32_t i = node.first; i < node.first + node.count; ++i) {
      const std::uint32_t t = order_[i];
      const Triangle& tri = scene_.triangles[t];
      const Vec3 a = scene_.vertex(tri[0]), b = scene_.vertex(tri[1]), c = scene_.vertex(tri[2]);
      const double h = rayTriangle(origin, dir, a, b, c);
      if (h > tMin && h <= (best ? best->t : tMax)) {
        const bool front = (b - a).cross(c - a).dot(dir) < 0.0;
        if (!best || h < best->t || (h == best->t && t < best->triangle)) best = RayHit{h, t, front};
      }
    }
  }
  return best;
}

std::vector<RayHit> SceneQuery::verticalHits(const Vec2& xy) const {
  std::vector<RayHit> hits;
  if (bounds_.empty()) return hits;
  const Vec3 origin(xy.x(), xy.y(), bounds_.hi.z() + 1.0);
  const Vec3 down(0, 0, -1);
  // One pass over all leaves whose box contains the vertical line: simpler than repeated
  // closest-hit queries and exact for coincident surfaces.
  std::uint32_t stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    if (xy.x() < node.box.lo.x() || xy.x() > node.box.hi.x() || xy.y() < node.box.lo.y() || xy.y() > node.box.hi.y())
      continue;
    if (node.count == 0) {
      const auto self = static_cast<std::uint32_t>(&node - nodes_.data());
      stack[top++] = node.first;
      stack[top++] = self + 1;
      continue;
    }
    for (std::uint32_t i = node.first; i < node.first + node.count; ++i) {
      const std::uint32_t t = order_[i];
      const Triangle& tri = scene_.triangles[t];
      const Vec3 a = scene_.vertex(tri[0]), b = scene_.vertex(tri[1]), c = scene_.vertex(tri[2]);
      const double h = rayTriangle(origin, down, a, b, c);
      if (h > 0) hits.push_back({h, t, (b - a).cross(c - a).z() > 0.0});
    }
  }
  std::sort(hits.begin(), hits.end(),
            [](const RayHit& a, const RayHit& b) { return a.t < b.t || (a.t == b.t && a.triangle < b.triangle); });
  return hits;
}

bool SceneQuery::cylinderBlocked(const Vec2& xy, double z0, double z1, double radiusM) const {
  if (nodes_.empty()) return false;
  Bounds3 q;
  q.lo = Vec3(xy.x() - radiusM, xy.y() - radiusM, z0);
  q.hi = Vec3(xy.x() + radiusM, xy.y() + radiusM, z1);
  std::uint32_t stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    if ((node.box.hi.array() < q.lo.array()).any() || (node.box.lo.array() > q.hi.array()).any()) continue;
    if (node.count == 0) {
      const auto self = static_cast<std::uint32_t>(&node - nodes_.data());
      stack[top++] = node.first;
      stack[top++] = self + 1;
      continue;
    }
    for (std::uint32_t i = node.first; i < node.first + node.count; ++i) {
      const Triangle& tri = scene_.triangles[order_[i]];
      if (slabDistance2D(scene_.vertex(tri[0]), scene_.vertex(tri[1]), scene_.vertex(tri[2]), xy, z0, z1) < radiusM)
        return true;
    }
  }
  return false;
}

}  // namespace bv::scenes

// The direction search of HrirSet: the convex hull of the measured directions (their spherical
// Delaunay triangulation), or a circle when all directions lie in one plane; nearest() and
// weights() over it.
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <utility>
#include <vector>

#include "hrir_set_detail.h"

namespace bv::hrtf {

using detail::Face;

namespace {

Face makeFace(const std::vector<Vec3>& p, int a, int b, int c) {
  Face f;
  f.v = {a, b, c};
  f.normal = (p[b] - p[a]).cross(p[c] - p[a]);
  const double n = f.normal.norm();
  if (n > 0.0) f.normal /= n;
  f.offset = f.normal.dot(p[a]);
  return f;
}

}  // namespace

int HrirSet::Impl::nearest(const Vec3& q) const {
  int best = 0;
  double bestDot = -2.0;
  for (int m = 0; m < static_cast<int>(directions.size()); ++m) {
    const double d = directions[m].dot(q);
    if (d > bestDot) {
      bestDot = d;
      best = m;
    }
  }
  return best;
}

void HrirSet::Impl::buildSearch() {
  // Distinct directions only (sets with several radii repeat directions); the first one stands.
  std::vector<int> unique;
  for (int m = 0; m < static_cast<int>(directions.size()); ++m) {
    bool dup = false;
    for (int u : unique)
      if (directions[u].dot(directions[m]) > 1.0 - 1e-12) {
        dup = true;
        break;
      }
    if (!dup) unique.push_back(m);
  }
  mode = Mode::Nearest;
  if (unique.size() < 3) return;
  const auto& p = directions;
  const int i0 = unique[0];
  int i1 = -1;
  double best = 1e-9;
  for (int u : unique)
    if ((p[u] - p[i0]).norm() > best) best = (p[u] - p[i0]).norm(), i1 = u;
  if (i1 < 0) return;
  int i2 = -1;
  best = 1e-9;
  const Vec3 axis = (p[i1] - p[i0]).normalized();
  for (int u : unique) {
    const double d = (p[u] - p[i0]).cross(axis).norm();
    if (d > best) best = d, i2 = u;
  }
  if (i2 < 0) return;
  int i3 = -1;
  best = 1e-9;
  const Vec3 n = (p[i1] - p[i0]).cross(p[i2] - p[i0]).normalized();
  for (int u : unique) {
    const double d = std::abs(n.dot(p[u] - p[i0]));
    if (d > best) best = d, i3 = u;
  }
  if (i3 < 0) {
    buildCircle(unique, i0, i1, i2);
  } else {
    buildHull(unique, i0, i1, i2, i3);
  }
}

void HrirSet::Impl::buildCircle(const std::vector<int>& unique, int i0, int i1, int i2) {
  const auto& p = directions;
  mode = Mode::Circle;
  circleNormal = (p[i1] - p[i0]).cross(p[i2] - p[i0]).normalized();
  // Centre of the circle the points lie on: their plane's closest point to the origin.
  const Vec3 centre = circleNormal.dot(p[i0]) * circleNormal;
  circleU = (p[i0] - centre).normalized();
  circleV = circleNormal.cross(circleU);
  circleAngles.clear();
  for (int u : unique) {
    const Vec3 r = p[u] - centre;
    circleAngles.emplace_back(std::atan2(r.dot(circleV), r.dot(circleU)), u);
  }
  std::sort(circleAngles.begin(), circleAngles.end());
}

void HrirSet::Impl::buildHull(const std::vector<int>& unique, int i0, int i1, int i2, int i3) {
  const auto& p = directions;
  mode = Mode::Hull;
  constexpr double kEps = 1e-10;
  faces.clear();
  const Vec3 inside = 0.25 * (p[i0] + p[i1] + p[i2] + p[i3]);
  auto addOriented = [&](int a, int b, int c) {
    Face f = makeFace(p, a, b, c);
    if (f.normal.dot(inside) - f.offset > 0.0) f = makeFace(p, a, c, b);
    faces.push_back(f);
  };
  addOriented(i0, i1, i2);
  addOriented(i0, i1, i3);
  addOriented(i0, i2, i3);
  addOriented(i1, i2, i3);
  for (int u : unique) {
    if (u == i0 || u == i1 || u == i2 || u == i3) continue;
    std::map<std::pair<int, int>, int> edges;  // directed edges of visible faces
    bool anyVisible = false;
    for (auto& f : faces) {
      if (!f.alive || f.normal.dot(p[u]) - f.offset <= kEps) continue;
      f.alive = false;
      anyVisible = true;
      for (int k = 0; k < 3; ++k) edges[{f.v[k], f.v[(k + 1) % 3]}] = 1;
    }
    if (!anyVisible) continue;  // inside the hull: not a vertex (cannot happen for distinct unit vectors)
    for (const auto& e : edges) {
      if (edges.count({e.first.second, e.first.first})) continue;  // interior edge of the visible region
      faces.push_back(makeFace(p, e.first.first, e.first.second, u));
    }
  }
  faces.erase(std::remove_if(faces.begin(), faces.end(), [](const Face& f) { return !f.alive; }), faces.end());
  facesOfVertex.assign(p.size(), {});
  for (int f = 0; f < static_cast<int>(faces.size()); ++f)
    for (int v : faces[f].v) facesOfVertex[v].push_back(f);
}

DirectionWeights HrirSet::Impl::weights(const Vec3& qIn) const {
  const Vec3 q = qIn.normalized();
  DirectionWeights w;
  const int nearestIndex = nearest(q);
  w.index = {nearestIndex, nearestIndex, nearestIndex};
  w.weight = {1.0, 0.0, 0.0};
  w.count = 1;
  if (mode == Mode::Nearest) return w;
  if (mode == Mode::Circle) {
    const double proj = q.dot(circleU) * q.dot(circleU) + q.dot(circleV) * q.dot(circleV);
    if (proj < 1e-18) return w;
    const double a = std::atan2(q.dot(circleV), q.dot(circleU));
    const std::size_t n = circleAngles.size();
    std::size_t hi =
        std::upper_bound(circleAngles.begin(), circleAngles.end(), std::make_pair(a, 1 << 30)) - circleAngles.begin();
    const std::size_t lo = (hi + n - 1) % n;
    hi %= n;
    double span = circleAngles[hi].first - circleAngles[lo].first;
    double off = a - circleAngles[lo].first;
    if (span <= 0.0) span += 2.0 * kPi;
    if (off < 0.0) off += 2.0 * kPi;
    const double t = std::clamp(off / span, 0.0, 1.0);
    w.index = {circleAngles[lo].second, circleAngles[hi].second, circleAngles[hi].second};
    w.weight = {1.0 - t, t, 0.0};
    w.count = 2;
    return w;
  }
  // Barycentric coordinates of the ray q in a face: q = a v0 + b v1 + c v2.
  auto bary = [&](const Face& f, std::array<double, 3>& out) {
    const Vec3& a = directions[f.v[0]];
    const Vec3& b = directions[f.v[1]];
    const Vec3& c = directions[f.v[2]];
    const double det = a.dot(b.cross(c));
    if (!(det > 0.0)) return -1e300;
    out = {q.dot(b.cross(c)) / det, q.dot(c.cross(a)) / det, q.dot(a.cross(b)) / det};
    return std::min({out[0], out[1], out[2]});
  };
  constexpr double kInside = -1e-12;
  int bestFace = -1;
  double bestMin = -1e300;
  std::array<double, 3> bestB{};
  auto consider = [&](int fi) {
    std::array<double, 3> b{};
    const double mn = bary(faces[fi], b);
    if (mn > bestMin) bestMin = mn, bestFace = fi, bestB = b;
  };
  for (int fi : facesOfVertex[nearestIndex]) consider(fi);
  if (bestMin < kInside)
    for (int fi = 0; fi < static_cast<int>(faces.size()); ++fi) consider(fi);
  if (bestFace < 0) return w;
  // Outside every facet's cone (directions far from a partial-sphere set): clamp to the closest.
  double sum = 0.0;
  for (double& b : bestB) {
    b = std::max(b, 0.0);
    sum += b;
  }
  if (!(sum > 0.0)) return w;
  w.count = 0;
  for (int k = 0; k < 3; ++k) {
    const double wk = bestB[k] / sum;
    if (wk <= 1e-12) continue;
    w.index[w.count] = faces[bestFace].v[k];
    w.weight[w.count] = wk;
    ++w.count;
  }
  for (int k = w.count; k < 3; ++k) w.index[k] = w.index[0], w.weight[k] = 0.0;
  return w;
}

}  // namespace bv::hrtf

// The direction search of HrirSet: the convex hull of the measured directions (their spherical
// Delaunay triangulation, built by Qhull) with any polar gap closed, or a circle when all
// directions lie in one plane; nearest() and weights() over it.
extern "C" {
#include <libqhull_r/qhull_ra.h>
}

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <string>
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
  for (int m = 0; m < measured; ++m) {
    const double d = directions[m].dot(q);
    if (d > bestDot) {
      bestDot = d;
      best = m;
    }
  }
  return best;
}

void HrirSet::Impl::buildSearch() {
  measured = static_cast<int>(directions.size());
  // Distinct directions only (sets with several radii repeat directions); the first one stands.
  std::vector<int> unique;
  for (int m = 0; m < measured; ++m) {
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
    completePoles(unique);
    buildHull(unique);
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

void HrirSet::Impl::buildHull(const std::vector<int>& unique) {
  const auto& p = directions;
  mode = Mode::Hull;
  std::vector<coordT> coords;
  coords.reserve(3 * unique.size());
  for (int u : unique) coords.insert(coords.end(), {p[u].x(), p[u].y(), p[u].z()});
  // Qhull reports through a FILE*: its messages are kept in memory for the error below. Its state
  // and the stream are released however this function leaves.
  struct QhullRun {
    char* messages = nullptr;
    std::size_t messagesSize = 0;
    std::FILE* err = nullptr;
    qhT storage;
    qhT* qh = &storage;
    bool started = false;
    ~QhullRun() {
      if (started) {
        qh_freeqhull(qh, !qh_ALL);
        int currentLong = 0, totalLong = 0;
        qh_memfreeshort(qh, &currentLong, &totalLong);
      }
      if (err) std::fclose(err);
      std::free(messages);
    }
    std::string text() {
      std::fflush(err);
      return messages ? std::string(messages, messagesSize) : std::string();
    }
  } run;
  run.err = open_memstream(&run.messages, &run.messagesSize);
  if (!run.err) throw std::bad_alloc();
  qhT* qh = run.qh;
  qh_zero(qh, run.err);
  run.started = true;
  // Qt: facets triangulated (the coplanar quads of a measurement grid become two triangles).
  char options[] = "qhull Qt";
  const int exitCode =
      qh_new_qhull(qh, 3, static_cast<int>(unique.size()), coords.data(), False, options, nullptr, run.err);
  faces.clear();
  if (exitCode == 0) {
    facetT* facet;
    FORALLfacets {
      std::array<int, 3> v{};
      int k = 0;
      vertexT *vertex, **vertexp;
      FOREACHvertex_(facet->vertices) if (k < 3) v[k++] = unique[qh_pointid(qh, vertex->point)];
      if (k != 3) continue;
      // Qhull's vertex order is its own: orient the face outwards by Qhull's normal, then start it
      // at its smallest index, so the HRIRs are summed in an order of the data, not of the hull.
      Face f = makeFace(p, v[0], v[1], v[2]);
      if (!(f.normal.squaredNorm() > 0.5)) continue;  // a zero-area triangle of the triangulation
      if (f.normal.dot(Vec3(facet->normal[0], facet->normal[1], facet->normal[2])) < 0.0) std::swap(v[1], v[2]);
      std::rotate(v.begin(), std::min_element(v.begin(), v.end()), v.end());
      faces.push_back(makeFace(p, v[0], v[1], v[2]));
    }
  }
  if (exitCode != 0)
    detail::fail(source, "SourcePosition", "Qhull could not build the hull of the measured directions: " + run.text());
  facesOfVertex.assign(p.size(), {});
  for (int f = 0; f < static_cast<int>(faces.size()); ++f)
    for (int v : faces[f].v) facesOfVertex[v].push_back(f);
}

// Sets without a measurement at a pole (MIT KEMAR has none below -40 degrees) leave a gap that a
// hull would close with one flat polygon over the lowest ring, triangulated as the hull builder
// chooses (a fan from one ring direction, which then gets half the weight of every direction
// below, front and back blended straight down). The gap is closed instead by a direction at the
// pole whose aligned HRIR and onset are the mean of the ring's: its triangles are the fan from the
// pole, the same whatever builds the hull, and a direction below the ring blends its two azimuth
// neighbours with the pole by its barycentric weights (at the pole, the ring's mean).
void HrirSet::Impl::completePoles(std::vector<int>& unique) {
  constexpr double kRing = 1e-9;  // z tolerance of a ring: SOFA stores elevations in degrees
  double zMin = 2.0, zMax = -2.0;
  for (int u : unique) zMin = std::min(zMin, directions[u].z()), zMax = std::max(zMax, directions[u].z());
  for (const double z : {zMin, zMax}) {
    if (std::abs(z) > 1.0 - kRing) continue;  // a measurement at the pole
    std::vector<int> ring;
    for (int u : unique)
      if (std::abs(directions[u].z() - z) < kRing) ring.push_back(u);
    if (ring.size() < 3) continue;  // not a ring: the hull's own facet stands
    // Only a ring around the pole closes a gap there: no gap of half a turn between its azimuths
    // (an arc, as a frontal set's lowest row, leaves the hull's own facets standing).
    std::vector<double> azimuths;
    for (int u : ring) azimuths.push_back(std::atan2(directions[u].y(), directions[u].x()));
    std::sort(azimuths.begin(), azimuths.end());
    double widestGap = 0.0, previous = azimuths[ring.size() - 1] - 2.0 * kPi;  // from the last, around
    for (const double a : azimuths) widestGap = std::max(widestGap, a - previous), previous = a;
    if (widestGap >= kPi - 1e-9) continue;
    const int pole = static_cast<int>(directions.size());
    directions.push_back(Vec3(0.0, 0.0, z < 0.0 ? -1.0 : 1.0));
    alignedSamples.resize(alignedSamples.size() + 2 * std::size_t(length), 0.0f);
    delays.resize(delays.size() + 2, 0.0);
    for (int ear = 0; ear < kEarCount; ++ear) {
      float* out = alignedSamples.data() + (std::size_t(pole) * 2 + ear) * length;
      double delay = 0.0;
      for (int u : ring) {
        const float* a = alignedPtr(u, ear);
        for (int n = 0; n < length; ++n) out[n] += a[n];
        delay += delays[std::size_t(u) * 2 + ear];
      }
      const float scale = 1.0f / static_cast<float>(ring.size());
      for (int n = 0; n < length; ++n) out[n] *= scale;
      delays[std::size_t(pole) * 2 + ear] = delay / static_cast<double>(ring.size());
    }
    unique.push_back(pole);
  }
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

// AcousticScene: the scene's reflecting planes, and the convex room's fast closest-hit path.
#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <unordered_map>

#include "bv/core/error.h"

#include "propagation_detail.h"

namespace bv::sim {
namespace {

using detail::kBaryEps;
using detail::kSurfaceEps;

Vec3 canonicalSign(const Vec3& n) {
  for (int i = 0; i < 3; ++i)
    if (std::abs(n[i]) > 1e-12) return n[i] > 0 ? n : Vec3(-n);
  return n;
}

// Whether every edge of the mesh, by its ends' positions, is shared by exactly two triangles: a
// closed surface without holes, T-junctions or dangling faces.
bool closedMesh(const scenes::Scene& scene) {
  const std::vector<detail::MeshSide> sides = detail::sortedSides(scene);
  for (std::size_t i = 0; i < sides.size();) {
    const std::size_t j = detail::sameEdgeRun(sides, i);
    if (j - i != 2) return false;
    i = j;
  }
  return true;
}

// Sound through partitions is not modelled: a material that would pass some is refused, never
// rendered as if opaque (the sidecar and material readers refuse it first, naming their file).
void refuseTransmission(const scenes::Scene& scene) {
  for (const scenes::Material& m : scene.materials)
    for (int b = 0; b < scenes::kNumBands; ++b)
      if (m.transmission[b] != 0.0f)
        throw InputError("material '" + m.name + "' transmits " + std::to_string(m.transmission[b]) +
                             " of the energy in band " + std::to_string(b) +
                             ": the renderer does not model transmission through surfaces",
                         {scene.name, "materials." + m.name + ".transmission", "0 in every band (an opaque surface)"});
}

// Coplanar triangles share one plane: quantised (normal, offset) cells, matched with a tolerance
// across neighbouring cells so rounding at a cell border cannot split a wall.
void groupIntoPlanes(const scenes::Scene& scene, std::vector<AcousticScene::Plane>& planes,
                     std::vector<std::uint32_t>& planeOf) {
  constexpr double kNormalTol = 1e-5, kOffsetTol = 1e-5;  // unit normal components; metres
  constexpr double kCell = 1e-3;
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> cells;
  auto cellKey = [](const std::array<long long, 4>& q) {
    std::uint64_t h = 0x9e3779b97f4a7c15ull;
    for (long long v : q) h = (h ^ static_cast<std::uint64_t>(v)) * 0x100000001b3ull;
    return h;
  };
  planeOf.resize(scene.triangleCount());
  for (std::size_t t = 0; t < scene.triangleCount(); ++t) {
    const Vec3 n = canonicalSign(scene.normal(t));
    const double d = n.dot(scene.vertex(scene.triangles[t][0]));
    std::array<long long, 4> q = {std::llround(n.x() / kCell), std::llround(n.y() / kCell), std::llround(n.z() / kCell),
                                  std::llround(d / kCell)};
    std::uint32_t found = 0xffffffffu;
    for (int i = 0; i < 81 && found == 0xffffffffu; ++i) {
      std::array<long long, 4> nq = q;
      int c = i;
      for (int k = 0; k < 4; ++k, c /= 3) nq[k] += c % 3 - 1;
      auto it = cells.find(cellKey(nq));
      if (it == cells.end()) continue;
      for (std::uint32_t p : it->second) {
        const AcousticScene::Plane& pl = planes[p];
        if ((pl.normal - n).cwiseAbs().maxCoeff() < kNormalTol && std::abs(pl.offset - d) < kOffsetTol) {
          found = p;
          break;
        }
      }
    }
    if (found == 0xffffffffu) {
      found = static_cast<std::uint32_t>(planes.size());
      planes.push_back({n, d, {}});
      cells[cellKey(q)].push_back(found);
    }
    planes[found].triangles.push_back(static_cast<std::uint32_t>(t));
    planeOf[t] = found;
  }
}

// Convex: every vertex on one side of every plane (stops at the first plane that is not); the
// side the room lies on per plane, +1 / -1.
bool convexSides(const scenes::Scene& scene, const std::vector<AcousticScene::Plane>& planes,
                 std::vector<double>& innerSign) {
  constexpr double kConvexTol = 1e-6;                    // metres
  bool convex = !planes.empty() && planes.size() <= 64;  // the fast path scans every plane per ray
  innerSign.assign(planes.size(), 0.0);
  for (std::size_t p = 0; convex && p < planes.size(); ++p) {
    double lo = 0, hi = 0;
    for (const scenes::Vertex& v : scene.vertices) {
      const double d = planes[p].normal.dot(Vec3(v.x, v.y, v.z)) - planes[p].offset;
      lo = std::min(lo, d);
      hi = std::max(hi, d);
    }
    if (lo < -kConvexTol && hi > kConvexTol) convex = false;
    innerSign[p] = hi > kConvexTol ? 1.0 : -1.0;
    if (hi <= kConvexTol && lo >= -kConvexTol) convex = false;  // a flat scene: no inside
  }
  return convex;
}

}  // namespace

AcousticScene::AcousticScene(const EmbreeDevice& device, const scenes::Scene& scene) : tracer_(device, scene) {
  refuseTransmission(scene);
  groupIntoPlanes(scene, planes_, planeOfTriangle_);
  wedges_ = detail::findWedges(scene, tracer_, planeOfTriangle_);
  convex_ = convexSides(scene, planes_, innerSign_);
  if (convex_) {
    for (std::size_t p = 0; p < planes_.size(); ++p)
      inward_.push_back({innerSign_[p] * planes_[p].normal, innerSign_[p] * planes_[p].offset});
    planeTriangles_.resize(planes_.size());
    for (std::size_t p = 0; p < planes_.size(); ++p)
      for (std::uint32_t t : planes_[p].triangles) {
        const auto& tri = scene.triangles[t];
        FastTriangle f;
        f.a = scene.vertex(tri[0]);
        f.e0 = scene.vertex(tri[1]) - f.a;
        f.e1 = scene.vertex(tri[2]) - f.a;
        f.d00 = f.e0.dot(f.e0);
        f.d01 = f.e0.dot(f.e1);
        f.d11 = f.e1.dot(f.e1);
        const double det = f.d00 * f.d11 - f.d01 * f.d01;
        if (det <= 0) continue;  // degenerate: never hit
        f.invDet = 1.0 / det;
        f.normal = scene.normal(t).cast<float>();
        f.id = t;
        planeTriangles_[p].push_back(f);
      }
    // A closed convex room: the triangles of a plane tile the room's whole face on it, so a ray
    // from inside leaving through that plane hits one of them; where they also share a material,
    // which one does not matter (the acoustics read the material and the plane only).
    const bool closed = closedMesh(scene);
    wholeFace_.assign(planes_.size(), 0);
    for (std::size_t p = 0; closed && p < planes_.size(); ++p) {
      const auto& tris = planeTriangles_[p];
      wholeFace_[p] = !tris.empty() && std::all_of(tris.begin(), tris.end(), [&](const FastTriangle& f) {
        return scene.triangleMaterial[f.id] == scene.triangleMaterial[tris.front().id];
      });
    }
  }
}

bool AcousticScene::insideConvex(const Vec3& p, double margin) const {
  if (!convex_) return false;
  for (std::size_t i = 0; i < planes_.size(); ++i)
    if (innerSign_[i] * (planes_[i].normal.dot(p) - planes_[i].offset) <= margin) return false;
  return true;
}

bool AcousticScene::convexClosestHit(const Vec3& o, const Vec3& d, double tNear, double tFar, TraceHit& h) const {
  // The nearest plane the ray leaves through (the room lies on the inner side of each): the least
  // t = depth / speed, compared as depth_i speed_best < depth_best speed_i (speeds > 0), one
  // division for the plane found.
  double bestDepth = 1.0, bestSpeed = 0.0;  // t = +infinity
  std::size_t plane = inward_.size();
  for (std::size_t i = 0; i < inward_.size(); ++i) {
    const double speed = -inward_[i].normal.dot(d);
    if (speed <= 0) continue;  // moving away from this wall
    const double depth = inward_[i].normal.dot(o) - inward_[i].offset;
    if (depth * bestSpeed < bestDepth * speed) {
      bestDepth = depth;
      bestSpeed = speed;
      plane = i;
    }
  }
  h = TraceHit{};
  if (plane == inward_.size()) return false;
  const double best = bestDepth / bestSpeed;
  if (!(best >= tNear)) return false;
  if (best > tFar) return true;  // no hit within the segment
  if (wholeFace_[plane]) {
    const FastTriangle& f = planeTriangles_[plane].front();
    h.t = static_cast<float>(best);
    h.triangle = f.id;
    h.geometricNormal = f.normal;
    return true;
  }
  const Vec3 x = o + best * d;
  for (const FastTriangle& f : planeTriangles_[plane]) {
    const Vec3 w = x - f.a;
    const double d20 = w.dot(f.e0), d21 = w.dot(f.e1);
    const double v = (f.d11 * d20 - f.d01 * d21) * f.invDet;
    const double u = (f.d00 * d21 - f.d01 * d20) * f.invDet;
    if (v >= -kBaryEps && u >= -kBaryEps && u + v <= 1.0 + kBaryEps) {
      h.t = static_cast<float>(best);
      h.triangle = f.id;
      h.geometricNormal = f.normal;
      return true;
    }
  }
  return false;  // a hole in the wall
}

}  // namespace bv::sim

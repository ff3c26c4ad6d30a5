#pragma once
// What the office generator (office_generator.cpp: the layout, the placement of furniture) and
// its furniture catalogue (office_furniture.cpp: the shape of each item) share. The catalogue's
// sizes are generator.h's.
#include <cstdint>
#include <vector>

#include "bv/core/rng.h"
#include "bv/scenes/plan.h"

namespace bv::scenes::detail {

constexpr double kWallGap = 0.02;  // furniture keeps this far from walls

// Maps (along, depth) to world xy: p = origin + a t + d n (t, n axis-aligned unit vectors).
struct Frame {
  Vec2 origin, t, n;
  Vec2 at(double a, double d) const { return origin + a * t + d * n; }
  Rect2 rect(double a0, double a1, double d0, double d1) const {
    const Vec2 p = at(a0, d0), q = at(a1, d1);
    return {p.cwiseMin(q), p.cwiseMax(q)};
  }
  Part part(double a0, double a1, double d0, double d1, double z0, double z1, Label label, std::uint16_t m) const {
    const Rect2 r = rect(a0, a1, d0, d1);
    return {Vec3(r.lo.x(), r.lo.y(), z0), Vec3(r.hi.x(), r.hi.y(), z1), label, m};
  }
};

struct RoomMaterials {
  std::uint16_t wall, floor, ceiling, desk, shelf, cabinet, fabric, metal, whiteboard, monitor, plant, door, glass,
      pillar;
};

// The furniture catalogue: each item in frame `f`, `a0` along and `d0` deep, its sizes drawn from
// `rng` (in a fixed order: the generator's streams depend on it).
Item box(const Frame& f, double a0, double w, double d0, double d, double h, Label label, std::uint16_t m);
Item chair(Rng& rng, const Frame& f, double a0, double d0, const RoomMaterials& m);
// A desk with a monitor and a chair, against the frame's wall (depth 0 at the wall).
// `width` < 0: drawn from the catalogue range.
std::vector<Item> workstation(Rng& rng, const Frame& f, double a0, double d0, const RoomMaterials& m,
                              double width = -1.0);
Item shelf(Rng& rng, const Frame& f, double a0, const RoomMaterials& m, double ceilingM);
Item cabinet(Rng& rng, const Frame& f, double a0, const RoomMaterials& m);
Item couch(Rng& rng, const Frame& f, double a0, const RoomMaterials& m);
Item plant(Rng& rng, const Frame& f, double a0, double d0, const RoomMaterials& m);

}  // namespace bv::scenes::detail

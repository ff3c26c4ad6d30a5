// The office generator (generator.h): the rooms along a corridor or an open area, their doors and
// windows, and the furniture placed in them (the shapes are office_furniture.cpp's).
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "bv/core/rng.h"
#include "bv/scenes/generator.h"

#include "office_detail.h"

namespace bv::scenes {

using namespace detail;

namespace {

// Stream ids for Rng::keyed(seed, stream, ...): layout, per-room materials, per-room furniture.
enum Stream : std::uint64_t { kLayout = 1, kMaterials = 2, kFurniture = 3 };

// A frame on a wall of room r: a is the absolute coordinate along the wall, d the distance from
// the wall face into the room.
Frame wallFrame(const Room& r, Side s) {
  switch (s) {
    case Side::South:
      return {Vec2(0, r.rect.lo.y()), Vec2(1, 0), Vec2(0, 1)};
    case Side::North:
      return {Vec2(0, r.rect.hi.y()), Vec2(1, 0), Vec2(0, -1)};
    case Side::West:
      return {Vec2(r.rect.lo.x(), 0), Vec2(0, 1), Vec2(1, 0)};
    case Side::East:
      return {Vec2(r.rect.hi.x(), 0), Vec2(0, 1), Vec2(-1, 0)};
  }
  return {};
}
bool alongX(Side s) {
  return s == Side::South || s == Side::North;
}
double wallLo(const Room& r, Side s) {
  return alongX(s) ? r.rect.lo.x() : r.rect.lo.y();
}
double wallHi(const Room& r, Side s) {
  return alongX(s) ? r.rect.hi.x() : r.rect.hi.y();
}
constexpr Side kSides[4] = {Side::South, Side::North, Side::West, Side::East};

class Builder {
 public:
  Builder(const OfficeParams& p, std::uint64_t seed, const MaterialLibrary& lib)
      : params_(p), seed_(seed), lib_(lib), rng_(Rng::keyed(seed, kLayout)) {}

  FloorPlan plan;

  double u(double lo, double hi) { return rng_.uniform(lo, hi); }
  bool chance(double p) { return rng_.uniform() < p; }

  double ceiling() { return u(params_.ceilingMinM, params_.ceilingMaxM); }

  std::uint32_t addRoom(RoomKind kind, const Rect2& rect, double ceilingM) {
    Room r;
    r.kind = kind;
    r.rect = rect;
    r.ceilingHeightM = ceilingM;
    const auto index = static_cast<std::uint32_t>(plan.rooms.size());
    Rng mrng = Rng::keyed(seed_, kMaterials, index);
    const bool corridor = kind == RoomKind::Corridor;
    const char* wall = mrng.uniform() < 0.85 ? "painted_plasterboard" : "concrete_wall";
    const double f = mrng.uniform();
    const char* floor = corridor ? (f < 0.6 ? "linoleum_on_concrete" : "concrete_floor")
                                 : (f < 0.5   ? "carpet_on_concrete"
                                    : f < 0.8 ? "carpet_on_foam"
                                              : "linoleum_on_concrete");
    const char* ceil = mrng.uniform() < 0.7 ? "acoustic_ceiling_tile" : "plasterboard_ceiling";
    RoomMaterials m{};
    const std::string suffix = std::to_string(index);
    m.wall = material(wall, mrng, suffix);
    m.floor = material(floor, mrng, suffix);
    m.ceiling = material(ceil, mrng, suffix);
    m.desk = material("wood_laminate", mrng, suffix);
    m.shelf = material("wooden_shelf", mrng, suffix);
    m.cabinet = material("metal_cabinet", mrng, suffix);
    m.fabric = material("fabric_upholstery", mrng, suffix);
    m.metal = m.cabinet;
    m.whiteboard = material("whiteboard", mrng, suffix);
    m.monitor = material("monitor", mrng, suffix);
    m.plant = material("plant_foliage", mrng, suffix);
    m.door = material("wooden_door", mrng, suffix);
    m.glass = material("glass_window", mrng, suffix);
    m.pillar = material("concrete_wall", mrng, suffix);
    r.wallMaterial = m.wall;
    r.floorMaterial = m.floor;
    r.ceilingMaterial = m.ceiling;
    plan.rooms.push_back(r);
    mats_.push_back(m);
    reserved_.emplace_back();
    wallUsed_.emplace_back();
    return index;
  }

  const RoomMaterials& mats(std::uint32_t room) const { return mats_[room]; }

  // A door (or doorway without a leaf) between two rooms; `leafRoom` gets the open leaf.
  void addDoor(std::uint32_t a, std::uint32_t b, double lo, double hi, bool leaf, std::uint32_t leafRoom) {
    const double w = u(0.85, 1.0);
    if (hi - lo < w + 0.7) return;  // the common wall is too short for a door
    const double u0 = u(lo + 0.3, hi - 0.3 - w);
    Opening o{a, b, u0, u0 + w, 2.1};
    plan.openings.push_back(o);
    Side sa, sb;
    double gap;
    openingSides(plan, o, sa, sb, gap);
    const bool hingeLow = chance(0.5);
    for (auto [room, side] : {std::pair{a, sa}, std::pair{b, sb}}) {
      wallUsed_[room].push_back({side, u0 - 0.1, u0 + w + 0.1});
      const Frame f = wallFrame(plan.rooms[room], side);
      const double depth =
          std::min(1.0 + (room == leafRoom && leaf ? 0.2 : 0.0),
                   0.8 * (alongX(side) ? plan.rooms[room].rect.depth() : plan.rooms[room].rect.width()));
      reserved_[room].push_back(f.rect(u0 - 0.15, u0 + w + 0.15, 0.0, std::max(depth, w + 0.2)));
      if (leaf && room == leafRoom) {
        const double l0 = hingeLow ? u0 - 0.05 : u0 + w + 0.01;
        Item item;
        item.room = room;
        item.label = Label::Door;
        item.parts.push_back(f.part(l0, l0 + 0.04, 0.01, 0.01 + w, 0.005, 2.09, Label::Door, mats(room).door));
        plan.items.push_back(item);
        reserved_[room].push_back(f.rect(l0 - 0.02, l0 + 0.06, 0.0, w + 0.05));
      }
    }
  }

  // Windows on an exterior wall; with `door`, a closed exterior door panel instead of one window.
  void addWindows(std::uint32_t room, Side side, bool door = false) {
    const Room& r = plan.rooms[room];
    const double lo = wallLo(r, side) + 0.3, hi = wallHi(r, side) - 0.3;
    const double len = hi - lo;
    if (len < 1.2) return;
    const int slots = std::max(1, std::min(4, static_cast<int>(len / 2.2)));
    const double slot = len / slots;
    const int doorSlot = door ? static_cast<int>(rng_.below(static_cast<std::uint32_t>(slots))) : -1;
    for (int k = 0; k < slots; ++k) {
      if (k == doorSlot) {
        const double w = 1.0;
        if (slot < w + 0.2) continue;
        const double u0 = lo + k * slot + 0.5 * (slot - w);
        if (!wallFree(room, side, u0 - 0.05, u0 + w + 0.05)) continue;
        plan.panels.push_back({room, side, u0, u0 + w, 0.0, 2.1, Label::Door, mats(room).door});
        wallUsed_[room].push_back({side, u0 - 0.1, u0 + w + 0.1});
        const Frame f = wallFrame(r, side);
        reserved_[room].push_back(f.rect(u0 - 0.15, u0 + w + 0.15, 0.0, 1.0));
        continue;
      }
      if (!chance(0.8)) continue;
      const double w = std::min(u(1.0, 1.6), slot - 0.3);
      if (w < 0.6) continue;
      const double u0 = lo + k * slot + u(0.15, slot - 0.15 - w);
      if (!wallFree(room, side, u0 - 0.05, u0 + w + 0.05)) continue;
      const double z0 = u(0.8, 1.0), z1 = std::min(r.ceilingHeightM - 0.3, u(2.0, 2.3));
      plan.panels.push_back({room, side, u0, u0 + w, z0, z1, Label::Window, mats(room).glass});
      wallUsed_[room].push_back({side, u0 - 0.05, u0 + w + 0.05});
    }
  }

  bool wallFree(std::uint32_t room, Side side, double a0, double a1) const {
    for (const WallUse& w : wallUsed_[room])
      if (w.side == side && a0 < w.a1 && w.a0 < a1) return false;
    return true;
  }

  // Places `items` (one piece of furniture, possibly with companions) when their footprints fit
  // inside the room and clear of everything placed or reserved; `margin` is kept free around them.
  bool place(std::uint32_t room, std::vector<Item> items, double margin = 0.05, bool toCeiling = false) {
    const Room& r = plan.rooms[room];
    const Rect2 inner = r.rect.expanded(-kWallGap + 1e-9);
    std::vector<Rect2> footprints;
    for (Item& it : items) {
      it.room = room;
      const Bounds3 b = it.bounds();
      const Rect2 fp{Vec2(b.lo.x(), b.lo.y()), Vec2(b.hi.x(), b.hi.y())};
      if (!inner.contains(fp) || (!toCeiling && b.hi.z() > r.ceilingHeightM - 0.02)) return false;
      for (const Rect2& o : reserved_[room])
        if (fp.overlaps(o)) return false;
      for (const Rect2& o : placed_)
        if (fp.overlaps(o)) return false;
      footprints.push_back(fp);
    }
    // Stacked items (a monitor on a desk) share footprints; only other placements are checked.
    for (const Rect2& fp : footprints) placed_.push_back(fp.expanded(margin));
    for (Item& it : items) plan.items.push_back(std::move(it));
    return true;
  }
  void reserve(std::uint32_t room, const Rect2& r) { reserved_[room].push_back(r); }

  // ---- furniture (the catalogue of shapes: office_furniture.cpp) -----------------------------
  // A random position along a random wall of the room for an item `width` wide.
  bool wallSpot(std::uint32_t room, double width, Side& side, double& a0, bool tall) {
    const Room& r = plan.rooms[room];
    side = kSides[rng_.below(4)];
    const double lo = wallLo(r, side) + kWallGap, hi = wallHi(r, side) - kWallGap - width;
    if (hi <= lo) return false;
    a0 = u(lo, hi);
    return !tall || wallFree(room, side, a0, a0 + width);
  }

  void furnishAlongWalls(std::uint32_t room, int shelves, int cabinets, int plants, int couches, int boards) {
    const Room& r = plan.rooms[room];
    const RoomMaterials& m = mats(room);
    Side s;
    double a0;
    for (int i = 0; i < shelves; ++i)
      for (int t = 0; t < 12; ++t)
        if (wallSpot(room, 1.0, s, a0, true) && place(room, {shelf(rng_, wallFrame(r, s), a0, m, r.ceilingHeightM)}))
          break;
    for (int i = 0; i < cabinets; ++i)
      for (int t = 0; t < 12; ++t)
        if (wallSpot(room, 1.2, s, a0, false) && place(room, {cabinet(rng_, wallFrame(r, s), a0, m)})) break;
    for (int i = 0; i < couches; ++i)
      for (int t = 0; t < 12; ++t)
        if (wallSpot(room, 2.2, s, a0, false) && place(room, {couch(rng_, wallFrame(r, s), a0, m)})) break;
    for (int i = 0; i < plants; ++i)
      for (int t = 0; t < 12; ++t)
        if (wallSpot(room, 0.7, s, a0, false) && place(room, {plant(rng_, wallFrame(r, s), a0, kWallGap, m)})) break;
    for (int i = 0; i < boards; ++i)
      for (int t = 0; t < 12; ++t) {
        const double w = u(1.2, 2.0), h = u(1.0, 1.2);
        if (r.ceilingHeightM < 0.9 + h + 0.1 || !wallSpot(room, w, s, a0, true)) continue;
        Item it;
        it.label = Label::Whiteboard;
        it.parts.push_back(wallFrame(r, s).part(a0, a0 + w, 0.01, 0.03, 0.9, 0.9 + h, Label::Whiteboard, m.whiteboard));
        if (place(room, {it}, 0.0)) {
          wallUsed_[room].push_back({s, a0, a0 + w});
          break;
        }
      }
  }

  int count(double expected) {
    // Poisson-free rounding with a random remainder keeps the mean at expected * density.
    const double x = expected * params_.furnitureDensity;
    const double whole = std::floor(x);
    return static_cast<int>(whole) + (chance(x - whole) ? 1 : 0);
  }

  void useWall(std::uint32_t room, Side side, double a0, double a1) { wallUsed_[room].push_back({side, a0, a1}); }

  void furnish(std::uint32_t room) {
    rng_ = Rng::keyed(seed_, kFurniture, room);
    const Room& r = plan.rooms[room];
    const RoomMaterials& m = mats(room);
    const double area = r.rect.area();
    switch (r.kind) {
      case RoomKind::Office: {
        const int desks = count(area < 12 ? 1.0 : 2.0);
        for (int i = 0; i < desks; ++i)
          for (int t = 0; t < 16; ++t) {
            Side s;
            double a0;
            if (!wallSpot(room, 1.8, s, a0, false)) continue;
            auto ws = workstation(rng_, wallFrame(r, s), a0, kWallGap, m);
            if (place(room, ws)) {
              const Bounds3 b = plan.items.back().bounds();  // the chair: keep room behind it
              reserve(room, Rect2{Vec2(b.lo.x(), b.lo.y()), Vec2(b.hi.x(), b.hi.y())}.expanded(0.3));
              break;
            }
          }
        furnishAlongWalls(room, count(0.8), count(0.8), count(0.5), area > 16 ? count(0.3) : 0, count(0.5));
        break;
      }
      case RoomKind::Conference: {
        conferenceTable(room);
        furnishAlongWalls(room, 0, count(1.0), count(1.0), 0, count(1.0));
        break;
      }
      case RoomKind::Lounge: {
        furnishAlongWalls(room, 0, count(1.0), count(2.0), count(1.5), 0);
        for (int t = 0; t < 12; ++t) {
          const double w = u(0.8, 1.2), d = u(0.5, 0.7);
          const Vec2 c(u(r.rect.lo.x() + 1, r.rect.hi.x() - 1), u(r.rect.lo.y() + 1, r.rect.hi.y() - 1));
          Frame f{c, Vec2(1, 0), Vec2(0, 1)};
          Item table = box(f, -0.5 * w, w, -0.5 * d, d, 0.45, Label::Desk, m.desk);
          if (count(1.0) == 0 || place(room, {table}, 0.4)) break;
        }
        break;
      }
      case RoomKind::OpenPlan: {
        const int clusters = count(area / 14.0);
        for (int i = 0; i < clusters; ++i)
          for (int t = 0; t < 10; ++t)
            if (deskCluster(room)) break;
        furnishAlongWalls(room, count(area / 40), count(area / 40), count(area / 25), count(area / 60), count(1.0));
        break;
      }
      case RoomKind::Corridor: {
        const double width = std::min(r.rect.width(), r.rect.depth());
        if (width < 1.7) break;  // keep narrow corridors clear
        const double length = std::max(r.rect.width(), r.rect.depth());
        const int n = count(length / 8.0);
        for (int i = 0; i < n; ++i)
          for (int t = 0; t < 12; ++t) {
            Side s;
            double a0;
            const bool isPlant = chance(0.6);
            if (!wallSpot(room, isPlant ? 0.7 : 1.2, s, a0, false)) continue;
            const Frame f = wallFrame(r, s);
            if (place(room, {isPlant ? plant(rng_, f, a0, kWallGap, m) : cabinet(rng_, f, a0, m)})) break;
          }
        break;
      }
    }
  }

  void conferenceTable(std::uint32_t room) {
    const Room& r = plan.rooms[room];
    const RoomMaterials& m = mats(room);
    const bool xLong = r.rect.width() >= r.rect.depth();
    const double longDim = xLong ? r.rect.width() : r.rect.depth();
    const double shortDim = xLong ? r.rect.depth() : r.rect.width();
    const double len = std::min(u(2.4, 4.8), longDim - 2.4), wid = std::min(u(1.0, 1.4), shortDim - 2.6);
    if (len < 1.6 || wid < 0.8) return;
    const Vec2 c = r.rect.lo + 0.5 * (r.rect.hi - r.rect.lo) + Vec2(u(-0.3, 0.3), u(-0.3, 0.3));
    const Frame f{c, xLong ? Vec2(1, 0) : Vec2(0, 1), xLong ? Vec2(0, 1) : Vec2(1, 0)};
    const double h = u(0.72, 0.76);
    Item table;
    table.label = Label::Desk;
    table.parts.push_back(f.part(-0.5 * len, 0.5 * len, -0.5 * wid, 0.5 * wid, h - 0.04, h, Label::Desk, m.desk));
    for (double s : {-1.0, 1.0}) {
      const double a = s * (0.5 * len - 0.35);
      table.parts.push_back(f.part(a - 0.025, a + 0.025, -0.3 * wid, 0.3 * wid, 0.0, h - 0.04, Label::Desk, m.desk));
    }
    if (!place(room, {table}, 0.05)) return;
    const int perSide = static_cast<int>((len - 0.1) / 0.7);
    for (double side : {-1.0, 1.0})
      for (int i = 0; i < perSide; ++i) {
        const double a0 = -0.5 * len + 0.5 * (len - perSide * 0.7) + i * 0.7 + 0.075;
        // Chairs face the table: the back rest is at the far side from the table.
        const Frame cf{f.origin, f.t, side * f.n};
        place(room, {chair(rng_, cf, side > 0 ? a0 : a0, 0.5 * wid + 0.08, m)}, 0.02);
      }
  }

  bool deskCluster(std::uint32_t room) {
    const Room& r = plan.rooms[room];
    const RoomMaterials& m = mats(room);
    const int k = 2 + static_cast<int>(rng_.below(2));
    const bool xAxis = chance(0.5);
    const Vec2 c(u(r.rect.lo.x() + 2, r.rect.hi.x() - 2), u(r.rect.lo.y() + 2, r.rect.hi.y() - 2));
    std::vector<Item> items;
    double along = 0.0;
    const double w = u(1.2, 1.6);
    for (double side : {-1.0, 1.0}) {
      const Frame f{c, xAxis ? Vec2(1, 0) : Vec2(0, 1), side * (xAxis ? Vec2(0, 1) : Vec2(1, 0))};
      for (int i = 0; i < k; ++i) {
        along = -0.5 * k * w + i * w;
        // Desks back to back at the cluster's centre line; each desk's "wall" is that line.
        auto ws = workstation(rng_, f, along + 0.005, 0.005, m, w - 0.01);
        for (Item& it : ws) items.push_back(std::move(it));
      }
    }
    if (!place(room, items, 0.1)) return false;
    // An aisle around the cluster.
    Bounds3 b;
    for (std::size_t i = plan.items.size() - items.size(); i < plan.items.size(); ++i) b.extend(plan.items[i].bounds());
    reserve(room, Rect2{Vec2(b.lo.x(), b.lo.y()), Vec2(b.hi.x(), b.hi.y())}.expanded(0.8));
    return true;
  }

  void pillars(std::uint32_t room) {
    rng_ = Rng::keyed(seed_, kFurniture, room, 1);
    const Room& r = plan.rooms[room];
    const double spacing = u(5.5, 7.5), size = u(0.4, 0.6);
    const int nx = static_cast<int>((r.rect.width() - 2.4) / spacing) + 1;
    const int ny = static_cast<int>((r.rect.depth() - 2.4) / spacing) + 1;
    if (r.rect.width() < 6 || r.rect.depth() < 6) return;
    const double x0 = r.rect.lo.x() + 0.5 * (r.rect.width() - (nx - 1) * spacing);
    const double y0 = r.rect.lo.y() + 0.5 * (r.rect.depth() - (ny - 1) * spacing);
    for (int i = 0; i < nx; ++i)
      for (int j = 0; j < ny; ++j) {
        const Vec2 c(x0 + i * spacing, y0 + j * spacing);
        Item p;
        p.label = Label::Pillar;
        p.parts.push_back({Vec3(c.x() - 0.5 * size, c.y() - 0.5 * size, 0.0),
                           Vec3(c.x() + 0.5 * size, c.y() + 0.5 * size, r.ceilingHeightM), Label::Pillar,
                           mats(room).pillar});
        place(room, {p}, 0.7, /*toCeiling=*/true);
      }
  }

 private:
  std::uint16_t material(const std::string& base, Rng& mrng, const std::string& suffix) {
    Material m = lib_.get(base);
    // Draw the jitter even when inactive so that streams stay aligned across settings.
    Material j = jitterMaterial(m, params_.jitter, mrng, suffix);
    if (params_.jitter.active()) m = j;
    for (std::size_t i = 0; i < plan.materials.size(); ++i)
      if (plan.materials[i].name == m.name) return static_cast<std::uint16_t>(i);
    plan.materials.push_back(m);
    return static_cast<std::uint16_t>(plan.materials.size() - 1);
  }

  struct WallUse {
    Side side;
    double a0, a1;
  };
  const OfficeParams& params_;
  std::uint64_t seed_;
  const MaterialLibrary& lib_;
  Rng rng_;
  std::vector<RoomMaterials> mats_;
  std::vector<std::vector<Rect2>> reserved_;  // per room: door zones, aisles
  std::vector<std::vector<WallUse>> wallUsed_;
  std::vector<Rect2> placed_;  // footprints of everything placed (all rooms), with margins
};

struct SideSpec {
  RoomKind kind;
  double width, depth;
};

// Rooms along both sides of a central cell [0, L] x [0, centralDepth]: north rooms above it and
// south rooms below it, separated by the wall gap; each room gets a door into the central cell.
void spine(Builder& b, const OfficeParams& p, RoomKind centralKind, double centralDepth, double minLength,
           std::vector<SideSpec> north, std::vector<SideSpec> south, bool centralNorthWindows = true) {
  const double t = p.wallThicknessM;
  auto total = [&](const std::vector<SideSpec>& v) {
    double s = 0;
    for (const SideSpec& r : v) s += r.width;
    return s + (v.empty() ? 0.0 : t * (v.size() - 1));
  };
  const double length = std::max({minLength, total(north), total(south)});
  for (auto* side : {&north, &south})
    if (!side->empty()) side->back().width += length - total(*side);
  const double centralCeiling = b.ceiling();
  const std::uint32_t central = b.addRoom(centralKind, {Vec2(0, 0), Vec2(length, centralDepth)}, centralCeiling);
  std::vector<std::uint32_t> northRooms, southRooms;
  for (int pass = 0; pass < 2; ++pass) {
    const auto& specs = pass == 0 ? north : south;
    auto& ids = pass == 0 ? northRooms : southRooms;
    double x = 0;
    for (const SideSpec& s : specs) {
      const Rect2 rect = pass == 0 ? Rect2{Vec2(x, centralDepth + t), Vec2(x + s.width, centralDepth + t + s.depth)}
                                   : Rect2{Vec2(x, -t - s.depth), Vec2(x + s.width, -t)};
      ids.push_back(b.addRoom(s.kind, rect, b.ceiling()));
      x += s.width + t;
    }
  }
  // Doors, windows, connecting doors.
  for (int pass = 0; pass < 2; ++pass) {
    const auto& ids = pass == 0 ? northRooms : southRooms;
    for (std::size_t i = 0; i < ids.size(); ++i) {
      const Room& r = b.plan.rooms[ids[i]];
      b.addDoor(central, ids[i], r.rect.lo.x(), r.rect.hi.x(), true, ids[i]);
      if (i > 0 && b.chance(0.25)) {
        const Room& q = b.plan.rooms[ids[i - 1]];
        b.addDoor(ids[i - 1], ids[i], std::max(q.rect.lo.y(), r.rect.lo.y()), std::min(q.rect.hi.y(), r.rect.hi.y()),
                  false, ids[i]);
      }
    }
    for (std::size_t i = 0; i < ids.size(); ++i) {
      b.addWindows(ids[i], pass == 0 ? Side::North : Side::South);
      if (i == 0 && b.chance(0.5)) b.addWindows(ids[i], Side::West);
      if (i + 1 == ids.size() && b.chance(0.5)) b.addWindows(ids[i], Side::East);
    }
  }
  b.addWindows(central, Side::West, /*door=*/true);
  b.addWindows(central, Side::East);
  if (northRooms.empty() && centralNorthWindows) b.addWindows(central, Side::North);
  if (southRooms.empty()) b.addWindows(central, Side::South);
}

int defaultRooms(const std::string& preset) {
  if (preset == "office" || preset == "mixed") return 8;
  return 3;
}

}  // namespace

FloorPlan generateFloorPlan(const OfficeParams& params, std::uint64_t seed, const MaterialLibrary& library) {
  params.validate("office parameters");
  Builder b(params, seed, library);
  const int n = params.rooms > 0 ? params.rooms : defaultRooms(params.preset);
  b.plan.name = params.preset + "-seed" + std::to_string(seed);
  auto office = [&](double depth) { return SideSpec{RoomKind::Office, b.u(2.8, 4.5), depth}; };
  if (params.preset == "office") {
    const double dn = b.u(3.5, 5.5), ds = b.u(3.5, 5.5);
    std::vector<SideSpec> north, south;
    for (int i = 0; i < n; ++i) (i % 2 == 0 ? north : south).push_back(office(i % 2 == 0 ? dn : ds));
    spine(b, params, RoomKind::Corridor, b.u(1.6, 2.2), 0.0, north, south);
  } else if (params.preset == "hallway") {
    const double w = b.u(1.8, 2.6), length = b.u(15.0, 25.0), ds = b.u(3.5, 5.0);
    std::vector<SideSpec> south;
    for (int i = 0; i < n; ++i) south.push_back(office(ds));
    spine(b, params, RoomKind::Corridor, w, length, {}, south, /*centralNorthWindows=*/false);
    // The L: a second corridor cell going north from the east end, merged with the first.
    const Room first = b.plan.rooms[0];
    const double x1 = first.rect.hi.x();
    const std::uint32_t arm =
        b.addRoom(RoomKind::Corridor, {Vec2(x1 - w, w), Vec2(x1, w + b.u(6.0, 12.0))}, first.ceilingHeightM);
    b.plan.openings.push_back({0, arm, x1 - w, x1, first.ceilingHeightM});
    b.useWall(0, Side::North, x1 - w - 0.1, x1);
    b.useWall(arm, Side::South, x1 - w, x1);
    b.reserve(0, {Vec2(x1 - w, 0.0), Vec2(x1, w)});
    b.reserve(arm, {Vec2(x1 - w, w), Vec2(x1, w + 1.2)});
    b.addWindows(0, Side::North);
    b.addWindows(arm, Side::North);
    b.addWindows(arm, Side::West);
  } else if (params.preset == "conference") {
    std::vector<SideSpec> north{{RoomKind::Conference, b.u(6.0, 9.0), b.u(5.0, 7.0)}}, south;
    const double ds = b.u(3.5, 5.0);
    for (int i = 1; i < n; ++i) {
      if (i % 2 == 1)
        south.push_back(i == 1 ? SideSpec{RoomKind::Lounge, b.u(3.5, 5.0), ds} : office(ds));
      else
        north.push_back(office(b.u(3.5, 5.5)));
    }
    spine(b, params, RoomKind::Corridor, b.u(1.6, 2.2), 0.0, north, south);
  } else if (params.preset == "open-plan") {
    std::vector<SideSpec> north;
    const double dn = b.u(3.5, 5.0);
    for (int i = 0; i < n; ++i)
      north.push_back({i % 2 == 0 ? RoomKind::Conference : RoomKind::Office, b.u(3.5, 5.0), dn});
    spine(b, params, RoomKind::OpenPlan, b.u(8.0, 14.0), b.u(14.0, 22.0), north, {});
  } else {  // mixed
    std::vector<SideSpec> north, south{{RoomKind::OpenPlan, b.u(10.0, 16.0), b.u(8.0, 12.0)}};
    const double dn = b.u(3.5, 5.5), ds = b.u(3.5, 5.5);
    for (int i = 1; i < n; ++i) {
      const double k = b.u(0.0, 1.0);
      const RoomKind kind = k < 0.6 ? RoomKind::Office : k < 0.8 ? RoomKind::Conference : RoomKind::Lounge;
      SideSpec s{kind, kind == RoomKind::Office ? b.u(2.8, 4.5) : b.u(5.0, 8.0), i % 2 == 0 ? ds : dn};
      (i % 2 == 0 ? south : north).push_back(s);
    }
    spine(b, params, RoomKind::Corridor, b.u(1.8, 2.4), 0.0, north, south);
  }
  // Pillars first (they are structure), then furniture, each room from its own stream.
  for (std::uint32_t r = 0; r < b.plan.rooms.size(); ++r)
    if (b.plan.rooms[r].kind == RoomKind::OpenPlan) b.pillars(r);
  for (std::uint32_t r = 0; r < b.plan.rooms.size(); ++r) b.furnish(r);
  b.plan.validate("generated plan '" + b.plan.name + "'");
  return b.plan;
}

Scene generateOffice(const OfficeParams& params, std::uint64_t seed, const MaterialLibrary& library) {
  return buildScene(generateFloorPlan(params, seed, library));
}

}  // namespace bv::scenes

#include "bv/scenes/plan.h"

#include <algorithm>
#include <cmath>
#include <deque>

#include "bv/core/check.h"
#include "bv/core/config.h"
#include "bv/core/error.h"
#include "bv/scenes/materials.h"

namespace bv::scenes {
namespace {

constexpr double kEps = 1e-9;

// An axis-aligned rectangle [lo, hi] that is flat along one axis, as a quad facing `facing`.
void addAxisQuad(Scene& scene, const Vec3& lo, const Vec3& hi, const Vec3& facing, std::uint16_t material, Label label,
                 std::uint32_t object = 0) {
  int flat = 0;
  for (int k = 1; k < 3; ++k)
    if (std::abs(hi[k] - lo[k]) < std::abs(hi[flat] - lo[flat])) flat = k;
  const int i = (flat + 1) % 3, j = (flat + 2) % 3;
  if (hi[i] - lo[i] <= kEps || hi[j] - lo[j] <= kEps) return;  // empty
  Vec3 a = lo, b = lo, c = lo, d = lo;
  b[i] = hi[i];
  c[i] = hi[i];
  c[j] = hi[j];
  d[j] = hi[j];
  // (b - a) x (d - a) points along +flat for the cyclic axis order (flat, i, j).
  if (facing[flat] > 0)
    scene.addQuad(a, b, c, d, material, label, object);
  else
    scene.addQuad(a, d, c, b, material, label, object);
}

struct WallFrame {
  double coord;  // the wall plane's x (west/east) or y (south/north)
  double uLo, uHi;
  Vec3 inward;
  bool alongX;  // u is x
};

WallFrame wallFrame(const Room& r, Side s) {
  switch (s) {
    case Side::South:
      return {r.rect.lo.y(), r.rect.lo.x(), r.rect.hi.x(), Vec3(0, 1, 0), true};
    case Side::North:
      return {r.rect.hi.y(), r.rect.lo.x(), r.rect.hi.x(), Vec3(0, -1, 0), true};
    case Side::West:
      return {r.rect.lo.x(), r.rect.lo.y(), r.rect.hi.y(), Vec3(1, 0, 0), false};
    case Side::East:
      return {r.rect.hi.x(), r.rect.lo.y(), r.rect.hi.y(), Vec3(-1, 0, 0), false};
  }
  return {};
}

Vec3 wallPoint(const WallFrame& w, double u, double z) {
  return w.alongX ? Vec3(u, w.coord, z) : Vec3(w.coord, u, z);
}

const char* sideName(Side s) {
  switch (s) {
    case Side::South:
      return "south";
    case Side::North:
      return "north";
    case Side::West:
      return "west";
    case Side::East:
      return "east";
  }
  return "?";
}

// A region cut out of a wall: a hole (material < 0) or a panel.
struct Cut {
  double u0, u1, z0, z1;
  int panel;  // index into plan.panels, or -1 for an opening
};

std::vector<Cut> wallCuts(const FloorPlan& plan, std::uint32_t room, Side side) {
  std::vector<Cut> cuts;
  const double ceiling = plan.rooms[room].ceilingHeightM;
  for (const Opening& o : plan.openings) {
    Side sa, sb;
    double gap;
    if (!openingSides(plan, o, sa, sb, gap)) continue;
    if ((o.roomA == room && sa == side) || (o.roomB == room && sb == side))
      cuts.push_back({o.u0, o.u1, 0.0, std::min(o.heightM, ceiling), -1});
  }
  for (std::size_t p = 0; p < plan.panels.size(); ++p) {
    const WallPanel& w = plan.panels[p];
    if (w.room == room && w.side == side) cuts.push_back({w.u0, w.u1, w.z0, w.z1, static_cast<int>(p)});
  }
  return cuts;
}

// The wall as vertical strips between the cut boundaries; inside each strip the wall, holes and
// panels alternate in z. All strips share exact boundary coordinates, so there are no cracks.
void addWall(Scene& scene, const FloorPlan& plan, std::uint32_t room, Side side) {
  const Room& r = plan.rooms[room];
  const WallFrame w = wallFrame(r, side);
  const std::vector<Cut> cuts = wallCuts(plan, room, side);
  std::vector<double> us = {w.uLo, w.uHi};
  for (const Cut& c : cuts) {
    us.push_back(std::clamp(c.u0, w.uLo, w.uHi));
    us.push_back(std::clamp(c.u1, w.uLo, w.uHi));
  }
  std::sort(us.begin(), us.end());
  us.erase(std::unique(us.begin(), us.end()), us.end());
  for (std::size_t k = 0; k + 1 < us.size(); ++k) {
    const double ua = us[k], ub = us[k + 1];
    std::vector<const Cut*> inStrip;
    for (const Cut& c : cuts)
      if (c.u0 <= ua + kEps && c.u1 >= ub - kEps) inStrip.push_back(&c);
    std::sort(inStrip.begin(), inStrip.end(), [](const Cut* a, const Cut* b) { return a->z0 < b->z0; });
    double z = 0.0;
    auto emit = [&](double z0, double z1, std::uint16_t material, Label label) {
      if (z1 - z0 <= kEps) return;
      const Vec3 p0 = wallPoint(w, ua, z0), p1 = wallPoint(w, ub, z1);
      addAxisQuad(scene, p0.cwiseMin(p1), p0.cwiseMax(p1), w.inward, material, label);
    };
    for (const Cut* c : inStrip) {
      emit(z, c->z0, r.wallMaterial, Label::Wall);
      if (c->panel >= 0) {
        const WallPanel& p = plan.panels[static_cast<std::size_t>(c->panel)];
        emit(c->z0, c->z1, p.material, p.label);
      }
      z = std::max(z, c->z1);
    }
    emit(z, r.ceilingHeightM, r.wallMaterial, Label::Wall);
  }
}

void addReveal(Scene& scene, const FloorPlan& plan, const Opening& o) {
  Side sa, sb;
  double gap;
  BV_CHECK(openingSides(plan, o, sa, sb, gap));
  if (gap <= kEps) return;
  const Room& a = plan.rooms[o.roomA];
  const WallFrame fa = wallFrame(a, sa);
  const WallFrame fb = wallFrame(plan.rooms[o.roomB], sb);
  const double c0 = std::min(fa.coord, fb.coord), c1 = std::max(fa.coord, fb.coord);
  const double h = o.heightM;
  auto pt = [&](double u, double c, double z) { return fa.alongX ? Vec3(u, c, z) : Vec3(c, u, z); };
  const Vec3 uDir = fa.alongX ? Vec3(1, 0, 0) : Vec3(0, 1, 0);
  addAxisQuad(scene, pt(o.u0, c0, 0).cwiseMin(pt(o.u0, c1, h)), pt(o.u0, c0, 0).cwiseMax(pt(o.u0, c1, h)), uDir,
              a.wallMaterial, Label::Wall);
  addAxisQuad(scene, pt(o.u1, c0, 0).cwiseMin(pt(o.u1, c1, h)), pt(o.u1, c0, 0).cwiseMax(pt(o.u1, c1, h)), -uDir,
              a.wallMaterial, Label::Wall);
  addAxisQuad(scene, pt(o.u0, c0, h).cwiseMin(pt(o.u1, c1, h)), pt(o.u0, c0, h).cwiseMax(pt(o.u1, c1, h)),
              Vec3(0, 0, -1), a.wallMaterial, Label::Wall);
  addAxisQuad(scene, pt(o.u0, c0, 0).cwiseMin(pt(o.u1, c1, 0)), pt(o.u0, c0, 0).cwiseMax(pt(o.u1, c1, 0)),
              Vec3(0, 0, 1), a.floorMaterial, Label::Floor);
}

bool boxesOverlap(const Bounds3& a, const Bounds3& b) {
  return (a.lo.array() < b.hi.array() - kEps).all() && (b.lo.array() < a.hi.array() - kEps).all();
}

}  // namespace

const char* roomKindName(RoomKind kind) {
  switch (kind) {
    case RoomKind::Office:
      return "office";
    case RoomKind::Corridor:
      return "corridor";
    case RoomKind::Conference:
      return "conference";
    case RoomKind::OpenPlan:
      return "open-plan";
    case RoomKind::Lounge:
      return "lounge";
  }
  return "?";
}

Bounds3 Item::bounds() const {
  Bounds3 b;
  for (const Part& p : parts) {
    b.extend(p.lo);
    b.extend(p.hi);
  }
  return b;
}

bool openingSides(const FloorPlan& plan, const Opening& o, Side& sideA, Side& sideB, double& gapM) {
  if (o.roomA >= plan.rooms.size() || o.roomB >= plan.rooms.size() || o.roomA == o.roomB) return false;
  const Rect2& a = plan.rooms[o.roomA].rect;
  const Rect2& b = plan.rooms[o.roomB].rect;
  struct Candidate {
    Side sa, sb;
    double gap;
    bool alongX;
  };
  const Candidate candidates[4] = {{Side::North, Side::South, b.lo.y() - a.hi.y(), true},
                                   {Side::South, Side::North, a.lo.y() - b.hi.y(), true},
                                   {Side::East, Side::West, b.lo.x() - a.hi.x(), false},
                                   {Side::West, Side::East, a.lo.x() - b.hi.x(), false}};
  for (const Candidate& c : candidates) {
    if (c.gap < -kEps || c.gap > kMaxWallThicknessM) continue;
    const double lo = c.alongX ? std::max(a.lo.x(), b.lo.x()) : std::max(a.lo.y(), b.lo.y());
    const double hi = c.alongX ? std::min(a.hi.x(), b.hi.x()) : std::min(a.hi.y(), b.hi.y());
    if (o.u0 < lo - kEps || o.u1 > hi + kEps || o.u1 <= o.u0) continue;
    sideA = c.sa;
    sideB = c.sb;
    gapM = std::max(0.0, c.gap);
    return true;
  }
  return false;
}

void FloorPlan::validate(const std::string& file) const {
  auto fail = [&](const std::string& field, const std::string& message) { throw InputError(message, {file, field}); };
  if (rooms.empty()) fail("rooms", "a plan needs at least one room");
  for (std::size_t i = 0; i < materials.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (materials[i].name == materials[j].name) fail("materials", "material '" + materials[i].name + "' twice");
  auto checkMaterial = [&](const std::string& field, std::uint16_t m) {
    if (m >= materials.size()) fail(field, "material index " + std::to_string(m) + " out of range");
  };
  for (std::size_t i = 0; i < rooms.size(); ++i) {
    const Room& r = rooms[i];
    const std::string f = "rooms[" + std::to_string(i) + "]";
    if (!(r.rect.width() >= 0.5 && r.rect.depth() >= 0.5)) fail(f, "room smaller than 0.5 m x 0.5 m");
    if (!(r.ceilingHeightM >= 1.8 && r.ceilingHeightM <= 20.0))
      fail(f + ".ceiling_height_m", "ceiling height outside [1.8, 20] m");
    checkMaterial(f + ".wall", r.wallMaterial);
    checkMaterial(f + ".floor", r.floorMaterial);
    checkMaterial(f + ".ceiling", r.ceilingMaterial);
    for (std::size_t j = 0; j < i; ++j)
      if (r.rect.overlaps(rooms[j].rect)) fail(f, "overlaps rooms[" + std::to_string(j) + "]");
  }
  for (std::size_t i = 0; i < openings.size(); ++i) {
    const Opening& o = openings[i];
    const std::string f = "openings[" + std::to_string(i) + "]";
    Side sa, sb;
    double gap;
    if (!openingSides(*this, o, sa, sb, gap))
      fail(f, "rooms " + std::to_string(o.roomA) + " and " + std::to_string(o.roomB) +
                  " do not face each other across a wall of at most " + std::to_string(kMaxWallThicknessM) +
                  " m along u = [" + std::to_string(o.u0) + ", " + std::to_string(o.u1) + "]");
    if (o.u1 - o.u0 < 0.3) fail(f, "opening narrower than 0.3 m");
    const double ca = rooms[o.roomA].ceilingHeightM, cb = rooms[o.roomB].ceilingHeightM;
    const bool full = o.heightM >= std::min(ca, cb) - kEps;
    if (o.heightM < 0.5) fail(f, "opening lower than 0.5 m");
    if (full && (gap > kEps || std::abs(ca - cb) > kEps))
      fail(f, "an opening up to the ceiling needs a zero wall gap and equal ceilings (else the room is not closed)");
  }
  for (std::size_t i = 0; i < panels.size(); ++i) {
    const WallPanel& p = panels[i];
    const std::string f = "panels[" + std::to_string(i) + "]";
    if (p.room >= rooms.size()) fail(f, "room index out of range");
    checkMaterial(f + ".material", p.material);
    const WallFrame w = wallFrame(rooms[p.room], p.side);
    if (p.u0 < w.uLo - kEps || p.u1 > w.uHi + kEps || p.u1 <= p.u0 || p.z0 < -kEps ||
        p.z1 > rooms[p.room].ceilingHeightM + kEps || p.z1 <= p.z0)
      fail(f, std::string("panel outside its ") + sideName(p.side) + " wall");
  }
  for (std::uint32_t r = 0; r < rooms.size(); ++r)
    for (Side s : {Side::South, Side::North, Side::West, Side::East}) {
      const std::vector<Cut> cuts = wallCuts(*this, r, s);
      for (std::size_t i = 0; i < cuts.size(); ++i)
        for (std::size_t j = 0; j < i; ++j)
          if (cuts[i].u0 < cuts[j].u1 - kEps && cuts[j].u0 < cuts[i].u1 - kEps && cuts[i].z0 < cuts[j].z1 - kEps &&
              cuts[j].z0 < cuts[i].z1 - kEps)
            fail("rooms[" + std::to_string(r) + "]",
                 std::string("openings or panels overlap on the ") + sideName(s) + " wall");
    }
  std::vector<Bounds3> boxes;
  for (std::size_t i = 0; i < items.size(); ++i) {
    const Item& it = items[i];
    const std::string f = "items[" + std::to_string(i) + "]";
    if (it.room >= rooms.size()) fail(f, "room index out of range");
    if (it.parts.empty()) fail(f, "item without parts");
    for (const Part& p : it.parts) {
      if (!((p.hi - p.lo).array() > 1e-4).all()) fail(f, "a part thinner than 0.1 mm");
      checkMaterial(f + ".material", p.material);
    }
    const Bounds3 b = it.bounds();
    const Room& r = rooms[it.room];
    if (b.lo.x() < r.rect.lo.x() - kEps || b.lo.y() < r.rect.lo.y() - kEps || b.hi.x() > r.rect.hi.x() + kEps ||
        b.hi.y() > r.rect.hi.y() + kEps || b.lo.z() < -kEps || b.hi.z() > r.ceilingHeightM + kEps)
      fail(f, "item reaches outside room " + std::to_string(it.room));
    for (std::size_t j = 0; j < boxes.size(); ++j)
      if (boxesOverlap(b, boxes[j])) fail(f, "item intersects items[" + std::to_string(j) + "]");
    boxes.push_back(b);
  }
}

std::vector<std::uint32_t> FloorPlan::reachableRooms() const {
  std::vector<bool> seen(rooms.size(), false);
  std::vector<std::uint32_t> order;
  if (rooms.empty()) return order;
  std::deque<std::uint32_t> queue{0};
  seen[0] = true;
  while (!queue.empty()) {
    const std::uint32_t r = queue.front();
    queue.pop_front();
    order.push_back(r);
    for (const Opening& o : openings) {
      const std::uint32_t other = o.roomA == r ? o.roomB : o.roomB == r ? o.roomA : r;
      if (other != r && other < rooms.size() && !seen[other]) {
        seen[other] = true;
        queue.push_back(other);
      }
    }
  }
  return order;
}

Scene buildScene(const FloorPlan& plan) {
  Scene scene;
  scene.name = plan.name;
  for (const Material& m : plan.materials) scene.addMaterial(m);
  for (std::uint32_t r = 0; r < plan.rooms.size(); ++r) {
    const Room& room = plan.rooms[r];
    const Vec3 lo(room.rect.lo.x(), room.rect.lo.y(), 0.0);
    const Vec3 hi(room.rect.hi.x(), room.rect.hi.y(), room.ceilingHeightM);
    addAxisQuad(scene, lo, Vec3(hi.x(), hi.y(), 0.0), Vec3(0, 0, 1), room.floorMaterial, Label::Floor);
    addAxisQuad(scene, Vec3(lo.x(), lo.y(), hi.z()), hi, Vec3(0, 0, -1), room.ceilingMaterial, Label::Ceiling);
    for (Side s : {Side::South, Side::North, Side::West, Side::East}) addWall(scene, plan, r, s);
  }
  for (const Opening& o : plan.openings) addReveal(scene, plan, o);
  for (std::size_t i = 0; i < plan.items.size(); ++i)
    for (const Part& p : plan.items[i].parts)
      addBox(scene, p.lo, p.hi, p.material, p.label, /*inwards=*/false, static_cast<std::uint32_t>(i + 1));
  scene.checkConsistent();
  return scene;
}

namespace {

// Reads a plan file's arrays into plan, its materials collected as the entries name them.
class PlanReader {
 public:
  PlanReader(FloorPlan& plan, const MaterialLibrary& library) : plan_(plan), library_(library) {}

  void rooms(const ConfigNode& root) {
    for (const ConfigNode& r : root.childArray("rooms")) {
      Room room;
      const std::string kind = r.require<std::string>("kind");
      bool found = false;
      for (RoomKind k :
           {RoomKind::Office, RoomKind::Corridor, RoomKind::Conference, RoomKind::OpenPlan, RoomKind::Lounge})
        if (kind == roomKindName(k)) room.kind = k, found = true;
      if (!found)
        r.fail("kind", "unknown room kind '" + kind + "'", "office, corridor, conference, open-plan or lounge");
      const auto lo = vec(r, "lo", 2), hi = vec(r, "hi", 2);
      room.rect = {Vec2(lo[0], lo[1]), Vec2(hi[0], hi[1])};
      room.ceilingHeightM = ranged(r, "ceiling_height_m", 1.8, 20.0);
      room.wallMaterial = material(r, "wall");
      room.floorMaterial = material(r, "floor");
      room.ceilingMaterial = material(r, "ceiling");
      plan_.rooms.push_back(room);
    }
  }

  void openings(const ConfigNode& root) {
    for (const ConfigNode& o : root.childArray("openings")) {
      Opening op;
      const auto rooms = o.require<std::vector<double>>("rooms");
      if (rooms.size() != 2) o.fail("rooms", "needs two room indices");
      for (double r : rooms)
        if (!(r >= 0 && r < static_cast<double>(plan_.rooms.size()) && r == std::floor(r)))
          o.fail("rooms", "room index " + formatNumber(r) + " is not one of the plan's rooms", roomIndices());
      op.roomA = static_cast<std::uint32_t>(rooms[0]);
      op.roomB = static_cast<std::uint32_t>(rooms[1]);
      const auto u = vec(o, "u", 2);
      op.u0 = u[0];
      op.u1 = u[1];
      op.heightM = ranged(o, "height_m", 0.5, 20.0);
      plan_.openings.push_back(op);
    }
  }

  void panels(const ConfigNode& root) {
    for (const ConfigNode& p : root.childArray("panels")) {
      WallPanel panel;
      panel.room = room(p);
      const std::string side = p.require<std::string>("side");
      bool found = false;
      for (Side s : {Side::South, Side::North, Side::West, Side::East})
        if (side == sideName(s)) panel.side = s, found = true;
      if (!found) p.fail("side", "unknown side '" + side + "'", "south, north, west or east");
      const auto u = vec(p, "u", 2), z = vec(p, "z", 2);
      panel.u0 = u[0];
      panel.u1 = u[1];
      panel.z0 = z[0];
      panel.z1 = z[1];
      panel.label = label(p, "label");
      panel.material = material(p, "material");
      plan_.panels.push_back(panel);
    }
  }

  void items(const ConfigNode& root) {
    for (const ConfigNode& i : root.childArray("items")) {
      Item item;
      item.room = room(i);
      item.label = label(i, "label");
      for (const ConfigNode& p : i.childArray("parts")) {
        Part part;
        const auto lo = vec(p, "lo", 3), hi = vec(p, "hi", 3);
        part.lo = Vec3(lo[0], lo[1], lo[2]);
        part.hi = Vec3(hi[0], hi[1], hi[2]);
        part.label = p.has("label") ? label(p, "label") : item.label;
        part.material = material(p, "material");
        item.parts.push_back(part);
      }
      plan_.items.push_back(std::move(item));
    }
  }

 private:
  // The plan's index of the library material `key` names (added on first use).
  std::uint16_t material(const ConfigNode& node, const std::string& key) {
    const auto name = node.require<std::string>(key);
    if (!library_.contains(name)) node.fail(key, "unknown material '" + name + "'", "a material of " + library_.file());
    for (std::size_t i = 0; i < plan_.materials.size(); ++i)
      if (plan_.materials[i].name == name) return static_cast<std::uint16_t>(i);
    plan_.materials.push_back(library_.get(name));
    return static_cast<std::uint16_t>(plan_.materials.size() - 1);
  }
  // n coordinates in metres, each within kMaxPlanCoordinateM of the origin.
  static std::vector<double> vec(const ConfigNode& node, const std::string& key, std::size_t n) {
    const auto v = node.require<std::vector<double>>(key);
    if (v.size() != n) node.fail(key, "has " + std::to_string(v.size()) + " values", std::to_string(n) + " numbers");
    for (std::size_t i = 0; i < n; ++i)
      if (!(std::abs(v[i]) <= kMaxPlanCoordinateM))
        node.fail(
            key, "element " + std::to_string(i) + " is " + formatNumber(v[i]),
            "coordinates in [-" + formatNumber(kMaxPlanCoordinateM) + ", " + formatNumber(kMaxPlanCoordinateM) + "] m");
    return v;
  }
  static double ranged(const ConfigNode& node, const std::string& key, double lo, double hi) {
    const double v = node.require<double>(key);
    if (!(v >= lo && v <= hi))
      node.fail(key, "is " + formatNumber(v) + " m",
                "a value in [" + formatNumber(lo) + ", " + formatNumber(hi) + "] m");
    return v;
  }
  // The index of one of the rooms read so far (rooms come first in a plan).
  std::uint32_t room(const ConfigNode& node) const {
    const auto r = node.require<std::uint64_t>("room");
    if (r >= plan_.rooms.size())
      node.fail("room", "room index " + std::to_string(r) + " is not one of the plan's rooms", roomIndices());
    return static_cast<std::uint32_t>(r);
  }
  std::string roomIndices() const { return "a room index in [0, " + std::to_string(plan_.rooms.size()) + ")"; }
  static Label label(const ConfigNode& node, const std::string& key) {
    try {
      return labelFromName(node.require<std::string>(key));
    } catch (const ConfigError&) {
      throw;
    } catch (const InputError& e) {
      node.fail(key, e.message(), e.context().expected);
    }
  }

  FloorPlan& plan_;
  const MaterialLibrary& library_;
};

}  // namespace

FloorPlan readPlanFile(const std::string& path, const MaterialLibrary& library) {
  return readPlan(ConfigNode::parseFile(path), library);
}

FloorPlan readPlan(const ConfigNode& root, const MaterialLibrary& library) {
  if (root.require<std::string>("format") != "batvision-plan")
    root.fail("format", "is not a batvision plan", "\"batvision-plan\"");
  if (root.require<int>("version") != 1) root.fail("version", "unsupported version", "1");
  root.get("comment", "");
  FloorPlan plan;
  plan.name = root.require<std::string>("name");
  PlanReader reader(plan, library);
  reader.rooms(root);
  reader.openings(root);
  reader.panels(root);
  reader.items(root);
  root.finish();
  plan.validate(root.file());
  return plan;
}

}  // namespace bv::scenes

#pragma once
// Floor plans: axis-aligned rooms (cells) with walls, door openings, wall panels (windows, closed
// doors), furniture and pillars, and the one function that turns a plan into a closed triangle mesh.
//
// Frame: world, z up, metres; the floor of every room is at z = 0. A room is the free interior
// box [rect.lo, rect.hi] x [0, ceilingHeightM]; walls are the faces of that box (normals inwards),
// so two neighbouring rooms are separated by a gap that is the wall's thickness. An opening joins
// two rooms through their facing walls: both faces get the hole and, when the gap is not zero, the
// reveal (jambs, lintel, floor strip) closes it, so every room stays closed: a ray from inside hits
// geometry in every direction. An opening with a zero gap and the full ceiling height merges two
// rooms into one space (an L-shaped room is two rectangles joined that way).
//
// Plans come from the procedural generator (generator.h) or from a hand-written plan file
// (`*.plan.json`, readPlanFile) so that small test scenes are readable text.
#include <cstdint>
#include <string>
#include <vector>

#include "bv/scenes/scene.h"

namespace bv {
class ConfigNode;
}  // namespace bv

namespace bv::scenes {

class MaterialLibrary;

struct Rect2 {
  Vec2 lo = Vec2::Zero();
  Vec2 hi = Vec2::Zero();
  double width() const { return hi.x() - lo.x(); }
  double depth() const { return hi.y() - lo.y(); }
  double area() const { return width() * depth(); }
  // Open-interior overlap: rectangles that only touch do not overlap.
  bool overlaps(const Rect2& o) const {
    return lo.x() < o.hi.x() && o.lo.x() < hi.x() && lo.y() < o.hi.y() && o.lo.y() < hi.y();
  }
  bool contains(const Rect2& o) const {
    return o.lo.x() >= lo.x() && o.hi.x() <= hi.x() && o.lo.y() >= lo.y() && o.hi.y() <= hi.y();
  }
  Rect2 expanded(double m) const { return {lo - Vec2(m, m), hi + Vec2(m, m)}; }
};

enum class RoomKind : std::uint8_t { Office, Corridor, Conference, OpenPlan, Lounge };
const char* roomKindName(RoomKind kind);

// The four walls of a room, named by the direction of their outward normal.
enum class Side : std::uint8_t { South /* y = lo.y */, North /* y = hi.y */, West /* x = lo.x */, East /* x = hi.x */ };

struct Room {
  RoomKind kind = RoomKind::Office;
  Rect2 rect;  // free interior, metres
  double ceilingHeightM = 2.7;
  std::uint16_t wallMaterial = 0;  // indices into FloorPlan::materials
  std::uint16_t floorMaterial = 0;
  std::uint16_t ceilingMaterial = 0;
};

// A hole through the wall between rooms a and b, u0..u1 along the wall (x for walls along x, y for
// walls along y), from the floor to heightM.
struct Opening {
  std::uint32_t roomA = 0, roomB = 0;
  double u0 = 0, u1 = 0;
  double heightM = 2.1;
};

// A flush region of a room's wall with its own material and label (a window pane, a closed door):
// u0..u1 along the wall, z0..z1 above the floor.
struct WallPanel {
  std::uint32_t room = 0;
  Side side = Side::South;
  double u0 = 0, u1 = 0, z0 = 0, z1 = 0;
  Label label = Label::Window;
  std::uint16_t material = 0;
};

// One piece of furniture (or a pillar, an open door leaf): axis-aligned boxes with outward
// normals, all with one object id in the mesh (its index in FloorPlan::items + 1).
struct Part {
  Vec3 lo = Vec3::Zero(), hi = Vec3::Zero();
  Label label = Label::Other;
  std::uint16_t material = 0;
};
struct Item {
  std::uint32_t room = 0;
  Label label = Label::Other;  // what the item is (a desk, a chair ...); parts may differ (a monitor)
  std::vector<Part> parts;
  Bounds3 bounds() const;
};

struct FloorPlan {
  std::string name;
  std::vector<Material> materials;  // possibly jittered copies of library materials
  std::vector<Room> rooms;
  std::vector<Opening> openings;
  std::vector<WallPanel> panels;
  std::vector<Item> items;

  // Throws InputError (context: `file`) when the plan cannot make a closed scene: rooms that
  // overlap, an opening whose rooms do not face each other or that is wider than their common
  // wall, a reveal that is not below both ceilings, overlapping holes or panels, items outside
  // their room or overlapping each other, a material index out of range.
  void validate(const std::string& file) const;
  // Rooms reachable from room 0 through openings (breadth-first), in visiting order.
  std::vector<std::uint32_t> reachableRooms() const;
};

// A plan's coordinates stay within a kilometre of its origin (a building's floor).
constexpr double kMaxPlanCoordinateM = 1000.0;

// The closed triangle mesh of a plan. Objects: 0 for the structure, i + 1 for items[i].
Scene buildScene(const FloorPlan& plan);

// Plan files: {"format": "batvision-plan", "version": 1, "name": ..., "rooms": [{"kind", "lo": [x, y],
// "hi": [x, y], "ceiling_height_m", "wall", "floor", "ceiling"}], "openings": [{"rooms": [a, b],
// "u": [u0, u1], "height_m"}], "panels": [{"room", "side", "u": [..], "z": [..], "label",
// "material"}], "items": [{"room", "label", "parts": [{"lo": [x, y, z], "hi": [...], "label",
// "material"}]}]}; materials are library names, sides are "south" (y = lo.y), "north", "west"
// (x = lo.x), "east". Unknown keys are errors; the plan is validated. Ranges, each refused naming
// its key: coordinates (lo, hi, u, z) in [-kMaxPlanCoordinateM, kMaxPlanCoordinateM] m, ceiling
// heights in [1.8, 20] m, opening heights in [0.5, 20] m, room indices those of the plan's rooms.
FloorPlan readPlanFile(const std::string& path, const MaterialLibrary& library);
// The same from a parsed document (root.file() names it in messages).
FloorPlan readPlan(const ConfigNode& root, const MaterialLibrary& library);

// Which walls an opening goes through: the side of room a, the side of room b, and the gap
// between their faces (the wall thickness, metres). False when the rooms do not face each other
// across at most kMaxWallThicknessM along the opening's range.
constexpr double kMaxWallThicknessM = 0.6;
bool openingSides(const FloorPlan& plan, const Opening& opening, Side& sideA, Side& sideB, double& gapM);

}  // namespace bv::scenes

#pragma once
// Rig poses on the floor of a scene, deterministic by seed.
//
// The floor is found geometrically, not by label: along the vertical line through a candidate
// (x, y), the lowest upward-facing surface that a ray from above reaches (so desk tops and
// shelves, which have floor below them, are never taken for floor). A pose is valid when
//  - the head centre, headHeightM above that floor, is inside closed geometry: a ray straight up
//    meets the front (room-facing) side of a surface;
//  - no triangle comes within clearanceRadiusM (horizontally) of the rig's vertical axis between
//    floorClearanceM and rigTopM above the floor (the car's body: it may drive under a desk top
//    that is higher than rigTopM).
// Uniform mode: independent positions and headings, uniform over the scene's xy bounds (rejection
// sampling). Trajectory mode: a car driving around: each step moves stepM forward and turns by a
// normal angle (turnSigmaRadians); blocked steps turn away (trying +-30, 60 ... degrees), and a
// trajectory that cannot go on restarts at a fresh uniform pose.
#include <cstdint>
#include <string>
#include <vector>

#include "bv/core/math.h"
#include "bv/scenes/query.h"

namespace bv {
class ConfigNode;
}

namespace bv::scenes {

struct PoseSamplerConfig {
  enum class Mode { Uniform, Trajectory };
  Mode mode = Mode::Uniform;
  int count = 16;                  // poses to return
  double headHeightM = 0.30;       // head centre above the floor (also the rig's default: sim::Rig)
  double clearanceRadiusM = 0.30;  // free radius around the rig's axis
  double floorClearanceM = 0.03;   // obstacles lower than this above the floor are ignored (thresholds)
  double rigTopM = 0.50;           // obstacles higher than this above the floor are ignored
  double stepM = 0.25;             // trajectory step; must not exceed clearanceRadiusM
  double turnSigmaRadians = 0.15;  // trajectory heading noise per step
  int maxAttemptsPerPose = 2000;   // uniform rejection sampling budget
  // Uniform poses (and a trajectory's start) that face a surface closer than this are refused: the
  // rays from the head along the heading and 20 degrees to either side all hit within it (a view
  // that is a blank wall teaches the network nothing about the room). 0 turns the test off.
  double minViewDistanceM = 1.0;

  // {"mode": "uniform"|"trajectory", "count", "head_height_m", "clearance_radius_m",
  //  "floor_clearance_m", "rig_top_m", "step_m", "turn_sigma_rad", "max_attempts_per_pose",
  //  "min_view_distance_m"}
  static PoseSamplerConfig fromConfig(const ConfigNode& node);
  // Throws ConfigError for values out of range, naming `source` (a file, or what the values came
  // from) and the key, prefixed with `keyPath` (the config object's path, "poses") when given.
  void validate(const std::string& source, const std::string& keyPath = "") const;
};

struct FloorPoint {
  bool found = false;
  double floorZ = 0.0;
};

class PoseSampler {
 public:
  // Keeps a reference to the query (and through it to the scene).
  PoseSampler(const SceneQuery& query, PoseSamplerConfig config);

  // The floor under (x, y), as described above.
  FloorPoint floorAt(const Vec2& xy) const;
  // Whether a rig at (x, y) standing on the floor there is a valid pose; its head position.
  bool valid(const Vec2& xy, Vec3* head = nullptr) const;
  // Why a rig whose head centre is at `head` (a pose a user gave) cannot be simulated; "" when it
  // can. Rejected: no floor under the head (outside the scene), a head that is not inside closed
  // geometry (below the floor, above the ceiling, or inside a solid object such as a cabinet:
  // the rays straight up and down from it must both meet the front side of a surface), and a rig
  // body that does not fit: a triangle within clearanceRadiusM of the axis between
  // floorClearanceM and rigTopM above the floor below the head (the test valid() makes). Unlike
  // valid(), the head may be at any height above that floor.
  // A free-field scene (hasFloor() false: a plate, a wall, objects in the open) has no floor to
  // stand on: there a given head is valid anywhere but inside a solid object (a ray up or down
  // from it meeting the back side of a surface).
  std::string whyInvalid(const Vec3& head) const;
  // Whether any surface could be a floor: a triangle labelled floor or facing up (normal z > 0.7).
  bool hasFloor() const { return hasFloor_; }
  // Whether a rig at `head` heading `yawRadians` faces a surface within minViewDistanceM (see the
  // config); false when the test is off.
  bool facesNearSurface(const Vec3& head, double yawRadians) const;
  // `config.count` poses. Throws InputError naming the scene when it has no floor (saying to give
  // the pose) or when no valid pose is found within the attempt budget (no room for the rig).
  std::vector<RigPose> sample(std::uint64_t seed) const;

 private:
  const SceneQuery& query_;
  PoseSamplerConfig config_;
  bool hasFloor_ = false;
};

}  // namespace bv::scenes

#include "bv/scenes/poses.h"

#include <cmath>

#include "bv/core/config.h"
#include "bv/core/error.h"
#include "bv/core/rng.h"

namespace bv::scenes {
PoseSamplerConfig PoseSamplerConfig::fromConfig(const ConfigNode& node) {
  PoseSamplerConfig c;
  const std::string mode = node.get("mode", "uniform");
  if (mode == "uniform")
    c.mode = Mode::Uniform;
  else if (mode == "trajectory")
    c.mode = Mode::Trajectory;
  else
    node.fail("mode", "unknown mode '" + mode + "'", "uniform or trajectory");
  c.count = node.get("count", c.count);
  c.headHeightM = node.get("head_height_m", c.headHeightM);
  c.clearanceRadiusM = node.get("clearance_radius_m", c.clearanceRadiusM);
  c.floorClearanceM = node.get("floor_clearance_m", c.floorClearanceM);
  c.rigTopM = node.get("rig_top_m", c.rigTopM);
  c.stepM = node.get("step_m", c.stepM);
  c.turnSigmaRadians = node.get("turn_sigma_rad", c.turnSigmaRadians);
  c.maxAttemptsPerPose = node.get("max_attempts_per_pose", c.maxAttemptsPerPose);
  c.minViewDistanceM = node.get("min_view_distance_m", c.minViewDistanceM);
  c.validate(node.file(), node.path());
  return c;
}

void PoseSamplerConfig::validate(const std::string& source, const std::string& keyPath) const {
  auto fail = [&](const std::string& field, const std::string& expected) {
    throw ConfigError("out of range", {source, keyPath.empty() ? field : keyPath + "." + field, expected});
  };
  if (count < 1 || count > 10000000) fail("count", "1 ... 10^7");
  if (!(headHeightM > 0 && headHeightM < 3)) fail("head_height_m", "(0, 3) m");
  if (!(clearanceRadiusM > 0 && clearanceRadiusM < 5)) fail("clearance_radius_m", "(0, 5) m");
  if (!(rigTopM >= headHeightM && rigTopM < 5)) fail("rig_top_m", "[head_height_m, 5) m");
  if (!(floorClearanceM >= 0 && floorClearanceM < rigTopM)) fail("floor_clearance_m", "[0, rig_top_m)");
  if (!(stepM > 0 && stepM <= clearanceRadiusM))
    fail("step_m", "(0, clearance_radius_m]: a step longer than the clearance could jump through a thin obstacle");
  if (!(turnSigmaRadians >= 0 && turnSigmaRadians <= kPi)) fail("turn_sigma_rad", "[0, pi]");
  if (maxAttemptsPerPose < 1) fail("max_attempts_per_pose", ">= 1");
  if (!(minViewDistanceM >= 0 && minViewDistanceM < 100)) fail("min_view_distance_m", "0 (off) .. 100 m");
}

PoseSampler::PoseSampler(const SceneQuery& query, PoseSamplerConfig config) : query_(query), config_(config) {
  config_.validate("pose sampler");
  const Scene& s = query_.scene();
  for (std::size_t t = 0; t < s.triangleCount() && !hasFloor_; ++t) {
    if (s.triangleLabel[t] == Label::Floor) hasFloor_ = true;
    const Vec3 a = s.vertex(s.triangles[t][0]), b = s.vertex(s.triangles[t][1]), c = s.vertex(s.triangles[t][2]);
    const Vec3 n = (b - a).cross(c - a);
    if (n.norm() > 0 && n.z() / n.norm() > 0.7) hasFloor_ = true;
  }
}

FloorPoint PoseSampler::floorAt(const Vec2& xy) const {
  const std::vector<RayHit> hits = query_.verticalHits(xy);
  const Scene& s = query_.scene();
  FloorPoint best;
  // Hits come highest first; the last upward-facing (front face seen from above) one is lowest.
  const double zTop = query_.bounds().hi.z() + 1.0;
  for (const RayHit& h : hits)
    if (h.frontFace && s.normal(h.triangle).z() > 0.7) {
      best.found = true;
      best.floorZ = zTop - h.t;
    }
  return best;
}

bool PoseSampler::valid(const Vec2& xy, Vec3* head) const {
  const FloorPoint f = floorAt(xy);
  if (!f.found) return false;
  const Vec3 h(xy.x(), xy.y(), f.floorZ + config_.headHeightM);
  const auto up = query_.closestHit(h, Vec3(0, 0, 1));
  if (!up || !up->frontFace) return false;  // open above, or inside a solid
  if (query_.cylinderBlocked(xy, f.floorZ + config_.floorClearanceM, f.floorZ + config_.rigTopM,
                             config_.clearanceRadiusM))
    return false;
  if (head) *head = h;
  return true;
}

std::string PoseSampler::whyInvalid(const Vec3& head) const {
  const Vec2 xy(head.x(), head.y());
  const auto down = query_.closestHit(head, Vec3(0, 0, -1));
  const auto up = query_.closestHit(head, Vec3(0, 0, 1));
  if (!hasFloor_) {
    if ((down && !down->frontFace) || (up && !up->frontFace)) return "the head is inside a solid object";
    return "";
  }
  if (!floorAt(xy).found) return "no floor under it: outside the scene";
  if (!down || !down->frontFace || !up || !up->frontFace)
    return "the head is not inside the room: below the floor, above the ceiling or inside a solid object";
  const double floorZ = head.z() - down->t;
  if (query_.cylinderBlocked(xy, floorZ + config_.floorClearanceM, floorZ + config_.rigTopM, config_.clearanceRadiusM))
    return "the rig does not fit: furniture or a wall within the clearance radius " +
           formatNumber(config_.clearanceRadiusM) + " m of its axis, below " + formatNumber(config_.rigTopM) +
           " m above the floor";
  return "";
}

bool PoseSampler::facesNearSurface(const Vec3& head, double yawRadians) const {
  if (config_.minViewDistanceM <= 0) return false;
  for (double offset : {-degToRad(20.0), 0.0, degToRad(20.0)}) {
    const Vec3 dir(std::cos(yawRadians + offset), std::sin(yawRadians + offset), 0.0);
    if (!query_.closestHit(head, dir, 1e-6, config_.minViewDistanceM)) return false;
  }
  return true;
}

std::vector<RigPose> PoseSampler::sample(std::uint64_t seed) const {
  const Bounds3& b = query_.bounds();
  std::vector<RigPose> poses;
  if (b.empty()) throw InputError("scene has no geometry to place the rig on", {query_.scene().name});
  if (!hasFloor_)
    throw InputError("a free-field scene (no floor to stand the rig on): give the pose",
                     {query_.scene().name, "--pose", "x,y,z,yaw"});
  Rng rng = Rng::keyed(seed, 0x9053);
  auto uniformPose = [&](RigPose& pose) {
    for (int a = 0; a < config_.maxAttemptsPerPose; ++a) {
      const Vec2 xy(rng.uniform(b.lo.x(), b.hi.x()), rng.uniform(b.lo.y(), b.hi.y()));
      const double yaw = rng.uniform(-kPi, kPi);
      Vec3 head;
      if (valid(xy, &head) && !facesNearSurface(head, yaw)) {
        pose = {head, yaw};
        return true;
      }
    }
    return false;
  };
  auto noPose = [&] {
    throw InputError("found no valid rig pose in " + std::to_string(config_.maxAttemptsPerPose) +
                         " attempts (no floor under a closed ceiling, or no room for a clearance of " +
                         std::to_string(config_.clearanceRadiusM) + " m)",
                     {query_.scene().name});
  };
  if (config_.mode == PoseSamplerConfig::Mode::Uniform) {
    for (int i = 0; i < config_.count; ++i) {
      RigPose p;
      if (!uniformPose(p)) noPose();
      poses.push_back(p);
    }
    return poses;
  }
  RigPose current;
  if (!uniformPose(current)) noPose();
  poses.push_back(current);
  while (static_cast<int>(poses.size()) < config_.count) {
    const double yaw = current.yawRadians + config_.turnSigmaRadians * rng.normal();
    bool moved = false;
    // Try the drawn heading, then turn away from obstacles in growing steps, alternating sides.
    for (int k = 0; k <= 12 && !moved; ++k) {
      const double turn = (k == 0 ? 0.0 : degToRad(30.0) * ((k + 1) / 2)) * (k % 2 ? 1.0 : -1.0);
      const double y = std::remainder(yaw + turn, 2 * kPi);
      const Vec2 xy(current.headWorld.x() + config_.stepM * std::cos(y),
                    current.headWorld.y() + config_.stepM * std::sin(y));
      Vec3 head;
      // Steps must stay on (nearly) the same floor: a car does not climb onto furniture.
      if (valid(xy, &head) && std::abs(head.z() - current.headWorld.z()) < 0.05) {
        current = {head, y};
        moved = true;
      }
    }
    if (!moved && !uniformPose(current)) noPose();
    poses.push_back(current);
  }
  return poses;
}

}  // namespace bv::scenes

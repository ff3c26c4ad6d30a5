#pragma once
// The BatVision car's rig: where the speaker, the ears (head centre) and the camera sit relative
// to each other. Every offset is in the rig frame (x forward, y left, z up; origin at the head
// centre) in metres. Defaults from docs/design.md ("The rig").
#include <array>

#include "bv/core/config.h"
#include "bv/core/math.h"
#include "bv/scenes/poses.h"

namespace bv::sim {

// How the direct sound reaches the ears (direct_path.h). Config object "rig.direct":
//   model    string  "head_shadow" (default): the near-field path around a spherical head;
//                    "hrir": the far-field HRIR of the speaker's direction (only right for a distant
//                    speaker); "none": no direct sound
//   gain_db  [l, r]  per-ear gain of the direct path on top of spreading and directivity, dB, each in
//                    [-80, 20]: what the head, the car body and the pinna take away, found by
//                    `batvision calibrate`
enum class DirectModel { HeadShadow, Hrir, None };
struct DirectPathConfig {
  DirectModel model = DirectModel::HeadShadow;
  std::array<double, 2> gainDb{0.0, 0.0};
};

struct Rig {
  // Head centre above the floor, m: 0.30, defined once, as the pose sampler's default.
  double headHeightM = scenes::PoseSamplerConfig{}.headHeightM;
  // Speaker: 12 cm ahead of and 6 cm below the head centre, facing forward - on the car's front below
  // the head, 13.4 cm from its centre, 4.7 cm outside a KEMAR-sized head. (An earlier default, 5 cm
  // ahead and 5 cm below, sat inside the head.)
  Vec3 speakerOffsetRig = Vec3(0.12, 0.0, -0.06);
  // The head as a sphere for placing the rig: nothing may sit inside it (KEMAR: about 8.75 cm).
  double headRadiusM = 0.0875;
  Vec3 cameraOffsetRig = Vec3(0.0, 0.0, 0.10);  // camera: 10 cm above the head centre, facing forward
  DirectPathConfig direct;

  Vec3 speakerWorld(const RigPose& pose) const { return worldFromRig(pose) * speakerOffsetRig; }
  Vec3 cameraWorld(const RigPose& pose) const { return worldFromRig(pose) * cameraOffsetRig; }
  Vec3 forwardWorld(const RigPose& pose) const { return rigDirectionToWorld(pose, Vec3::UnitX()); }
};

// Reads a "rig" object: head_height_m (m, default 0.30), speaker_offset_m ([x, y, z] rig frame,
// default [0.12, 0, -0.06]), camera_offset_m ([x, y, z] rig frame, default [0, 0, 0.10]),
// head_radius_m (m, default 0.0875), direct (DirectPathConfig above). A speaker or camera inside the head sphere is a
// ConfigError.
Rig parseRig(const ConfigNode& node);

}  // namespace bv::sim

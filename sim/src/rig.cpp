#include "bv/sim/rig.h"

#include <cstdio>

namespace bv::sim {
namespace {

Vec3 readVec3(const ConfigNode& node, const std::string& key, const Vec3& fallback) {
  const std::vector<double> v = node.get(key, std::vector<double>{fallback.x(), fallback.y(), fallback.z()});
  if (v.size() != 3) node.fail(key, "has " + std::to_string(v.size()) + " elements", "[x, y, z]");
  return Vec3(v[0], v[1], v[2]);
}

}  // namespace

Rig parseRig(const ConfigNode& node) {
  Rig rig;
  rig.headHeightM = node.get("head_height_m", rig.headHeightM);
  if (!(rig.headHeightM > 0.0 && rig.headHeightM < 3.0)) node.fail("head_height_m", "out of range", "0 < h < 3 m");
  rig.speakerOffsetRig = readVec3(node, "speaker_offset_m", rig.speakerOffsetRig);
  rig.cameraOffsetRig = readVec3(node, "camera_offset_m", rig.cameraOffsetRig);
  // Both sit on the car: within 2 m of the head's centre on every axis.
  for (const auto& [key, offset] : {std::pair<const char*, Vec3>{"speaker_offset_m", rig.speakerOffsetRig},
                                    {"camera_offset_m", rig.cameraOffsetRig}})
    if (!(offset.cwiseAbs().maxCoeff() <= 2.0)) {
      char message[160];
      std::snprintf(message, sizeof message, "is [%.6g, %.6g, %.6g], off the car", offset.x(), offset.y(), offset.z());
      node.fail(key, message, "each component within -2 ... 2 m of the head's centre");
    }
  rig.headRadiusM = node.get("head_radius_m", rig.headRadiusM);
  if (!(rig.headRadiusM >= 0.0 && rig.headRadiusM < 0.5)) node.fail("head_radius_m", "out of range", "0 <= r < 0.5 m");
  auto outside = [&](const char* key, const Vec3& offset, const char* what) {
    if (offset.norm() <= rig.headRadiusM) {
      char message[160];
      std::snprintf(message, sizeof message, "the %s sits inside the head (%.3f m from its centre, head radius %.4f m)",
                    what, offset.norm(), rig.headRadiusM);
      node.fail(key, message, "an offset longer than head_radius_m");
    }
  };
  const ConfigNode direct = node.child("direct");
  const std::string model = direct.get("model", "head_shadow");
  if (model == "head_shadow")
    rig.direct.model = DirectModel::HeadShadow;
  else if (model == "hrir")
    rig.direct.model = DirectModel::Hrir;
  else if (model == "none")
    rig.direct.model = DirectModel::None;
  else
    direct.fail("model", "unknown model '" + model + "'", "head_shadow, hrir or none");
  const std::vector<double> gains =
      direct.get("gain_db", std::vector<double>{rig.direct.gainDb[0], rig.direct.gainDb[1]});
  if (gains.size() != 2) direct.fail("gain_db", "has " + std::to_string(gains.size()) + " elements", "[left, right]");
  for (int e = 0; e < 2; ++e) {
    if (!(gains[e] >= -80.0 && gains[e] <= 20.0)) direct.fail("gain_db", "out of range", "each in [-80, 20] dB");
    rig.direct.gainDb[e] = gains[e];
  }
  outside("speaker_offset_m", rig.speakerOffsetRig, "speaker");
  outside("camera_offset_m", rig.cameraOffsetRig, "camera");
  return rig;
}

}  // namespace bv::sim

#pragma once
// The shipped default simulation config: the calibration against the real BatVision V2 sample
// (scripts/configs/bv2_sample_calibrated.json, compiled in; `batvision calibrate` refits it). The
// commands' default config, and the best estimate of the real rig's chirp.
#include <string>

namespace bv::sim {

const std::string& shippedCalibratedConfig();
inline constexpr const char* kShippedCalibratedConfigName = "<built-in: scripts/configs/bv2_sample_calibrated.json>";

}  // namespace bv::sim

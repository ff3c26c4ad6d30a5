#pragma once
// A simulation config small enough for tests yet running every stage of generation.
namespace bv::testing {

constexpr const char* kFastConfig = R"({
  "rays": 1500, "duration_s": 0.08, "specular_order": 2,
  "synthesis": {"filter_length": 1023},
  "binaural": {"diffuse_directions": 16},
  "camera": {"width": 48, "height": 27},
  "recording": {"sensor": {"frames": 6000}}
})";

}  // namespace bv::testing

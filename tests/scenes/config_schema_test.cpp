// The scene spec's and the pose sampler's every key, from their own parsers, against the values no
// key may hold (tests/config_schema.h): what `preset:office?...`, a scene file's "office" object and
// a dataset config's "poses" object are read with.
#include "../config_schema.h"

#include "bv/core/config.h"
#include "bv/scenes/generator.h"
#include "bv/scenes/poses.h"

namespace bv::scenes {
namespace {

TEST(ConfigSchema, EveryOfficeParameterHasARangeAndAType) {
  testing::walkSchema("office.json", [](const ConfigNode& n) { OfficeParams::fromConfig(n).validate("office.json"); });
}

TEST(ConfigSchema, EveryPoseSamplerKeyHasARangeAndAType) {
  testing::walkSchema("poses.json",
                      [](const ConfigNode& n) { PoseSamplerConfig::fromConfig(n).validate("poses.json"); });
}

}  // namespace
}  // namespace bv::scenes

// The training config's every key, from its own parser, against the values no key may hold
// (tests/config_schema.h).
#include "bv/model/training.h"

#include "../config_schema.h"

namespace bv::model {
namespace {

TEST(ConfigSchema, EveryTrainingKeyHasARangeAndAType) {
  testing::walkSchema("train.json", [](const ConfigNode& n) { (void)TrainConfig::fromConfig(n); });
}

}  // namespace
}  // namespace bv::model

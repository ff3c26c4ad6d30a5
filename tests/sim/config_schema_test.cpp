// The simulation config's every key, from its own parser, against the values no key may hold
// (tests/config_schema.h).
#include "../config_schema.h"

#include "bv/sim/simulator.h"

namespace bv::sim {
namespace {

TEST(ConfigSchema, EverySimulationKeyHasARangeAndAType) {
  testing::walkSchema("sim.json", [](const ConfigNode& n) { (void)SimulationConfig::fromConfig(n); });
}

}  // namespace
}  // namespace bv::sim

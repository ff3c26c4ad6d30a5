// libFuzzer target: a simulation config (JSON text through ConfigNode and every section's checks).
#include "bv/core/config.h"
#include "bv/sim/simulator.h"

#include "fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return bv::fuzz::guarded([&] {
    const bv::ConfigNode node =
        bv::ConfigNode::parseString(std::string(reinterpret_cast<const char*>(data), size), "fuzz.json");
    (void)bv::sim::SimulationConfig::fromConfig(node);
  });
}

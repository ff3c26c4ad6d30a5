// libFuzzer target: a floor plan (*.plan.json) read and built into a scene.
#include "bv/scenes/materials.h"
#include "bv/scenes/plan.h"

#include "fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return bv::fuzz::guarded([&] {
    const bv::scenes::FloorPlan plan = bv::scenes::readPlanFile(bv::fuzz::writeInput(data, size, ".plan.json"),
                                                                bv::scenes::MaterialLibrary::shipped());
    (void)bv::scenes::buildScene(plan);
  });
}

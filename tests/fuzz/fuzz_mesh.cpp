// libFuzzer target: a mesh file (OBJ through assimp and batvision's import checks).
#include "bv/scenes/mesh_io.h"
#include "fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return bv::fuzz::guarded([&] {
    bv::scenes::ImportOptions o;
    o.defaultMaterial = "concrete_wall";
    o.useSidecar = false;
    (void)bv::scenes::importMesh(bv::fuzz::writeInput(data, size, ".obj"), o);
  });
}

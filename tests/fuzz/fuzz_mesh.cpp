// libFuzzer target: a glTF file on disk through importMesh: the hierarchy guard on files, the
// confined IO system (every buffer or image URI resolved inside the mesh's folder or refused) and
// batvision's import checks. glTF, not OBJ: assimp's OBJ reader fills two 16 MiB buffers for every
// file, which would hold this target to a few hundred inputs a minute (fuzz_obj reads OBJ bytes).
#include "bv/scenes/mesh_io.h"

#include "fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return bv::fuzz::guarded([&] {
    bv::scenes::ImportOptions o;
    o.defaultMaterial = "concrete_wall";
    o.useSidecar = false;
    (void)bv::scenes::importMesh(bv::fuzz::writeInput(data, size, ".gltf"), o);
  });
}

// libFuzzer target: a .obj mesh from memory (importMeshBytes: assimp's in-memory reading, the
// glTF node-hierarchy guard, the refusal of any other file it names, batvision's checks).
#include "bv/scenes/mesh_io.h"

#include "fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return bv::fuzz::guarded([&] {
    bv::scenes::ImportOptions o;
    o.defaultMaterial = "concrete_wall";
    (void)bv::scenes::importMeshBytes(std::string(reinterpret_cast<const char*>(data), size), "fuzz.obj", o);
  });
}

#pragma once
// What the parts of mesh_io.h share (scenes/src: mesh_import.cpp reads a mesh through assimp,
// gltf_hierarchy.cpp guards assimp against a glTF's node hierarchy, mesh_sidecar.cpp writes and
// applies the sidecar, mesh_export.cpp writes glTF/GLB/OBJ): the file-name conventions and the
// y-up conversion, which import and export must agree on.
#include <assimp/vector3.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <string>

#include "bv/scenes/scene.h"

namespace bv::scenes::detail {

inline std::string lowerExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

inline bool yUpByDefault(const std::string& path) {
  const std::string ext = lowerExtension(path);
  return ext == ".gltf" || ext == ".glb" || ext == ".obj";
}

// World (z up) to file (y up) and back; both exact in floating point.
inline aiVector3D toYUp(const Vertex& v) {
  return aiVector3D(v.x, v.z, -v.y);
}
inline Vertex fromYUp(const aiVector3D& p) {
  return {p.x, -p.z, p.y, 0.0f};
}

// The sidecar document of `scene` exported as `meshFile` (its name beside the sidecar).
std::string sidecarJson(const Scene& scene, const std::string& meshFile, bool yUp);

// The JSON of a glTF: a .gltf's bytes, or a .glb's first chunk (empty when the bytes are not a
// glTF 2 binary: assimp says what is wrong with them). `source` names the file in messages.
std::string gltfJson(const std::string& bytes, bool binary, const std::string& source);
// Refuses a glTF node hierarchy assimp would recurse through too deeply or forever (a cycle).
void checkGltfHierarchyJson(const std::string& text, const std::string& path);
// The same guard on a file: a .gltf whole, a .glb's header and JSON chunk only; other formats pass.
void checkGltfNodeHierarchy(const std::string& path);

}  // namespace bv::scenes::detail

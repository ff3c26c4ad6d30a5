#pragma once
// Mesh import (assimp: OBJ/MTL, PLY, glTF/GLB, FBX, STL, and whatever else assimp reads) and
// export (glTF/GLB, OBJ/MTL), with a JSON sidecar that carries what mesh formats cannot: the full
// acoustic materials and the per-triangle labels and objects, so that a generated scene exported
// and imported again is the same scene (same triangles in the same order, same materials).
//
// Sidecar: "<mesh path>.scene.json" next to the mesh ("office.glb.scene.json"). It records the triangle
// count and a checksum of the triangle corners (world frame, float32 bits); on import a sidecar
// that does not match its mesh is an error (delete it to map materials by name instead).
//
// Frames: the scene is z up, metres. glTF is y up by specification and Blender's OBJ exchange is
// y up by default, so export writes y-up files for .gltf/.glb/.obj ((x, y, z) -> (x, z, -y),
// exact in floating point) and import converts back; other formats are taken as z up unless told.
#include <cstddef>
#include <map>
#include <optional>
#include <string>

#include "bv/scenes/materials.h"
#include "bv/scenes/scene.h"

namespace bv::scenes {

enum class UpAxis { Auto, Y, Z };

struct ImportOptions {
  double unitScale = 1.0;        // metres per file unit (0.01 for centimetres, 0.001 for millimetres)
  UpAxis upAxis = UpAxis::Auto;  // Auto: the sidecar's, else Y for .gltf/.glb/.obj, Z otherwise
  std::string mappingFile;       // name-pattern rules; empty: the shipped scenes/data/material_mapping.json
  std::string libraryFile;       // material library; empty: the shipped one
  std::optional<std::string> defaultMaterial;  // for names no rule maps (counted in the report)
  bool useSidecar = true;
  double maxExtentM = 2000.0;  // larger scenes are rejected (a unit mistake, most likely)
  double minExtentM = 0.05;    // so are smaller ones
};

struct ImportReport {
  std::size_t inputTriangles = 0;                     // after triangulation
  std::size_t degenerateDropped = 0;                  // zero-area or repeated-index triangles, dropped
  std::size_t nonTrianglePrimitives = 0;              // points and lines, ignored
  std::size_t defaultedTriangles = 0;                 // triangles given the default material
  std::map<std::string, std::size_t> defaultedNames;  // "material / object" -> triangles
  bool usedSidecar = false;
};

// Throws InputError naming the file for: a file assimp cannot read (its message included), an
// empty mesh, NaN/inf positions, out-of-range indices, absurd extents, unmapped names (without a
// default), a sidecar that does not match.
Scene importMesh(const std::string& path, const ImportOptions& options = {}, ImportReport* report = nullptr);
// The same import from bytes in memory (the fuzzers' entry, and meshes that come from no folder):
// `name` gives the format by its extension (.obj, .gltf, .glb) and names the mesh in messages. No
// sidecar is read, and a mesh that refers to another file (an .mtl, an external buffer or image)
// is refused naming it; embedded (data: URI or GLB) buffers are read.
Scene importMeshBytes(const std::string& bytes, const std::string& name, const ImportOptions& options = {},
                      ImportReport* report = nullptr);

// Writes the mesh (format from the extension: .glb, .gltf, .obj) and its sidecar, each atomically.
// Materials are named and carry the albedo as their diffuse colour, so the files open in Blender
// or MeshLab. Throws InputError for an unsupported extension, IoError when writing fails.
void exportScene(const Scene& scene, const std::string& path);

std::string sidecarPath(const std::string& meshPath);
// Gives an imported scene the materials, labels and objects of a sidecar document (root.file()
// names it in messages, `meshPath` the mesh it must match: triangle count and geometry checksum).
void applySidecar(Scene& scene, const ConfigNode& root, const std::string& meshPath);
// The checksum recorded in sidecars (FNV-1a over the float32 corners of every triangle in order).
std::string geometryChecksum(const Scene& scene);

}  // namespace bv::scenes

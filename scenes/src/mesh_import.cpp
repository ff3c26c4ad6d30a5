// Import (mesh_io.h): a mesh read through assimp, confined to its own folder (or to no file at
// all, from memory), and converted to a scene: world frame, metres, materials mapped by name or
// given by the sidecar.
#include <assimp/BaseImporter.h>
#include <assimp/DefaultIOSystem.h>
#include <assimp/IOStream.hpp>
#include <assimp/Importer.hpp>
#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "bv/core/config.h"
#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/scenes/mesh_io.h"

#include "mesh_io_detail.h"

namespace bv::scenes {
namespace {

namespace fs = std::filesystem;

// assimp 5.2's MTL reader writes through its current material, which is null before the first
// `newmtl`: a material library whose first statement is anything else ("norm...", "map_Kd ...",
// "Kd 1 1 1") crashes it (found by the obj fuzzer). Such a library is refused before assimp reads
// it; the text says which line. Empty when the library starts as it must.
std::string mtlStatementBeforeNewmtl(const std::string& text) {
  std::size_t line = 0;
  for (std::size_t at = 0; at < text.size();) {
    const std::size_t end = std::min(text.find('\n', at), text.size());
    ++line;
    std::size_t b = at;
    while (b < end && (text[b] == ' ' || text[b] == '\t' || text[b] == '\r')) ++b;
    if (b < end && text[b] != '#') {
      if (text.compare(b, 6, "newmtl") == 0) return "";
      return "line " + std::to_string(line) +
             " has a statement before any newmtl (a material library starts with newmtl)";
    }
    at = end + 1;
  }
  return "";
}

// The files a mesh refers to (glTF buffers and images, an OBJ's material library) are read only
// from the mesh's own folder or below it: a URI such as "../../etc/passwd" or "/etc/passwd" is
// refused (and remembered, so the import fails naming it) instead of followed.
class ConfinedIOSystem : public Assimp::DefaultIOSystem {
 public:
  explicit ConfinedIOSystem(const std::filesystem::path& base)
      : base_(std::filesystem::absolute(base.empty() ? std::filesystem::path(".") : base).lexically_normal()) {}
  bool Exists(const char* file) const override { return inside(file) && Assimp::DefaultIOSystem::Exists(file); }
  Assimp::IOStream* Open(const char* file, const char* mode = "rb") override {
    if (!inside(file)) {
      if (refused_.empty()) refused_ = file;
      return nullptr;
    }
    if (badMaterialFile(file)) return nullptr;
    return Assimp::DefaultIOSystem::Open(file, mode);
  }
  const std::string& refused() const { return refused_; }
  // A material library assimp must not parse (see mtlStatementBeforeNewmtl), with what is wrong.
  const std::string& badMaterial() const { return badMaterial_; }
  const std::filesystem::path& base() const { return base_; }

 private:
  bool inside(const char* file) const {
    const std::filesystem::path rel = std::filesystem::absolute(file).lexically_normal().lexically_relative(base_);
    const bool ok = !rel.empty() && *rel.begin() != "..";
    if (!ok && refused_.empty()) refused_ = file;
    return ok;
  }
  bool badMaterialFile(const char* file) {
    std::string ext = std::filesystem::path(file).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    if (ext != ".mtl" || !Assimp::DefaultIOSystem::Exists(file)) return false;
    const std::string why = mtlStatementBeforeNewmtl(readFile(file));
    if (why.empty()) return false;
    if (badMaterial_.empty()) badMaterial_ = std::string(file) + ": " + why;
    return true;
  }
  std::filesystem::path base_;
  mutable std::string refused_;
  std::string badMaterial_;
};

// An in-memory mesh refers to no other file: every name assimp asks for besides the mesh itself
// (an OBJ's .mtl, a glTF's external buffer or image) is refused and remembered, as ConfinedIOSystem
// refuses names outside the mesh's folder.
class NoFilesIOSystem : public Assimp::IOSystem {
 public:
  bool Exists(const char* file) const override {
    if (refused_.empty()) refused_ = file;
    return false;
  }
  char getOsSeparator() const override { return '/'; }
  Assimp::IOStream* Open(const char* file, const char* /*mode*/) override {
    if (refused_.empty()) refused_ = file;
    return nullptr;
  }
  void Close(Assimp::IOStream* stream) override { delete stream; }
  const std::string& refused() const { return refused_; }

 private:
  mutable std::string refused_;
};

// Only the readers of the mesh's own format: assimp otherwise falls back to every reader whose
// signature test passes, so that a broken .gltf could come back read as an OBJ (and cost the OBJ
// reader's two 16 MiB buffers to find out). An extension no reader claims keeps them all.
void keepReadersOf(Assimp::Importer& importer, const std::string& dotExtension) {
  const std::string ext = dotExtension.empty() ? "" : dotExtension.substr(1);
  std::vector<Assimp::BaseImporter*> others;
  bool claimed = false;
  for (std::size_t i = 0; i < importer.GetImporterCount(); ++i) {
    Assimp::BaseImporter* reader = importer.GetImporter(i);
    std::set<std::string> extensions;
    reader->GetExtensionList(extensions);
    if (extensions.count(ext))
      claimed = true;
    else
      others.push_back(reader);
  }
  if (!claimed) return;
  for (Assimp::BaseImporter* reader : others) {
    importer.UnregisterLoader(reader);
    delete reader;  // an unregistered reader is no longer the importer's to delete
  }
}

// The shipped name-pattern rules over the shipped library, read once (the fuzzers import thousands
// of meshes a second); a copy is taken because an import may set its default material.
const MaterialMapping& shippedMapping() {
  static const MaterialMapping mapping = MaterialMapping::load(defaultMappingPath(), MaterialLibrary::shipped());
  return mapping;
}

// The axis convention of a mesh named `path` (its sidecar's, when it has one and it is used).
bool meshYUp(const std::string& path, const ImportOptions& options, const std::string* sidecar) {
  bool yUp = detail::yUpByDefault(path);
  if (options.upAxis == UpAxis::Y) yUp = true;
  if (options.upAxis == UpAxis::Z) yUp = false;
  if (options.upAxis == UpAxis::Auto && sidecar) {
    const ConfigNode peek = ConfigNode::parseFile(*sidecar);
    yUp = peek.get("up_axis", yUp ? "y" : "z") == "y";
  }
  return yUp;
}

// The name-pattern rules an import without a sidecar maps its material and object names with,
// over `lib`, with the options' default material for names no rule maps.
MaterialMapping nameMapping(const ImportOptions& options, const MaterialLibrary& lib, const std::string& path) {
  MaterialMapping mapping =
      options.mappingFile.empty() && options.libraryFile.empty()
          ? shippedMapping()
          : MaterialMapping::load(options.mappingFile.empty() ? defaultMappingPath() : options.mappingFile, lib);
  if (options.defaultMaterial) {
    if (!lib.contains(*options.defaultMaterial)) {
      std::string known;
      for (const Material& m : lib.materials()) known += (known.empty() ? "" : ", ") + m.name;
      throw InputError("unknown material '" + *options.defaultMaterial + "' (not in " + lib.file() + ")",
                       {path, "default material", "one of: " + known});
    }
    mapping.setDefault(options.defaultMaterial);
  }
  return mapping;
}

// A node of assimp's hierarchy with its transform to the file's frame.
struct PlacedNode {
  const aiNode* node;
  aiMatrix4x4 transform;
};

// Every node, depth-first with children in file order.
std::vector<PlacedNode> nodesDepthFirst(const aiScene* ai) {
  std::vector<PlacedNode> stack{{ai->mRootNode, ai->mRootNode->mTransformation}};
  std::vector<PlacedNode> order;
  while (!stack.empty()) {
    PlacedNode p = stack.back();
    stack.pop_back();
    order.push_back(p);
    for (unsigned c = p.node->mNumChildren; c-- > 0;)
      stack.push_back({p.node->mChildren[c], p.transform * p.node->mChildren[c]->mTransformation});
  }
  return order;
}

// What every mesh of one import is read with. `path` names the mesh in messages; `mapping` is
// empty when a sidecar gives the materials.
struct MeshReader {
  const aiScene* ai;
  const std::string& path;
  const ImportOptions& options;
  bool yUp;
  const MaterialLibrary& lib;
  const std::optional<MaterialMapping>& mapping;
  ImportReport& rep;
};

// The material and label the mapping gives a mesh's `tris` triangles (material 0, Other without
// a mapping), counted in the report when defaulted.
std::pair<std::uint16_t, Label> meshMaterial(const MeshReader& r, const aiMesh* mesh, const std::string& objectName,
                                             std::size_t tris, Scene& scene) {
  std::string materialName;
  if (mesh->mMaterialIndex < r.ai->mNumMaterials) {
    aiString n;
    if (r.ai->mMaterials[mesh->mMaterialIndex]->Get(AI_MATKEY_NAME, n) == AI_SUCCESS) materialName = n.C_Str();
  }
  std::uint16_t material = 0;
  Label label = Label::Other;
  if (r.mapping) {
    const MaterialMapping::Match match = r.mapping->map(materialName, objectName, r.path);
    material = scene.addMaterial(r.lib.get(match.material));
    label = match.label;
    if (match.defaulted) {
      r.rep.defaultedTriangles += tris;
      r.rep.defaultedNames[materialName + " / " + objectName] += tris;
    }
  }
  return {material, label};
}

// The mesh's vertices in world (z-up) metres, appended to the scene's.
void appendVertices(const MeshReader& r, const PlacedNode& p, const aiMesh* mesh, const std::string& meshName,
                    Scene& scene) {
  const bool identity = p.transform.IsIdentity();
  for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
    aiVector3D q = identity ? mesh->mVertices[v] : p.transform * mesh->mVertices[v];
    if (!std::isfinite(q.x) || !std::isfinite(q.y) || !std::isfinite(q.z))
      throw InputError("vertex " + std::to_string(v) + " of mesh '" + meshName + "' is not finite (NaN or inf)",
                       {r.path});
    if (r.options.unitScale != 1.0) q *= static_cast<ai_real>(r.options.unitScale);
    scene.vertices.push_back(r.yUp ? detail::fromYUp(q) : Vertex{q.x, q.y, q.z, 0.0f});
  }
}

// The mesh's triangles over its vertices from `base` on, degenerate ones dropped; its points and
// lines only counted.
void appendTriangles(const MeshReader& r, const aiMesh* mesh, const std::string& meshName, unsigned meshIndex,
                     std::uint32_t base, std::pair<std::uint16_t, Label> attributes, Scene& scene) {
  for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
    const aiFace& face = mesh->mFaces[f];
    if (face.mNumIndices != 3) {
      ++r.rep.nonTrianglePrimitives;
      continue;
    }
    ++r.rep.inputTriangles;
    Triangle tri;
    for (int c = 0; c < 3; ++c) {
      if (face.mIndices[c] >= mesh->mNumVertices)
        throw InputError("face " + std::to_string(f) + " of mesh '" + meshName + "' has vertex index " +
                             std::to_string(face.mIndices[c]) + " out of range (" + std::to_string(mesh->mNumVertices) +
                             " vertices)",
                         {r.path});
      tri[c] = base + face.mIndices[c];
    }
    const Vec3 a = scene.vertex(tri[0]), b = scene.vertex(tri[1]), c = scene.vertex(tri[2]);
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] || (b - a).cross(c - a).norm() < 2e-12) {
      ++r.rep.degenerateDropped;
      continue;
    }
    scene.triangles.push_back(tri);
    scene.triangleMaterial.push_back(attributes.first);
    scene.triangleLabel.push_back(attributes.second);
    scene.triangleObject.push_back(meshIndex);
  }
}

// Mesh `meshIndex` of node `p`, with its material, vertices and triangles, appended to the scene.
void appendMesh(const MeshReader& r, const PlacedNode& p, unsigned meshIndex, Scene& scene) {
  if (meshIndex >= r.ai->mNumMeshes) throw InputError("node refers to a missing mesh", {r.path});
  const aiMesh* mesh = r.ai->mMeshes[meshIndex];
  const std::string meshName = mesh->mName.length ? mesh->mName.C_Str() : "";
  const std::string objectName = p.node->mName.length ? p.node->mName.C_Str() : meshName;
  std::size_t tris = 0;
  for (unsigned f = 0; f < mesh->mNumFaces; ++f) tris += mesh->mFaces[f].mNumIndices == 3;
  if (tris == 0) {  // points or lines only: nothing to map a material to (an all-empty mesh fails later)
    r.rep.nonTrianglePrimitives += mesh->mNumFaces;
    return;
  }
  const std::pair<std::uint16_t, Label> attributes = meshMaterial(r, mesh, objectName, tris, scene);
  const auto base = static_cast<std::uint32_t>(scene.vertices.size());
  appendVertices(r, p, mesh, meshName, scene);
  appendTriangles(r, mesh, meshName, meshIndex, base, attributes, scene);
}

// Refuses an imported scene with no triangles or an implausible extent.
void checkImported(const Scene& scene, const std::string& path, const ImportOptions& options, const ImportReport& rep) {
  if (scene.triangleCount() == 0)
    throw InputError(rep.degenerateDropped > 0 ? "mesh has no triangles left after dropping " +
                                                     std::to_string(rep.degenerateDropped) + " degenerate ones"
                                               : std::string("mesh is empty: no triangles"),
                     {path});
  const double extent = scene.bounds().extent().maxCoeff();
  if (extent > options.maxExtentM || extent < options.minExtentM)
    throw InputError("scene extent " + std::to_string(extent) +
                         " m is implausible (check the unit scale: 0.01 for cm, "
                         "0.001 for mm)",
                     {path, "unit_scale",
                      "an extent between " + std::to_string(options.minExtentM) + " and " +
                          std::to_string(options.maxExtentM) + " m"});
}

// assimp's scene as batvision's: triangles in world (z-up) metres with their materials, labels and
// objects, every vertex and index checked. `path` names the mesh in messages.
Scene sceneFromAssimp(const aiScene* ai, const std::string& path, const ImportOptions& options, bool yUp,
                      bool haveSidecar, ImportReport& rep) {
  const MaterialLibrary loadedLib =
      options.libraryFile.empty() ? MaterialLibrary{} : MaterialLibrary::load(options.libraryFile);
  const MaterialLibrary& lib = options.libraryFile.empty() ? MaterialLibrary::shipped() : loadedLib;
  std::optional<MaterialMapping> mapping;
  if (!haveSidecar) mapping = nameMapping(options, lib, path);
  const MeshReader reader{ai, path, options, yUp, lib, mapping, rep};
  Scene scene;
  scene.name = fs::path(path).stem().string();
  for (const PlacedNode& p : nodesDepthFirst(ai))
    for (unsigned k = 0; k < p.node->mNumMeshes; ++k) appendMesh(reader, p, p.node->mMeshes[k], scene);
  checkImported(scene, path, options, rep);
  return scene;
}

void checkUnitScale(const ImportOptions& options, const std::string& path) {
  if (!(options.unitScale > 0 && std::isfinite(options.unitScale)))
    throw InputError("unit scale must be a positive number", {path, "unit_scale"});
}

constexpr unsigned kImportSteps = aiProcess_Triangulate | aiProcess_SortByPType;

}  // namespace

Scene importMesh(const std::string& path, const ImportOptions& options, ImportReport* report) {
  ImportReport local;
  ImportReport& rep = report ? *report : local;
  rep = ImportReport{};
  if (!fileExists(path)) throw IoError("mesh file not found", {path});
  checkUnitScale(options, path);
  const std::string sidecar = sidecarPath(path);
  const bool haveSidecar = options.useSidecar && fileExists(sidecar);
  const bool yUp = meshYUp(path, options, haveSidecar ? &sidecar : nullptr);

  detail::checkGltfNodeHierarchy(path);
  Assimp::Importer importer;
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, 0);
  keepReadersOf(importer, detail::lowerExtension(path));
  auto* io = new ConfinedIOSystem(std::filesystem::path(path).parent_path());
  importer.SetIOHandler(io);  // the importer owns it
  const aiScene* ai = importer.ReadFile(path, kImportSteps);
  if (!io->refused().empty())
    throw InputError("names " + io->refused() + ", outside the mesh's folder " + io->base().string() +
                         " (a mesh's buffers, images and material files must lie beside it)",
                     {path});
  if (!io->badMaterial().empty()) throw InputError("its material library " + io->badMaterial(), {path});
  if (!ai || !ai->mRootNode) throw InputError(std::string("cannot read mesh: ") + importer.GetErrorString(), {path});
  Scene scene = sceneFromAssimp(ai, path, options, yUp, haveSidecar, rep);
  if (haveSidecar) {
    applySidecar(scene, ConfigNode::parseFile(sidecar), path);
    rep.usedSidecar = true;
  }
  scene.checkConsistent();
  return scene;
}

Scene importMeshBytes(const std::string& bytes, const std::string& name, const ImportOptions& options,
                      ImportReport* report) {
  ImportReport local;
  ImportReport& rep = report ? *report : local;
  rep = ImportReport{};
  checkUnitScale(options, name);
  const std::string ext = detail::lowerExtension(name);
  if (ext != ".obj" && ext != ".gltf" && ext != ".glb")
    throw InputError("cannot read a mesh from memory in this format", {name, "", ".obj, .gltf or .glb"});
  if (bytes.empty()) throw InputError("mesh is empty: no bytes", {name});
  if (ext != ".obj") detail::checkGltfHierarchyJson(detail::gltfJson(bytes, ext == ".glb", name), name);
  // An OBJ's material library is another file; refused here, before assimp, whose memory reader
  // would otherwise fall back to reading the OBJ's own bytes as its material library.
  if (ext == ".obj")
    for (std::size_t at = 0; at < bytes.size();) {
      const std::size_t end = std::min(bytes.find('\n', at), bytes.size());
      std::size_t b = at;
      while (b < end && (bytes[b] == ' ' || bytes[b] == '\t')) ++b;
      if (bytes.compare(b, 6, "mtllib") == 0)
        throw InputError("names a material library (" + bytes.substr(b, std::min<std::size_t>(end - b, 80)) +
                             "): a mesh read from memory cannot refer to other files",
                         {name});
      at = end + 1;
    }
  Assimp::Importer importer;
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, 0);
  keepReadersOf(importer, ext);
  auto* io = new NoFilesIOSystem;
  importer.SetIOHandler(io);  // the importer owns it
  const aiScene* ai = importer.ReadFileFromMemory(bytes.data(), bytes.size(), kImportSteps, ext.c_str() + 1);
  if (!io->refused().empty())
    throw InputError("names " + io->refused() + ": a mesh read from memory cannot refer to other files", {name});
  if (!ai || !ai->mRootNode) throw InputError(std::string("cannot read mesh: ") + importer.GetErrorString(), {name});
  Scene scene = sceneFromAssimp(ai, name, options, meshYUp(name, options, nullptr), false, rep);
  scene.checkConsistent();
  return scene;
}

}  // namespace bv::scenes

// Export (mesh_io.h): the scene as glTF/GLB (through tinygltf) or OBJ/MTL (through assimp), one mesh
// per run of triangles with the same material, label and object, staged in a private folder
// with its sidecar and moved into place.
#include <assimp/Exporter.hpp>
#include <assimp/material.h>
#include <assimp/scene.h>
#include <nlohmann/json.hpp>
#include <tiny_gltf.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <numeric>
#include <string>
#include <vector>

#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/scenes/mesh_io.h"

#include "mesh_io_detail.h"

namespace bv::scenes {
namespace {

namespace fs = std::filesystem;

struct Run {
  std::size_t begin, end;
};

std::vector<Run> attributeRuns(const Scene& s) {
  std::vector<Run> runs;
  for (std::size_t t = 0; t < s.triangleCount(); ++t) {
    if (runs.empty() || s.triangleMaterial[t] != s.triangleMaterial[t - 1] ||
        s.triangleLabel[t] != s.triangleLabel[t - 1] || s.triangleObject[t] != s.triangleObject[t - 1])
      runs.push_back({t, t + 1});
    else
      runs.back().end = t + 1;
  }
  return runs;
}

// One mesh per attribute run, over its own vertices.
struct RunMesh {
  std::string name;
  std::uint16_t material = 0;
  std::vector<std::uint32_t> vertices;  // scene vertex ids, in first-use order
  std::vector<std::uint32_t> indices;   // 3 per triangle, into `vertices`
};

std::vector<RunMesh> runMeshes(const Scene& scene) {
  const std::vector<Run> runs = attributeRuns(scene);
  std::vector<RunMesh> out(runs.size());
  std::vector<std::int64_t> local(scene.vertices.size(), -1);
  for (std::size_t r = 0; r < runs.size(); ++r) {
    const Run& run = runs[r];
    RunMesh& m = out[r];
    m.name = std::string(labelName(scene.triangleLabel[run.begin])) + "_" +
             std::to_string(scene.triangleObject[run.begin]) + "_" + std::to_string(r);
    m.material = scene.triangleMaterial[run.begin];
    for (std::size_t t = run.begin; t < run.end; ++t)
      for (std::uint32_t v : scene.triangles[t]) {
        if (local[v] < 0) {
          local[v] = static_cast<std::int64_t>(m.vertices.size());
          m.vertices.push_back(v);
        }
        m.indices.push_back(static_cast<std::uint32_t>(local[v]));
      }
    for (std::uint32_t v : m.vertices) local[v] = -1;
  }
  return out;
}

std::unique_ptr<aiScene> assimpScene(const Scene& scene, const std::vector<RunMesh>& meshes, bool yUp) {
  auto ai = std::make_unique<aiScene>();
  ai->mRootNode = new aiNode("scene");
  ai->mNumMaterials = static_cast<unsigned>(scene.materials.size());
  ai->mMaterials = new aiMaterial*[ai->mNumMaterials];
  for (std::size_t m = 0; m < scene.materials.size(); ++m) {
    auto* mat = new aiMaterial();
    aiString name(scene.materials[m].name);
    mat->AddProperty(&name, AI_MATKEY_NAME);
    const float a = scene.materials[m].albedo;
    aiColor4D colour(a, a, a, 1.0f);
    mat->AddProperty(&colour, 1, AI_MATKEY_COLOR_DIFFUSE);
    mat->AddProperty(&colour, 1, AI_MATKEY_BASE_COLOR);
    ai->mMaterials[m] = mat;
  }
  ai->mNumMeshes = static_cast<unsigned>(meshes.size());
  ai->mMeshes = new aiMesh*[meshes.size()];
  ai->mRootNode->mNumChildren = static_cast<unsigned>(meshes.size());
  ai->mRootNode->mChildren = new aiNode*[meshes.size()];
  for (std::size_t r = 0; r < meshes.size(); ++r) {
    const RunMesh& m = meshes[r];
    auto* mesh = new aiMesh();
    mesh->mName = aiString(m.name);
    mesh->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
    mesh->mMaterialIndex = m.material;
    mesh->mNumVertices = static_cast<unsigned>(m.vertices.size());
    mesh->mVertices = new aiVector3D[m.vertices.size()];
    for (std::size_t i = 0; i < m.vertices.size(); ++i) {
      const Vertex& v = scene.vertices[m.vertices[i]];
      mesh->mVertices[i] = yUp ? detail::toYUp(v) : aiVector3D(v.x, v.y, v.z);
    }
    mesh->mNumFaces = static_cast<unsigned>(m.indices.size() / 3);
    mesh->mFaces = new aiFace[mesh->mNumFaces];
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      mesh->mFaces[f].mNumIndices = 3;
      mesh->mFaces[f].mIndices = new unsigned[3]{m.indices[3 * f], m.indices[3 * f + 1], m.indices[3 * f + 2]};
    }
    ai->mMeshes[r] = mesh;
    auto* node = new aiNode(m.name);
    node->mParent = ai->mRootNode;
    node->mNumMeshes = 1;
    node->mMeshes = new unsigned[1]{static_cast<unsigned>(r)};
    ai->mRootNode->mChildren[r] = node;
  }
  return ai;
}

// glTF 2.0 through tinygltf, not assimp: Debian's assimp (5.2) grows the exporter's buffer by the
// exact amount for every accessor, so a large scene's export was quadratic. The same content
// assimp wrote: a root node "scene" with one child node and mesh per run, positions (with their
// bounds) and 32-bit indices in one buffer, one material per scene material with its albedo as
// base colour. `binName` empty: a .glb (the buffer in its BIN chunk); otherwise a .gltf whose
// buffer is the file `binName` beside it.
tinygltf::Model gltfModel(const Scene& scene, const std::vector<RunMesh>& meshes, bool yUp,
                          const std::string& binName) {
  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "batvision";
  model.defaultScene = 0;
  model.scenes.emplace_back().nodes = {0};
  tinygltf::Buffer& buffer = model.buffers.emplace_back();
  buffer.uri = binName;
  std::vector<unsigned char>& bin = buffer.data;
  std::size_t binBytes = 0;
  for (const RunMesh& m : meshes) binBytes += (3 * m.vertices.size() + m.indices.size()) * 4;
  bin.reserve(binBytes);
  model.bufferViews.reserve(2 * meshes.size());
  model.accessors.reserve(2 * meshes.size());
  model.meshes.reserve(meshes.size());
  model.nodes.reserve(meshes.size() + 1);
  auto append = [&](const void* data, std::size_t bytes, int target) {
    tinygltf::BufferView& view = model.bufferViews.emplace_back();
    view.buffer = 0;
    view.byteOffset = bin.size();
    view.byteLength = bytes;
    view.target = target;
    const auto* p = static_cast<const unsigned char*>(data);
    bin.insert(bin.end(), p, p + bytes);  // 4-byte elements: every view stays aligned
    return static_cast<int>(model.bufferViews.size() - 1);
  };
  tinygltf::Node& root = model.nodes.emplace_back();
  root.name = "scene";
  root.children.resize(meshes.size());
  std::iota(root.children.begin(), root.children.end(), 1);
  for (std::size_t r = 0; r < meshes.size(); ++r) {
    const RunMesh& m = meshes[r];
    std::vector<float> xyz(3 * m.vertices.size());
    std::vector<double> lo(3, std::numeric_limits<double>::infinity()), hi(3, -std::numeric_limits<double>::infinity());
    for (std::size_t i = 0; i < m.vertices.size(); ++i) {
      const Vertex& v = scene.vertices[m.vertices[i]];
      const aiVector3D p = yUp ? detail::toYUp(v) : aiVector3D(v.x, v.y, v.z);
      for (int k = 0; k < 3; ++k) {
        xyz[3 * i + k] = p[static_cast<unsigned>(k)];
        lo[k] = std::min<double>(lo[k], xyz[3 * i + k]);
        hi[k] = std::max<double>(hi[k], xyz[3 * i + k]);
      }
    }
    const int position = static_cast<int>(model.accessors.size());
    tinygltf::Accessor& positions = model.accessors.emplace_back();
    positions.bufferView = append(xyz.data(), xyz.size() * sizeof(float), TINYGLTF_TARGET_ARRAY_BUFFER);
    positions.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    positions.count = m.vertices.size();
    positions.type = TINYGLTF_TYPE_VEC3;
    positions.minValues = lo;
    positions.maxValues = hi;
    tinygltf::Accessor& indices = model.accessors.emplace_back();
    indices.bufferView =
        append(m.indices.data(), m.indices.size() * sizeof(std::uint32_t), TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    indices.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    indices.count = m.indices.size();
    indices.type = TINYGLTF_TYPE_SCALAR;
    tinygltf::Mesh& mesh = model.meshes.emplace_back();
    mesh.name = m.name;
    tinygltf::Primitive& primitive = mesh.primitives.emplace_back();
    primitive.attributes["POSITION"] = position;
    primitive.indices = position + 1;
    primitive.material = m.material;
    primitive.mode = TINYGLTF_MODE_TRIANGLES;
    tinygltf::Node& node = model.nodes.emplace_back();
    node.name = m.name;
    node.mesh = static_cast<int>(r);
  }
  for (const Material& m : scene.materials) {
    tinygltf::Material& material = model.materials.emplace_back();
    material.name = m.name;
    material.pbrMetallicRoughness.baseColorFactor = {m.albedo, m.albedo, m.albedo, 1.0};
    material.pbrMetallicRoughness.metallicFactor = 0.0;
  }
  return model;
}

void writeGltf(const Scene& scene, const std::vector<RunMesh>& meshes, bool yUp, const fs::path& file,
               const std::string& binName) {
  const tinygltf::Model model = gltfModel(scene, meshes, yUp, binName);
  const std::size_t binBytes = model.buffers[0].data.size();
  tinygltf::TinyGLTF gltf;
  if (binName.empty()) {
    // Streamed into the private folder (exportScene) and checked once closed: a glb is the size
    // of its scene, and a copy in memory first cost a third of the export.
    std::ofstream glb(file, std::ios::binary);
    if (!glb || !gltf.WriteGltfSceneToStream(&model, glb, /*prettyPrint=*/false, /*writeBinary=*/true))
      throw IoError("tinygltf could not write the glb", {file.string()});
    const std::streamoff bytes = glb.tellp();
    glb.close();
    if (!glb) throw IoError("the glb was not written whole (a full disk?)", {file.string()});
    // A glb's lengths are 32-bit (tinygltf's wrap): refused before it is moved into place.
    if (bytes > std::streamoff{0xffffffff})
      throw InputError("the scene is too large for a glb (over 4 GiB); export .gltf", {file.string()});
    return;
  }
  // A .gltf with its buffer in a file: tinygltf writes both itself, unchecked, so they are checked
  // here before they are moved into place (the buffer's size, and the JSON whole).
  if (!gltf.WriteGltfSceneToFile(&model, file.string(), /*embedImages=*/false, /*embedBuffers=*/false,
                                 /*prettyPrint=*/false, /*writeBinary=*/false))
    throw IoError("tinygltf could not write the gltf", {file.string()});
  const fs::path binFile = file.parent_path() / binName;
  std::error_code ec;
  if (fs::file_size(binFile, ec) != binBytes || ec)
    throw IoError("the buffer file was not written whole (a full disk?)", {binFile.string()});
  if (!nlohmann::json::accept(readFile(file.string())))
    throw IoError("the gltf was not written whole (a full disk?)", {file.string()});
}

}  // namespace

void exportScene(const Scene& scene, const std::string& path) {
  scene.checkConsistent();
  const std::string ext = detail::lowerExtension(path);
  const char* format = ext == ".glb" ? "glb2" : ext == ".gltf" ? "gltf2" : ext == ".obj" ? "obj" : nullptr;
  if (!format) throw InputError("cannot export to '" + ext + "'", {path, "", ".glb, .gltf or .obj"});
  if (scene.triangleCount() == 0) throw InputError("nothing to export: the scene has no triangles", {path});
  const bool yUp = detail::yUpByDefault(path);
  const std::vector<RunMesh> meshes = runMeshes(scene);

  // assimp names companion files (.mtl, .bin) after the target, so it writes into a private
  // directory beside the target; the files are then renamed into place one by one.
  const fs::path target = fs::absolute(path);
  // A folder where the mesh or its sidecar would go: refused before anything is written (the
  // mesh was written, then its sidecar failed).
  for (const std::string& p : {path, sidecarPath(path)}) {
    std::error_code e;
    if (fs::is_directory(p, e)) throw InputError("is a folder: cannot write the scene there", {p});
  }
  const fs::path dir = target.parent_path();
  makeDirectories(dir.string());
  const std::string prefix = "." + target.filename().string() + ".export-";
  const fs::path temp = dir / (prefix + std::to_string(::getpid()));
  std::error_code ec;
  // A killed export left its private directory: remove those whose process is gone.
  for (auto it = fs::directory_iterator(dir, ec); !ec && it != fs::directory_iterator(); it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    const long pid = std::strtol(name.c_str() + prefix.size(), nullptr, 10);
    if (pid > 0 && ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH)
      fs::remove_all(it->path(), ec), ec.clear();
  }
  ec.clear();
  fs::remove_all(temp, ec);
  fs::create_directories(temp, ec);
  if (ec) throw IoError("cannot create a temporary directory: " + ec.message(), {temp.string()});
  // Whatever fails below (assimp, a rename, memory), the private directory goes with it.
  struct RemoveOnExit {
    fs::path dir;
    ~RemoveOnExit() {
      std::error_code e;
      fs::remove_all(dir, e);
    }
  } guard{temp};
  if (ext == ".obj") {
    const std::unique_ptr<aiScene> ai = assimpScene(scene, meshes, yUp);
    Assimp::Exporter exporter;
    if (exporter.Export(ai.get(), format, (temp / target.filename()).string()) != AI_SUCCESS)
      throw IoError(std::string("assimp could not export: ") + exporter.GetErrorString(), {path});
  } else {
    writeGltf(scene, meshes, yUp, temp / target.filename(), ext == ".gltf" ? target.stem().string() + ".bin" : "");
  }
  // The sidecar is staged with the mesh's files, so a failed write (a full disk) leaves neither.
  writeFileAtomic((temp / fs::path(sidecarPath(target.filename().string()))).string(),
                  detail::sidecarJson(scene, target.filename().string(), yUp));
  for (const auto& entry : fs::directory_iterator(temp)) {
    fs::rename(entry.path(), dir / entry.path().filename(), ec);
    if (ec)
      throw IoError("cannot move the exported file into place: " + ec.message(),
                    {(dir / entry.path().filename()).string()});
  }
}

}  // namespace bv::scenes

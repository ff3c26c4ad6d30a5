// Export (mesh_io.h): the scene as glTF/GLB (written here) or OBJ/MTL (through assimp), one mesh
// per run of triangles with the same material, label and object, staged in a private folder
// with its sidecar and moved into place.
#include <assimp/Exporter.hpp>
#include <assimp/material.h>
#include <assimp/scene.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <csignal>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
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

// glTF 2.0 written here, not by assimp: Debian's assimp (5.2) grows the exporter's buffer by the
// exact amount for every accessor, so a large scene's export was quadratic (a 20,000-room plan:
// 98 s as glb, 2.3 s as obj). The same content assimp wrote: a root node "scene" with one child
// node and mesh per run, positions (with their bounds) and 32-bit indices in one buffer, one
// material per scene material with its albedo as base colour. `binName` empty: a .glb (the
// buffer in its BIN chunk); otherwise a .gltf whose buffer is the file `binName` beside it.
void writeGltf(const Scene& scene, const std::vector<RunMesh>& meshes, bool yUp, const fs::path& file,
               const std::string& binName) {
  nlohmann::ordered_json j;
  j["asset"] = {{"version", "2.0"}, {"generator", "batvision"}};
  j["scene"] = 0;
  j["scenes"] = nlohmann::ordered_json::array({{{"nodes", {0}}}});
  nlohmann::ordered_json nodes = nlohmann::ordered_json::array(), meshList = nlohmann::ordered_json::array();
  nlohmann::ordered_json accessors = nlohmann::ordered_json::array(), views = nlohmann::ordered_json::array();
  std::vector<std::size_t> children(meshes.size());
  std::iota(children.begin(), children.end(), std::size_t{1});
  nodes.push_back({{"name", "scene"}, {"children", children}});
  std::string bin;
  auto append = [&](const void* data, std::size_t bytes, int target) {
    views.push_back({{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", bytes}, {"target", target}});
    bin.append(static_cast<const char*>(data), bytes);  // 4-byte elements: every view stays aligned
  };
  for (std::size_t r = 0; r < meshes.size(); ++r) {
    const RunMesh& m = meshes[r];
    std::vector<float> xyz(3 * m.vertices.size());
    std::array<float, 3> lo{}, hi{};
    lo.fill(std::numeric_limits<float>::infinity());
    hi.fill(-std::numeric_limits<float>::infinity());
    for (std::size_t i = 0; i < m.vertices.size(); ++i) {
      const Vertex& v = scene.vertices[m.vertices[i]];
      const aiVector3D p = yUp ? detail::toYUp(v) : aiVector3D(v.x, v.y, v.z);
      for (int k = 0; k < 3; ++k) {
        xyz[3 * i + k] = p[static_cast<unsigned>(k)];
        lo[k] = std::min(lo[k], xyz[3 * i + k]);
        hi[k] = std::max(hi[k], xyz[3 * i + k]);
      }
    }
    const std::size_t position = accessors.size();
    append(xyz.data(), xyz.size() * sizeof(float), 34962);
    accessors.push_back({{"bufferView", views.size() - 1},
                         {"componentType", 5126},
                         {"count", m.vertices.size()},
                         {"type", "VEC3"},
                         {"min", lo},
                         {"max", hi}});
    append(m.indices.data(), m.indices.size() * sizeof(std::uint32_t), 34963);
    accessors.push_back(
        {{"bufferView", views.size() - 1}, {"componentType", 5125}, {"count", m.indices.size()}, {"type", "SCALAR"}});
    meshList.push_back({{"name", m.name},
                        {"primitives", nlohmann::ordered_json::array({{{"attributes", {{"POSITION", position}}},
                                                                       {"indices", position + 1},
                                                                       {"material", m.material},
                                                                       {"mode", 4}}})}});
    nodes.push_back({{"name", m.name}, {"mesh", r}});
  }
  nlohmann::ordered_json materials = nlohmann::ordered_json::array();
  for (const Material& m : scene.materials)
    materials.push_back({{"name", m.name},
                         {"pbrMetallicRoughness",
                          {{"baseColorFactor", {m.albedo, m.albedo, m.albedo, 1.0}}, {"metallicFactor", 0.0}}}});
  j["nodes"] = nodes;
  j["meshes"] = meshList;
  j["materials"] = materials;
  j["accessors"] = accessors;
  j["bufferViews"] = views;
  nlohmann::ordered_json buffer = {{"byteLength", bin.size()}};
  if (!binName.empty()) buffer["uri"] = binName;
  j["buffers"] = nlohmann::ordered_json::array({buffer});
  std::string json = j.dump();
  if (!binName.empty()) {
    writeFileAtomic((file.parent_path() / binName).string(), bin);
    writeFileAtomic(file.string(), json);
    return;
  }
  while (json.size() % 4) json += ' ';
  while (bin.size() % 4) bin += '\0';
  auto u32 = [](std::size_t v) {
    const auto x = static_cast<std::uint32_t>(v);
    const char b[4] = {static_cast<char>(x & 0xff), static_cast<char>((x >> 8) & 0xff),
                       static_cast<char>((x >> 16) & 0xff), static_cast<char>((x >> 24) & 0xff)};
    return std::string(b, 4);
  };
  const std::size_t total = 12 + 8 + json.size() + 8 + bin.size();
  if (total > 0xffffffffull)
    throw InputError("the scene is too large for a glb (over 4 GiB); export .gltf", {file.string()});
  writeFileAtomic(file.string(), "glTF" + u32(2) + u32(total) + u32(json.size()) + "JSON" + json + u32(bin.size()) +
                                     std::string("BIN\0", 4) + bin);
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

#include "bv/scenes/mesh_io.h"

#include <assimp/BaseImporter.h>
#include <assimp/Exporter.hpp>
#include <assimp/DefaultIOSystem.h>
#include <assimp/IOStream.hpp>
#include <assimp/Importer.hpp>
#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <limits>
#include <array>
#include <numeric>
#include <set>

#include "bv/core/config.h"
#include "bv/core/error.h"
#include "bv/core/fs.h"

namespace bv::scenes {
namespace {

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
      return "line " + std::to_string(line) + " has a statement before any newmtl (a material library starts with newmtl)";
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


namespace fs = std::filesystem;

std::string lowerExtension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

bool yUpByDefault(const std::string& path) {
  const std::string ext = lowerExtension(path);
  return ext == ".gltf" || ext == ".glb" || ext == ".obj";
}

// World (z up) to file (y up) and back; both exact in floating point.
aiVector3D toYUp(const Vertex& v) { return aiVector3D(v.x, v.z, -v.y); }
Vertex fromYUp(const aiVector3D& p) { return {p.x, -p.z, p.y, 0.0f}; }

struct Run {
  std::size_t begin, end;
};

std::vector<Run> attributeRuns(const Scene& s) {
  std::vector<Run> runs;
  for (std::size_t t = 0; t < s.triangleCount(); ++t) {
    if (runs.empty() || s.triangleMaterial[t] != s.triangleMaterial[t - 1] || s.triangleLabel[t] != s.triangleLabel[t - 1] ||
        s.triangleObject[t] != s.triangleObject[t - 1])
      runs.push_back({t, t + 1});
    else
      runs.back().end = t + 1;
  }
  return runs;
}

template <typename T>
std::vector<std::uint64_t> runLength(const std::vector<T>& values) {
  std::vector<std::uint64_t> out;
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (i > 0 && values[i] == values[i - 1]) {
      out.back() += 1;
    } else {
      out.push_back(static_cast<std::uint64_t>(values[i]));
      out.push_back(1);
    }
  }
  return out;
}

template <typename T>
std::vector<T> expandRuns(const ConfigNode& node, const std::string& key, std::size_t n, double maxValue) {
  const auto flat = node.require<std::vector<double>>(key);
  if (flat.size() % 2 != 0) node.fail(key, "odd length", "pairs of value, count");
  std::vector<T> out;
  out.reserve(n);
  for (std::size_t i = 0; i < flat.size(); i += 2) {
    if (!(flat[i] >= 0 && flat[i] <= maxValue && flat[i] == std::floor(flat[i])) || !(flat[i + 1] >= 1) ||
        out.size() + static_cast<std::size_t>(flat[i + 1]) > n)
      node.fail(key, "bad run at position " + std::to_string(i), "value in range and counts summing to the triangle count");
    out.insert(out.end(), static_cast<std::size_t>(flat[i + 1]), static_cast<T>(flat[i]));
  }
  if (out.size() != n) node.fail(key, "runs cover " + std::to_string(out.size()) + " triangles", std::to_string(n));
  return out;
}

std::string sidecarJson(const Scene& scene, const std::string& meshFile, bool yUp) {
  nlohmann::ordered_json j;
  j["format"] = "batvision-scene";
  j["version"] = 1;
  j["name"] = scene.name;
  j["mesh"] = meshFile;
  j["up_axis"] = yUp ? "y" : "z";
  j["triangle_count"] = scene.triangleCount();
  j["geometry_checksum"] = geometryChecksum(scene);
  std::vector<std::string> labels;
  for (int i = 0; i < static_cast<int>(Label::kCount); ++i) labels.push_back(labelName(static_cast<Label>(i)));
  j["label_names"] = labels;
  auto bands = [](const BandArray& b) {
    std::vector<double> v(b.begin(), b.end());
    return v;
  };
  nlohmann::ordered_json mats = nlohmann::ordered_json::array();
  for (const Material& m : scene.materials) {
    nlohmann::ordered_json mj;
    mj["name"] = m.name;
    mj["absorption"] = bands(m.absorption);
    mj["scattering"] = bands(m.scattering);
    mj["transmission"] = bands(m.transmission);
    mj["albedo"] = static_cast<double>(m.albedo);
    mj["source"] = m.source;
    mats.push_back(mj);
  }
  j["materials"] = mats;
  std::vector<std::uint8_t> labelBytes(scene.triangleLabel.size());
  for (std::size_t t = 0; t < labelBytes.size(); ++t) labelBytes[t] = static_cast<std::uint8_t>(scene.triangleLabel[t]);
  j["triangles"]["material"] = runLength(scene.triangleMaterial);
  j["triangles"]["label"] = runLength(labelBytes);
  j["triangles"]["object"] = runLength(scene.triangleObject);
  // One top-level key per line (materials one per line): diffable, yet compact.
  std::string out = "{\n";
  bool first = true;
  for (const auto& item : j.items()) {
    out += first ? "" : ",\n";
    first = false;
    out += " " + nlohmann::ordered_json(item.key()).dump() + ": ";
    if (item.key() == "materials" || item.key() == "triangles") {
      out += item.key() == "materials" ? "[\n" : "{\n";
      std::size_t i = 0;
      for (const auto& sub : item.value().items()) {
        out += i++ ? ",\n  " : "  ";
        if (item.key() == "triangles") out += nlohmann::ordered_json(sub.key()).dump() + ": ";
        out += sub.value().dump();
      }
      out += item.key() == "materials" ? "\n ]" : "\n }";
    } else {
      out += item.value().dump();
    }
  }
  return out + "\n}\n";
}

}  // namespace

void applySidecar(Scene& scene, const ConfigNode& root, const std::string& meshPath) {
  const std::string& sidecar = root.file();
  if (root.require<std::string>("format") != "batvision-scene") root.fail("format", "not a batvision scene sidecar");
  if (root.require<int>("version") != 1) root.fail("version", "unsupported version", "1");
  root.get("mesh", "");
  root.get("up_axis", "");
  const auto n = root.require<std::uint64_t>("triangle_count");
  if (n != scene.triangleCount() || root.require<std::string>("geometry_checksum") != geometryChecksum(scene))
    throw InputError("the sidecar " + sidecar + " does not match the mesh (" + std::to_string(scene.triangleCount()) +
                         " triangles read, sidecar says " + std::to_string(n) +
                         "; was the mesh edited? delete the sidecar to map materials by name)",
                     {meshPath});
  scene.name = root.get("name", scene.name);
  const auto labelNames = root.require<std::vector<std::string>>("label_names");
  std::vector<Label> labelMap;
  for (const std::string& l : labelNames) labelMap.push_back(labelFromName(l));
  scene.materials.clear();
  for (const ConfigNode& m : root.childArray("materials")) {
    Material mat;
    mat.name = m.require<std::string>("name");
    for (auto [key, dst] : {std::pair{"absorption", &mat.absorption}, std::pair{"scattering", &mat.scattering},
                            std::pair{"transmission", &mat.transmission}}) {
      const auto v = m.require<std::vector<double>>(key);
      if (v.size() != kNumBands) m.fail(key, "wrong band count", std::to_string(kNumBands));
      for (int b = 0; b < kNumBands; ++b) {
        // Outside [0, 1] a reflection would gain energy or a transmission exceed the incident sound.
        if (!(v[b] >= 0.0 && v[b] <= 1.0))
          m.fail(key, "band " + std::to_string(b) + " is " + std::to_string(v[b]), "each band in [0, 1]");
        // The renderer does not model sound through surfaces: a transmitting material is refused.
        if (dst == &mat.transmission && v[b] != 0.0)
          m.fail(key, "band " + std::to_string(b) + " is " + std::to_string(v[b]) +
                          ": the renderer does not model transmission through surfaces",
                 "0 in every band (an opaque surface)");
        (*dst)[b] = static_cast<float>(v[b]);
      }
    }
    const double albedo = m.require<double>("albedo");
    if (!(albedo >= 0.0 && albedo <= 1.0)) m.fail("albedo", "is " + std::to_string(albedo), "a value in [0, 1]");
    mat.albedo = static_cast<float>(albedo);
    mat.source = m.require<std::string>("source");
    scene.materials.push_back(mat);
  }
  const ConfigNode tri = root.child("triangles");
  scene.triangleMaterial = expandRuns<std::uint16_t>(tri, "material", n, static_cast<double>(scene.materials.size()) - 1);
  const auto labels = expandRuns<std::uint32_t>(tri, "label", n, static_cast<double>(labelMap.size()) - 1);
  scene.triangleObject = expandRuns<std::uint32_t>(tri, "object", n, 4294967295.0);
  for (std::size_t t = 0; t < n; ++t) scene.triangleLabel[t] = labelMap[labels[t]];
  root.finish();
}

std::string sidecarPath(const std::string& meshPath) { return meshPath + ".scene.json"; }

std::string geometryChecksum(const Scene& scene) {
  std::string bytes;
  bytes.reserve(scene.triangleCount() * 36);
  // Text formats may not keep the sign of zero; -0 and +0 hash alike.
  for (const Triangle& tri : scene.triangles)
    for (std::uint32_t i : tri) {
      const Vertex& v = scene.vertices[i];
      for (float c : {v.x, v.y, v.z}) {
        const float f = c == 0.0f ? 0.0f : c;
        bytes.append(reinterpret_cast<const char*>(&f), sizeof(float));
      }
    }
  return bytesChecksum(bytes);
}

namespace {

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
    m.name = std::string(labelName(scene.triangleLabel[run.begin])) + "_" + std::to_string(scene.triangleObject[run.begin]) +
             "_" + std::to_string(r);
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
      mesh->mVertices[i] = yUp ? toYUp(v) : aiVector3D(v.x, v.y, v.z);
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
      const aiVector3D p = yUp ? toYUp(v) : aiVector3D(v.x, v.y, v.z);
      for (int k = 0; k < 3; ++k) {
        xyz[3 * i + k] = p[static_cast<unsigned>(k)];
        lo[k] = std::min(lo[k], xyz[3 * i + k]);
        hi[k] = std::max(hi[k], xyz[3 * i + k]);
      }
    }
    const std::size_t position = accessors.size();
    append(xyz.data(), xyz.size() * sizeof(float), 34962);
    accessors.push_back({{"bufferView", views.size() - 1}, {"componentType", 5126}, {"count", m.vertices.size()},
                         {"type", "VEC3"}, {"min", lo}, {"max", hi}});
    append(m.indices.data(), m.indices.size() * sizeof(std::uint32_t), 34963);
    accessors.push_back({{"bufferView", views.size() - 1}, {"componentType", 5125}, {"count", m.indices.size()}, {"type", "SCALAR"}});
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
                         {"pbrMetallicRoughness", {{"baseColorFactor", {m.albedo, m.albedo, m.albedo, 1.0}},
                                                   {"metallicFactor", 0.0}}}});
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
    const char b[4] = {static_cast<char>(x & 0xff), static_cast<char>((x >> 8) & 0xff), static_cast<char>((x >> 16) & 0xff),
                       static_cast<char>((x >> 24) & 0xff)};
    return std::string(b, 4);
  };
  const std::size_t total = 12 + 8 + json.size() + 8 + bin.size();
  if (total > 0xffffffffull) throw InputError("the scene is too large for a glb (over 4 GiB); export .gltf", {file.string()});
  writeFileAtomic(file.string(), "glTF" + u32(2) + u32(total) + u32(json.size()) + "JSON" + json + u32(bin.size()) +
                                     std::string("BIN\0", 4) + bin);
}

}  // namespace

void exportScene(const Scene& scene, const std::string& path) {
  scene.checkConsistent();
  const std::string ext = lowerExtension(path);
  const char* format = ext == ".glb" ? "glb2" : ext == ".gltf" ? "gltf2" : ext == ".obj" ? "obj" : nullptr;
  if (!format) throw InputError("cannot export to '" + ext + "'", {path, "", ".glb, .gltf or .obj"});
  if (scene.triangleCount() == 0) throw InputError("nothing to export: the scene has no triangles", {path});
  const bool yUp = yUpByDefault(path);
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
    if (pid > 0 && ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH) fs::remove_all(it->path(), ec), ec.clear();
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
                  sidecarJson(scene, target.filename().string(), yUp));
  for (const auto& entry : fs::directory_iterator(temp)) {
    fs::rename(entry.path(), dir / entry.path().filename(), ec);
    if (ec) throw IoError("cannot move the exported file into place: " + ec.message(), {(dir / entry.path().filename()).string()});
  }
}

namespace {

// assimp builds a glTF node hierarchy, and frees it, recursively: a deep one overflows the stack
// (100,000 nested nodes crashed the import). The hierarchy is measured here first, iteratively,
// from the file's JSON (a .gltf, or a .glb's first chunk), and refused beyond kMaxNodeDepth or
// when a node is its own ancestor (assimp would recurse forever).
constexpr std::size_t kMaxNodeDepth = 1000;

// A little-endian 32-bit word of `b` at `at` (the caller checked the length).
std::uint32_t le32(const std::string& b, std::size_t at) {
  return static_cast<std::uint32_t>(static_cast<unsigned char>(b[at])) |
         static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 1])) << 8 |
         static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 2])) << 16 |
         static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 3])) << 24;
}

// The JSON of a glTF: a .gltf's bytes, or a .glb's first chunk (empty when the bytes are not a
// glTF 2 binary: assimp says what is wrong with them). `source` names the file in messages.
std::string gltfJson(const std::string& bytes, bool binary, const std::string& source) {
  if (!binary) return bytes;
  auto u32 = [&](std::size_t at) { return le32(bytes, at); };
  if (bytes.size() < 20 || bytes.compare(0, 4, "glTF") != 0 || u32(16) != 0x4E4F534Au) return "";
  const std::uint64_t length = u32(12);
  if (length > bytes.size() - 20) throw InputError("truncated glb: its JSON chunk is cut short", {source});
  return bytes.substr(20, static_cast<std::size_t>(length));
}

void checkGltfHierarchyJson(const std::string& text, const std::string& path) {
  nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object() || !j.contains("nodes") || !j["nodes"].is_array()) return;  // assimp's to judge
  const nlohmann::json& nodes = j["nodes"];
  const std::size_t n = nodes.size();
  std::vector<std::vector<std::size_t>> children(n);
  std::vector<char> hasParent(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (!nodes[i].is_object() || !nodes[i].contains("children") || !nodes[i]["children"].is_array()) continue;
    for (const auto& c : nodes[i]["children"]) {
      if (!c.is_number_unsigned() || c.get<std::uint64_t>() >= n)
        throw InputError("node " + std::to_string(i) + " names a child that is not a node", {path});
      children[i].push_back(c.get<std::size_t>());
      hasParent[c.get<std::size_t>()] = 1;
    }
  }
  // Depth-first from every root with an explicit stack; a node met twice on one branch is a cycle.
  std::vector<char> state(n, 0);  // 0 unseen, 1 on the current branch, 2 done
  for (std::size_t root = 0; root < n; ++root) {
    if (hasParent[root] || state[root] != 0) continue;  // reached from its root, or in a cycle (below)
    std::vector<std::pair<std::size_t, std::size_t>> stack{{root, 0}};  // (node, next child)
    state[root] = 1;
    while (!stack.empty()) {
      auto& [node, next] = stack.back();
      if (next == children[node].size()) {
        state[node] = 2;
        stack.pop_back();
        continue;
      }
      const std::size_t child = children[node][next++];
      if (state[child] == 1) throw InputError("the node hierarchy has a cycle (node " + std::to_string(child) + ")", {path});
      if (state[child] == 2) continue;
      state[child] = 1;
      stack.emplace_back(child, 0);
      if (stack.size() > kMaxNodeDepth)
        throw InputError("the node hierarchy is more than " + std::to_string(kMaxNodeDepth) +
                             " levels deep (flatten it, e.g. by applying the transforms)",
                         {path});
    }
  }
  for (std::size_t i = 0; i < n; ++i)
    if (state[i] == 0) throw InputError("the node hierarchy has a cycle (node " + std::to_string(i) + ")", {path});
}

// The guard on a file: a .gltf whole, a .glb's header and JSON chunk only (its buffers may be large).
void checkGltfNodeHierarchy(const std::string& path) {
  const std::string ext = lowerExtension(path);
  if (ext != ".gltf" && ext != ".glb") return;
  if (ext == ".gltf") return checkGltfHierarchyJson(readFile(path), path);
  std::ifstream in(path, std::ios::binary);
  std::string head(20, '\0');
  in.read(head.data(), 20);
  head.resize(static_cast<std::size_t>(std::max<std::streamsize>(0, in.gcount())));
  if (head.size() < 20 || head.compare(0, 4, "glTF") != 0) return;
  auto u32 = [&](std::size_t at) { return le32(head, at); };
  if (u32(16) != 0x4E4F534Au) return;
  const std::uint64_t length = u32(12);
  std::error_code ec;
  const std::uint64_t size = fs::file_size(path, ec);
  if (ec || length > size - 20) throw InputError("truncated glb: its JSON chunk is cut short", {path});
  std::string text(length, '\0');
  in.read(text.data(), static_cast<std::streamsize>(length));
  if (static_cast<std::uint64_t>(in.gcount()) != length) throw IoError("cannot read the glb's JSON chunk", {path});
  checkGltfHierarchyJson(text, path);
}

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
    if (extensions.count(ext)) claimed = true;
    else others.push_back(reader);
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
  bool yUp = yUpByDefault(path);
  if (options.upAxis == UpAxis::Y) yUp = true;
  if (options.upAxis == UpAxis::Z) yUp = false;
  if (options.upAxis == UpAxis::Auto && sidecar) {
    const ConfigNode peek = ConfigNode::parseFile(*sidecar);
    yUp = peek.get("up_axis", yUp ? "y" : "z") == "y";
  }
  return yUp;
}

// assimp's scene as batvision's: triangles in world (z-up) metres with their materials, labels and
// objects, every vertex and index checked. `path` names the mesh in messages.
Scene sceneFromAssimp(const aiScene* ai, const std::string& path, const ImportOptions& options, bool yUp, bool haveSidecar,
                      ImportReport& rep) {
  const MaterialLibrary loadedLib =
      options.libraryFile.empty() ? MaterialLibrary{} : MaterialLibrary::load(options.libraryFile);
  const MaterialLibrary& lib = options.libraryFile.empty() ? MaterialLibrary::shipped() : loadedLib;
  std::optional<MaterialMapping> mapping;
  if (!haveSidecar) {
    mapping = options.mappingFile.empty() && options.libraryFile.empty()
                  ? shippedMapping()
                  : MaterialMapping::load(options.mappingFile.empty() ? defaultMappingPath() : options.mappingFile, lib);
    if (options.defaultMaterial) {
      if (!lib.contains(*options.defaultMaterial)) {
        std::string known;
        for (const Material& m : lib.materials()) known += (known.empty() ? "" : ", ") + m.name;
        throw InputError("unknown material '" + *options.defaultMaterial + "' (not in " + lib.file() + ")",
                         {path, "default material", "one of: " + known});
      }
      mapping->setDefault(options.defaultMaterial);
    }
  }

  Scene scene;
  scene.name = fs::path(path).stem().string();
  struct Pending {
    const aiNode* node;
    aiMatrix4x4 transform;
  };
  std::vector<Pending> stack{{ai->mRootNode, ai->mRootNode->mTransformation}};
  std::vector<Pending> order;
  while (!stack.empty()) {  // depth-first, children in file order
    Pending p = stack.back();
    stack.pop_back();
    order.push_back(p);
    for (unsigned c = p.node->mNumChildren; c-- > 0;)
      stack.push_back({p.node->mChildren[c], p.transform * p.node->mChildren[c]->mTransformation});
  }
  for (const Pending& p : order) {
    const bool identity = p.transform.IsIdentity();
    for (unsigned k = 0; k < p.node->mNumMeshes; ++k) {
      const unsigned meshIndex = p.node->mMeshes[k];
      if (meshIndex >= ai->mNumMeshes) throw InputError("node refers to a missing mesh", {path});
      const aiMesh* mesh = ai->mMeshes[meshIndex];
      const std::string meshName = mesh->mName.length ? mesh->mName.C_Str() : "";
      const std::string objectName = p.node->mName.length ? p.node->mName.C_Str() : meshName;
      std::string materialName;
      if (mesh->mMaterialIndex < ai->mNumMaterials) {
        aiString n;
        if (ai->mMaterials[mesh->mMaterialIndex]->Get(AI_MATKEY_NAME, n) == AI_SUCCESS) materialName = n.C_Str();
      }
      std::size_t tris = 0;
      for (unsigned f = 0; f < mesh->mNumFaces; ++f) tris += mesh->mFaces[f].mNumIndices == 3;
      if (tris == 0) {  // points or lines only: nothing to map a material to (an all-empty mesh fails below)
        rep.nonTrianglePrimitives += mesh->mNumFaces;
        continue;
      }
      std::uint16_t material = 0;
      Label label = Label::Other;
      if (mapping) {
        const MaterialMapping::Match match = mapping->map(materialName, objectName, path);
        material = scene.addMaterial(lib.get(match.material));
        label = match.label;
        if (match.defaulted) {
          rep.defaultedTriangles += tris;
          rep.defaultedNames[materialName + " / " + objectName] += tris;
        }
      }
      const auto base = static_cast<std::uint32_t>(scene.vertices.size());
      for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
        aiVector3D q = identity ? mesh->mVertices[v] : p.transform * mesh->mVertices[v];
        if (!std::isfinite(q.x) || !std::isfinite(q.y) || !std::isfinite(q.z))
          throw InputError("vertex " + std::to_string(v) + " of mesh '" + meshName + "' is not finite (NaN or inf)",
                           {path});
        if (options.unitScale != 1.0) q *= static_cast<ai_real>(options.unitScale);
        scene.vertices.push_back(yUp ? fromYUp(q) : Vertex{q.x, q.y, q.z, 0.0f});
      }
      for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
        const aiFace& face = mesh->mFaces[f];
        if (face.mNumIndices != 3) {
          ++rep.nonTrianglePrimitives;
          continue;
        }
        ++rep.inputTriangles;
        Triangle tri;
        for (int c = 0; c < 3; ++c) {
          if (face.mIndices[c] >= mesh->mNumVertices)
            throw InputError("face " + std::to_string(f) + " of mesh '" + meshName + "' has vertex index " +
                                 std::to_string(face.mIndices[c]) + " out of range (" +
                                 std::to_string(mesh->mNumVertices) + " vertices)",
                             {path});
          tri[c] = base + face.mIndices[c];
        }
        const Vec3 a = scene.vertex(tri[0]), b = scene.vertex(tri[1]), c = scene.vertex(tri[2]);
        if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] || (b - a).cross(c - a).norm() < 2e-12) {
          ++rep.degenerateDropped;
          continue;
        }
        scene.triangles.push_back(tri);
        scene.triangleMaterial.push_back(material);
        scene.triangleLabel.push_back(label);
        scene.triangleObject.push_back(meshIndex);
      }
    }
  }
  if (scene.triangleCount() == 0)
    throw InputError(rep.degenerateDropped > 0 ? "mesh has no triangles left after dropping " +
                                                     std::to_string(rep.degenerateDropped) + " degenerate ones"
                                               : std::string("mesh is empty: no triangles"),
                     {path});
  const double extent = scene.bounds().extent().maxCoeff();
  if (extent > options.maxExtentM || extent < options.minExtentM)
    throw InputError("scene extent " + std::to_string(extent) + " m is implausible (check the unit scale: 0.01 for cm, "
                         "0.001 for mm)",
                     {path, "unit_scale", "an extent between " + std::to_string(options.minExtentM) + " and " +
                                              std::to_string(options.maxExtentM) + " m"});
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

  checkGltfNodeHierarchy(path);
  Assimp::Importer importer;
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, 0);
  keepReadersOf(importer, lowerExtension(path));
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

Scene importMeshBytes(const std::string& bytes, const std::string& name, const ImportOptions& options, ImportReport* report) {
  ImportReport local;
  ImportReport& rep = report ? *report : local;
  rep = ImportReport{};
  checkUnitScale(options, name);
  const std::string ext = lowerExtension(name);
  if (ext != ".obj" && ext != ".gltf" && ext != ".glb")
    throw InputError("cannot read a mesh from memory in this format", {name, "", ".obj, .gltf or .glb"});
  if (bytes.empty()) throw InputError("mesh is empty: no bytes", {name});
  if (ext != ".obj") checkGltfHierarchyJson(gltfJson(bytes, ext == ".glb", name), name);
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

// The sidecar (mesh_io.h): what mesh formats cannot carry (the full acoustic materials, the
// per-triangle labels and objects), written beside an exported mesh and applied to an import,
// with the geometry checksum that ties it to its mesh.
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "bv/core/config.h"
#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/scenes/mesh_io.h"

#include "mesh_io_detail.h"

namespace bv::scenes {
namespace {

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
      node.fail(key, "bad run at position " + std::to_string(i),
                "value in range and counts summing to the triangle count");
    out.insert(out.end(), static_cast<std::size_t>(flat[i + 1]), static_cast<T>(flat[i]));
  }
  if (out.size() != n) node.fail(key, "runs cover " + std::to_string(out.size()) + " triangles", std::to_string(n));
  return out;
}

}  // namespace

namespace detail {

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

}  // namespace detail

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
          m.fail(key,
                 "band " + std::to_string(b) + " is " + std::to_string(v[b]) +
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
  scene.triangleMaterial =
      expandRuns<std::uint16_t>(tri, "material", n, static_cast<double>(scene.materials.size()) - 1);
  const auto labels = expandRuns<std::uint32_t>(tri, "label", n, static_cast<double>(labelMap.size()) - 1);
  scene.triangleObject = expandRuns<std::uint32_t>(tri, "object", n, 4294967295.0);
  for (std::size_t t = 0; t < n; ++t) scene.triangleLabel[t] = labelMap[labels[t]];
  root.finish();
}

std::string sidecarPath(const std::string& meshPath) {
  return meshPath + ".scene.json";
}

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

}  // namespace bv::scenes

// The glTF node-hierarchy guard of mesh import (mesh_io_detail.h).
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "bv/core/error.h"
#include "bv/core/fs.h"

#include "mesh_io_detail.h"

namespace bv::scenes::detail {
namespace {

namespace fs = std::filesystem;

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

}  // namespace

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
  if (j.is_discarded() || !j.is_object() || !j.contains("nodes") || !j["nodes"].is_array())
    return;  // assimp's to judge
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
    if (hasParent[root] || state[root] != 0) continue;                  // reached from its root, or in a cycle (below)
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
      if (state[child] == 1)
        throw InputError("the node hierarchy has a cycle (node " + std::to_string(child) + ")", {path});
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

}  // namespace bv::scenes::detail

#pragma once
// Typed reading of JSON configuration files, in the manner of pbrt's ParameterDictionary: every
// key is read with its type (and a default where it is optional), and finish() fails on any key
// that nobody read, naming the file and the key. A wrong type names the expected type.
//
//   bv::ConfigNode root = bv::ConfigNode::parseFile("sim.json");
//   double temperature = root.get("temperature_c", 20.0);
//   bv::ConfigNode rig = root.child("rig");
//   double height = rig.get("head_height_m", 0.30);
//   root.finish();   // throws bv::ConfigError: sim.json: rig.hed_height: unknown key (expected one of ...)
//
// Supported value types: bool, int, std::int64_t, std::uint32_t, std::uint64_t, float, double,
// std::string, std::vector<int>, std::vector<double>, std::vector<std::string>.
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace bv {

// The text of a configuration file: IoError for a folder, a device or pipe, or a file above
// kMaxConfigBytes (16 MiB), naming the file.
inline constexpr std::uintmax_t kMaxConfigBytes = 16u << 20;
std::string readConfigText(const std::string& path);

class ConfigNode {
 public:
  // Throws IoError when the file cannot be read, ConfigError when it is not valid JSON or its
  // top level is not an object.
  static ConfigNode parseFile(const std::string& path);
  // `sourceName` stands in for the file name in messages ("--config", "<built-in>").
  static ConfigNode parseString(const std::string& text, const std::string& sourceName);
  // An empty object: every get() returns its default.
  static ConfigNode empty(const std::string& sourceName);

  bool has(const std::string& key) const;

  template <typename T>
  T get(const std::string& key, const T& defaultValue) const;
  std::string get(const std::string& key, const char* defaultValue) const {
    return get<std::string>(key, std::string(defaultValue));
  }
  // Throws ConfigError when the key is missing.
  template <typename T>
  T require(const std::string& key) const;

  // A nested object; an absent key gives an empty object whose gets return their defaults.
  // Taking the same key again returns the same node (keys read through either count as read).
  ConfigNode child(const std::string& key) const;
  // An array of objects (absent: empty).
  std::vector<ConfigNode> childArray(const std::string& key) const;
  // All members of this object as (key, node) pairs in file order, each marked as read; for maps
  // keyed by user names such as a material library.
  std::vector<std::pair<std::string, ConfigNode>> members() const;
  // The keys of this object, in file order (marks nothing as read).
  std::vector<std::string> keys() const;

  // Throws ConfigError for the first key, here or in any child() taken from this node, that was
  // never read.
  void finish() const;

  const std::string& file() const;
  // Dotted path of this node inside its file ("" for the root, "rig", "materials[2]").
  const std::string& path() const;
  // A ConfigError located at `key` of this node.
  [[noreturn]] void fail(const std::string& key, const std::string& message, const std::string& expected = "") const;

  // The node as compact JSON, as written in the file.
  std::string dump() const;
  // Every key that was read, with the value used (the file's or the default), as JSON: the
  // complete configuration a run used, for recording it beside the run's outputs.
  std::string dumpEffective(int indent = -1) const;

  struct State;

 private:
  explicit ConfigNode(std::shared_ptr<State> state) : state_(std::move(state)) {}
  std::shared_ptr<State> state_;
};

}  // namespace bv

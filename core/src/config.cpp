#include "bv/core/config.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include "bv/core/error.h"

namespace bv {

using Json = nlohmann::ordered_json;

struct ConfigNode::State {
  Json value;
  std::string file;
  std::string path;
  mutable std::set<std::string> asked;  // keys read or asked for (present or not)
  mutable std::vector<std::shared_ptr<State>> children;
  mutable Json used = Json::object();  // key -> value a get()/require() returned
  // For dumpEffective(): the key each child hangs under, and whether it is an array element.
  mutable std::vector<std::pair<std::string, bool>> childKeys;
};

namespace {

std::string keyPath(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}

const char* typeName(const Json& j) {
  switch (j.type()) {
    case Json::value_t::null:
      return "null";
    case Json::value_t::boolean:
      return "a boolean";
    case Json::value_t::number_integer:
    case Json::value_t::number_unsigned:
      return "an integer";
    case Json::value_t::number_float:
      return "a number";
    case Json::value_t::string:
      return "a string";
    case Json::value_t::array:
      return "an array";
    case Json::value_t::object:
      return "an object";
    default:
      return "an unsupported value";
  }
}

// Converts one JSON value to T or explains why not.
template <typename T>
struct Convert;

[[noreturn]] void wrongType(const ConfigNode::State& s, const std::string& key, const Json& j, const char* expected) {
  throw ConfigError(std::string("wrong type: found ") + typeName(j), {s.file, keyPath(s.path, key), expected});
}

template <>
struct Convert<bool> {
  static bool from(const ConfigNode::State& s, const std::string& key, const Json& j) {
    if (!j.is_boolean()) wrongType(s, key, j, "a boolean");
    return j.get<bool>();
  }
};

template <>
struct Convert<double> {
  static double from(const ConfigNode::State& s, const std::string& key, const Json& j) {
    if (!j.is_number()) wrongType(s, key, j, "a number");
    return j.get<double>();
  }
};

template <>
struct Convert<float> {
  static float from(const ConfigNode::State& s, const std::string& key, const Json& j) {
    return static_cast<float>(Convert<double>::from(s, key, j));
  }
};

template <typename I>
I integerFrom(const ConfigNode::State& s, const std::string& key, const Json& j, const char* expected) {
  if (j.is_number_integer() || j.is_number_unsigned()) {
    if (j.is_number_unsigned()) {
      const auto v = j.get<std::uint64_t>();
      if (v <= static_cast<std::uint64_t>(std::numeric_limits<I>::max())) return static_cast<I>(v);
    } else {
      const auto v = j.get<std::int64_t>();
      if (v >= static_cast<std::int64_t>(std::numeric_limits<I>::min()) &&
          (v < 0 || static_cast<std::uint64_t>(v) <= static_cast<std::uint64_t>(std::numeric_limits<I>::max())))
        return static_cast<I>(v);
    }
    throw ConfigError("integer out of range", {s.file, keyPath(s.path, key), expected});
  }
  wrongType(s, key, j, expected);
}

template <>
struct Convert<int> {
  static int from(const ConfigNode::State& s, const std::string& key, const Json& j) {
    return integerFrom<int>(s, key, j, "an integer");
  }
};
template <>
struct Convert<std::int64_t> {
  static std::int64_t from(const ConfigNode::State& s, const std::string& key, const Json& j) {
    return integerFrom<std::int64_t>(s, key, j, "an integer");
  }
};
template <>
struct Convert<std::uint32_t> {
  static std::uint32_t from(const ConfigNode::State& s, const std::string& key, const Json& j) {
    return integerFrom<std::uint32_t>(s, key, j, "a non-negative integer");
  }
};
template <>
struct Convert<std::uint64_t> {
  static std::uint64_t from(const ConfigNode::State& s, const std::string& key, const Json& j) {
    return integerFrom<std::uint64_t>(s, key, j, "a non-negative integer");
  }
};

template <>
struct Convert<std::string> {
  static std::string from(const ConfigNode::State& s, const std::string& key, const Json& j) {
    if (!j.is_string()) wrongType(s, key, j, "a string");
    return j.get<std::string>();
  }
};

template <typename E>
struct Convert<std::vector<E>> {
  static std::vector<E> from(const ConfigNode::State& s, const std::string& key, const Json& j) {
    if (!j.is_array()) wrongType(s, key, j, "an array");
    std::vector<E> out;
    out.reserve(j.size());
    for (std::size_t i = 0; i < j.size(); ++i)
      out.push_back(Convert<E>::from(s, key + "[" + std::to_string(i) + "]", j[i]));
    return out;
  }
};

std::shared_ptr<ConfigNode::State> makeState(Json value, std::string file, std::string path) {
  auto s = std::make_shared<ConfigNode::State>();
  s->value = std::move(value);
  s->file = std::move(file);
  s->path = std::move(path);
  return s;
}

// Edit distance, for "did you mean" hints on misspelled keys.
std::size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0u : 1u)});
      diag = up;
    }
  }
  return row[b.size()];
}

void finishState(const ConfigNode::State& s) {
  if (s.value.is_object()) {
    for (const auto& item : s.value.items()) {
      if (s.asked.count(item.key())) continue;
      std::string expected;
      std::string best;
      std::size_t bestDistance = 3;  // suggest only close matches
      for (const auto& known : s.asked) {
        const std::size_t d = editDistance(item.key(), known);
        if (d < bestDistance) bestDistance = d, best = known;
        expected += (expected.empty() ? "" : ", ") + known;
      }
      std::string message = "unknown key";
      if (!best.empty()) message += " (did you mean '" + best + "'?)";
      throw ConfigError(message, {s.file, keyPath(s.path, item.key()), expected.empty() ? "" : "one of: " + expected});
    }
  }
  for (const auto& c : s.children) finishState(*c);
}

// Parser state for the duplicate-key check: one frame per open object or array, with the keys an
// object has so far and the element index of an array.
struct DuplicateGuard {
  struct Frame {
    bool object = true;
    std::set<std::string> keys;
    std::string key;  // the key whose value is being read (objects)
    long index = -1;  // the element being read (arrays)
  };
  std::vector<Frame> frames;
  std::string source;

  std::string path() const {
    std::string p;
    for (std::size_t i = 0; i < frames.size(); ++i) {
      const Frame& f = frames[i];
      if (i + 1 == frames.size() && f.object) break;  // the key being added is named by the caller
      if (f.object)
        p = keyPath(p, f.key);
      else
        p += "[" + std::to_string(f.index) + "]";
    }
    return p;
  }
  void element() {
    if (!frames.empty() && !frames.back().object) ++frames.back().index;
  }
  bool operator()(int /*depth*/, Json::parse_event_t event, Json& parsed) {
    using E = Json::parse_event_t;
    switch (event) {
      case E::object_start:
      case E::array_start:
        element();
        frames.push_back(Frame{event == E::object_start, {}, "", -1});
        break;
      case E::object_end:
      case E::array_end:
        frames.pop_back();
        break;
      case E::key: {
        Frame& f = frames.back();
        const std::string key = parsed.get<std::string>();
        if (!f.keys.insert(key).second)
          throw ConfigError("the key appears twice in one object (a JSON parser would keep only one of the two values)",
                            {source, keyPath(path(), key), "each key once", -1});
        f.key = key;
        break;
      }
      case E::value:
        element();
        break;
    }
    return true;
  }
};

}  // namespace

ConfigNode ConfigNode::parseString(const std::string& text, const std::string& sourceName) {
  Json j;
  DuplicateGuard guard;
  guard.source = sourceName;
  try {
    j = Json::parse(
        text, [&guard](int depth, Json::parse_event_t event, Json& parsed) { return guard(depth, event, parsed); });
  } catch (const Json::exception& e) {
    // A syntax error (nlohmann's message carries the line and column) or a number out of range
    // (1e999): either way the file is named.
    throw ConfigError(std::string("not valid JSON: ") + e.what(), {sourceName, "", "", -1});
  }
  if (!j.is_object()) throw ConfigError(std::string("top level is ") + typeName(j), {sourceName, "", "an object"});
  return ConfigNode(makeState(std::move(j), sourceName, ""));
}

std::string readConfigText(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw IoError("is a folder, not a configuration file", {path, "", "", -1});
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot open configuration file", {path, "", "", -1});
  // A device or a pipe (/dev/zero) would be read for ever: configuration files are regular files
  // of bounded size.
  if (!std::filesystem::is_regular_file(path, ec))
    throw IoError("is not a regular file", {path, "", "a JSON configuration file", -1});
  const auto size = std::filesystem::file_size(path, ec);
  if (!ec && size > kMaxConfigBytes)
    throw IoError("is " + std::to_string(size) + " bytes, more than a configuration file may be",
                  {path, "", "at most " + std::to_string(kMaxConfigBytes) + " bytes", -1});
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw IoError("cannot read configuration file", {path, "", "", -1});
  return ss.str();
}

ConfigNode ConfigNode::parseFile(const std::string& path) {
  return parseString(readConfigText(path), path);
}

ConfigNode ConfigNode::empty(const std::string& sourceName) {
  return ConfigNode(makeState(Json::object(), sourceName, ""));
}

bool ConfigNode::has(const std::string& key) const {
  state_->asked.insert(key);
  return state_->value.contains(key);
}

template <typename T>
T ConfigNode::get(const std::string& key, const T& defaultValue) const {
  state_->asked.insert(key);
  auto it = state_->value.find(key);
  const T value = it == state_->value.end() ? defaultValue : Convert<T>::from(*state_, key, *it);
  state_->used[key] = value;
  return value;
}

template <typename T>
T ConfigNode::require(const std::string& key) const {
  state_->asked.insert(key);
  auto it = state_->value.find(key);
  if (it == state_->value.end())
    throw ConfigError("required key is missing", {state_->file, keyPath(state_->path, key)});
  const T value = Convert<T>::from(*state_, key, *it);
  state_->used[key] = value;
  return value;
}

ConfigNode ConfigNode::child(const std::string& key) const {
  state_->asked.insert(key);
  // The same object taken again is the same node: the keys read through either count as read.
  for (std::size_t i = 0; i < state_->children.size(); ++i)
    if (state_->childKeys[i] == std::pair<std::string, bool>(key, false)) return ConfigNode(state_->children[i]);
  auto it = state_->value.find(key);
  Json value = Json::object();
  if (it != state_->value.end()) {
    if (!it->is_object()) wrongType(*state_, key, *it, "an object");
    value = *it;
  }
  auto c = makeState(std::move(value), state_->file, keyPath(state_->path, key));
  state_->children.push_back(c);
  state_->childKeys.emplace_back(key, false);
  return ConfigNode(c);
}

std::vector<ConfigNode> ConfigNode::childArray(const std::string& key) const {
  state_->asked.insert(key);
  std::vector<ConfigNode> out;
  auto it = state_->value.find(key);
  if (it == state_->value.end()) return out;
  if (!it->is_array()) wrongType(*state_, key, *it, "an array of objects");
  for (std::size_t i = 0; i < it->size(); ++i) {
    const std::string name = key + "[" + std::to_string(i) + "]";
    if (!(*it)[i].is_object()) wrongType(*state_, name, (*it)[i], "an object");
    auto c = makeState((*it)[i], state_->file, keyPath(state_->path, name));
    state_->children.push_back(c);
    state_->childKeys.emplace_back(key, true);
    out.push_back(ConfigNode(c));
  }
  return out;
}

std::vector<std::pair<std::string, ConfigNode>> ConfigNode::members() const {
  std::vector<std::pair<std::string, ConfigNode>> out;
  for (const auto& item : state_->value.items()) {
    state_->asked.insert(item.key());
    if (!item.value().is_object()) wrongType(*state_, item.key(), item.value(), "an object");
    auto c = makeState(item.value(), state_->file, keyPath(state_->path, item.key()));
    state_->children.push_back(c);
    state_->childKeys.emplace_back(item.key(), false);
    out.emplace_back(item.key(), ConfigNode(c));
  }
  return out;
}

std::vector<std::string> ConfigNode::keys() const {
  std::vector<std::string> out;
  for (const auto& item : state_->value.items()) out.push_back(item.key());
  return out;
}

void ConfigNode::finish() const {
  finishState(*state_);
}

const std::string& ConfigNode::file() const {
  return state_->file;
}
const std::string& ConfigNode::path() const {
  return state_->path;
}

void ConfigNode::fail(const std::string& key, const std::string& message, const std::string& expected) const {
  throw ConfigError(message, {state_->file, keyPath(state_->path, key), expected});
}

std::string ConfigNode::dump() const {
  return state_->value.dump();
}

namespace {

Json effectiveOf(const ConfigNode::State& s) {
  Json out = s.used;
  for (std::size_t i = 0; i < s.children.size(); ++i) {
    const auto& [key, isElement] = s.childKeys[i];
    Json child = effectiveOf(*s.children[i]);
    if (!isElement) {
      // The same child taken twice merges (both reads are part of the configuration).
      if (out.contains(key) && out[key].is_object())
        out[key].update(child);
      else
        out[key] = std::move(child);
      continue;
    }
    if (!out.contains(key) || !out[key].is_array()) out[key] = Json::array();
    out[key].push_back(std::move(child));
  }
  return out;
}

}  // namespace

std::string ConfigNode::dumpEffective(int indent) const {
  return effectiveOf(*state_).dump(indent);
}

#define BV_CONFIG_INSTANTIATE(T)                                     \
  template T ConfigNode::get<T>(const std::string&, const T&) const; \
  template T ConfigNode::require<T>(const std::string&) const;
BV_CONFIG_INSTANTIATE(bool)
BV_CONFIG_INSTANTIATE(int)
BV_CONFIG_INSTANTIATE(std::int64_t)
BV_CONFIG_INSTANTIATE(std::uint32_t)
BV_CONFIG_INSTANTIATE(std::uint64_t)
BV_CONFIG_INSTANTIATE(float)
BV_CONFIG_INSTANTIATE(double)
BV_CONFIG_INSTANTIATE(std::string)
BV_CONFIG_INSTANTIATE(std::vector<double>)
BV_CONFIG_INSTANTIATE(std::vector<int>)
BV_CONFIG_INSTANTIATE(std::vector<std::string>)
#undef BV_CONFIG_INSTANTIATE

}  // namespace bv

#pragma once
// The schema walk (issue 26): a config type's keys come from the code itself - what its parser
// reads from an empty file (ConfigNode::dumpEffective: every key asked for, with its default) -
// and each key is given the values no key may hold. Each must be refused with an InputError that
// names the key's full path; a key that takes 1e300 silently has no range, and the walk fails on it.
//
//   walkSchema("sim", [](const ConfigNode& n) { (void)SimulationConfig::fromConfig(n); });
#include <gtest/gtest.h>

#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "bv/core/config.h"
#include "bv/core/error.h"

namespace bv::testing {

using SchemaJson = nlohmann::ordered_json;

struct SchemaKey {
  std::vector<std::string> path;  // object keys from the root
  SchemaJson value;               // the default
  std::string dotted() const {
    std::string s;
    for (const auto& p : path) s += (s.empty() ? "" : ".") + p;
    return s;
  }
};

// Every leaf of an effective config: a scalar, or an array of scalars (one key). Arrays of
// objects are walked through their first element only where the default has one.
inline void schemaLeaves(const SchemaJson& j, std::vector<std::string>& path, std::vector<SchemaKey>& out) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    path.push_back(it.key());
    if (it->is_object())
      schemaLeaves(*it, path, out);
    else if (!(it->is_array() && !it->empty() && it->front().is_object()))
      out.push_back({path, *it});
    path.pop_back();
  }
}

// The config with `key` set to `value` (every other key absent: its default).
inline SchemaJson withKey(const SchemaKey& key, const SchemaJson& value) {
  SchemaJson root = SchemaJson::object();
  SchemaJson* at = &root;
  for (std::size_t i = 0; i + 1 < key.path.size(); ++i) at = &(*at)[key.path[i]];
  (*at)[key.path.back()] = value;
  return root;
}

// The bad values for a key of this default's type: out of every physical range, or of the wrong type.
inline std::vector<std::pair<std::string, std::string>> badValues(const SchemaJson& value) {
  // (label, JSON text)
  std::vector<std::pair<std::string, std::string>> bad;
  const bool number = value.is_number();
  const bool numbers = value.is_array() && !value.empty() && value.front().is_number();
  if (number) {
    bad = {{"+1e300", "1e300"}, {"-1e300", "-1e300"}, {"a huge integer", "184467440737095516150"},
           {"a string", "\"x\""}, {"an array", "[1]"}, {"null", "null"}};
  } else if (numbers) {
    std::string big = "[", small = "[";
    for (std::size_t i = 0; i < value.size(); ++i) big += std::string(i ? ", " : "") + "1e300", small += std::string(i ? ", " : "") + "-1e300";
    bad = {{"+1e300 elements", big + "]"}, {"-1e300 elements", small + "]"}, {"a string", "\"x\""}, {"null", "null"}};
  } else if (value.is_boolean()) {
    bad = {{"a number", "1e300"}, {"a string", "\"x\""}, {"null", "null"}};
  } else if (value.is_string()) {
    bad = {{"a number", "1e300"}, {"an array", "[1]"}, {"null", "null"}};
  }
  return bad;
}

// Walks every key `parse` reads from an empty config named `source`; `skip` lists keys whose
// bad values another test covers (none should be needed).
inline void walkSchema(const std::string& source, const std::function<void(const ConfigNode&)>& parse,
                       const std::vector<std::string>& skip = {}) {
  const ConfigNode empty = ConfigNode::parseString("{}", source);
  parse(empty);
  std::vector<SchemaKey> keys;
  std::vector<std::string> path;
  schemaLeaves(SchemaJson::parse(empty.dumpEffective()), path, keys);
  ASSERT_GT(keys.size(), 3u) << source << ": the effective config lists too few keys to be its schema";
  int tried = 0;
  for (const SchemaKey& key : keys) {
    const std::string dotted = key.dotted();
    if (std::find(skip.begin(), skip.end(), dotted) != skip.end()) continue;
    for (const auto& [label, text] : badValues(key.value)) {
      const SchemaJson config = withKey(key, SchemaJson::parse(text));
      std::string message = "(accepted)";
      try {
        parse(ConfigNode::parseString(config.dump(), source));
      } catch (const InputError& e) {
        message = e.what();
      } catch (const std::exception& e) {
        message = std::string("(not an InputError) ") + e.what();
      }
      ++tried;
      EXPECT_NE(message.find(source + ": " + dotted), std::string::npos)
          << dotted << " = " << label << " (" << text << "): " << message;
    }
    // A duplicate of the key is refused by the parser, naming it.
    std::string twice = withKey(key, key.value).dump();
    const std::string member = "\"" + key.path.back() + "\":" + key.value.dump();
    twice.insert(twice.find(member) + member.size(), "," + member);
    std::string message = "(accepted)";
    try {
      parse(ConfigNode::parseString(twice, source));
    } catch (const InputError& e) {
      message = e.what();
    }
    EXPECT_NE(message.find(source + ": " + dotted + ": the key appears twice"), std::string::npos) << twice << ": " << message;
  }
  EXPECT_GT(tried, 0);
  std::printf("%s: %zu keys, %d bad values tried\n", source.c_str(), keys.size(), tried);
}

}  // namespace bv::testing

#pragma once
// The schema walk (issue 26): a config type's keys come from the code itself - what its parser
// reads from an empty file (ConfigNode::dumpEffective: every key asked for, with its default) -
// and each key is given the values no key may hold. Each must be refused with an InputError that
// names the key's full path; a key that takes 1e300 silently has no range, and the walk fails on it.
//
//   walkSchema("sim", [](const ConfigNode& n) { (void)SimulationConfig::fromConfig(n); });
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <functional>
#include <string>
#include <vector>

#include "bv/core/config.h"
#include "bv/core/error.h"

namespace bv::testing {

using SchemaJson = nlohmann::ordered_json;

// One step from the root: an object's key, then an element's index where the key holds an array
// of objects.
struct SchemaStep {
  std::string key;
  long index = -1;
};

struct SchemaKey {
  std::vector<SchemaStep> path;  // from the root
  SchemaJson value;              // the default
  // The key's path as the parsers name it: rooms[0].lo, triangles.material.
  std::string dotted() const {
    std::string s;
    for (const auto& p : path) {
      s += (s.empty() ? "" : ".") + p.key;
      if (p.index >= 0) s += "[" + std::to_string(p.index) + "]";
    }
    return s;
  }
};

// Every leaf of an effective config: a scalar, or an array of scalars (one key). An array of
// objects is walked through its first element (every element is read by the same code).
inline void schemaLeaves(const SchemaJson& j, std::vector<SchemaStep>& path, std::vector<SchemaKey>& out) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (it->is_object()) {
      path.push_back({it.key()});
      schemaLeaves(*it, path, out);
    } else if (it->is_array() && !it->empty() && it->front().is_object()) {
      path.push_back({it.key(), 0});
      schemaLeaves(it->front(), path, out);
    } else {
      path.push_back({it.key()});
      out.push_back({path, *it});
    }
    path.pop_back();
  }
}

// `base` with `key` set to `value` (every other key as base has it; absent: its default).
inline SchemaJson withKey(const SchemaJson& base, const SchemaKey& key, const SchemaJson& value) {
  SchemaJson root = base;
  SchemaJson* at = &root;
  for (std::size_t i = 0; i + 1 < key.path.size(); ++i) {
    at = &(*at)[key.path[i].key];
    if (key.path[i].index >= 0) at = &(*at)[static_cast<std::size_t>(key.path[i].index)];
  }
  (*at)[key.path.back().key] = value;
  return root;
}

// The bad values for a key of this default's type: out of every physical range, or of the wrong type.
inline std::vector<std::pair<std::string, std::string>> badValues(const SchemaJson& value) {
  // (label, JSON text)
  std::vector<std::pair<std::string, std::string>> bad;
  const bool number = value.is_number();
  const bool numbers = value.is_array() && !value.empty() && value.front().is_number();
  if (number) {
    bad = {{"+1e300", "1e300"},   {"-1e300", "-1e300"}, {"a huge integer", "184467440737095516150"},
           {"a string", "\"x\""}, {"an array", "[1]"},  {"null", "null"}};
  } else if (numbers) {
    std::string big = "[", small = "[";
    for (std::size_t i = 0; i < value.size(); ++i)
      big += std::string(i ? ", " : "") + "1e300", small += std::string(i ? ", " : "") + "-1e300";
    bad = {{"+1e300 elements", big + "]"}, {"-1e300 elements", small + "]"}, {"a string", "\"x\""}, {"null", "null"}};
  } else if (value.is_boolean()) {
    bad = {{"a number", "1e300"}, {"a string", "\"x\""}, {"null", "null"}};
  } else if (value.is_string()) {
    bad = {{"a number", "1e300"}, {"an array", "[1]"}, {"null", "null"}};
  }
  return bad;
}

// Walks every key `parse` reads from `baseText` (a valid document of the type; "{}" where every key
// has a default), the document named `source`; `skip` lists keys that hold no value to range (a
// file's "format" tag checked by name, say) - each with its reason at the call.
inline void walkSchema(const std::string& source, const std::function<void(const ConfigNode&)>& parse,
                       const std::vector<std::string>& skip = {}, const std::string& baseText = "{}") {
  const ConfigNode valid = ConfigNode::parseString(baseText, source);
  parse(valid);
  const SchemaJson base = SchemaJson::parse(baseText);
  std::vector<SchemaKey> keys;
  std::vector<SchemaStep> path;
  schemaLeaves(SchemaJson::parse(valid.dumpEffective()), path, keys);
  ASSERT_GT(keys.size(), 3u) << source << ": the effective config lists too few keys to be its schema";
  int tried = 0;
  for (const SchemaKey& key : keys) {
    const std::string dotted = key.dotted();
    if (std::find(skip.begin(), skip.end(), dotted) != skip.end()) continue;
    for (const auto& [label, text] : badValues(key.value)) {
      const SchemaJson config = withKey(base, key, SchemaJson::parse(text));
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
    const std::string marker = "\"" + key.path.back().key + "\":\"@@bv-schema-duplicate@@\"";
    std::string twice = withKey(base, key, "@@bv-schema-duplicate@@").dump();
    const std::string member = "\"" + key.path.back().key + "\":" + key.value.dump();
    twice.replace(twice.find(marker), marker.size(), member + "," + member);
    std::string message = "(accepted)";
    try {
      parse(ConfigNode::parseString(twice, source));
    } catch (const InputError& e) {
      message = e.what();
    }
    EXPECT_NE(message.find(source + ": " + dotted + ": the key appears twice"), std::string::npos)
        << twice << ": " << message;
  }
  EXPECT_GT(tried, 0);
  std::printf("%s: %zu keys, %d bad values tried\n", source.c_str(), keys.size(), tried);
}

}  // namespace bv::testing

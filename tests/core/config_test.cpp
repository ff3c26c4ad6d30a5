#include "bv/core/config.h"

#include <gtest/gtest.h>

#include "bv/core/error.h"

namespace bv {
namespace {

std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "<no ConfigError thrown>";
}

TEST(Config, ReadsTypedValuesAndDefaults) {
  auto c = ConfigNode::parseString(R"({"a": 1.5, "n": 3, "name": "office", "flag": true, "v": [1, 2.5],
                                       "rig": {"head_height_m": 0.3}})",
                                   "test.json");
  EXPECT_DOUBLE_EQ(c.get("a", 0.0), 1.5);
  EXPECT_EQ(c.get("n", 0), 3);
  EXPECT_DOUBLE_EQ(c.get("n", 0.0), 3.0);  // an integer is a valid number
  EXPECT_EQ(c.get("name", "x"), "office");
  EXPECT_TRUE(c.get("flag", false));
  EXPECT_EQ(c.get("v", std::vector<double>{}), (std::vector<double>{1, 2.5}));
  EXPECT_EQ(c.get("missing", 7), 7);
  EXPECT_DOUBLE_EQ(c.child("rig").get("head_height_m", 0.0), 0.3);
  EXPECT_NO_THROW(c.finish());
}

TEST(Config, EffectiveConfigHoldsDefaultsAndGivenValues) {
  auto c = ConfigNode::parseString(R"({"rays": 500, "air": {"temperature_c": 25}, "rooms": [{"w": 1}]})", "e.json");
  c.get("rays", 100);
  c.get("seed", 7);
  const ConfigNode air = c.child("air");
  air.get("temperature_c", 20.0);
  air.get("humidity_percent", 50.0);
  c.child("rig").get("head_height_m", 0.3);
  c.childArray("rooms")[0].get("w", 0);
  EXPECT_EQ(c.dumpEffective(),
            R"({"rays":500,"seed":7,"air":{"temperature_c":25.0,"humidity_percent":50.0},"rig":{"head_height_m":0.3},)"
            R"("rooms":[{"w":1}]})");
}

TEST(Config, UnknownKeyNamesFileAndKey) {
  auto c = ConfigNode::parseString(R"({"head_height_m": 0.3, "hed_height_m": 0.4})", "rig.json");
  c.get("head_height_m", 0.0);
  const std::string msg = errorOf([&] { c.finish(); });
  EXPECT_NE(msg.find("rig.json"), std::string::npos) << msg;
  EXPECT_NE(msg.find("hed_height_m"), std::string::npos) << msg;
  EXPECT_NE(msg.find("unknown key"), std::string::npos) << msg;
  EXPECT_NE(msg.find("did you mean 'head_height_m'"), std::string::npos) << msg;
}

// A key twice in one object is an error naming its path (nlohmann alone keeps one of the two
// values silently), at the top level, in a nested object and in an array's object; the same key in
// two different objects is fine.
TEST(Config, DuplicateKeysAreErrorsNamingThePath) {
  EXPECT_NE(errorOf([] {
              ConfigNode::parseString(R"({"rays": 1500, "rays": 9})", "sim.json");
            }).find("sim.json: rays: the key appears twice"),
            std::string::npos);
  EXPECT_NE(errorOf([] {
              ConfigNode::parseString(R"({"rig": {"a": 1, "b": {"c": 1, "c": 2}}})", "sim.json");
            }).find("sim.json: rig.b.c: the key appears twice"),
            std::string::npos);
  EXPECT_NE(errorOf([] {
              ConfigNode::parseString(R"({"m": [{"x": 1}, 5, [1], {"name": "a", "name": "b"}]})", "lib.json");
            }).find("lib.json: m[3].name: the key appears twice"),
            std::string::npos);
  EXPECT_NO_THROW(
      ConfigNode::parseString(R"({"a": {"x": 1}, "b": {"x": 2}, "c": [{"x": 1}, {"x": 2}], "x": 3})", "ok.json"));
}

TEST(Config, UnknownKeyInNestedObjectNamesThePath) {
  auto c = ConfigNode::parseString(R"({"rig": {"speaker": {"gain_db": 0, "gian": 1}}})", "sim.json");
  c.child("rig").child("speaker").get("gain_db", 0.0);
  const std::string msg = errorOf([&] { c.finish(); });
  EXPECT_NE(msg.find("sim.json: rig.speaker.gian: unknown key"), std::string::npos) << msg;
}

TEST(Config, ChildTakenTwiceIsOneNode) {
  // A reader that takes "hrtf" once for its keys and once more to ask has() must not make the
  // first reader's keys unknown.
  auto c = ConfigNode::parseString(R"({"hrtf": {"sofa_path": "a.sofa", "rate": 1}})", "sim.json");
  EXPECT_EQ(c.child("hrtf").get("sofa_path", std::string()), "a.sofa");
  EXPECT_FALSE(c.child("hrtf").has("sample_rate_hz"));
  c.child("hrtf").get("rate", 0);
  EXPECT_NO_THROW(c.finish());
  EXPECT_EQ(c.dumpEffective(), R"({"hrtf":{"sofa_path":"a.sofa","rate":1}})");
  auto d = ConfigNode::parseString(R"({"hrtf": {"sofa_path": "a.sofa", "sofa_pth": 1}})", "sim.json");
  d.child("hrtf").get("sofa_path", std::string());
  d.child("hrtf").has("sample_rate_hz");
  EXPECT_NE(errorOf([&] { d.finish(); }).find("sim.json: hrtf.sofa_pth: unknown key"), std::string::npos);
}

TEST(Config, UnreadObjectIsUnknown) {
  auto c = ConfigNode::parseString(R"({"camera": {"fov": 80}})", "sim.json");
  EXPECT_NE(errorOf([&] { c.finish(); }).find("camera"), std::string::npos);
}

TEST(Config, WrongTypeNamesExpectedType) {
  auto c = ConfigNode::parseString(R"({"rays": "many", "seed": -1, "sub": 3, "names": ["a", 2]})", "sim.json");
  std::string msg = errorOf([&] { c.get("rays", 0); });
  EXPECT_NE(msg.find("sim.json: rays: wrong type: found a string (expected an integer)"), std::string::npos) << msg;
  msg = errorOf([&] { c.get("seed", std::uint64_t{0}); });
  EXPECT_NE(msg.find("seed"), std::string::npos) << msg;
  EXPECT_NE(msg.find("non-negative integer"), std::string::npos) << msg;
  msg = errorOf([&] { c.child("sub"); });
  EXPECT_NE(msg.find("expected an object"), std::string::npos) << msg;
  msg = errorOf([&] { c.get("names", std::vector<std::string>{}); });
  EXPECT_NE(msg.find("names[1]"), std::string::npos) << msg;
  EXPECT_NE(msg.find("expected a string"), std::string::npos) << msg;
}

TEST(Config, FloatIsNotAnInteger) {
  auto c = ConfigNode::parseString(R"({"n": 2.5})", "x.json");
  EXPECT_NE(errorOf([&] { c.get("n", 0); }).find("expected an integer"), std::string::npos);
}

TEST(Config, RequireMissingKey) {
  auto c = ConfigNode::parseString(R"({})", "x.json");
  EXPECT_NE(errorOf([&] { c.require<double>("distance_m"); }).find("x.json: distance_m: required key is missing"),
            std::string::npos);
}

TEST(Config, MalformedJsonNamesFile) {
  const std::string msg = errorOf([] { ConfigNode::parseString("{\"a\": 1,}", "broken.json"); });
  EXPECT_NE(msg.find("broken.json"), std::string::npos) << msg;
  EXPECT_NE(msg.find("not valid JSON"), std::string::npos) << msg;
  EXPECT_NE(errorOf([] { ConfigNode::parseString("[1]", "arr.json"); }).find("expected an object"), std::string::npos);
}

TEST(Config, MissingFileIsIoError) {
  EXPECT_THROW(ConfigNode::parseFile("/nonexistent/batvision.json"), IoError);
}

TEST(Config, FolderIsIoErrorSayingSo) {
  try {
    ConfigNode::parseFile(BV_SOURCE_DIR);
    FAIL() << "no error";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("is a folder, not a configuration file"), std::string::npos) << e.what();
  }
}

TEST(Config, ArraysAndMembers) {
  auto c =
      ConfigNode::parseString(R"({"rooms": [{"w": 1}, {"w": 2, "x": 0}], "mats": {"glass": {"a": 0.1}}})", "m.json");
  auto rooms = c.childArray("rooms");
  ASSERT_EQ(rooms.size(), 2u);
  EXPECT_EQ(rooms[1].get("w", 0), 2);
  auto mats = c.child("mats").members();
  ASSERT_EQ(mats.size(), 1u);
  EXPECT_EQ(mats[0].first, "glass");
  EXPECT_DOUBLE_EQ(mats[0].second.get("a", 0.0), 0.1);
  rooms[0].get("w", 0);
  const std::string msg = errorOf([&] { c.finish(); });
  EXPECT_NE(msg.find("rooms[1].x"), std::string::npos) << msg;
}

}  // namespace
}  // namespace bv

namespace bv {
namespace {

TEST(ConfigNumbers, AnOverflowingNumberIsAConfigErrorNamingTheFile) {
  // nlohmann reports 1e999 as out_of_range, not as a parse error: it must still name the file.
  try {
    ConfigNode::parseString(R"({"rays": 1e999})", "huge.json");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.rfind("huge.json", 0), 0u) << m;
    EXPECT_NE(m.find("1e999"), std::string::npos) << m;
  }
}

}  // namespace
}  // namespace bv

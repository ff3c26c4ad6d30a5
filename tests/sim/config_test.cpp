// The simulation config file: defaults, every key read, unknown keys and bad values rejected.
#include <gtest/gtest.h>

#include "bv/core/error.h"
#include "bv/sim/sim_config.h"

namespace bv::sim {
namespace {

TEST(SimConfig, DefaultsAndOverrides) {
  const SimConfig d = parseSimConfig(ConfigNode::empty("<built-in>"));
  EXPECT_EQ(d.propagation.rays, PropagationConfig{}.rays);
  EXPECT_EQ(d.directivity.omniFraction, 1.0);
  const SimConfig c = parseSimConfig(ConfigNode::parseString(
      R"({"rays": 500, "specular_order": 2, "air": {"temperature_c": 30, "absorption": false},
          "speaker": {"directivity": "cardioid"}, "rig": {"speaker_offset_m": [0.1, 0, 0]},
          "synthesis": {"filter_length": 1023, "late_part": false}})",
      "sim.json"));
  EXPECT_EQ(c.propagation.rays, 500u);
  EXPECT_EQ(c.propagation.specularOrder, 2);
  EXPECT_EQ(c.propagation.air.temperatureC, 30.0);
  EXPECT_FALSE(c.propagation.airAbsorption);
  EXPECT_EQ(c.directivity.omniFraction, 0.5);
  EXPECT_EQ(c.rig.speakerOffsetRig, Vec3(0.1, 0, 0));
  EXPECT_EQ(c.synthesis.filterLength, 1023);
  EXPECT_FALSE(c.synthesis.latePart);
}

TEST(SimConfig, BadInputNamesFileAndKey) {
  auto message = [](const std::string& json) {
    try {
      parseSimConfig(ConfigNode::parseString(json, "sim.json"));
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(R"({"rayz": 5})").find("rayz"), std::string::npos);
  EXPECT_NE(message(R"({"specular_order": 12})").find("specular_order"), std::string::npos);
  EXPECT_NE(message(R"({"synthesis": {"filter_length": 1024}})").find("filter_length"), std::string::npos);
  EXPECT_NE(message(R"({"speaker": {"directivity": "figure8"}})").find("directivity"), std::string::npos);
  EXPECT_NE(message(R"({"air": {"humidity_percent": 120}})").find("sim.json"), std::string::npos);
}

// A cardioid's energy gain averages to 1 over the sphere and vanishes behind it.
TEST(SimConfig, DirectivityIsNormalised) {
  for (double a : {1.0, 0.7, 0.5, 0.25}) {
    Directivity d{a};
    double mean = 0;
    const int n = 2000;
    for (int i = 0; i < n; ++i) {
      const double mu = -1 + (i + 0.5) * 2.0 / n;
      mean += d.energyGain(Vec3::UnitX(), Vec3(mu, std::sqrt(1 - mu * mu), 0)) / n;
    }
    EXPECT_NEAR(mean, 1.0, 1e-6);
  }
  EXPECT_NEAR(Directivity{0.5}.energyGain(Vec3::UnitX(), -Vec3::UnitX()), 0.0, 1e-12);
}

TEST(SimConfig, SpeakerFollowsThePose) {
  SimConfig c;
  RigPose pose;
  pose.headWorld = Vec3(1, 2, 0.3);
  pose.yawRadians = kPi / 2;  // facing world +y
  const Source s = speakerAt(c, pose);
  const Vec3 o = Rig{}.speakerOffsetRig;  // rig x (forward) is world +y at this yaw, rig y is world -x
  EXPECT_NEAR((s.positionWorld - Vec3(1 - o.y(), 2 + o.x(), 0.3 + o.z())).norm(), 0.0, 1e-12);
  EXPECT_NEAR((s.forwardWorld - Vec3::UnitY()).norm(), 0.0, 1e-12);
}

}  // namespace
}  // namespace bv::sim

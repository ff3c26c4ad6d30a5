// Calibration (calibrate.h): recovering known parameters from synthetic "real" data made with
// other settings, and the request's errors.
#include "bv/simreal/calibrate.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <string>

#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/dataset/generator.h"

#include "../temp_dir.h"

namespace bv::simreal {
namespace {

using namespace bv::dataset;

using Json = nlohmann::json;
using testing::TempDir;

// Small but complete: the recording keeps the real length (the noise statistic reads its last
// quarter), the camera is tiny.
std::string config(double gainDb, double micLowHz, double ambientDbfs) {
  Json j = Json::parse(R"({
    "rays": 2000, "duration_s": 0.3, "specular_order": 2,
    "synthesis": {"filter_length": 1023},
    "binaural": {"diffuse_directions": 16},
    "camera": {"width": 48, "height": 27},
    "recording": {"sensor": {"microphone": {"high_hz": 12000}}}
  })");
  j["recording"]["sensor"]["gain_db"] = gainDb;
  j["recording"]["sensor"]["microphone"]["low_hz"] = micLowHz;
  j["recording"]["sensor"]["noise"]["ambient_noise_dbfs"] = ambientDbfs;
  return j.dump();
}

// Truth: gain -20 dB, microphone high-pass at 2000 Hz, ambient noise -50 dBFS; the fit starts
// from -26 dB, 1000 Hz, -62 dBFS and simulates its own poses (not the truth's) in the same scenes,
// so it matches statistics, not samples. Measured recovery: within 0.3 dB, 5 % and 0.5 dB;
// the bounds below leave room for other pose draws.
TEST(Calibrate, RecoversGainMicrophoneEdgeAndNoiseLevel) {
  TempDir tmp;
  GeneratorOptions o;
  o.scenes = {"preset:office?seed=21", "preset:hallway?seed=22"};
  o.samples = 10;
  o.seed = 5;
  o.configText = config(-20.0, 2000.0, -50.0);
  generateShard(o, tmp.file("truth"), {});
  mergeDataset(tmp.file("truth"));

  CalibrationRequest r;
  r.realDir = tmp.file("truth");
  r.scenes = o.scenes;
  r.poses = 10;
  r.seed = 9;
  r.fit = {"gain", "mic_low", "noise"};
  r.rounds = 3;
  r.configText = config(-26.0, 1000.0, -62.0);
  r.configSource = "base.json";
  r.outPath = tmp.file("out/calibrated.json");
  const CalibrationResult result = calibrate(r);
  const Json fitted = Json::parse(readFile(r.outPath));
  const Json& sensor = fitted["recording"]["sensor"];
  std::printf(
      "recovered: gain %.2f dB (truth -20), microphone low edge %.0f Hz (2000), ambient noise %.2f dBFS (-50)\n",
      sensor["gain_db"].get<double>(), sensor["microphone"]["low_hz"].get<double>(),
      sensor["noise"]["ambient_noise_dbfs"].get<double>());
  EXPECT_NEAR(sensor["gain_db"].get<double>(), -20.0, 1.0);
  EXPECT_NEAR(sensor["microphone"]["low_hz"].get<double>() / 2000.0, 1.0, 0.2);
  EXPECT_NEAR(sensor["noise"]["ambient_noise_dbfs"].get<double>(), -50.0, 1.5);
  EXPECT_LT(result.objectiveAfter, result.objectiveBefore);
  EXPECT_LT(result.after.noiseFloorDb, 1.0);
  // The config says what was fitted, and the simulator takes it as it is.
  ASSERT_TRUE(fitted["calibration"].is_array());
  EXPECT_NE(fitted["calibration"][1].get<std::string>().find("mic_low"), std::string::npos);
  EXPECT_TRUE(fileExists(tmp.file("out/calibrated.md")));
  EXPECT_TRUE(fileExists(tmp.file("out/calibrated.summary.json")));
}

TEST(Calibrate, BadRequestsAreOneClearError) {
  TempDir tmp;
  CalibrationRequest r;
  r.realDir = std::string(BV_REAL_SAMPLE_DIR);
  r.outPath = tmp.file("c.json");
  r.fit = {"gain", "speed"};
  try {
    calibrate(r);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown parameter group 'speed'"), std::string::npos) << e.what();
  }
  r.fit = {};
  r.realDir = tmp.file("nosuch");
  EXPECT_THROW(calibrate(r), InputError);
  r.realDir = std::string(BV_REAL_SAMPLE_DIR);
  r.configText = R"({"rayz": 3})";
  EXPECT_THROW(calibrate(r), ConfigError);
  EXPECT_FALSE(fileExists(tmp.file("c.json")));
}

}  // namespace
}  // namespace bv::simreal

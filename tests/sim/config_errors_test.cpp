// Every bad value in a simulation config file is reported while the file is read, as
// "<file>: <full.key.path>: <what> (expected ...)", wherever in the tree the key sits and whichever
// module checks it (the recording's frequencies against the synthesis rate included).
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "bv/core/config.h"
#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/sim/simulator.h"

namespace bv::sim {
namespace {

// The message of the error SimulationConfig::fromConfig throws for `json` read as "c.json".
std::string errorOf(const std::string& json) {
  try {
    (void)SimulationConfig::fromConfig(ConfigNode::parseString(json, "c.json"));
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

// The message starts with "c.json: <key>: " and contains `what`.
void expectNamed(const std::string& json, const std::string& key, const std::string& what) {
  const std::string message = errorOf(json);
  EXPECT_EQ(message.rfind("c.json: " + key + ": ", 0), 0u) << "config " << json << "\n  gave: " << message;
  EXPECT_NE(message.find(what), std::string::npos) << "config " << json << "\n  gave: " << message;
}

TEST(ConfigErrors, GoodConfigParses) {
  EXPECT_EQ(errorOf(R"({"synthesis": {"sample_rate_hz": 96000},
                        "recording": {"source": {"f1_hz": 40000}, "sensor": {"microphone": {"high_hz": 30000}}}})"),
            "(no error)");
}

TEST(Config, RelativePathsAreFoundBesideTheConfigFile) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "bv_config_paths";
  std::filesystem::create_directories(dir / "sub");
  const std::string path = (dir / "sim.json").string();
  writeFileAtomic(path, R"({"hrtf": {"sofa_path": "sub/ears.sofa"},
                            "recording": {"source": {"type": "wav", "wav_path": "chirp.wav"},
                                          "sensor": {"microphone": {"type": "fir", "fir_path": "/abs/mic.wav"}}}})");
  const SimulationConfig c = SimulationConfig::fromFile(path);
  EXPECT_EQ(c.hrtf.sofaPath, (dir / "sub/ears.sofa").string());
  EXPECT_EQ(c.recording.source.wavPath, (dir / "chirp.wav").string());
  EXPECT_EQ(c.recording.sensor.microphone.firPath, "/abs/mic.wav");
  std::filesystem::remove_all(dir);
}

TEST(ConfigErrors, CameraPreset) {
  expectNamed(R"({"camera": {"preset": "zed"}})", "camera.preset", "unknown camera preset 'zed'");
  // The early default speaker position, 5 cm ahead of and below the head centre, is inside the head.
  expectNamed(R"({"rig": {"speaker_offset_m": [0.05, 0, -0.05]}})", "rig.speaker_offset_m",
              "the speaker sits inside the head");
  expectNamed(R"({"rig": {"head_radius_m": 0.2}})", "rig.speaker_offset_m", "inside the head (0.134 m from its centre");
  expectNamed(R"({"camera": {"width": 0}})", "camera.width", "out of range");
}

TEST(ConfigErrors, SensorBandPassCorners) {
  // Above Nyquist at the default 44.1 kHz.
  expectNamed(R"({"recording": {"sensor": {"microphone": {"high_hz": 30000}}}})", "recording.sensor.microphone.high_hz",
              "< 22050");
  expectNamed(R"({"recording": {"sensor": {"speaker": {"high_hz": 22050}}}})", "recording.sensor.speaker.high_hz",
              "< 22050");
  // Below Nyquist at 44.1 kHz but not at the configured rate.
  expectNamed(R"({"synthesis": {"sample_rate_hz": 16000}, "recording": {"source": {"f1_hz": 7000}}})",
              "recording.sensor.speaker.high_hz", "< 8000");
  expectNamed(R"({"recording": {"sensor": {"microphone": {"low_hz": 5000, "high_hz": 4000}}}})",
              "recording.sensor.microphone.low_hz", "low_hz < high_hz");
  expectNamed(R"({"recording": {"sensor": {"microphone": {"low_hz": -1}}}})", "recording.sensor.microphone.low_hz",
              "0 < low_hz");
  expectNamed(R"({"recording": {"sensor": {"speaker": {"order": 3}}}})", "recording.sensor.speaker.order",
              "2, 4, 6 or 8");
  expectNamed(R"({"recording": {"sensor": {"speaker": {"type": "fir"}}}})", "recording.sensor.speaker.fir_path",
              "needs a file");
}

TEST(ConfigErrors, SensorValues) {
  expectNamed(R"({"recording": {"sensor": {"frames": 0}}})", "recording.sensor.frames", "positive");
  expectNamed(R"({"recording": {"sensor": {"latency_samples": 30000}}})", "recording.sensor.latency_samples",
              "in [0, frames)");
  expectNamed(R"({"recording": {"sensor": {"noise": {"self_noise_dbfs": 30}}}})",
              "recording.sensor.noise.self_noise_dbfs", "-200 ... 20");
  expectNamed(R"({"recording": {"sensor": {"gain_db": 1e9}}})", "recording.sensor.gain_db", "gain 1e+09 dB");
}

TEST(ConfigErrors, SourceSignal) {
  expectNamed(R"({"recording": {"source": {"f1_hz": 30000}}})", "recording.source.f1_hz", "end frequency 30000");
  expectNamed(R"({"recording": {"source": {"f0_hz": 0}}})", "recording.source.f0_hz", "start frequency");
  // The default 20 kHz is above Nyquist at 32 kHz.
  expectNamed(R"({"synthesis": {"sample_rate_hz": 32000}})", "recording.source.f1_hz", "(0, 16000)");
  expectNamed(R"({"recording": {"source": {"duration_s": -1}}})", "recording.source.duration_s", "in (0, 60]");
  expectNamed(R"({"recording": {"source": {"fade_in_s": 0.002, "fade_out_s": 0.002}}})", "recording.source.fade_in_s",
              "do not fit");
  expectNamed(R"({"recording": {"source": {"type": "exponential_sweep", "f0_hz": 1000, "f1_hz": 1000}}})",
              "recording.source.f1_hz", "f0 = f1");
  expectNamed(R"({"recording": {"source": {"type": "wav"}}})", "recording.source.wav_path", "needs a file");
}

TEST(ConfigErrors, AcousticsAndSynthesis) {
  expectNamed(R"({"synthesis": {"filter_length": 64}})", "synthesis.filter_length", "odd");
  expectNamed(R"({"synthesis": {"sample_rate_hz": 1000}})", "synthesis.sample_rate_hz", "8000 ... 384000");
  expectNamed(R"({"air": {"humidity_percent": 120}})", "air.humidity_percent", "0 ... 100");
  expectNamed(R"({"rays": 0})", "rays", "at least 1");
  expectNamed(R"({"roulette_db": 3})", "roulette_db", "0 (off) or in (-300, 0)");
  EXPECT_EQ(SimulationConfig::fromConfig(ConfigNode::parseString(R"({"roulette_db": -20})", "c.json"))
                .acoustics.propagation.rouletteDb,
            -20.0);
  expectNamed(R"({"rig": {"head_height_m": 5}})", "rig.head_height_m", "out of range");
}

// The values no room, air or rig has (issue 26's list), each refused naming the key, the value and
// the range; the edges of each range are accepted.
TEST(ConfigErrors, PhysicalRanges) {
  expectNamed(R"({"air": {"temperature_c": 1e300}})", "air.temperature_c",
              "is 1e+300, out of range (expected -50 ... 60 C)");
  expectNamed(R"({"air": {"temperature_c": -60}})", "air.temperature_c", "-50 ... 60 C");
  expectNamed(R"({"air": {"pressure_kpa": 1e300}})", "air.pressure_kpa", "50 ... 120 kPa");
  expectNamed(R"({"air": {"pressure_kpa": 10}})", "air.pressure_kpa", "is 10, out of range");
  expectNamed(R"({"rig": {"camera_offset_m": [1e9, 0, 0]}})", "rig.camera_offset_m", "is [1e+09, 0, 0], off the car");
  expectNamed(R"({"rig": {"speaker_offset_m": [100, 0, 0]}})", "rig.speaker_offset_m", "within -2 ... 2 m");
  expectNamed(R"({"receiver_radius_m": 1e300})", "receiver_radius_m", "(0, 2] m");
  expectNamed(R"({"duration_s": 1e-300})", "duration_s", "1e-3 ... 30 s");
  expectNamed(R"({"late_bin_s": 1e-12})", "late_bin_s", "1e-5 ... 0.1 s");
  expectNamed(R"({"late_bin_s": 1e-300})", "late_bin_s", "1e-5 ... 0.1 s");
  expectNamed(R"({"energy_threshold_db": -1e300})", "energy_threshold_db", "-300 ... 0 dB");
  expectNamed(R"({"binaural": {"exact_diffuse_until_s": 1e300}})", "binaural.exact_diffuse_until_s", "0 ... 30 s");
  expectNamed(R"({"split_time_s": 1e300})", "split_time_s", "0 ... 30 s");
  expectNamed(R"({"camera": {"max_range_m": 1e300}})", "camera.max_range_m", "(0, 1000] m");
  expectNamed(R"({"synthesis": {"filter_length": 999999999}})", "synthesis.filter_length",
              "is 999999999, out of range");
  EXPECT_EQ(errorOf(R"({"air": {"temperature_c": -50, "pressure_kpa": 120}, "duration_s": 0.001, "late_bin_s": 1e-5,
                        "receiver_radius_m": 2, "energy_threshold_db": -300, "rig": {"camera_offset_m": [2, -2, 0.5]},
                        "synthesis": {"filter_length": 65535}, "camera": {"max_range_m": 1000}})"),
            "(no error)");
}

TEST(ConfigErrors, PosesAndHrtf) {
  expectNamed(R"({"poses": {"count": 0}})", "poses.count", "out of range");
  expectNamed(R"({"poses": {"step_m": 1}})", "poses.step_m", "out of range");
  // Valid on its own; out of range against the rig's head height, which replaces the poses' own.
  expectNamed(R"({"rig": {"head_height_m": 0.8}})", "poses.rig_top_m", "[head_height_m, 5) m");
  expectNamed(R"({"hrtf": {"sample_rate_hz": 100}})", "hrtf.sample_rate_hz", "out of range");
}

}  // namespace
}  // namespace bv::sim

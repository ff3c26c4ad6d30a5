// The recording: convolution with the source, sensor latency and gain, noise level, clipping, files.
#include "bv/sim/recording.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "bv/core/config.h"
#include "bv/core/error.h"

namespace bv::sim {
namespace {

RecordingConfig plainConfig() {
  RecordingConfig c;
  c.sensor.frames = 4000;
  c.sensor.latencySamples = 50;
  c.sensor.gainDb = 0.0;
  c.sensor.clip = false;
  c.sensor.speaker.kind = ResponseKind::None;
  c.sensor.microphone.kind = ResponseKind::None;
  c.sensor.noise.selfNoiseDbfs = -300;
  c.sensor.noise.ambientNoiseDbfs = -300;
  return c;
}

AudioBuffer impulses(std::size_t length, std::size_t leftAt, float leftAmp, std::size_t rightAt, float rightAmp) {
  AudioBuffer ir;
  ir.sampleRate = 44100;
  ir.channels.assign(2, std::vector<float>(length, 0.0f));
  ir.channels[0][leftAt] = leftAmp;
  ir.channels[1][rightAt] = rightAmp;
  return ir;
}

// Acceptance: the recording of a single delayed impulse is the chirp delayed and scaled.
TEST(Recorder, SingleImpulseGivesTheDelayedScaledChirp) {
  RecordingConfig c = plainConfig();
  c.sensor.gainDb = -6.0;
  const Recorder rec(c, 44100);
  const std::vector<float>& chirp = rec.sourceSignal();
  ASSERT_EQ(rec.emittedSignal(), chirp);  // no speaker response
  const Recording r = rec.record(impulses(6000, 100, 0.5f, 250, -0.25f), 1, 0);
  ASSERT_EQ(r.audio.channelCount(), 2);
  ASSERT_EQ(r.audio.frameCount(), 4000u);
  const double g = std::pow(10.0, -6.0 / 20.0);
  double maxErr = 0.0;
  for (int ear = 0; ear < 2; ++ear) {
    const long at = (ear == 0 ? 100 : 250) + 50;
    const double amp = (ear == 0 ? 0.5 : -0.25) * g;
    for (long n = 0; n < 4000; ++n) {
      const long k = n - at;
      const double expected = (k >= 0 && k < static_cast<long>(chirp.size())) ? amp * chirp[k] : 0.0;
      maxErr = std::max(maxErr, std::abs(r.audio.channels[ear][n] - expected));
    }
  }
  // Float precision: a 4096-point single-precision FFT round trip of a unit-peak signal.
  EXPECT_LT(maxErr, 1e-6);
}

// Real ears are never matched: a per-ear gain scales that ear only, and a right microphone of its
// own filters the right ear only.
TEST(Recorder, PerEarGainAndRightMicrophone) {
  RecordingConfig c = plainConfig();
  const AudioBuffer ir = impulses(6000, 100, 0.5f, 100, 0.5f);
  const AudioBuffer same = Recorder(c, 44100).recordClean(ir);
  c.sensor.earGainDb = {0.0, -6.0};
  const AudioBuffer quieter = Recorder(c, 44100).recordClean(ir);
  const double g = std::pow(10.0, -6.0 / 20.0);
  double errLeft = 0, errRight = 0;
  for (std::size_t n = 0; n < same.frameCount(); ++n) {
    errLeft = std::max(errLeft, static_cast<double>(std::abs(quieter.channels[0][n] - same.channels[0][n])));
    errRight = std::max(errRight, std::abs(quieter.channels[1][n] - g * same.channels[1][n]));
  }
  EXPECT_EQ(errLeft, 0.0);
  EXPECT_LT(errRight, 1e-7);
  c.sensor.earGainDb = {0.0, 0.0};
  ResponseConfig narrow;
  narrow.kind = ResponseKind::BandPass;
  narrow.lowHz = 4000;
  narrow.highHz = 6000;
  c.sensor.microphoneRight = narrow;
  const AudioBuffer filtered = Recorder(c, 44100).recordClean(ir);
  double diffLeft = 0, diffRight = 0;
  for (std::size_t n = 0; n < same.frameCount(); ++n) {
    diffLeft = std::max(diffLeft, static_cast<double>(std::abs(filtered.channels[0][n] - same.channels[0][n])));
    diffRight = std::max(diffRight, static_cast<double>(std::abs(filtered.channels[1][n] - same.channels[1][n])));
  }
  EXPECT_EQ(diffLeft, 0.0);
  EXPECT_GT(diffRight, 0.1);
  // Config: both keys parse, and a bad per-ear gain names its key.
  const SensorConfig parsed = SensorConfig::fromConfig(
      ConfigNode::parseString(R"({"ear_gain_db": [1.5, -2], "microphone_right": {"low_hz": 3000}})", "s.json"), 44100);
  EXPECT_EQ(parsed.earGainDb[0], 1.5);
  EXPECT_EQ(parsed.earGainDb[1], -2.0);
  ASSERT_TRUE(parsed.microphoneRight.has_value());
  EXPECT_EQ(parsed.microphoneRight->lowHz, 3000.0);
  EXPECT_FALSE(SensorConfig::fromConfig(ConfigNode::parseString("{}", "s.json"), 44100).microphoneRight.has_value());
  try {
    SensorConfig::fromConfig(ConfigNode::parseString(R"({"ear_gain_db": [0]})", "s.json"), 44100);
    FAIL() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("ear_gain_db"), std::string::npos) << e.what();
  }
}

// Acceptance: the noise model's measured SNR is within 0.5 dB of the configured one.
TEST(Recorder, MeasuredSnrMatchesConfiguredLevels) {
  RecordingConfig c = plainConfig();
  c.sensor.frames = 20000;
  c.sensor.microphone = ResponseConfig{};  // default band-pass
  c.sensor.speaker = ResponseConfig{};
  c.sensor.gainDb = 0.0;
  const AudioBuffer ir = impulses(20000, 300, 1.0f, 320, 0.5f);
  const Recorder clean(c, 44100);
  const AudioBuffer s = clean.recordClean(ir);
  for (double noiseDbfs : {-40.0, -55.0}) {
    c.sensor.noise.selfNoiseDbfs = noiseDbfs - 3.0;
    c.sensor.noise.ambientNoiseDbfs = noiseDbfs - 3.0;  // the two add to noiseDbfs (within 0.01 dB)
    const Recorder rec(c, 44100);
    const Recording r = rec.record(ir, 42, 7);
    for (int ear = 0; ear < 2; ++ear) {
      double ps = 0.0, pn = 0.0;
      for (std::size_t n = 0; n < 20000; ++n) {
        ps += double(s.channels[ear][n]) * s.channels[ear][n];
        const double e = double(r.audio.channels[ear][n]) - s.channels[ear][n];
        pn += e * e;
      }
      const double configuredSnr =
          10 * std::log10(ps / 20000) - 10 * std::log10(2 * std::pow(10.0, (noiseDbfs - 3) / 10));
      const double measuredSnr = 10 * std::log10(ps / pn);
      EXPECT_NEAR(measuredSnr, configuredSnr, 0.5) << noiseDbfs << " ear " << ear;
    }
  }
}

TEST(Recorder, DeterministicAndKeyed) {
  RecordingConfig c = plainConfig();
  c.sensor.noise = NoiseConfig{};
  const Recorder rec(c, 44100);
  const AudioBuffer ir = impulses(3000, 10, 1.0f, 12, 1.0f);
  EXPECT_EQ(rec.record(ir, 5, 1).audio.channels, rec.record(ir, 5, 1).audio.channels);
  EXPECT_NE(rec.record(ir, 5, 1).audio.channels, rec.record(ir, 5, 2).audio.channels);
}

TEST(Recorder, ClipsToTheConverterRange) {
  RecordingConfig c = plainConfig();
  c.sensor.clip = true;
  c.sensor.gainDb = 20.0;
  const Recorder rec(c, 44100);
  const Recording r = rec.record(impulses(3000, 10, 1.0f, 12, 0.01f), 1, 0);
  EXPECT_GT(r.clippedSamples, 50u);
  for (const auto& ch : r.audio.channels)
    for (float v : ch) ASSERT_LE(std::abs(v), 1.0f);
}

TEST(Recorder, RejectsMismatchedImpulseResponses) {
  const Recorder rec(plainConfig(), 44100);
  AudioBuffer mono;
  mono.channels.assign(1, std::vector<float>(100, 0.0f));
  EXPECT_THROW(rec.record(mono, 1, 0), InputError);
  AudioBuffer other = impulses(100, 1, 1, 1, 1);
  other.sampleRate = 48000;
  EXPECT_THROW(rec.record(other, 1, 0), InputError);
}

TEST(Recorder, WritesStereoWavInTheConfiguredFormat) {
  RecordingConfig c = plainConfig();
  c.sensor.sampleFormat = SampleFormat::Pcm24;
  const Recorder rec(c, 44100);
  const Recording r = rec.record(impulses(3000, 10, 0.5f, 12, 0.25f), 1, 0);
  const std::string path =
      (std::filesystem::temp_directory_path() / ("bv_recording_" + std::to_string(::getpid()) + ".wav")).string();
  writeRecording(path, r, c.sensor);
  const AudioBuffer back = readWav(path, 44100, 2);
  std::filesystem::remove(path);
  ASSERT_EQ(back.frameCount(), 4000u);
  for (int ear = 0; ear < 2; ++ear)
    for (std::size_t n = 0; n < 4000; ++n) ASSERT_NEAR(back.channels[ear][n], r.audio.channels[ear][n], 1.2e-7);
}

TEST(RecordingConfig, ParsesSourceAndSensor) {
  const ConfigNode n = ConfigNode::parseString(
      R"({"source": {"type": "linear_sweep", "duration_s": 0.005}, "sensor": {"frames": 10000}})", "r.json");
  const RecordingConfig c = RecordingConfig::fromConfig(n, 44100);
  n.finish();
  EXPECT_EQ(c.source.durationSeconds, 0.005);
  EXPECT_EQ(c.sensor.frames, 10000);
}

}  // namespace
}  // namespace bv::sim

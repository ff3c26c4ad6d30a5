// Sensor model: Butterworth responses against the closed form, noise levels and spectra.
#include "bv/sim/sensor.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>

#include "bv/core/config.h"
#include "bv/core/error.h"
#include "bv/core/math.h"
#include "bv/core/rng.h"
#include "bv/sim/fft.h"

namespace bv::sim {
namespace {

double dbOf(double power) {
  return 10.0 * std::log10(power);
}

TEST(FrequencyResponse, ButterworthBandPassMatchesClosedForm) {
  for (int order : {2, 4, 8}) {
    ResponseConfig c;
    c.lowHz = 1500;
    c.highHz = 9000;
    c.order = order;
    const int rate = 44100;
    const FrequencyResponse r(c, rate);
    // The filter's impulse response, measured by DFT, against
    // |H|^2 = 1 / (1 + (t0 / t)^2N) * 1 / (1 + (t / t1)^2N), t = tan(pi f / fs).
    std::vector<float> h(1 << 14, 0.0f);
    h[0] = 1.0f;
    r.apply(h);
    for (double f : {200.0, 1000.0, 1500.0, 3000.0, 6000.0, 9000.0, 12000.0, 18000.0}) {
      std::complex<double> measured = 0.0;
      for (std::size_t n = 0; n < h.size(); ++n) measured += double(h[n]) * std::polar(1.0, -2 * kPi * f * n / rate);
      const double t = std::tan(kPi * f / rate), t0 = std::tan(kPi * c.lowHz / rate),
                   t1 = std::tan(kPi * c.highHz / rate);
      const double expected = 1.0 / (1.0 + std::pow(t0 / t, 2 * order)) / (1.0 + std::pow(t / t1, 2 * order));
      if (dbOf(expected) > -90.0) {
        EXPECT_NEAR(dbOf(std::norm(measured)), dbOf(expected), 0.01) << order << " " << f;
      } else {  // float impulse response: below -90 dB only its noise floor is left
        EXPECT_LT(dbOf(std::norm(measured)), -85.0) << order << " " << f;
      }
      EXPECT_NEAR(std::abs(r.response(f) - measured), 0.0, 1e-4);
    }
  }
}

TEST(FrequencyResponse, NoneIsIdentityAndBadCornersAreErrors) {
  ResponseConfig none;
  none.kind = ResponseKind::None;
  std::vector<float> x{1, 2, 3};
  FrequencyResponse(none, 44100).apply(x);
  EXPECT_EQ(x, (std::vector<float>{1, 2, 3}));
  ResponseConfig c;
  c.highHz = 30000;
  EXPECT_THROW(FrequencyResponse(c, 44100), InputError);
  c = {};
  c.order = 3;
  EXPECT_THROW(FrequencyResponse(c, 44100), InputError);
  const ConfigNode n = ConfigNode::parseString(R"({"type": "bandpass", "low_hz": 5000, "high_hz": 4000})", "s.json");
  EXPECT_THROW(ResponseConfig::fromConfig(n, 44100), ConfigError);
}

TEST(SensorNoise, LevelsMatchTheConfiguration) {
  ResponseConfig mic;  // default band-pass shapes the ambient part
  const FrequencyResponse r(mic, 44100);
  for (double self : {-40.0, -200.0}) {
    for (double ambient : {-200.0, -50.0, -30.0}) {
      NoiseConfig c;
      c.selfNoiseDbfs = self;
      c.ambientNoiseDbfs = ambient;
      const auto x = sensorNoise(c, r, 44100, 20000, 9, 3, 0);
      double p = 0.0;
      for (float v : x) p += double(v) * v;
      p /= x.size();
      const double expected =
          (self > -200 ? std::pow(10.0, self / 10) : 0.0) + (ambient > -200 ? std::pow(10.0, ambient / 10) : 0.0);
      if (expected == 0.0) {
        EXPECT_EQ(p, 0.0);
      } else {
        // 20 000 samples of noise 7 kHz wide: the power estimate's spread is about 0.1 dB.
        EXPECT_NEAR(dbOf(p), dbOf(expected), 0.3) << self << " " << ambient;
      }
    }
  }
}

TEST(SensorNoise, AmbientNoiseIsPinkBeforeTheMicrophone) {
  ResponseConfig flat;
  flat.kind = ResponseKind::None;
  const FrequencyResponse r(flat, 44100);
  NoiseConfig c;
  c.selfNoiseDbfs = -300;
  c.ambientNoiseDbfs = -20;
  const int frames = 1 << 16;
  const auto x = sensorNoise(c, r, 44100, frames, 1, 2, 1);
  const auto s = RealFft(frames).forward(x);
  auto band = [&](double lo) {
    double e = 0.0;
    for (int k = 0; k < static_cast<int>(s.size()); ++k) {
      const double f = double(k) * 44100 / frames;
      if (f >= lo && f < 2 * lo) e += std::norm(s[k]);
    }
    return e;
  };
  // Pink: equal energy per octave.
  EXPECT_NEAR(dbOf(band(4000) / band(500)), 0.0, 0.5);
  EXPECT_NEAR(dbOf(band(8000) / band(1000)), 0.0, 0.5);
}

TEST(SensorNoise, KeyedAndIndependentPerChannel) {
  const FrequencyResponse r(ResponseConfig{}, 44100);
  NoiseConfig c;
  const auto a = sensorNoise(c, r, 44100, 4000, 5, 7, 0);
  const auto b = sensorNoise(c, r, 44100, 4000, 5, 7, 0);
  const auto other = sensorNoise(c, r, 44100, 4000, 5, 7, 1);
  const auto nextRecording = sensorNoise(c, r, 44100, 4000, 5, 8, 0);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, other);
  EXPECT_NE(a, nextRecording);
  double cross = 0.0, pa = 0.0, po = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i)
    cross += double(a[i]) * other[i], pa += double(a[i]) * a[i], po += double(other[i]) * other[i];
  EXPECT_LT(std::abs(cross) / std::sqrt(pa * po), 0.1);
}

TEST(SensorNoise, HasItsOwnStreamTag) {
  // Self-noise at 0 dBFS is the stream's normals themselves. Keyed by (seed, index, channel, kind)
  // alone it would be the stream of any other use of the same small integers with the same seed,
  // e.g. the scene generator's furniture stream (3, room, 1).
  NoiseConfig c;
  c.selfNoiseDbfs = 0.0;
  c.ambientNoiseDbfs = -200.0;
  ResponseConfig none;
  none.kind = ResponseKind::None;
  const FrequencyResponse r(none, 44100);
  const std::uint64_t seed = 11;
  for (std::uint64_t index : {0, 1, 3})
    for (int channel : {0, 1}) {
      const std::vector<float> x = sensorNoise(c, r, 44100, 64, seed, index, channel);
      for (std::uint64_t kind : {1, 2}) {
        Rng untagged = Rng::keyed(seed, index, channel, kind);
        double maxDiff = 0.0;
        for (float v : x) maxDiff = std::max(maxDiff, std::abs(double(v) - untagged.normal()));
        EXPECT_GT(maxDiff, 0.5) << "index " << index << " channel " << channel << " kind " << kind;
      }
    }
}

// A folder of its own under the system temp directory, removed at the end of the test.
struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const std::string& name)
      : path(std::filesystem::temp_directory_path() / ("bv_sensor_" + name + "_" + std::to_string(::getpid()))) {
    std::filesystem::create_directories(path);
  }
  ~TempDir() { std::filesystem::remove_all(path); }
  std::string file(const std::string& name) const { return (path / name).string(); }
};

void writeMono(const std::string& path, const std::vector<float>& x, int rate, int channels = 1) {
  AudioBuffer b;
  b.sampleRate = rate;
  b.channels.assign(channels, x);
  writeWav(path, b, SampleFormat::Float32);
}

// The message of the InputError `f` throws ("(no error)" when none).
template <typename F>
std::string inputErrorOf(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(FrequencyResponse, MeasuredFirIsTheWavFile) {
  const TempDir dir("fir");
  // A decaying, signed impulse response of 61 taps with its peak at sample 3.
  std::vector<float> h(61);
  Rng rng = Rng::keyed(17, 1);
  for (std::size_t n = 0; n < h.size(); ++n) h[n] = static_cast<float>(rng.normal() * std::exp(-double(n) / 12.0));
  h[3] = 1.5f;
  const std::string path = dir.file("mic.wav");
  writeMono(path, h, 44100);

  const ConfigNode node = ConfigNode::parseString(R"({"type": "fir", "fir_path": ")" + path + R"("})", "s.json");
  const ResponseConfig c = ResponseConfig::fromConfig(node, 44100);
  node.finish();
  ASSERT_EQ(c.kind, ResponseKind::Fir);
  EXPECT_EQ(c.firPath, path);
  const FrequencyResponse r(c, 44100);

  // The impulse response is the file's samples (float32 WAV: exact), applied causally.
  double sumAbs = 0.0, energy = 0.0;
  for (float v : h) sumAbs += std::abs(v), energy += double(v) * v;
  std::vector<float> delta(200, 0.0f);
  delta[0] = 1.0f;
  r.apply(delta);
  for (std::size_t n = 0; n < delta.size(); ++n)
    EXPECT_NEAR(delta[n], n < h.size() ? h[n] : 0.0f, 1e-6 * sumAbs) << "sample " << n;

  // A signal: the direct convolution sum, truncated to the signal's length.
  std::vector<float> x(300);
  for (float& v : x) v = static_cast<float>(rng.normal());
  std::vector<float> y = x;
  r.apply(y);
  ASSERT_EQ(y.size(), x.size());
  double xMax = 0.0;
  for (float v : x) xMax = std::max(xMax, double(std::abs(v)));
  for (std::size_t n = 0; n < x.size(); ++n) {
    double ref = 0.0;
    for (std::size_t k = 0; k < h.size() && k <= n; ++k) ref += double(h[k]) * x[n - k];
    EXPECT_NEAR(y[n], ref, 1e-5 * sumAbs * xMax) << "sample " << n;
  }

  // The frequency response is the DTFT of the file's samples; the white-noise gain their energy.
  for (double f : {0.0, 250.0, 3000.0, 11025.0, 20000.0}) {
    std::complex<double> ref = 0.0;
    for (std::size_t n = 0; n < h.size(); ++n)
      ref += double(h[n]) * std::polar(1.0, -2.0 * kPi * f / 44100 * double(n));
    EXPECT_NEAR(std::abs(r.response(f) - ref), 0.0, 1e-9 * sumAbs) << f << " Hz";
  }
  EXPECT_NEAR(r.whiteNoisePowerGain(), energy, 1e-6 * energy);
}

TEST(FrequencyResponse, FirFileThatIsNotMonoAtTheRateIsAnInputErrorNamingIt) {
  const TempDir dir("firbad");
  const std::vector<float> h{1.0f, 0.5f, 0.25f};
  ResponseConfig c;
  c.kind = ResponseKind::Fir;

  c.firPath = dir.file("stereo.wav");
  writeMono(c.firPath, h, 44100, 2);
  std::string message = inputErrorOf([&] { FrequencyResponse(c, 44100); });
  EXPECT_NE(message.find(c.firPath), std::string::npos) << message;
  EXPECT_NE(message.find("channel count 2"), std::string::npos) << message;

  c.firPath = dir.file("rate.wav");
  writeMono(c.firPath, h, 48000);
  message = inputErrorOf([&] { FrequencyResponse(c, 44100); });
  EXPECT_NE(message.find(c.firPath), std::string::npos) << message;
  EXPECT_NE(message.find("sample rate 48000"), std::string::npos) << message;

  c.firPath = dir.file("missing.wav");
  message = inputErrorOf([&] { FrequencyResponse(c, 44100); });
  EXPECT_NE(message.find(c.firPath), std::string::npos) << message;
  EXPECT_NE(message.find("does not exist"), std::string::npos) << message;
}

TEST(SensorConfig, ParsesAndRejects) {
  const ConfigNode n = ConfigNode::parseString(
      R"({"frames": 8000, "latency_samples": 100, "gain_db": -10, "clip": false, "sample_format": "pcm24",
          "speaker": {"type": "none"}, "microphone": {"low_hz": 1000, "high_hz": 5000, "order": 4},
          "noise": {"self_noise_dbfs": -70, "ambient_noise_dbfs": -65}})",
      "s.json");
  const SensorConfig c = SensorConfig::fromConfig(n, 44100);
  n.finish();
  EXPECT_EQ(c.frames, 8000);
  EXPECT_EQ(c.latencySamples, 100);
  EXPECT_EQ(c.gainDb, -10);
  EXPECT_FALSE(c.clip);
  EXPECT_EQ(c.sampleFormat, SampleFormat::Pcm24);
  EXPECT_EQ(c.speaker.kind, ResponseKind::None);
  EXPECT_EQ(c.microphone.order, 4);
  EXPECT_EQ(c.noise.ambientNoiseDbfs, -65);
  EXPECT_THROW(SensorConfig::fromConfig(ConfigNode::parseString(R"({"sample_format": "mp3"})", "s.json"), 44100),
               ConfigError);
  EXPECT_THROW(SensorConfig::fromConfig(ConfigNode::parseString(R"({"latency_samples": 30000})", "s.json"), 44100),
               ConfigError);
}

}  // namespace
}  // namespace bv::sim

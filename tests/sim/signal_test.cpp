// Source signals against their closed forms, and FFT convolution against direct summation.
#include "bv/sim/signal.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <complex>
#include <filesystem>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "bv/core/config.h"
#include "bv/core/error.h"
#include "bv/core/math.h"
#include "bv/core/rng.h"
#include "bv/sim/audio.h"
#include "bv/sim/sensor.h"

namespace bv::sim {
namespace {

// Energy of x in [lo, hi) Hz, from its zero-padded spectrum.
double bandEnergy(const std::vector<float>& x, int rate, double lo, double hi) {
  const int n = fastFftSize(static_cast<int>(2 * x.size()));
  std::vector<float> p(n, 0.0f);
  std::copy(x.begin(), x.end(), p.begin());
  const auto s = RealFft(n).forward(p);
  double e = 0.0;
  for (int k = 0; k < static_cast<int>(s.size()); ++k) {
    const double f = double(k) * rate / n;
    if (f >= lo && f < hi) e += std::norm(s[k]);
  }
  return e;
}

TEST(Sweep, LinearSweepHasAFlatSpectrumInItsBand) {
  SourceSignalConfig c;
  c.durationSeconds = 1.0;
  c.f0Hz = 100;
  c.f1Hz = 16000;
  c.fadeInSeconds = c.fadeOutSeconds = 0.01;
  const auto x = makeSourceSignal(c, 44100);
  ASSERT_EQ(x.size(), 44100u);
  const double total = bandEnergy(x, 44100, 0, 22050);
  EXPECT_GT(bandEnergy(x, 44100, 100, 16000) / total, 0.995);
  // Energy density constant in frequency: an octave holds twice the one below.
  const double e1 = bandEnergy(x, 44100, 1000, 2000), e2 = bandEnergy(x, 44100, 2000, 4000);
  const double e3 = bandEnergy(x, 44100, 4000, 8000);
  EXPECT_NEAR(e2 / e1, 2.0, 0.05);
  EXPECT_NEAR(e3 / e2, 2.0, 0.05);
}

TEST(Sweep, ExponentialSweepHasEqualEnergyPerOctave) {
  SourceSignalConfig c;
  c.kind = SourceKind::ExponentialSweep;
  c.durationSeconds = 1.0;
  c.f0Hz = 100;
  c.f1Hz = 16000;
  c.fadeInSeconds = c.fadeOutSeconds = 0.01;
  const auto x = makeSourceSignal(c, 44100);
  const double e1 = bandEnergy(x, 44100, 500, 1000), e2 = bandEnergy(x, 44100, 1000, 2000);
  const double e3 = bandEnergy(x, 44100, 4000, 8000);
  EXPECT_NEAR(e2 / e1, 1.0, 0.05);
  EXPECT_NEAR(e3 / e2, 1.0, 0.05);
}

TEST(Sweep, InstantaneousFrequencyFollowsTheLaw) {
  // Zero crossings of the sweep: the phase advances by pi between them, so the time between two
  // crossings is 1 / (2 f(t)) with f the closed-form instantaneous frequency.
  for (SourceKind kind : {SourceKind::LinearSweep, SourceKind::ExponentialSweep}) {
    SourceSignalConfig c;
    c.kind = kind;
    c.durationSeconds = 0.5;
    c.f0Hz = 200;
    c.f1Hz = 2000;
    const int rate = 96000;
    const auto x = makeSourceSignal(c, rate);
    std::vector<double> crossings;
    for (std::size_t n = 1; n < x.size(); ++n)
      if ((x[n - 1] < 0) != (x[n] < 0)) crossings.push_back(n - 1 + x[n - 1] / double(x[n - 1] - x[n]));
    for (std::size_t i = 10; i + 10 < crossings.size(); i += 37) {
      const double t = 0.5 * (crossings[i] + crossings[i + 1]) / rate;
      const double f = kind == SourceKind::LinearSweep ? c.f0Hz + (c.f1Hz - c.f0Hz) * t / c.durationSeconds
                                                       : c.f0Hz * std::pow(c.f1Hz / c.f0Hz, t / c.durationSeconds);
      const double measured = 0.5 * rate / (crossings[i + 1] - crossings[i]);
      EXPECT_NEAR(measured / f, 1.0, 0.01) << t;
    }
  }
}

TEST(Sweep, DefaultIsThreeMillisecondsWithFades) {
  const auto x = makeSourceSignal(SourceSignalConfig{}, 44100);
  EXPECT_EQ(x.size(), 132u);  // 3 ms at 44.1 kHz
  EXPECT_EQ(x.front(), 0.0f);
  float peak = 0.0f;
  for (float v : x) peak = std::max(peak, std::abs(v));
  EXPECT_LE(peak, 1.0f);
  EXPECT_GT(peak, 0.9f);
  EXPECT_LT(std::abs(x.back()), 0.05f);
}

TEST(Sweep, BadParametersNameTheField) {
  SourceSignalConfig c;
  c.f1Hz = 30000;
  EXPECT_THROW(makeSourceSignal(c, 44100), InputError);
  c = {};
  c.fadeInSeconds = 0.002;
  c.fadeOutSeconds = 0.002;
  EXPECT_THROW(makeSourceSignal(c, 44100), InputError);
  try {
    makeSourceSignal(
        [] {
          SourceSignalConfig b;
          b.durationSeconds = -1;
          return b;
        }(),
        44100);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("source.duration_s"), std::string::npos) << e.what();
  }
  const ConfigNode bad = ConfigNode::parseString(R"({"type": "chirp"})", "cfg.json");
  EXPECT_THROW(SourceSignalConfig::fromConfig(bad, 44100), ConfigError);
  const ConfigNode unknown = ConfigNode::parseString(R"({"f0": 20})", "cfg.json");
  (void)SourceSignalConfig::fromConfig(unknown, 44100);
  EXPECT_THROW(unknown.finish(), ConfigError);
}

TEST(Sweep, ConfigParsesEveryKey) {
  const ConfigNode n = ConfigNode::parseString(
      R"({"type": "exponential_sweep", "f0_hz": 50, "f1_hz": 12000, "duration_s": 0.01, "amplitude": 0.5,
          "fade_in_s": 0.001, "fade_out_s": 0.002})",
      "cfg.json");
  const SourceSignalConfig c = SourceSignalConfig::fromConfig(n, 44100);
  n.finish();
  EXPECT_EQ(c.kind, SourceKind::ExponentialSweep);
  EXPECT_EQ(c.f0Hz, 50);
  EXPECT_EQ(c.f1Hz, 12000);
  EXPECT_EQ(c.durationSeconds, 0.01);
  EXPECT_EQ(c.amplitude, 0.5);
  EXPECT_EQ(c.fadeInSeconds, 0.001);
  EXPECT_EQ(c.fadeOutSeconds, 0.002);
}

TEST(SourceSignal, WavFileIsTheSignal) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("bv_signal_wav_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  // A click train with a random-phase tail: nothing a sweep generator could produce by accident.
  std::vector<float> x(1234);
  Rng rng = Rng::keyed(8, 2);
  for (std::size_t n = 0; n < x.size(); ++n) x[n] = static_cast<float>(0.3 * rng.normal() + (n % 200 == 0 ? 0.6 : 0.0));
  AudioBuffer mono;
  mono.sampleRate = 44100;
  mono.channels = {x};
  const std::string path = (dir / "chirp.wav").string();
  writeWav(path, mono, SampleFormat::Float32);

  const ConfigNode n = ConfigNode::parseString(R"({"type": "wav", "wav_path": ")" + path + R"("})", "cfg.json");
  const SourceSignalConfig c = SourceSignalConfig::fromConfig(n, 44100);
  n.finish();
  ASSERT_EQ(c.kind, SourceKind::WavFile);
  EXPECT_EQ(makeSourceSignal(c, 44100), x);  // float32 WAV: bit-exact

  auto messageOf = [&](const SourceSignalConfig& bad) {
    try {
      makeSourceSignal(bad, 44100);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  SourceSignalConfig bad = c;
  bad.wavPath = (dir / "stereo.wav").string();
  AudioBuffer stereo = mono;
  stereo.channels.push_back(x);
  writeWav(bad.wavPath, stereo, SampleFormat::Float32);
  std::string message = messageOf(bad);
  EXPECT_NE(message.find(bad.wavPath), std::string::npos) << message;
  EXPECT_NE(message.find("channel count 2"), std::string::npos) << message;

  bad.wavPath = (dir / "rate.wav").string();
  AudioBuffer slow = mono;
  slow.sampleRate = 22050;
  writeWav(bad.wavPath, slow, SampleFormat::Float32);
  message = messageOf(bad);
  EXPECT_NE(message.find(bad.wavPath), std::string::npos) << message;
  EXPECT_NE(message.find("sample rate 22050"), std::string::npos) << message;
  std::filesystem::remove_all(dir);
}

TEST(Convolution, MatchesDirectSum) {
  Rng rng = Rng::keyed(3, 4);
  std::vector<float> a(777), b(129);
  for (float& v : a) v = static_cast<float>(rng.normal());
  for (float& v : b) v = static_cast<float>(rng.normal());
  const auto y = fftConvolve(a, b);
  ASSERT_EQ(y.size(), a.size() + b.size() - 1);
  const FftConvolver conv(b, 1000);
  const auto z = conv.apply(a, 500);
  ASSERT_EQ(z.size(), 500u);
  double peak = 0.0;
  for (std::size_t n = 0; n < y.size(); ++n) {
    double s = 0.0;
    for (std::size_t k = 0; k < b.size(); ++k)
      if (n >= k && n - k < a.size()) s += double(a[n - k]) * b[k];
    peak = std::max(peak, std::abs(s));
    // Float FFT of size 1024: errors of a few 1e-7 relative to sum |a| |b| (about 100 here).
    EXPECT_NEAR(y[n], s, 2e-4) << n;
    if (n < z.size()) {
      EXPECT_NEAR(z[n], s, 2e-4) << n;
    }
  }
  EXPECT_GT(peak, 10.0);
}

}  // namespace
}  // namespace bv::sim

namespace bv::sim {
namespace {

// Silent, non-finite and huge WAV sources and FIRs are one InputError naming the file (they used to
// reach the plots and the recordings as NaN).
TEST(SourceSignal, UnusableWavSamplesAreRefused) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("bv_signal_bad_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::vector<std::pair<std::string, std::vector<float>>> cases = {
      {"zeros", std::vector<float>(64, 0.0f)},
      {"nan", {0.1f, std::numeric_limits<float>::quiet_NaN(), 0.2f}},
      {"inf", {0.1f, std::numeric_limits<float>::infinity()}},
      {"huge", {0.1f, 1e30f}}};
  for (const auto& [name, x] : cases) {
    AudioBuffer mono;
    mono.channels = {x};
    const std::string path = (dir / (name + ".wav")).string();
    writeWav(path, mono, SampleFormat::Float32);
    SourceSignalConfig c;
    c.kind = SourceKind::WavFile;
    c.wavPath = path;
    try {
      makeSourceSignal(c, 44100);
      ADD_FAILURE() << name << ": no error";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    }
    ResponseConfig fir;
    fir.kind = ResponseKind::Fir;
    fir.firPath = path;
    EXPECT_THROW(FrequencyResponse(fir, 44100), InputError) << name;
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace bv::sim

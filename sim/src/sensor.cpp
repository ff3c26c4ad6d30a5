#include "bv/sim/sensor.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>
#include <utility>

#include "bv/core/check.h"
#include "bv/core/config.h"
#include "bv/core/error.h"
#include "bv/core/math.h"
#include "bv/core/rng.h"
#include "bv/scenes/scene.h"
#include "bv/sim/fft.h"
#include "bv/sim/signal.h"

#include "bad_value.h"

namespace bv::sim {

namespace {

using detail::BadValue;
using detail::number;

std::optional<BadValue> checkBandPass(const ResponseConfig& c, int sampleRate) {
  const double nyquist = 0.5 * sampleRate;
  const std::string corners = "band-pass corners " + number(c.lowHz) + " and " + number(c.highHz) + " Hz";
  const std::string expected = "0 < low_hz < high_hz < " + number(nyquist) + " Hz, the Nyquist frequency at " +
                               std::to_string(sampleRate) + " Hz";
  if (!(c.highHz > 0.0 && c.highHz < nyquist)) return BadValue{"high_hz", corners, expected};
  if (!(c.lowHz > 0.0 && c.lowHz < c.highHz)) return BadValue{"low_hz", corners, expected};
  if (!(c.highHz < nyquist)) return BadValue{"high_hz", corners, expected};
  if (c.order < 2 || c.order > 8 || c.order % 2 != 0)
    return BadValue{"order", "Butterworth order " + std::to_string(c.order), "2, 4, 6 or 8"};
  return std::nullopt;
}

std::vector<double> readOctaveGains(const ConfigNode& node, const char* key) {
  std::vector<double> gains = node.get(key, std::vector<double>{});
  if (!node.has(key)) return gains;
  if (gains.size() != static_cast<std::size_t>(scenes::kNumBands))
    node.fail(key, "has " + std::to_string(gains.size()) + " values", "one gain per octave band, 125 ... 16000 Hz (8)");
  for (double g : gains)
    if (!(std::isfinite(g) && g >= -40.0 && g <= 40.0))
      node.fail(key, "gain " + number(g) + " dB", "each in [-40, 40] dB");
  return gains;
}

}  // namespace

ResponseConfig ResponseConfig::fromConfig(const ConfigNode& node, int sampleRateHz) {
  BV_CHECK_GT(sampleRateHz, 0);
  ResponseConfig c;
  const std::string type = node.get("type", "bandpass");
  if (type == "bandpass") {
    c.kind = ResponseKind::BandPass;
  } else if (type == "fir") {
    c.kind = ResponseKind::Fir;
  } else if (type == "none") {
    c.kind = ResponseKind::None;
  } else {
    node.fail("type", "unknown response type '" + type + "'", "bandpass, fir or none");
  }
  c.lowHz = node.get("low_hz", c.lowHz);
  c.highHz = node.get("high_hz", c.highHz);
  c.order = node.get("order", c.order);
  c.firPath = node.get("fir_path", "");
  c.eqDb = readOctaveGains(node, "eq_db");
  if (c.kind == ResponseKind::BandPass)
    if (const std::optional<BadValue> bad = checkBandPass(c, sampleRateHz))
      node.fail(bad->key, bad->message, bad->expected);
  if (c.kind == ResponseKind::Fir && c.firPath.empty())
    node.fail("fir_path", "type 'fir' needs a file", "a mono WAV impulse response");
  return c;
}

NoiseConfig NoiseConfig::fromConfig(const ConfigNode& node) {
  NoiseConfig c;
  c.selfNoiseDbfs = node.get("self_noise_dbfs", c.selfNoiseDbfs);
  c.ambientNoiseDbfs = node.get("ambient_noise_dbfs", c.ambientNoiseDbfs);
  c.ambientEqDb = readOctaveGains(node, "ambient_eq_db");
  for (const auto& [key, v] :
       {std::pair<const char*, double>{"self_noise_dbfs", c.selfNoiseDbfs}, {"ambient_noise_dbfs", c.ambientNoiseDbfs}})
    // -200 dBFS is 150 dB below any converter's floor: a noise-free recording.
    if (!(v >= -200.0 && v <= 20.0)) node.fail(key, "noise level " + std::to_string(v) + " dBFS", "-200 ... 20");
  return c;
}

SensorConfig SensorConfig::fromConfig(const ConfigNode& node, int sampleRateHz) {
  SensorConfig c;
  c.frames = node.get("frames", c.frames);
  if (c.frames <= 0) node.fail("frames", "frames per recording must be positive", "> 0");
  c.latencySamples = node.get("latency_samples", c.latencySamples);
  if (c.latencySamples < 0 || c.latencySamples >= c.frames)
    node.fail("latency_samples", "latency " + std::to_string(c.latencySamples), "in [0, frames)");
  c.gainDb = node.get("gain_db", c.gainDb);
  // Beyond these the recording is silence or overflows float32 (with clipping off).
  if (!(std::isfinite(c.gainDb) && c.gainDb >= -200.0 && c.gainDb <= 100.0))
    node.fail("gain_db", "gain " + number(c.gainDb) + " dB", "-200 ... 100 dB");
  c.clip = node.get("clip", c.clip);
  const std::string format = node.get("sample_format", "float32");
  if (format == "float32") {
    c.sampleFormat = SampleFormat::Float32;
  } else if (format == "pcm32") {
    c.sampleFormat = SampleFormat::Pcm32;
  } else if (format == "pcm24") {
    c.sampleFormat = SampleFormat::Pcm24;
  } else if (format == "pcm16") {
    c.sampleFormat = SampleFormat::Pcm16;
  } else {
    node.fail("sample_format", "unknown sample format '" + format + "'", "float32, pcm32, pcm24 or pcm16");
  }
  c.speaker = ResponseConfig::fromConfig(node.child("speaker"), sampleRateHz);
  c.microphone = ResponseConfig::fromConfig(node.child("microphone"), sampleRateHz);
  if (node.has("microphone_right"))
    c.microphoneRight = ResponseConfig::fromConfig(node.child("microphone_right"), sampleRateHz);
  const std::vector<double> ears = node.get("ear_gain_db", std::vector<double>{c.earGainDb[0], c.earGainDb[1]});
  if (ears.size() != 2)
    node.fail("ear_gain_db", "has " + std::to_string(ears.size()) + " elements", "[left, right] dB");
  for (double g : ears)
    if (!(std::isfinite(g) && g >= -60.0 && g <= 60.0))
      node.fail("ear_gain_db", "gain " + number(g) + " dB", "each in [-60, 60] dB");
  c.earGainDb = {ears[0], ears[1]};
  c.noise = NoiseConfig::fromConfig(node.child("noise"));
  return c;
}

namespace {

struct Biquad {
  double b0, b1, b2, a1, a2;  // a0 normalised to 1
};

// RBJ cookbook low/high-pass: the bilinear transform of the analog section with its corner
// pre-warped, so a cascade with Butterworth Qs has |H|^2 = 1 / (1 + (tan(pi f / fs) /
// tan(pi fc / fs))^(+-2N)) exactly.
Biquad makeBiquad(bool highPass, double cornerHz, double q, int sampleRate) {
  const double w0 = 2.0 * kPi * cornerHz / sampleRate;
  const double cw = std::cos(w0), alpha = std::sin(w0) / (2.0 * q);
  const double a0 = 1.0 + alpha;
  Biquad b{};
  if (highPass) {
    b.b0 = (1.0 + cw) / 2.0 / a0;
    b.b1 = -(1.0 + cw) / a0;
  } else {
    b.b0 = (1.0 - cw) / 2.0 / a0;
    b.b1 = (1.0 - cw) / a0;
  }
  b.b2 = b.b0;
  b.a1 = -2.0 * cw / a0;
  b.a2 = (1.0 - alpha) / a0;
  return b;
}

// RBJ cookbook peaking equaliser of one octave's bandwidth (Q = sqrt 2) at each band centre below
// 0.9 x Nyquist; a band of 0 dB adds nothing.
void addOctaveEq(std::vector<Biquad>& sections, const std::vector<double>& gainsDb, int sampleRate) {
  for (std::size_t b = 0; b < gainsDb.size(); ++b) {
    const double centre = scenes::kBandCentresHz[b];
    if (gainsDb[b] == 0.0 || centre >= 0.45 * sampleRate) continue;
    const double a = std::pow(10.0, gainsDb[b] / 40.0);
    const double w0 = 2.0 * kPi * centre / sampleRate;
    const double cw = std::cos(w0), alpha = std::sin(w0) / (2.0 * std::sqrt(2.0));
    const double a0 = 1.0 + alpha / a;
    sections.push_back(
        {(1.0 + alpha * a) / a0, -2.0 * cw / a0, (1.0 - alpha * a) / a0, -2.0 * cw / a0, (1.0 - alpha / a) / a0});
  }
}

std::complex<double> sectionsResponse(const std::vector<Biquad>& sections, double frequencyHz, int sampleRate) {
  const double w = 2.0 * kPi * frequencyHz / sampleRate;
  const std::complex<double> z1 = std::polar(1.0, -w), z2 = std::polar(1.0, -2.0 * w);
  std::complex<double> h = 1.0;
  for (const Biquad& s : sections) h *= (s.b0 + s.b1 * z1 + s.b2 * z2) / (1.0 + s.a1 * z1 + s.a2 * z2);
  return h;
}

}  // namespace

struct FrequencyResponse::Impl {
  ResponseKind kind = ResponseKind::None;
  int sampleRate = 0;
  std::vector<Biquad> sections;
  std::vector<float> fir;
};

FrequencyResponse::FrequencyResponse(const ResponseConfig& config, int sampleRate) : impl_(std::make_unique<Impl>()) {
  impl_->kind = config.kind;
  impl_->sampleRate = sampleRate;
  if (config.kind == ResponseKind::BandPass) {
    if (const std::optional<BadValue> bad = checkBandPass(config, sampleRate))
      throw InputError(bad->message, {"", bad->key, bad->expected});
    const int n = config.order;
    for (int k = 0; k < n / 2; ++k) {
      const double q = 1.0 / (2.0 * std::sin((2.0 * k + 1.0) * kPi / (2.0 * n)));
      impl_->sections.push_back(makeBiquad(true, config.lowHz, q, sampleRate));
      impl_->sections.push_back(makeBiquad(false, config.highHz, q, sampleRate));
    }
  } else if (config.kind == ResponseKind::Fir) {
    impl_->fir = readWav(config.firPath, sampleRate, 1).channels[0];
    checkSignalSamples(impl_->fir, config.firPath, "impulse response");
  }
  addOctaveEq(impl_->sections, config.eqDb, sampleRate);
}

FrequencyResponse::~FrequencyResponse() = default;
FrequencyResponse::FrequencyResponse(FrequencyResponse&&) noexcept = default;
FrequencyResponse& FrequencyResponse::operator=(FrequencyResponse&&) noexcept = default;

void FrequencyResponse::apply(std::vector<float>& x) const {
  if (x.empty()) return;
  if (impl_->kind == ResponseKind::Fir) x = fftConvolve(x, impl_->fir, x.size());
  for (const Biquad& s : impl_->sections) {
    double z1 = 0.0, z2 = 0.0;  // transposed direct form II, double state
    for (float& v : x) {
      const double in = v;
      const double out = s.b0 * in + z1;
      z1 = s.b1 * in - s.a1 * out + z2;
      z2 = s.b2 * in - s.a2 * out;
      v = static_cast<float>(out);
    }
  }
}

std::complex<double> FrequencyResponse::response(double frequencyHz) const {
  std::complex<double> h = sectionsResponse(impl_->sections, frequencyHz, impl_->sampleRate);
  if (impl_->kind == ResponseKind::Fir) {
    const double w = 2.0 * kPi * frequencyHz / impl_->sampleRate;
    std::complex<double> fir = 0.0;
    for (std::size_t n = 0; n < impl_->fir.size(); ++n) fir += double(impl_->fir[n]) * std::polar(1.0, -w * double(n));
    h *= fir;
  }
  return h;
}

double FrequencyResponse::whiteNoisePowerGain() const {
  if (impl_->kind == ResponseKind::None && impl_->sections.empty()) return 1.0;
  std::vector<float> h(
      impl_->kind == ResponseKind::Fir && impl_->sections.empty() ? impl_->fir.size() : std::size_t(1) << 16, 0.0f);
  h[0] = 1.0f;
  apply(h);
  double sum = 0.0;
  for (float v : h) sum += double(v) * v;
  return sum;
}

std::vector<float> sensorNoise(const NoiseConfig& config, const FrequencyResponse& microphone, int sampleRate,
                               std::size_t frames, std::uint64_t seed, std::uint64_t recordingIndex, int channel) {
  constexpr double kOff = -200.0;
  std::vector<float> out(frames, 0.0f);
  if (frames == 0) return out;
  // The stream tag keeps these keys apart from every other stream keyed by the same seed and small
  // integers (the scene generator's (3, room, 1), say).
  constexpr std::uint64_t kNoiseStream = 0x6e6f697365ull;  // "noise"
  enum : std::uint64_t { kSelfNoise = 1, kAmbientNoise = 2 };
  if (config.selfNoiseDbfs > kOff) {
    const double sigma = std::pow(10.0, config.selfNoiseDbfs / 20.0);
    Rng rng = Rng::keyed(seed, kNoiseStream, recordingIndex, channel, kSelfNoise);
    for (float& v : out) v += static_cast<float>(sigma * rng.normal());
  }
  if (config.ambientNoiseDbfs > kOff) {
    // Pink noise shaped in the frequency domain over one FFT period (stationary from the first
    // sample, exact -3 dB/octave at any rate), then the microphone response; scaled by the
    // expected power so that the level is the configured one in expectation.
    const int n = fastFftSize(static_cast<int>(frames));
    const RealFft fft(n);
    std::vector<float> white(n);
    Rng rng = Rng::keyed(seed, kNoiseStream, recordingIndex, channel, kAmbientNoise);
    for (float& v : white) v = static_cast<float>(rng.normal());
    std::vector<std::complex<float>> spectrum = fft.forward(white);
    const double lowestHz = 20.0;  // below: flat, so the spectrum stays finite at DC
    std::vector<Biquad> shape;
    addOctaveEq(shape, config.ambientEqDb, sampleRate);
    double power = 0.0;  // (1/n) sum over all n bins of |G_k|^2
    for (int k = 0; k < fft.bins(); ++k) {
      const double f = double(k) * sampleRate / n;
      const std::complex<double> g =
          microphone.response(f) * sectionsResponse(shape, f, sampleRate) / std::sqrt(std::max(f, lowestHz) / lowestHz);
      spectrum[k] *= std::complex<float>(g);
      const bool unpaired = (k == 0) || (n % 2 == 0 && k == n / 2);
      power += (unpaired ? 1.0 : 2.0) * std::norm(g);
    }
    power /= n;
    const double scale = std::pow(10.0, config.ambientNoiseDbfs / 20.0) / std::sqrt(power) / n;
    std::vector<float> pink = fft.inverse(spectrum);
    for (std::size_t i = 0; i < frames; ++i) out[i] += static_cast<float>(scale * pink[i]);
  }
  return out;
}

}  // namespace bv::sim

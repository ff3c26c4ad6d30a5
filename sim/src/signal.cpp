#include "bv/sim/signal.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>

#include "bv/core/check.h"
#include "bv/core/config.h"
#include "bv/core/error.h"
#include "bv/core/math.h"
#include "bv/sim/audio.h"

#include "bad_value.h"

namespace bv::sim {

namespace {

using detail::BadValue;
using detail::number;

std::optional<BadValue> checkSweep(const SourceSignalConfig& c, int sampleRate) {
  const double nyquist = 0.5 * sampleRate;
  const std::string band =
      "in (0, " + number(nyquist) + ") Hz, below the Nyquist frequency at " + std::to_string(sampleRate) + " Hz";
  if (!(c.f0Hz > 0.0 && c.f0Hz < nyquist)) return BadValue{"f0_hz", "start frequency " + number(c.f0Hz) + " Hz", band};
  if (!(c.f1Hz > 0.0 && c.f1Hz < nyquist)) return BadValue{"f1_hz", "end frequency " + number(c.f1Hz) + " Hz", band};
  if (!(c.durationSeconds > 0.0) || c.durationSeconds > 60.0)
    return BadValue{"duration_s", "duration " + number(c.durationSeconds) + " s", "in (0, 60]"};
  // Full scale is 1; 100 (40 dB over it) is past any recording the sensor can clip to.
  if (!(std::abs(c.amplitude) <= 100.0))
    return BadValue{"amplitude", "amplitude " + number(c.amplitude), "-100 ... 100 (full scale 1)"};
  if (!(c.fadeOutSeconds >= 0.0 && c.fadeOutSeconds <= c.durationSeconds))
    return BadValue{"fade_out_s", "fade-out " + number(c.fadeOutSeconds) + " s", "0 ... duration_s"};
  if (!(c.fadeInSeconds >= 0.0 && c.fadeOutSeconds >= 0.0 && c.fadeInSeconds + c.fadeOutSeconds <= c.durationSeconds))
    return BadValue{
        "fade_in_s",
        "fades of " + number(c.fadeInSeconds) + " + " + number(c.fadeOutSeconds) + " s do not fit the sweep",
        "non-negative, together at most duration_s"};
  if (c.kind == SourceKind::ExponentialSweep && c.f0Hz == c.f1Hz)
    return BadValue{"f1_hz", "exponential sweep with f0 = f1", "f0 != f1 (use linear_sweep for a tone)"};
  return std::nullopt;
}

}  // namespace

SourceSignalConfig SourceSignalConfig::fromConfig(const ConfigNode& node, int sampleRateHz) {
  BV_CHECK_GT(sampleRateHz, 0);
  SourceSignalConfig c;
  const std::string type = node.get("type", "linear_sweep");
  if (type == "linear_sweep") {
    c.kind = SourceKind::LinearSweep;
  } else if (type == "exponential_sweep") {
    c.kind = SourceKind::ExponentialSweep;
  } else if (type == "wav") {
    c.kind = SourceKind::WavFile;
  } else {
    node.fail("type", "unknown source type '" + type + "'", "linear_sweep, exponential_sweep or wav");
  }
  c.f0Hz = node.get("f0_hz", c.f0Hz);
  c.f1Hz = node.get("f1_hz", c.f1Hz);
  c.durationSeconds = node.get("duration_s", c.durationSeconds);
  c.amplitude = node.get("amplitude", c.amplitude);
  c.fadeInSeconds = node.get("fade_in_s", c.fadeInSeconds);
  c.fadeOutSeconds = node.get("fade_out_s", c.fadeOutSeconds);
  c.wavPath = node.get("wav_path", "");
  if (c.kind == SourceKind::WavFile && c.wavPath.empty())
    node.fail("wav_path", "type 'wav' needs a file", "a mono WAV file");
  if (c.kind != SourceKind::WavFile)
    if (const std::optional<BadValue> bad = checkSweep(c, sampleRateHz))
      node.fail(bad->key, bad->message, bad->expected);
  return c;
}

void checkSignalSamples(const std::vector<float>& x, const std::string& path, const std::string& what) {
  if (x.empty()) throw InputError("the " + what + " has no samples", {path, "", "at least one sample"});
  double peak = 0;
  for (std::size_t n = 0; n < x.size(); ++n) {
    if (!std::isfinite(x[n]))
      throw InputError("the " + what + " has a non-finite sample at " + std::to_string(n),
                       {path, "", "finite samples"});
    peak = std::max(peak, static_cast<double>(std::abs(x[n])));
  }
  if (peak == 0) throw InputError("the " + what + " is all zeros", {path, "", "a signal that is not silent"});
  if (peak > 1e6)
    throw InputError("the " + what + " has samples up to " + std::to_string(peak), {path, "", "|x| <= 1e6"});
}

std::vector<float> makeSourceSignal(const SourceSignalConfig& c, int sampleRate) {
  BV_CHECK_GT(sampleRate, 0);
  if (c.kind == SourceKind::WavFile) {
    AudioBuffer wav = readWav(c.wavPath, sampleRate, 1);
    checkSignalSamples(wav.channels[0], c.wavPath, "source signal");
    return wav.channels[0];
  }
  if (const std::optional<BadValue> bad = checkSweep(c, sampleRate))
    throw InputError(bad->message, {"", "source." + bad->key, bad->expected});

  const double T = c.durationSeconds;
  const auto count = static_cast<std::size_t>(std::llround(T * sampleRate));
  std::vector<float> x(count);
  const double rateLog = std::log(c.f1Hz / c.f0Hz);
  const double fadeIn = c.fadeInSeconds, fadeOut = c.fadeOutSeconds;
  for (std::size_t n = 0; n < count; ++n) {
    const double t = double(n) / sampleRate;
    double phase;
    if (c.kind == SourceKind::LinearSweep) {
      phase = 2.0 * kPi * (c.f0Hz * t + (c.f1Hz - c.f0Hz) * t * t / (2.0 * T));
    } else {
      phase = 2.0 * kPi * c.f0Hz * T / rateLog * (std::exp(t * rateLog / T) - 1.0);
    }
    double fade = 1.0;
    if (fadeIn > 0.0 && t < fadeIn) fade *= 0.5 - 0.5 * std::cos(kPi * t / fadeIn);
    const double toEnd = T - t;
    if (fadeOut > 0.0 && toEnd < fadeOut) fade *= 0.5 - 0.5 * std::cos(kPi * std::max(0.0, toEnd) / fadeOut);
    x[n] = static_cast<float>(c.amplitude * fade * std::sin(phase));
  }
  return x;
}

std::vector<float> fftConvolve(const std::vector<float>& a, const std::vector<float>& b, std::size_t outCount) {
  if (a.empty() || b.empty()) return std::vector<float>(outCount, 0.0f);
  const std::size_t full = a.size() + b.size() - 1;
  if (outCount == 0) outCount = full;
  const int size = fastFftSize(static_cast<int>(full));  // no circular wrap-around
  const RealFft fft(size);
  std::vector<float> pa(size, 0.0f), pb(size, 0.0f);
  std::copy(a.begin(), a.end(), pa.begin());
  std::copy(b.begin(), b.end(), pb.begin());
  std::vector<std::complex<float>> sa = fft.forward(pa), sb = fft.forward(pb);
  const float scale = 1.0f / static_cast<float>(size);
  for (std::size_t k = 0; k < sa.size(); ++k) sa[k] *= sb[k] * scale;
  std::vector<float> y = fft.inverse(sa);
  y.resize(full);
  y.resize(outCount, 0.0f);
  return y;
}

FftConvolver::FftConvolver(std::vector<float> kernel, std::size_t maxSignalLength)
    : kernelLength_(kernel.size()),
      maxSignalLength_(maxSignalLength),
      fft_(fastFftSize(static_cast<int>(std::max<std::size_t>(1, kernel.size() + maxSignalLength)))) {
  BV_CHECK(!kernel.empty());
  std::vector<float> padded(fft_.size(), 0.0f);
  const float scale = 1.0f / static_cast<float>(fft_.size());
  for (std::size_t i = 0; i < kernel.size(); ++i) padded[i] = kernel[i] * scale;
  kernelSpectrum_ = fft_.forward(padded);
}

std::vector<float> FftConvolver::apply(const std::vector<float>& signal, std::size_t outCount) const {
  BV_CHECK_LE(signal.size(), maxSignalLength_);
  std::vector<float> padded(fft_.size(), 0.0f);
  std::copy(signal.begin(), signal.end(), padded.begin());
  std::vector<std::complex<float>> spectrum(fft_.bins());
  fft_.forward(padded.data(), spectrum.data());
  for (int k = 0; k < fft_.bins(); ++k) spectrum[k] *= kernelSpectrum_[k];
  fft_.inverse(spectrum.data(), padded.data());
  const std::size_t full = signal.empty() ? 0 : signal.size() + kernelLength_ - 1;
  padded.resize(std::min(full, padded.size()));
  padded.resize(outCount, 0.0f);
  return padded;
}

}  // namespace bv::sim

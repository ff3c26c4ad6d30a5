#pragma once
// Source signals (what the speaker plays) and FFT convolution.
//
// Signals are mono, float, at the simulation sample rate; sample 0 is the instant the speaker
// starts playing. Sweeps: x(t) = amplitude * fade(t) * sin(phi(t)) for t = n / rate in
// [0, duration), with
//   linear:      phi(t) = 2 pi (f0 t + (f1 - f0) t^2 / (2 T))
//   exponential: phi(t) = 2 pi f0 T / ln(f1 / f0) (exp(t ln(f1 / f0) / T) - 1)
// and raised-cosine (Hann) fades at both ends.
#include <complex>
#include <cstddef>
#include <string>
#include <vector>

#include "bv/sim/fft.h"

namespace bv {
class ConfigNode;
}

namespace bv::sim {

enum class SourceKind { LinearSweep, ExponentialSweep, WavFile };

// Config keys (section "source", all optional):
//   type               string  "linear_sweep" (default), "exponential_sweep" or "wav"
//   f0_hz              double  start frequency, Hz; default 20
//   f1_hz              double  end frequency, Hz; default 20000 (must be below Nyquist)
//   duration_s         double  sweep length, seconds; default 0.003 (the simulated-echo literature's
//                              3 ms chirp)
//   amplitude          double  peak amplitude, linear (1 = the sensor's unit input); default 1
//   fade_in_s          double  raised-cosine fade-in, seconds; default 0.0002
//   fade_out_s         double  raised-cosine fade-out, seconds; default 0.0002
//   wav_path           string  for type "wav": a mono WAV file at the simulation rate
struct SourceSignalConfig {
  SourceKind kind = SourceKind::LinearSweep;
  double f0Hz = 20.0;
  double f1Hz = 20000.0;
  double durationSeconds = 0.003;
  double amplitude = 1.0;
  double fadeInSeconds = 0.0002;
  double fadeOutSeconds = 0.0002;
  std::string wavPath;

  // Reads the keys above; a sweep is checked against `sampleRateHz`, the rate the signal will be
  // made at (the synthesis rate): a bad value is a ConfigError "<file>: <key path>: ...". The WAV
  // file itself is read (and its rate and channel count checked) by makeSourceSignal.
  static SourceSignalConfig fromConfig(const ConfigNode& node, int sampleRateHz);
};

// The source signal at `sampleRate`. Throws InputError (naming the field or the WAV file) for
// f0/f1 outside (0, Nyquist), an exponential sweep with f0 >= f1 or f0 <= 0, fades longer than
// the sweep, or a WAV file that is not mono at `sampleRate`.
std::vector<float> makeSourceSignal(const SourceSignalConfig& config, int sampleRate);
// A signal read from `path` (a WAV source, a measured FIR) is usable: at least one sample, all
// finite, not all zero, |x| <= 1e6. InputError naming the file and the first bad sample otherwise.
void checkSignalSamples(const std::vector<float>& x, const std::string& path, const std::string& what);

// Full linear convolution a * b truncated to `outCount` samples (0: na + nb - 1), by FFT
// (RealFft; plans made once per size). Error: a few float ulps of sum |a| max |b|.
std::vector<float> fftConvolve(const std::vector<float>& a, const std::vector<float>& b, std::size_t outCount = 0);

// Convolution with one fixed kernel, its spectrum computed once: for the source signal convolved
// with many impulse responses, or a measured FIR response applied to many channels. apply() is
// const and may run concurrently (RealFft's execute is thread-safe).
class FftConvolver {
 public:
  // `maxSignalLength`: the longest input apply() will get.
  FftConvolver(std::vector<float> kernel, std::size_t maxSignalLength);

  // (signal * kernel)[0, outCount); signal.size() <= maxSignalLength.
  std::vector<float> apply(const std::vector<float>& signal, std::size_t outCount) const;
  std::size_t kernelLength() const { return kernelLength_; }

 private:
  std::size_t kernelLength_;
  std::size_t maxSignalLength_;
  RealFft fft_;
  std::vector<std::complex<float>> kernelSpectrum_;  // fft_.bins() values
};

}  // namespace bv::sim

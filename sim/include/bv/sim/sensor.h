#pragma once
// The sensor model of the rig: what happens to sound between the simulated pressure at the ears
// and the samples in the recording. The speaker's and the microphones' frequency responses, a
// fixed system latency, a gain from pressure to converter units, microphone self-noise, ambient
// noise, and clipping to the converter's range.
//
// Levels are in dBFS: dB relative to an RMS of 1.0, the converter's full scale being +-1.0.
#include <array>
#include <complex>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bv/sim/audio.h"

namespace bv {
class ConfigNode;
}

namespace bv::sim {

enum class ResponseKind { None, BandPass, Fir };

// A frequency response (of the speaker or of a microphone). Config keys:
//   type       string  "bandpass", "fir" or "none"; default "bandpass"
//   low_hz     double  band-pass: high-pass corner (-3 dB), Hz; default 3500
//   high_hz    double  band-pass: low-pass corner (-3 dB), Hz; default 8000
//   order      int     band-pass: Butterworth order of each edge, even, 2..8; default 2
//   fir_path   string  fir: a mono WAV file holding the measured impulse response at the
//                      simulation rate (applied causally, sample 0 = no delay)
//   eq_db      [8]     optional, any type: an octave equaliser on top, the gains in dB (each in
//                      [-40, 40]) at 125, 250, ... 16000 Hz, as RBJ peaking biquads of one octave's
//                      bandwidth (bands at or above 0.9 x Nyquist are left out); what `batvision
//                      calibrate` fits to a real recording's spectrum
// Defaults (speaker and microphone alike, so the edges are 4th order overall) put most of the
// direct sound's energy in 2-8 kHz as in the real BatVision V2 sample. With the default rig and
// MIT KEMAR, first 20 ms after onset: 4-8 kHz -3.4 dB, 2-4 kHz -3.5 dB, below 2 kHz -25 dB, above
// 8 kHz -10 dB of the total (the real sample's README: -2, -6, and -14 to -19 dB).
struct ResponseConfig {
  ResponseKind kind = ResponseKind::BandPass;
  double lowHz = 3500.0;
  double highHz = 8000.0;
  int order = 2;
  std::string firPath;
  std::vector<double> eqDb;  // empty, or one gain per octave band (scenes::kBandCentresHz)

  // Reads the keys above; `sampleRateHz` is the rate the response will run at (the synthesis
  // rate), against whose Nyquist frequency the corners are checked. A bad value is a ConfigError
  // "<file>: <key path>: ..." (the FIR file itself is read by FrequencyResponse).
  static ResponseConfig fromConfig(const ConfigNode& node, int sampleRateHz);
};

// A causal filter: Butterworth high-pass and low-pass biquads (bilinear transform, pre-warped
// corners) or a measured FIR.
class FrequencyResponse {
 public:
  // Throws InputError for corners outside (0, Nyquist), low >= high, a bad order or FIR file.
  FrequencyResponse(const ResponseConfig& config, int sampleRate);
  ~FrequencyResponse();
  FrequencyResponse(FrequencyResponse&&) noexcept;
  FrequencyResponse& operator=(FrequencyResponse&&) noexcept;

  // Filters `x` in place (zero initial state).
  void apply(std::vector<float>& x) const;
  // The response at `frequencyHz` (complex gain).
  std::complex<double> response(double frequencyHz) const;
  // sum h[n]^2 of the impulse response: the power gain for white noise.
  double whiteNoisePowerGain() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Config keys (section "noise"):
//   self_noise_dbfs     double  microphone self-noise, white, RMS in the recording, dBFS; default
//                               -80; "off" by any value <= -200
//   ambient_noise_dbfs  double  ambient noise, pink (-3 dB/octave) before the microphone
//                               response, RMS in the recording (after that response), dBFS;
//                               default -60; <= -200: off
//   ambient_eq_db       [8]     optional octave shape of the ambient noise on top of pink, dB per
//                               band as the responses' eq_db (the level stays ambient_noise_dbfs)
// The two ears' noises are independent (a diffuse field decorrelates above about 1 kHz at
// 18 cm ear spacing); random numbers keyed by (seed, the "noise" stream tag, recording index,
// channel, noise kind).
struct NoiseConfig {
  double selfNoiseDbfs = -80.0;
  double ambientNoiseDbfs = -60.0;
  std::vector<double> ambientEqDb;  // empty or one gain per octave band

  static NoiseConfig fromConfig(const ConfigNode& node);
};

// Config keys (section "sensor"):
//   frames           int     frames per recording; default 20000 (as the real BV2 sample)
//   latency_samples  int     system latency (DAC to ADC), samples; default 208, which puts the
//                            direct sound's onset (5 % of peak) near sample 286 as in the real
//                            sample with the default rig, ears and responses
//   gain_db          double  gain from pressure (1 = the source's pressure at 1 m) to converter
//                            units, dB, in [-200, 100]; default -25.6 (the direct sound peaks near
//                            -6 dBFS with the default rig)
//   clip             bool    clip to the converter's range [-1, 1]; default true
//   sample_format    string  "float32" (default), "pcm32", "pcm24", "pcm16"
//   speaker          object  ResponseConfig of the speaker
//   microphone       object  ResponseConfig of each microphone (of the left one when
//                            microphone_right is given)
//   microphone_right object  ResponseConfig of the right microphone; default: as microphone
//   ear_gain_db      [l, r]  per-ear gain on top of gain_db, dB, each in [-60, 60]; default [0, 0]
//                            (real ears are never matched)
//   noise            object  NoiseConfig
struct SensorConfig {
  int frames = 20000;
  int latencySamples = 208;
  double gainDb = -25.6;
  bool clip = true;
  SampleFormat sampleFormat = SampleFormat::Float32;
  ResponseConfig speaker;
  ResponseConfig microphone;                      // both ears, unless microphoneRight is set
  std::optional<ResponseConfig> microphoneRight;  // the right ear's own response
  std::array<double, 2> earGainDb{0.0, 0.0};      // per-ear gain on top of gainDb (left, right), dB
  NoiseConfig noise;

  // Reads the keys above; the responses are checked against `sampleRateHz` (see ResponseConfig).
  static SensorConfig fromConfig(const ConfigNode& node, int sampleRateHz);
};

// Noise of one recording channel: `frames` samples at `sampleRate`, with `microphone` shaping the
// ambient part; levels from `config`. Deterministic in (seed, recordingIndex, channel).
std::vector<float> sensorNoise(const NoiseConfig& config, const FrequencyResponse& microphone, int sampleRate,
                               std::size_t frames, std::uint64_t seed, std::uint64_t recordingIndex, int channel);

}  // namespace bv::sim

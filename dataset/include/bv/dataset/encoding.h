#pragma once
// The audio window fed to the network and its three encodings (docs/design.md, "Datasets"):
//  - waveform: the raw window, 2 channels (left, right) x N samples;
//  - spectrogram: magnitude STFT per ear, n_fft 512, Hann window 64, hop 16, no dB;
//  - GCC-PHAT: the seed paper's equation 1 per ear against the source chirp.
// Plans (FFTW, through bv::sim::RealFft) are made once in the constructors; every encode call
// is const and may run concurrently from any number of threads.
#include <complex>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "bv/sim/audio.h"
#include "bv/sim/fft.h"

namespace bv::dataset {

// Window length that holds the echoes from `maxDepthM`: int(2 * maxDepthM / c * sampleRate)
// (the BatVision dataset loader's rule; it uses c = 340 m/s).
int windowSamplesForDepth(double maxDepthM, int sampleRate, double speedOfSoundMps);

// Where the window sits in a recording.
struct WindowConfig {
  // Window length in samples; 0 derives it from max_depth with windowSamplesForDepth(). The
  // default 3200 samples (72.6 ms at 44.1 kHz, echoes from about 12 m) is the original BatVision's.
  int samples = 3200;
  double speedOfSoundMps = 340.0;  // only for samples == 0
  // The centre start of the window (the one that captures the whole chirp and its echoes) is the
  // recording's onset minus this pre-roll; the onset is the first sample, in either channel, whose
  // magnitude reaches `onsetThreshold` times the recording's peak magnitude.
  int prerollSamples = 32;
  double onsetThreshold = 0.05;

  // The window length for a dataset with this max depth and sample rate (> 0).
  int resolve(double maxDepthM, int sampleRate) const;
};

// How the augmentation's noise level is drawn.
//  - FullScaleVariance (the seed paper's): the variance is uniform in [0, maxNoiseVariance) in
//    full-scale units (samples in [-1, 1)), whatever the recording's own level. On the calibrated
//    recordings (window RMS about 0.08, echoes about 0.035) 0.1 means about -9 dB SNR over the
//    window: the echoes drown.
//  - Snr: the signal-to-noise ratio is uniform in [minSnrDb, maxSnrDb] dB relative to the clean
//    window's RMS over both ears, so a quiet and a loud recording are disturbed alike.
enum class NoiseModel { FullScaleVariance, Snr };
// "full_scale_variance", "snr" (InputError naming `source` otherwise).
NoiseModel parseNoiseModel(const std::string& name, const std::string& source);
const char* noiseModelName(NoiseModel model);

// Training-time augmentations; deterministic by (seed, epoch, sample index).
struct AugmentationConfig {
  bool enabled = false;
  // The start is drawn uniformly from centre +- round(startJitterFraction * window length).
  // The seed's 0.3 of a 3200-sample window is +-21.8 ms, +-3.7 m of apparent range: it erases the
  // time of flight the depth is read from.
  double startJitterFraction = 0.3;
  // The start never passes the onset: the direct sound (the time origin of every echo) stays in
  // the window.
  bool keepDirectSound = false;
  NoiseModel noise = NoiseModel::FullScaleVariance;
  // FullScaleVariance: independent N(0, variance) noise on every sample of both ears, the variance
  // uniform in [0, maxNoiseVariance).
  double maxNoiseVariance = 0.1;
  // Snr: the SNR uniform in [minSnrDb, maxSnrDb] (dB over the clean window's RMS, both ears).
  double minSnrDb = 20.0, maxSnrDb = 40.0;
  std::uint64_t seed = 0;
};

// First sample index whose magnitude in any channel reaches threshold * peak (0 for silence).
int onsetSample(const sim::AudioBuffer& recording, double threshold);

// A two-ear window cut from a recording.
struct AudioWindow {
  int start = 0;             // first recording sample in the window (may be clamped, see cutWindow)
  double noiseVariance = 0;  // the variance of the added noise (0 without augmentation)
  std::vector<float> left;   // window length samples
  std::vector<float> right;  // window length samples
};

// Cuts `windowSamples` samples from a 2-channel recording. Without augmentation the window starts
// at the centre start (onset - pre-roll). With augmentation the start is jittered and noise is
// added, both drawn from bv::Rng::keyed(aug.seed, "window" stream id, epoch, sampleIndex), so the
// same (seed, epoch, index) always gives the same window. The start is clamped to
// [0, frames - windowSamples]; a recording shorter than the window is zero-padded at its end.
AudioWindow cutWindow(const sim::AudioBuffer& recording, int windowSamples, const WindowConfig& window,
                      const AugmentationConfig& aug, std::uint64_t epoch, std::uint64_t sampleIndex);

// GCC-PHAT of one ear against the source chirp (the seed's equation 1):
//   G(f) = X(f) S*(f) / (|X(f) S*(f)| + eps),   g = IFFT(G) / N,
// with X the N-point DFT of the window, S the DFT of the chirp zero-padded to N. The correlation
// is circular over N: out[k] is lag k for 0 <= k < N (a negative lag -k lands at N - k). A
// recording that is the chirp delayed by d samples peaks at out[d] with value close to 1.
// eps = relativeEpsilon * max_f |X S*| + 1e-30. PHAT gives every bin unit weight, including bins
// outside the chirp's band whose phase is rounding noise and aliasing, not delay; the epsilon damps
// a bin by |X S*| / (|X S*| + eps), i.e. noticeably only when its cross-power is more than about
// 30 dB (default 1e-3) below the strongest bin's. Because eps scales with the recording, the
// result is invariant to the recording's gain (up to float rounding); a silent window gives 0.
// (With 1e-3 a fractional delay of a band-limited chirp is recovered to 0.004 samples; with
// 1e-6 the out-of-band bins bias it by up to 0.05 samples.)
//
// Linear (`linear` true): the window and the chirp are zero-padded to 2N before the transform and
// out[k] is lag k for 0 <= k < N, with no wrap-around: a negative lag (a window that starts after
// the sound) is dropped instead of landing at the end of the array, where it would read as a
// distant echo. Same unit peak for a delayed chirp.
class GccPhat {
 public:
  static constexpr double kDefaultRelativeEpsilon = 1e-3;

  // `chirp`: the emitted signal at the recordings' sample rate, 1 <= length <= windowSamples.
  GccPhat(int windowSamples, const std::vector<float>& chirp, double relativeEpsilon = kDefaultRelativeEpsilon,
          bool linear = false);

  int windowSamples() const { return windowSamples_; }
  bool linear() const { return fft_.size() != windowSamples_; }
  // x: windowSamples() samples; out: windowSamples() lags.
  void compute(const float* x, float* out) const;
  std::vector<float> compute(const std::vector<float>& x) const;

 private:
  int windowSamples_;
  sim::RealFft fft_;                            // N, or 2N when linear
  std::vector<std::complex<float>> chirpConj_;  // S*(f), bins()
  double relativeEpsilon_;
};

// The lag of the correlation's maximum with sub-sample precision, in [0, N): the largest sample,
// refined by maximising the band-limited (trigonometric, periodic-sinc) interpolant of the
// sequence within one sample of it. O(N) per evaluation, ~30 evaluations: for analysis, not for
// the training loop.
double peakLag(const std::vector<float>& correlation);

struct SpectrogramConfig {
  int nFft = 512;
  int windowLength = 64;  // periodic Hann, centred in the n_fft frame (as torch.stft pads it)
  int hop = 16;
};

// Magnitude STFT with torch.stft's framing (center=True, reflect padding of n_fft / 2 on both
// sides): frames = 1 + N / hop, bins = n_fft / 2 + 1, frame t centred on sample t * hop.
class Spectrogram {
 public:
  Spectrogram(int windowSamples, const SpectrogramConfig& config = {});

  int windowSamples() const { return windowSamples_; }
  int bins() const { return fft_.bins(); }
  int frames() const { return 1 + windowSamples_ / config_.hop; }
  // x: windowSamples() samples; out: bins() x frames() magnitudes, row-major (bin-major, as
  // torch.stft's [freq, time]).
  void compute(const float* x, float* out) const;

 private:
  int windowSamples_;
  SpectrogramConfig config_;
  sim::RealFft fft_;
  std::vector<float> window_;  // nFft, zero outside the centred Hann
};

// Envelope: per ear, the energy of consecutive bins of EncodingOptions::envelopeBin samples in
// dB re full scale, mapped to [0, 1] as (dB + 100) / 100 (floor -100 dB): the ridge probe's
// feature at a finer time step (16 samples: 0.36 ms, 6 cm of range), the level kept.
enum class AudioEncoding { Waveform, Spectrogram, GccPhat, Envelope };
// "waveform", "spectrogram", "gcc_phat", "envelope" (InputError naming `source` otherwise).
AudioEncoding parseAudioEncoding(const std::string& name, const std::string& source);
const char* audioEncodingName(AudioEncoding encoding);

// An amplitude compression applied to every value of an encoding (after it is computed).
//  - None: the values as they are (linear amplitudes: the calibrated direct sound sits 20-30 dB
//    above the echoes, so the echoes are a few per cent of the input's range).
//  - MuLaw: y = sign(x) ln(1 + mu |x|) / ln(1 + mu), the telephone mu-law: a full-scale value
//    stays 1, a value 40 dB below it becomes about 0.23 with mu = 255 (a log envelope, in effect,
//    that keeps the sign and the zero).
enum class Compression { None, MuLaw };
// "none", "mu_law" (InputError naming `source` otherwise).
Compression parseCompression(const std::string& name, const std::string& source);
const char* compressionName(Compression compression);
float compressValue(float x, Compression compression, double mu);

// What shapes an encoding beyond its kind and window length.
struct EncodingOptions {
  SpectrogramConfig spectrogram;
  // GCC-PHAT only: a linear (zero-padded) correlation instead of the seed's circular one.
  bool gccLinear = false;
  Compression compression = Compression::None;  // not applied to the envelope (already in dB)
  double mu = 255.0;
  int envelopeBin = 16;  // Envelope only: samples per bin (>= 1)
};

// One encoding of a 2-ear window, left ear first.
class AudioEncoder {
 public:
  // `chirp` is used by GCC-PHAT only (may be empty otherwise).
  AudioEncoder(AudioEncoding encoding, int windowSamples, const std::vector<float>& chirp = {},
               const EncodingOptions& options = {});

  AudioEncoding encoding() const { return encoding_; }
  int windowSamples() const { return windowSamples_; }
  // waveform, GCC-PHAT: {2, N}; spectrogram: {2, bins, frames}; envelope: {2, N / envelopeBin}.
  std::vector<int> shape() const;
  std::size_t size() const;
  // out: size() floats in shape() order.
  void encode(const AudioWindow& window, float* out) const;
  std::vector<float> encode(const AudioWindow& window) const;

 private:
  AudioEncoding encoding_;
  int windowSamples_;
  EncodingOptions options_;
  std::optional<GccPhat> gcc_;              // set for GCC-PHAT
  std::optional<Spectrogram> spectrogram_;  // set for the spectrogram
};

}  // namespace bv::dataset

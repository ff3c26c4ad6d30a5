#pragma once
// Impulse-response synthesis from arrivals (omnidirectional receiver). The building blocks are
// public so that the binaural synthesis renders arrivals exactly the same way:
//  - BandFilterBank: linear-phase FIR octave filters h_b (one per band of scenes::kBandCentresHz)
//    that sum to a unit impulse delayed by latency() samples, exactly (flat response);
//  - FractionalDelay: a Kaiser-windowed sinc for exact, band-limited fractional delays;
//  - BandTrains: per-band impulse trains; addArrival() puts sign * sqrt(energy_b) at the arrival's
//    exact delay into train b, addLate() adds the statistical late part as Gaussian noise shaped
//    like a dense train of such arrivals (white noise through FractionalDelay::noiseShaping(), so
//    its expected spectrum is the sinc's power response averaged over sub-sample delays, as the
//    arrivals it replaces have) and with the LateField's energy per bin; render() filters train b
//    with h_b, sums and removes the latency: sample n of the result is the pressure at time
//    n / sampleRate after emission (relative to 1 at 1 m).
// A binaural renderer groups arrivals by HRIR direction, fills one BandTrains per group, renders
// each and convolves it with that direction's HRIR pair.
#include <cstdint>
#include <vector>

#include "bv/sim/arrival.h"
#include "bv/sim/audio.h"
#include "bv/sim/propagation.h"

namespace bv::sim {

struct SynthesisConfig {
  int sampleRate = 44100;   // Hz
  int filterLength = 4095;  // taps of each band filter, odd (latency (length - 1) / 2)
  int sincHalfWidth = 16;   // taps on each side of the fractional-delay sinc
  bool latePart = true;     // synthesise the LateField (false: drop it)
};

class BandFilterBank {
 public:
  // Bands split at the geometric means of adjacent centre frequencies, with raised-cosine
  // crossovers one octave wide on a log-frequency axis; `length` odd.
  BandFilterBank(int sampleRate, int length);
  // The bank for these arguments, designed once per process and shared (thread-safe; it lives to
  // the end of the process). Renderers use this, not a bank of their own.
  static const BandFilterBank& shared(int sampleRate, int length);

  int sampleRate() const { return sampleRate_; }
  int length() const { return length_; }
  int latency() const { return (length_ - 1) / 2; }
  // length() taps of band b, symmetric about latency().
  const std::vector<float>& band(int b) const { return bands_[b]; }
  // Magnitude of the designed zero-phase target of band b at `frequencyHz` (in [0, 1]).
  double targetResponse(int b, double frequencyHz) const;

 private:
  int sampleRate_;
  int length_;
  std::vector<std::vector<float>> bands_;
};

class FractionalDelay {
 public:
  explicit FractionalDelay(int halfWidth = 16);  // halfWidth in [1, 256]
  // The delay of this half width, designed once per process and shared (thread-safe; it lives to
  // the end of the process): the design (a Kaiser table and the noise-shaping filter's FFTs)
  // costs about 15 ms, more than rendering a direct path.
  static const FractionalDelay& shared(int halfWidth = 16);
  int halfWidth() const { return halfWidth_; }
  // Taps of one delay: h is nonzero on |x| <= halfWidth, so 2 halfWidth + 1 samples.
  int taps() const { return 2 * halfWidth_ + 1; }
  // out[n] += amplitude * h(n - positionSamples) for the taps that fall in [0, size). h is the
  // Kaiser-windowed sinc (cutoff at Nyquist), so an integer position writes one exact sample.
  void add(float* out, std::size_t size, double positionSamples, float amplitude) const;
  // The kernel of a delay with sub-sample part `fraction` in [0, 1): kernel[j] = h(j - halfWidth -
  // fraction) for j in [0, taps()) (kernel[0] is 0 unless fraction is 0). A delay of p samples puts
  // kernel[j] at sample floor(p) - halfWidth + j. One std::sin per call: sin(pi (m - fraction)) =
  // -(-1)^m sin(pi fraction) for integer m, so the taps equal the direct formula to double rounding.
  void kernel(double fraction, double* kernel) const;

  // The kernel's power response averaged over fractions uniform in [0, 1):
  //   P(f) = mean over fraction of |sum_j kernel[j] exp(-2 pi i f j)|^2,  f in cycles per sample.
  // It is the expected power spectrum of a train of unit arrivals at independent sub-sample
  // delays (random signs). For half width 16: within 3e-4 of 1 below 0.4 (17.6 kHz at 44.1 kHz),
  // 0.998 at 0.43, 0.935 at 0.45, 1/2 at Nyquist; its integral over [-1/2, 1/2], the mean energy a
  // unit arrival keeps, is 0.971. Computed once, in the constructor, from 128 fractions (midpoint
  // rule; P is smooth and periodic in the fraction, so the error is < 1e-6): a cosine series in the
  // mean autocorrelation of the kernel, lags up to 2 halfWidth.
  double meanPowerResponse(double cyclesPerSample) const;
  // Zero-phase FIR g whose power response equals P: taps noiseShaping()[j] = g[j -
  // noiseShapingHalfWidth()], j in [0, 2 noiseShapingHalfWidth() + 1), g even, with
  // | |G(f)|^2 - P(f) | <= kNoiseShapingTolerance at every f (G(f) = sum_n g[n] exp(-2 pi i f n),
  // real). White noise filtered by g has the expected spectrum of a dense train of exact arrivals
  // (BandTrains::addLate); sum_n g[n]^2 = integral of P = the mean energy of a delayed unit impulse.
  // The half width is the smallest that meets the tolerance (50 for half width 16, about 3 halfWidth in general).
  const std::vector<double>& noiseShaping() const { return shaping_; }
  int noiseShapingHalfWidth() const { return static_cast<int>(shaping_.size() / 2); }
  static constexpr double kNoiseShapingTolerance = 1e-5;

 private:
  int halfWidth_;
  std::vector<double> window_;       // Kaiser window tabulated over [0, halfWidth + 1], kTableStep per tap
  std::vector<double> correlation_;  // mean autocorrelation of the kernel, lags 0 .. 2 halfWidth
  std::vector<double> shaping_;      // noiseShaping()
};

class BandTrains {
 public:
  // `frames`: length of the rendered response.
  BandTrains(const BandFilterBank& bank, const FractionalDelay& delay, std::size_t frames);

  // Adds a.sign * sqrt(a.energy[b]) at a.delaySeconds to every band b.
  void addArrival(const Arrival& arrival);
  // Adds the LateField's direction bin `directionBin` (or all of them, -1) as Gaussian noise, one
  // sequence shared by the bands (so they sum flat, like an arrival): per field bin, white noise on
  // the bin's samples, scaled per band, filtered by FractionalDelay::noiseShaping() (so it spreads
  // noiseShapingHalfWidth() samples past the bin, as the sinc of an arrival at its edge does) and
  // with the expected energy of the arrivals it stands for: the bin's energy times
  // sum_n g[n]^2 (the mean energy a unit arrival keeps through the sinc). Random numbers keyed by
  // (seed, direction bin, field bin).
  void addLate(const LateField& late, int directionBin, std::uint64_t seed);
  // sum_b (train_b * h_b), latency removed; frames() samples.
  std::vector<float> render() const;

  std::size_t frames() const { return frames_; }
  // Samples before time 0 in train(b): index i of a train is time i - lead() (samples).
  std::size_t lead() const { return lead_; }
  // The impulse train of band b (before its band filter): lead() + frames() + a tail of
  // latency + halfWidth + 1 samples.
  const std::vector<float>& train(int b) const { return trains_[b]; }

 private:
  const BandFilterBank* bank_;
  const FractionalDelay* delay_;
  std::size_t frames_;
  std::size_t lead_;                        // samples kept before time 0 (sinc and filter pre-ringing)
  std::vector<std::vector<float>> trains_;  // kNumBands x (lead_ + frames_ + tail)
};

// The omnidirectional impulse response (one channel) of a propagation result.
AudioBuffer synthesizeImpulseResponse(const Propagation& propagation, const SynthesisConfig& config, std::size_t frames,
                                      std::uint64_t seed);

void validate(const SynthesisConfig& config);

}  // namespace bv::sim

// The statistical late part is consistent in energy, per band and over time, with the exact
// arrivals it replaces: the same propagation (same rays, same seed) with split_time 0.03 s and with
// split_time = duration (every arrival exact).
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <vector>

#include "bv/core/rng.h"
#include "bv/sim/fft.h"
#include "bv/sim/propagation.h"
#include "bv/sim/synthesis.h"

namespace bv::sim {
namespace {

constexpr int kBands = scenes::kNumBands;
constexpr double kSplit = 0.03, kDuration = 0.23, kWindow = 0.01;  // seconds
constexpr int kWindows = 20;                                       // 10 ms windows from kSplit

scenes::Material material(double absorption, double scattering) {
  scenes::Material m;
  m.name = "walls";
  m.absorption.fill(static_cast<float>(absorption));
  m.scattering.fill(static_cast<float>(scattering));
  return m;
}

struct Runs {
  Propagation split, exact;
};

Runs propagateBoth(const AcousticScene& scene, std::uint64_t seed,
                   double smoothing = PropagationConfig{}.lateSmoothing) {
  PropagationConfig cfg;
  cfg.rays = 1000;
  cfg.seed = seed;
  cfg.lateSmoothing = smoothing;
  cfg.durationSeconds = kDuration;
  cfg.splitTimeSeconds = kSplit;
  Source source;
  source.positionWorld = Vec3(1.2, 1.1, 1.3);
  const Vec3 receiver(3.1, 2.4, 1.6);
  Runs r;
  r.split = propagate(scene, source, receiver, cfg);
  cfg.splitTimeSeconds = kDuration;
  r.exact = propagate(scene, source, receiver, cfg);
  return r;
}

// Energy per window (after kSplit) and band of the statistical arrivals: diffuse arrivals of
// `p` plus its late field.
std::vector<std::array<double, kBands>> statisticalEnergy(const Propagation& p) {
  std::vector<std::array<double, kBands>> e(kWindows, std::array<double, kBands>{});
  auto window = [](double t) { return static_cast<int>(std::floor((t - kSplit) / kWindow)); };
  for (const Arrival& a : p.arrivals) {
    const int w = window(a.delaySeconds);
    if (a.kind == ArrivalKind::Diffuse && a.delaySeconds >= kSplit && w < kWindows)
      for (int b = 0; b < kBands; ++b) e[w][b] += a.energy[b];
  }
  for (int k = 0; k < p.late.binCount; ++k) {
    const int w = window(p.late.startSeconds + (k + 0.5) * p.late.binSeconds);
    if (w < 0 || w >= kWindows) continue;
    for (int d = 0; d < LateField::kDirectionBins; ++d)
      for (int b = 0; b < kBands; ++b) e[w][b] += p.late.at(k, d, b);
  }
  return e;
}

// (1) Bookkeeping: the late field, unsmoothed, holds exactly the energy of the statistical arrivals
// it replaces, per 10 ms window and band (the same rays; arrivals store float energies, hence 1e-5).
TEST(LateEnergy, LateFieldHoldsTheEnergyOfTheArrivalsItReplaces) {
  const scenes::Scene box = scenes::makeShoebox(Vec3(5, 4, 3), material(0.15, 0.6));
  const EmbreeDevice device;
  const AcousticScene scene(device, box);
  const Runs r = propagateBoth(scene, 5, 0.0);
  ASSERT_GT(r.split.late.totalEnergy(3), 0.0);
  EXPECT_EQ(r.exact.late.totalEnergy(3), 0.0);
  const auto a = statisticalEnergy(r.split), b = statisticalEnergy(r.exact);
  for (int w = 0; w < kWindows; ++w)
    for (int band = 0; band < kBands; ++band)
      EXPECT_NEAR(a[w][band], b[w][band], 1e-5 * b[w][band]) << "window " << w << ", band " << band;
}

// Smoothing: exact on exponential decays (a rate per band shared by the directions, an amplitude
// per direction), whatever the rate, to rounding; a fraction of 0 changes nothing.
TEST(LateEnergy, SmoothingIsExactOnExponentialDecays) {
  LateField late;
  late.startSeconds = 0.08;
  late.binSeconds = 0.001;
  late.binCount = 420;
  late.energy.assign(static_cast<std::size_t>(late.binCount) * LateField::kDirectionBins * kBands, 0.0);
  auto value = [&](int i, int d, int b) {
    const double t = late.startSeconds + (i + 0.5) * late.binSeconds;
    const double tau = 0.004 * std::pow(1.8, b);  // 4 ms ... 0.25 s: 4 orders of magnitude over the window at band 0
    return (1.0 + d) * std::exp(-t / tau);
  };
  for (int i = 0; i < late.binCount; ++i)
    for (int d = 0; d < LateField::kDirectionBins; ++d)
      for (int b = 0; b < kBands; ++b) late.at(i, d, b) = value(i, d, b);
  const LateField raw = late;
  smoothLateField(late, 0.0);
  EXPECT_EQ(late.energy, raw.energy);
  smoothLateField(late, 0.1);
  for (int i = 0; i < late.binCount; ++i)
    for (int d = 0; d < LateField::kDirectionBins; ++d)
      for (int b = 0; b < kBands; ++b)
        ASSERT_NEAR(late.at(i, d, b), raw.at(i, d, b), 1e-9 * raw.at(i, d, b)) << i << " " << d << " " << b;
}

// Smoothing removes the late field's Monte Carlo noise, not its energy: in a shoebox, 2 000 rays,
// against a reference of 40 000 unsmoothed rays, the relative L2 of the late field (per 1 ms bin,
// direction and band) falls below 0.6 of the unsmoothed estimate's (measured: 0.44 of it, 0.44
// against 1.00), and every direction keeps its energy per band (to rounding).
TEST(LateEnergy, SmoothingCutsTheLateFieldsNoiseNotItsEnergy) {
  const scenes::Scene box = scenes::makeShoebox(Vec3(5, 4, 3), material(0.15, 0.6));
  const EmbreeDevice device;
  const AcousticScene scene(device, box);
  PropagationConfig cfg;
  cfg.durationSeconds = kDuration;
  cfg.splitTimeSeconds = kSplit;
  cfg.lateSmoothing = 0.0;
  Source source;
  source.positionWorld = Vec3(1.2, 1.1, 1.3);
  const Vec3 receiver(3.1, 2.4, 1.6);
  cfg.rays = 40000;
  cfg.seed = 99;
  const LateField ref = propagate(scene, source, receiver, cfg).late;
  cfg.rays = 2000;
  cfg.seed = 3;
  const LateField raw = propagate(scene, source, receiver, cfg).late;
  cfg.lateSmoothing = 0.1;
  const LateField smooth = propagate(scene, source, receiver, cfg).late;
  auto error = [&](const LateField& f) {
    double num = 0, den = 0;
    for (std::size_t k = 0; k < ref.energy.size(); ++k)
      num += std::pow(f.energy[k] - ref.energy[k], 2), den += std::pow(ref.energy[k], 2);
    return std::sqrt(num / den);
  };
  const double eRaw = error(raw), eSmooth = error(smooth);
  EXPECT_LT(eSmooth, 0.6 * eRaw) << "smoothed " << eSmooth << ", unsmoothed " << eRaw;
  for (int d = 0; d < LateField::kDirectionBins; ++d)
    for (int b = 0; b < kBands; ++b) {
      double before = 0, after = 0;
      for (int i = 0; i < raw.binCount; ++i) before += raw.at(i, d, b), after += smooth.at(i, d, b);
      EXPECT_NEAR(after, before, 1e-12 * before) << "direction " << d << ", band " << b;
    }
}

// Energy per window and band of an impulse response analysed with the synthesis filter bank.
class BandAnalysis {
 public:
  BandAnalysis(const BandFilterBank& bank, std::size_t frames)
      : bank_(bank), frames_(frames), fft_(fastFftSize(static_cast<int>(frames) + bank.length())) {
    for (int b = 0; b < kBands; ++b) {
      std::vector<float> h(static_cast<std::size_t>(fft_.size()), 0.0f);
      std::copy(bank.band(b).begin(), bank.band(b).end(), h.begin());
      spectra_.push_back(fft_.forward(h));
    }
  }
  std::vector<std::array<double, kBands>> windows(const std::vector<float>& ir, int sampleRate) const {
    std::vector<float> x(static_cast<std::size_t>(fft_.size()), 0.0f);
    std::copy(ir.begin(), ir.end(), x.begin());
    const auto X = fft_.forward(x);
    std::vector<std::array<double, kBands>> e(kWindows, std::array<double, kBands>{});
    for (int b = 0; b < kBands; ++b) {
      std::vector<std::complex<float>> Y(X.size());
      for (std::size_t k = 0; k < X.size(); ++k) Y[k] = X[k] * spectra_[b][k];
      const std::vector<float> y = fft_.inverse(Y);
      for (int w = 0; w < kWindows; ++w) {
        const auto n0 = static_cast<std::size_t>((kSplit + w * kWindow) * sampleRate);
        const auto n1 = static_cast<std::size_t>((kSplit + (w + 1) * kWindow) * sampleRate);
        for (std::size_t n = n0; n < n1 && n < frames_; ++n) {
          const double v = y[n + static_cast<std::size_t>(bank_.latency())] / fft_.size();
          e[w][b] += v * v;
        }
      }
    }
    return e;
  }

 private:
  const BandFilterBank& bank_;
  std::size_t frames_;
  RealFft fft_;
  std::vector<std::vector<std::complex<float>>> spectra_;
};

// (2) Synthesis: the rendered late part has the band energy envelope of the exact arrivals it
// replaces. Both sides are random (random-sign arrivals, Gaussian late noise, and the rays), so we
// render 32 propagation seeds, each synthesised once with split 0.03 s and once all exact (the
// same rays: the ray noise cancels in the paired difference), analyse both with the synthesis
// filter bank, and require the mean difference per band and 10 ms window, and over the whole late
// span 0.03-0.23 s, within a few standard errors of the paired differences (estimated from their
// spread over seeds, so each ratio is Student's t with 31 degrees of freedom): 5.4 for the 160
// windows and 4.4 for the 8 whole spans, each family's false alarm 1e-3 (Bonferroni; t quantiles
// by the Cornish-Fisher expansion). 4 for every check, as before, was a 6 % false alarm per run
// (it fired once at -4.18 when the weight window changed the random streams; z over the 160
// windows then: mean -0.09, sd 1.09; with other seeds max 3.6). The
// standard error over the whole span is 5.5 % of the energy at 125 Hz (few degrees of freedom:
// k ~ 2 B T), 3.6 % at 1 kHz, 1.3 % at 16 kHz.
// History: this failed at 16 kHz while the late noise was white: late / exact over the whole span
// was 1.067 (se 0.013; every 10 ms window above 1), because exact arrivals pass through the
// Kaiser-windowed sinc fractional delay, whose power response averaged over fractions rolls off
// above 19 kHz (0.935 at 20 kHz, 1/2 at Nyquist). The late noise is now shaped by a filter with
// that mean power response (FractionalDelay::noiseShaping). Measured (32 seeds), late / exact per
// band: 0.867 (se 0.055), 0.918 (0.080), 0.951 (0.046), 0.993 (0.036), 1.040 (0.023), 0.998
// (0.022), 1.023 (0.016), 1.004 (0.013).
TEST(LateEnergy, SynthesisedLatePartMatchesExactArrivalsPerBandAndWindow) {
  const scenes::Scene box = scenes::makeShoebox(Vec3(5, 4, 3), material(0.15, 0.6));
  const EmbreeDevice device;
  const AcousticScene scene(device, box);
  SynthesisConfig syn;
  const auto frames = static_cast<std::size_t>(kDuration * syn.sampleRate);
  const BandFilterBank bank(syn.sampleRate, syn.filterLength);
  const BandAnalysis analysis(bank, frames);
  const int seeds = 32;
  // Per seed: window energies of each side, and the whole-span energies.
  std::vector<std::vector<std::array<double, kBands>>> late, exact;
  for (int k = 0; k < seeds; ++k) {
    const Runs r = propagateBoth(scene, 100 + static_cast<std::uint64_t>(k));
    late.push_back(
        analysis.windows(synthesizeImpulseResponse(r.split, syn, frames, 7 + k).channels[0], syn.sampleRate));
    exact.push_back(
        analysis.windows(synthesizeImpulseResponse(r.exact, syn, frames, 7 + k).channels[0], syn.sampleRate));
  }
  // Paired over seeds (both sides share the rays of a seed, so the ray Monte Carlo noise cancels
  // in the difference): mean of the exact side, mean difference and its standard error.
  struct Paired {
    double exact, difference, error;
  };
  auto paired = [&](int band, int w0, int w1) {
    std::vector<double> d(seeds, 0.0);
    double exactMean = 0;
    for (int k = 0; k < seeds; ++k)
      for (int w = w0; w < w1; ++w)
        d[k] += late[k][w][band] - exact[k][w][band], exactMean += exact[k][w][band] / seeds;
    double mean = 0, var = 0;
    for (double y : d) mean += y / seeds;
    for (double y : d) var += (y - mean) * (y - mean) / (seeds - 1);
    return Paired{exactMean, mean, std::sqrt(var / seeds)};
  };
  for (int b = 0; b < kBands; ++b) {
    for (int w = 0; w < kWindows; ++w) {
      const Paired p = paired(b, w, w + 1);
      EXPECT_LT(std::abs(p.difference), 5.4 * p.error) << "band " << b << ", window " << w;
    }
    const Paired p = paired(b, 0, kWindows);
    EXPECT_LT(std::abs(p.difference), 4.4 * p.error) << "band " << b << ", whole late span";
  }
}

}  // namespace
}  // namespace bv::sim

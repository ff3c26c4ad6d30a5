// Impulse-response synthesis: flat filter bank, exact fractional delays, energy and spectrum of the
// late part.
#include "bv/sim/synthesis.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <cstdio>
#include <vector>

#include "bv/core/rng.h"
#include "bv/sim/fft.h"

namespace bv::sim {
namespace {

constexpr int kBands = scenes::kNumBands;

TEST(Synthesis, FilterBankSumsToAUnitImpulse) {
  const BandFilterBank bank(44100, SynthesisConfig{}.filterLength);
  for (int n = 0; n < bank.length(); ++n) {
    double sum = 0;
    for (int b = 0; b < kBands; ++b) sum += bank.band(b)[n];
    EXPECT_NEAR(sum, n == bank.latency() ? 1.0 : 0.0, 1e-5) << n;
  }
  // Each band passes its own centre frequency and rejects the centres two octaves away.
  for (int b = 0; b < kBands; ++b) {
    auto gain = [&](double f) {
      std::complex<double> h = 0;
      for (int n = 0; n < bank.length(); ++n)
        h += double(bank.band(b)[n]) * std::polar(1.0, -2 * kPi * f * n / 44100.0);
      return std::abs(h);
    };
    const double fc = scenes::kBandCentresHz[b];
    EXPECT_NEAR(gain(fc), 1.0, 0.01) << "band " << b;
    if (b + 2 < kBands) {
      EXPECT_LT(gain(scenes::kBandCentresHz[b + 2]), 0.01);
    }
    if (b >= 2) {
      EXPECT_LT(gain(scenes::kBandCentresHz[b - 2]), 0.01);
    }
  }
}

// A flat-spectrum arrival renders as the windowed sinc at its exact delay; its band-limited peak
// (found by the phase slope of the spectrum) is at the delay within 0.01 samples.
TEST(Synthesis, ArrivalAtExactFractionalDelay) {
  const BandFilterBank bank(44100, 1023);
  const FractionalDelay delay(16);
  for (double d : {100.0, 100.25, 100.5, 237.731}) {
    BandTrains trains(bank, delay, 600);
    Arrival a;
    a.delaySeconds = d / 44100.0;
    a.energy.fill(0.25f);
    a.sign = -1.0f;
    trains.addArrival(a);
    const std::vector<float> ir = trains.render();
    std::vector<float> expected(ir.size(), 0.0f);
    delay.add(expected.data(), expected.size(), d, -0.5f);
    for (std::size_t n = 0; n < ir.size(); ++n) EXPECT_NEAR(ir[n], expected[n], 2e-5) << "delay " << d << " n " << n;
    // Group delay from the phase slope between 1 and 5 kHz.
    auto phase = [&](double f) {
      std::complex<double> x = 0;
      for (std::size_t n = 0; n < ir.size(); ++n) x += double(ir[n]) * std::polar(1.0, -2 * kPi * f * n / 44100.0);
      return std::arg(-x);
    };
    const double f1 = 1000, f2 = 1100;
    double dphi = phase(f2) - phase(f1);
    while (dphi > kPi) dphi -= 2 * kPi;
    while (dphi < -kPi) dphi += 2 * kPi;
    // Unwrap over the ambiguity of 2 pi per 441 samples at a 100 Hz step.
    const double est = -dphi / (2 * kPi * (f2 - f1)) * 44100.0;
    const double k = std::round((d - est) / 441.0);
    EXPECT_NEAR(est + 441.0 * k, d, 0.01);
  }
}

// The fractional delay's taps (one sin per delay, a tabulated window) against the windowed sinc
// evaluated directly here: sin(pi x) / (pi x) times the Kaiser window (beta 8) over |x| <= W + 1,
// within 2e-7 absolute (the window table's interpolation error is below 1e-7, plus float rounding),
// taps clipped at both ends of the buffer and nothing written outside |x| <= W.
TEST(Synthesis, FractionalDelayMatchesTheDirectWindowedSinc) {
  const int W = 16;
  const FractionalDelay delay(W);
  ASSERT_EQ(delay.taps(), 2 * W + 1);
  auto h = [&](double x) {
    if (std::abs(x) > W) return 0.0;
    const double sinc = x == 0.0 ? 1.0 : std::sin(kPi * x) / (kPi * x);
    const double r = x / (W + 1);
    return sinc * std::cyl_bessel_i(0.0, 8.0 * std::sqrt(1.0 - r * r)) / std::cyl_bessel_i(0.0, 8.0);
  };
  const std::size_t size = 120;
  for (double p : {60.0, 60.25, 60.5, 61.999999, 3.7, -5.3, 0.0, 110.123, 125.4, 2000.75}) {
    std::vector<float> out(size, 0.0f);
    delay.add(out.data(), size, p, -0.75f);
    for (std::size_t n = 0; n < size; ++n)
      EXPECT_NEAR(out[n], -0.75 * h(double(n) - p), 2e-7) << "position " << p << " n " << n;
  }
  // An integer delay writes one exact sample and exact zeros elsewhere.
  std::vector<float> out(size, 0.0f);
  delay.add(out.data(), size, 42.0, 0.5f);
  for (std::size_t n = 0; n < size; ++n) EXPECT_EQ(out[n], n == 42 ? 0.5f : 0.0f) << n;
  // kernel(): the same taps, starting halfWidth before floor(position).
  std::vector<double> k(static_cast<std::size_t>(delay.taps()));
  for (double f : {0.0, 0.1, 0.5, 0.999}) {
    delay.kernel(f, k.data());
    for (int j = 0; j < delay.taps(); ++j) EXPECT_NEAR(k[j], h(j - W - f), 2e-7) << f << " " << j;
  }
}

// The statistical late part carries, in expectation, the LateField's energy per bin.
TEST(Synthesis, LatePartEnergyMatchesField) {
  LateField late;
  late.startSeconds = 0.01;
  late.binSeconds = 0.002;
  late.binCount = 100;
  late.energy.assign(static_cast<std::size_t>(late.binCount) * LateField::kDirectionBins * kBands, 0.0);
  for (int i = 0; i < late.binCount; ++i)
    for (int b = 0; b < kBands; ++b) late.at(i, i % LateField::kDirectionBins, b) = 1e-3 * std::exp(-i / 30.0);
  Propagation p;
  p.late = late;
  SynthesisConfig cfg;
  const std::size_t frames = 44100 / 4;
  double measured = 0, expected = 0;
  for (int i = 0; i < late.binCount; ++i) expected += 1e-3 * std::exp(-i / 30.0);
  // Flat band energies: the bands sum flat, so the rendered energy is the field's energy times the
  // mean energy a unit arrival keeps through the fractional-delay sinc (about 0.97: it rolls off
  // above 0.43 cycles per sample), computed here from the kernel over 1000 fractions.
  {
    const FractionalDelay delay(cfg.sincHalfWidth);
    std::vector<double> k(static_cast<std::size_t>(delay.taps()));
    double kept = 0;
    for (int m = 0; m < 1000; ++m) {
      delay.kernel((m + 0.5) / 1000, k.data());
      for (double v : k) kept += v * v / 1000;
    }
    expected *= kept;
  }
  const int seeds = 8;
  for (int s = 0; s < seeds; ++s) {
    const AudioBuffer ir = synthesizeImpulseResponse(p, cfg, frames, 50 + s);
    for (float x : ir.channels[0]) measured += double(x) * x / seeds;
  }
  // ~8 x 8800 Gaussian samples: relative error of the energy well under 1 %.
  EXPECT_NEAR(measured, expected, 0.02 * expected);
  // Nothing before the late part starts (beyond the filters' pre-ringing of a few ms).
  const AudioBuffer ir = synthesizeImpulseResponse(p, cfg, frames, 1);
  double before = 0;
  for (int n = 0; n < 44100 * 0.005; ++n) before += double(ir.channels[0][n]) * ir.channels[0][n];
  EXPECT_LT(before, 1e-4 * expected);
}

// The sinc's power response averaged over sub-sample fractions, P(f), against a direct double-
// precision evaluation (DFT of the kernel taps at 1000 midpoint fractions, at frequencies off the
// constructor's FFT grid): within 1e-5 (the constructor uses 128 fractions and float FFTs).
double directMeanPower(const FractionalDelay& delay, double f, int fractions = 1000) {
  std::vector<double> k(static_cast<std::size_t>(delay.taps()));
  std::vector<std::complex<double>> phasor(k.size());
  for (std::size_t j = 0; j < k.size(); ++j) phasor[j] = std::polar(1.0, -2 * kPi * f * double(j));
  double p = 0;
  for (int m = 0; m < fractions; ++m) {
    delay.kernel((m + 0.5) / fractions, k.data());
    std::complex<double> K = 0;
    for (std::size_t j = 0; j < k.size(); ++j) K += k[j] * phasor[j];
    p += std::norm(K) / fractions;
  }
  return p;
}

TEST(Synthesis, MeanPowerResponseIsTheKernelsPowerAveragedOverFractions) {
  for (int W : {2, 16, 64}) {
    const FractionalDelay delay(W);
    for (int q = 0; q <= 60; ++q) {
      const double f = 0.5 * q / 60.0 * (q % 2 ? 0.9973 : 1.0);  // odd q off any power-of-two grid
      EXPECT_NEAR(delay.meanPowerResponse(f), directMeanPower(delay, f), 1e-5) << "W " << W << ", f " << f;
    }
  }
  // The numbers the documentation quotes (half width 16): flat to 3e-4 below 0.4 cycles per
  // sample, 0.998 at 19 kHz, 0.935 at 20 kHz (44.1 kHz), 1/2 at Nyquist.
  const FractionalDelay delay(16);
  for (double f = 0; f <= 0.4; f += 0.01) EXPECT_NEAR(delay.meanPowerResponse(f), 1.0, 3e-4) << f;
  EXPECT_NEAR(delay.meanPowerResponse(19000.0 / 44100), 0.998, 1e-3);
  EXPECT_NEAR(delay.meanPowerResponse(20000.0 / 44100), 0.935, 1e-3);
  EXPECT_NEAR(delay.meanPowerResponse(0.5), 0.5, 1e-3);
}

// The late noise's shaping filter: even, and its power response |G(f)|^2 (direct cosine sum, on a
// frequency grid finer than and off the constructor's) equals P(f) within kNoiseShapingTolerance,
// and the direct P(f) within that plus 1e-5; sum g^2 equals the mean energy of the kernel over
// fractions within 1e-5.
TEST(Synthesis, NoiseShapingFilterHasTheSincsMeanPowerResponse) {
  for (int W : {2, 16, 64}) {
    const FractionalDelay delay(W);
    const std::vector<double>& g = delay.noiseShaping();
    const int H = delay.noiseShapingHalfWidth();
    ASSERT_EQ(g.size(), static_cast<std::size_t>(2 * H + 1));
    for (int i = 0; i <= H; ++i) EXPECT_EQ(g[H - i], g[H + i]) << i;
    for (int q = 0; q <= 2000; ++q) {
      const double f = 0.5 * q / 2000.0 * 0.99991;
      double G = g[H];
      for (int i = 1; i <= H; ++i) G += 2 * g[H + i] * std::cos(2 * kPi * f * i);
      EXPECT_NEAR(G * G, delay.meanPowerResponse(f), FractionalDelay::kNoiseShapingTolerance)
          << "W " << W << ", f " << f;
      if (q % 40 == 0) {
        EXPECT_NEAR(G * G, directMeanPower(delay, f), FractionalDelay::kNoiseShapingTolerance + 1e-5) << f;
      }
    }
    double g2 = 0, kept = 0;
    for (double v : g) g2 += v * v;
    std::vector<double> k(static_cast<std::size_t>(delay.taps()));
    for (int m = 0; m < 1000; ++m) {
      delay.kernel((m + 0.5) / 1000, k.data());
      for (double v : k) kept += v * v / 1000;
    }
    EXPECT_NEAR(g2, kept, 1e-5) << "W " << W;
  }
}

// The late noise has the spectrum of the arrivals it stands for: a dense train of exact arrivals
// (random delays and signs, flat band energies) and the late field of the same energy per 1 ms bin,
// each rendered with 8 seeds. Energy per frequency region (one FFT of the whole response) against
// its expectation sum(E) * 2 integral of P over the region, within 4 standard deviations
// (chi-square, 2 B T degrees of freedom per render). The top region 20-22.05 kHz is where white
// noise would carry ~40 % too much.
TEST(Synthesis, LateNoiseHasTheSpectrumOfExactArrivals) {
  const int fs = 44100;
  const BandFilterBank bank(fs, 511);
  const FractionalDelay delay(16);
  const std::size_t frames = fs / 4;
  const double t0 = 0.02, t1 = 0.22, e = 1e-6;
  const int arrivals = 20000, seeds = 8;
  LateField late;
  late.startSeconds = t0;
  late.binSeconds = 0.001;
  late.binCount = 200;
  const RealFft fft(fastFftSize(static_cast<int>(frames)));
  const std::array<std::array<double, 2>, 3> regions{{{500.0, 10000.0}, {10000.0, 19000.0}, {20000.0, 22050.0}}};
  std::array<double, 3> exactEnergy{}, lateEnergy{};
  auto measure = [&](const std::vector<float>& y, std::array<double, 3>& acc) {
    std::vector<float> x(static_cast<std::size_t>(fft.size()), 0.0f);
    std::copy(y.begin(), y.end(), x.begin());
    const auto X = fft.forward(x);
    for (std::size_t r = 0; r < regions.size(); ++r)
      for (std::size_t k = 1; k + 1 < X.size(); ++k) {
        const double f = double(k) * fs / fft.size();
        if (f >= regions[r][0] && f < regions[r][1]) acc[r] += 2.0 * std::norm(X[k]) / fft.size() / seeds;
      }
  };
  for (int s = 0; s < seeds; ++s) {
    Rng rng = Rng::keyed(900 + s);
    BandTrains exact(bank, delay, frames);
    late.energy.assign(static_cast<std::size_t>(late.binCount) * LateField::kDirectionBins * kBands, 0.0);
    for (int i = 0; i < arrivals; ++i) {
      Arrival a;
      a.delaySeconds = t0 + (t1 - t0) * rng.uniform();
      a.sign = rng.uniform() < 0.5 ? -1.0f : 1.0f;
      a.energy.fill(static_cast<float>(e));
      exact.addArrival(a);
      const int bin = std::min(late.binCount - 1, static_cast<int>((a.delaySeconds - t0) / late.binSeconds));
      for (int b = 0; b < kBands; ++b) late.at(bin, i % LateField::kDirectionBins, b) += e;
    }
    BandTrains noise(bank, delay, frames);
    noise.addLate(late, -1, 40 + s);
    measure(exact.render(), exactEnergy);
    measure(noise.render(), lateEnergy);
  }
  for (std::size_t r = 0; r < regions.size(); ++r) {
    const double f0 = regions[r][0] / fs, f1 = regions[r][1] / fs;
    double integral = 0;
    const int steps = 400;
    for (int i = 0; i < steps; ++i)
      integral += delay.meanPowerResponse(f0 + (i + 0.5) * (f1 - f0) / steps) * (f1 - f0) / steps;
    // Energy per unit frequency spread over the response's length: sum(E) P(f) / frames per bin.
    const double expected = arrivals * e * 2.0 * integral;
    const double sd = expected * std::sqrt(2.0 / (2.0 * (f1 - f0) * (t1 - t0) * fs * seeds));
    EXPECT_NEAR(exactEnergy[r], expected, 4 * sd) << "exact arrivals, region " << r;
    EXPECT_NEAR(lateEnergy[r], expected, 4 * sd) << "late noise, region " << r;
  }
}

}  // namespace
}  // namespace bv::sim

#include "bv/dataset/encoding.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <set>

#include "bv/core/error.h"
#include "bv/core/rng.h"

namespace bv::dataset {
namespace {

constexpr double kRate = 44100;

// A closed-form linear sweep 20 Hz - 20 kHz over 3 ms with raised-cosine fades (10 % each end),
// evaluated at any time so that a delayed copy is exact for fractional delays too.
double chirpAt(double t, double f1 = 20000) {
  const double T = 0.003, f0 = 20, fade = 0.1 * T;
  if (t < 0 || t > T) return 0;
  double w = 1;
  if (t < fade) w = 0.5 - 0.5 * std::cos(M_PI * t / fade);
  if (t > T - fade) w = 0.5 - 0.5 * std::cos(M_PI * (T - t) / fade);
  return w * std::sin(2 * M_PI * (f0 * t + (f1 - f0) * t * t / (2 * T)));
}

std::vector<float> chirp(double f1 = 20000) {
  std::vector<float> s(static_cast<int>(std::ceil(0.003 * kRate)) + 1);
  for (std::size_t i = 0; i < s.size(); ++i) s[i] = static_cast<float>(chirpAt(i / kRate, f1));
  return s;
}

// The chirp delayed by `delay` samples (echoes: (delay, gain) pairs), n samples.
std::vector<float> recording(int n, const std::vector<std::pair<double, double>>& echoes, double f1 = 20000) {
  std::vector<float> x(n, 0.0f);
  for (int i = 0; i < n; ++i) {
    double v = 0;
    for (const auto& [delay, gain] : echoes) v += gain * chirpAt((i - delay) / kRate, f1);
    x[i] = static_cast<float>(v);
  }
  return x;
}

// |a - b| on a circle of n lags (lag -0.1 is lag n - 0.1).
double circularDistance(double a, double b, int n) {
  const double d = std::fmod(std::abs(a - b), n);
  return std::min(d, n - d);
}

TEST(WindowLength, FollowsMaxDepth) {
  EXPECT_EQ(windowSamplesForDepth(12.0, 44100, 340.0), 3112);  // int(2 * 12 / 340 * 44100)
  EXPECT_EQ(windowSamplesForDepth(30.0, 44100, 340.0), 7782);
  WindowConfig w;
  EXPECT_EQ(w.resolve(30.0, 44100), 3200);
  w.samples = 0;
  EXPECT_EQ(w.resolve(30.0, 44100), 7782);
}

TEST(GccPhat, IntegerDelayPeaksAtTheLag) {
  const int n = 3200;
  const GccPhat gcc(n, chirp());
  for (int k : {0, 1, 37, 500, 3000}) {
    const std::vector<float> g = gcc.compute(recording(n, {{k, 1.0}}));
    const int argmax = static_cast<int>(std::max_element(g.begin(), g.end()) - g.begin());
    EXPECT_EQ(argmax, k);
    EXPECT_GT(g[k], 0.9f) << "a pure delay whitens to (nearly) a unit impulse";
    EXPECT_NEAR(circularDistance(peakLag(g), k, n), 0.0, 0.01) << k;
  }
}

TEST(GccPhat, FractionalDelayPeaksAtTheLag) {
  const int n = 3200;
  // Tolerances on the sub-sample peak: the analytic 20 kHz sweep's fade-out spreads energy past
  // the 22.05 kHz Nyquist frequency, so its sampled delayed copy is not an exact fractional delay
  // (aliasing in the top bins, which PHAT weights like any other): 0.04 samples. Sweeps ending
  // at 16 and 12 kHz stay band-limited: 0.01 samples. (One sample is 7.8 mm of path at 44.1 kHz.)
  for (const auto& [f1, tolerance] : {std::pair{20000.0, 0.04}, std::pair{16000.0, 0.01}, std::pair{12000.0, 0.01}}) {
    const GccPhat gcc(n, chirp(f1));
    for (double d : {100.25, 100.5, 737.8, 1234.33, 2999.9}) {
      const std::vector<float> g = gcc.compute(recording(n, {{d, 1.0}}, f1));
      const int argmax = static_cast<int>(std::max_element(g.begin(), g.end()) - g.begin());
      EXPECT_LE(std::abs(argmax - d), 0.5 + 1e-9) << f1 << " Hz, delay " << d;
      EXPECT_NEAR(circularDistance(peakLag(g), d, n), 0.0, tolerance) << f1 << " Hz, delay " << d;
    }
  }
}

TEST(GccPhat, InvariantToTheRecordingsGain) {
  const int n = 3200;
  const GccPhat gcc(n, chirp());
  std::vector<float> x = recording(n, {{286, 1.0}, {900.4, 0.3}, {1500, -0.1}});
  Rng rng(7);
  for (float& v : x) v += static_cast<float>(0.01 * rng.normal());
  const std::vector<float> ref = gcc.compute(x);
  for (float gain : {1e-4f, 0.37f, 1000.0f}) {
    std::vector<float> scaled = x;
    for (float& v : scaled) v *= gain;
    const std::vector<float> g = gcc.compute(scaled);
    float worst = 0;
    for (int i = 0; i < n; ++i) worst = std::max(worst, std::abs(g[i] - ref[i]));
    EXPECT_LT(worst, 2e-6f) << "gain " << gain;  // float rounding only
  }
  const std::vector<float> silent = gcc.compute(std::vector<float>(n, 0.0f));
  for (float v : silent) ASSERT_EQ(v, 0.0f);
}

TEST(GccPhat, EchoesAppearAtTheirLags) {
  const int n = 3200;
  const GccPhat gcc(n, chirp());
  const std::vector<float> g = gcc.compute(recording(n, {{286, 1.0}, {1200, 0.3}}));
  std::vector<int> order(n);
  for (int i = 0; i < n; ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](int a, int b) { return g[a] > g[b]; });
  EXPECT_EQ(order[0], 286);
  EXPECT_EQ(order[1], 1200);
}

TEST(GccPhat, MatchesEquationOneInDoublePrecision) {
  // Direct evaluation of G = X S* / (|X S*| + eps), g = IDFT(G) / N, with naive DFTs.
  const int n = 48;
  Rng rng(3);
  std::vector<float> s(11), x(n);
  for (float& v : s) v = static_cast<float>(rng.uniform(-1, 1));
  for (float& v : x) v = static_cast<float>(rng.uniform(-1, 1));
  const GccPhat gcc(n, s);
  const std::vector<float> g = gcc.compute(x);
  std::vector<std::complex<double>> G(n);
  double peak = 0;
  for (int k = 0; k < n; ++k) {
    std::complex<double> X = 0, S = 0;
    for (int t = 0; t < n; ++t) X += double(x[t]) * std::polar(1.0, -2 * M_PI * k * t / n);
    for (int t = 0; t < 11; ++t) S += double(s[t]) * std::polar(1.0, -2 * M_PI * k * t / n);
    G[k] = X * std::conj(S);
    peak = std::max(peak, std::abs(G[k]));
  }
  for (auto& v : G) v /= std::abs(v) + GccPhat::kDefaultRelativeEpsilon * peak;
  for (int t = 0; t < n; ++t) {
    std::complex<double> v = 0;
    for (int k = 0; k < n; ++k) v += G[k] * std::polar(1.0, 2 * M_PI * k * t / n);
    EXPECT_NEAR(g[t], v.real() / n, 1e-5) << t;
  }
}

TEST(Spectrogram, MatchesTorchStftFramingAgainstNaiveDft) {
  const int n = 3200;
  const Spectrogram spec(n);
  ASSERT_EQ(spec.bins(), 257);
  ASSERT_EQ(spec.frames(), 201);
  Rng rng(11);
  std::vector<float> x(n);
  for (float& v : x) v = static_cast<float>(rng.uniform(-1, 1));
  std::vector<float> out(static_cast<std::size_t>(spec.bins()) * spec.frames());
  spec.compute(x.data(), out.data());
  // Reference: reflect-pad by 256, frame t = padded[16 t, 16 t + 512), periodic Hann(64) centred
  // at offset 224 of the frame, |DFT|.
  auto padded = [&](int i) {
    int j = i - 256;
    if (j < 0) j = -j;
    if (j >= n) j = 2 * (n - 1) - j;
    return double(x[j]);
  };
  for (int t : {0, 1, 7, 100, 199, 200}) {
    for (int b : {0, 1, 31, 128, 255, 256}) {
      std::complex<double> v = 0;
      for (int m = 0; m < 64; ++m) {
        const double w = 0.5 - 0.5 * std::cos(2 * M_PI * m / 64);
        v += w * padded(16 * t + 224 + m) * std::polar(1.0, -2 * M_PI * b * (224 + m) / 512.0);
      }
      EXPECT_NEAR(out[static_cast<std::size_t>(b) * spec.frames() + t], std::abs(v), 1e-4 * (1 + std::abs(v)))
          << "frame " << t << " bin " << b;
    }
  }
}

sim::AudioBuffer stereo(int frames, int onset) {
  sim::AudioBuffer a;
  a.channels.assign(2, std::vector<float>(frames, 0.0f));
  for (int i = onset; i < frames; ++i) {
    a.channels[0][i] = static_cast<float>(std::sin(0.05 * i) * std::exp(-(i - onset) / 2000.0));
    a.channels[1][i] = 0.5f * a.channels[0][i];
  }
  return a;
}

TEST(Window, CentreStartIsTheOnsetMinusPreroll) {
  const sim::AudioBuffer rec = stereo(20000, 1000);
  EXPECT_NEAR(onsetSample(rec, 0.05), 1000, 3);
  const AudioWindow w = cutWindow(rec, 3200, {}, {}, 0, 0);
  EXPECT_EQ(w.start, onsetSample(rec, 0.05) - 32);
  EXPECT_EQ(w.noiseVariance, 0.0);
  for (int i = 0; i < 3200; ++i) ASSERT_EQ(w.left[i], rec.channels[0][w.start + i]);
  // A recording shorter than the window is zero-padded.
  const AudioWindow s = cutWindow(stereo(2000, 100), 3200, {}, {}, 0, 0);
  EXPECT_EQ(s.start, 0);
  EXPECT_EQ(s.left[2500], 0.0f);
}

TEST(Window, AugmentationIsKeyedAndStaysInRange) {
  const sim::AudioBuffer rec = stereo(20000, 2000);
  const int centre = cutWindow(rec, 3200, {}, {}, 0, 0).start;
  AugmentationConfig aug;
  aug.enabled = true;
  aug.seed = 99;
  int lo = 1 << 30, hi = -1;
  double varianceSum = 0;
  const int count = 1000;
  std::set<int> starts;
  for (int i = 0; i < count; ++i) {
    const AudioWindow w = cutWindow(rec, 3200, {}, aug, 3, static_cast<std::uint64_t>(i));
    lo = std::min(lo, w.start);
    hi = std::max(hi, w.start);
    starts.insert(w.start);
    ASSERT_GE(w.noiseVariance, 0.0);
    ASSERT_LT(w.noiseVariance, 0.1);
    varianceSum += w.noiseVariance;
  }
  EXPECT_GE(lo, centre - 960);  // 30 % of 3200
  EXPECT_LE(hi, centre + 960);
  EXPECT_LT(lo, centre - 900);  // and the whole range is used
  EXPECT_GT(hi, centre + 900);
  EXPECT_GT(starts.size(), 500u);
  // Mean of U[0, 0.1) over 1000 draws: 0.05 +- 3 sigma (sigma = 0.1 / sqrt(12 * 1000) = 0.00091).
  EXPECT_NEAR(varianceSum / count, 0.05, 0.0028);

  // Same (seed, epoch, index): the same window, bit for bit; another epoch: another window.
  const AudioWindow a = cutWindow(rec, 3200, {}, aug, 5, 17);
  const AudioWindow b = cutWindow(rec, 3200, {}, aug, 5, 17);
  const AudioWindow c = cutWindow(rec, 3200, {}, aug, 6, 17);
  EXPECT_EQ(a.start, b.start);
  EXPECT_EQ(a.left, b.left);
  EXPECT_EQ(a.right, b.right);
  EXPECT_NE(a.left, c.left);
}

TEST(Window, AddedNoiseHasTheDrawnVariance) {
  sim::AudioBuffer silent;
  silent.channels.assign(2, std::vector<float>(4000, 0.0f));
  AugmentationConfig aug;
  aug.enabled = true;
  aug.seed = 1;
  for (std::uint64_t i = 0; i < 20; ++i) {
    const AudioWindow w = cutWindow(silent, 3200, {}, aug, 0, i);
    if (w.noiseVariance < 0.005) continue;
    double sum = 0, sq = 0;
    for (const auto* ch : {&w.left, &w.right})
      for (float v : *ch) {
        sum += v;
        sq += double(v) * v;
      }
    const double m = 6400;
    const double var = sq / m - (sum / m) * (sum / m);
    // The sample variance of 6400 normals has relative sd sqrt(2 / 6400) = 1.8 %: 5 sigma.
    EXPECT_NEAR(var / w.noiseVariance, 1.0, 0.09) << i;
    EXPECT_NEAR(sum / m, 0.0, 5 * std::sqrt(w.noiseVariance / m)) << i;
  }
}

TEST(AudioEncoder, ShapesAndChannelOrder) {
  const int n = 3200;
  AudioWindow w;
  w.left = recording(n, {{100, 1.0}});
  w.right = recording(n, {{140, 1.0}});
  const AudioEncoder wave(AudioEncoding::Waveform, n);
  EXPECT_EQ(wave.shape(), (std::vector<int>{2, n}));
  const std::vector<float> wv = wave.encode(w);
  EXPECT_EQ(wv[n + 150], w.right[150]);
  const AudioEncoder gcc(AudioEncoding::GccPhat, n, chirp());
  const std::vector<float> g = gcc.encode(w);
  EXPECT_EQ(std::max_element(g.begin(), g.begin() + n) - g.begin(), 100);
  EXPECT_EQ(std::max_element(g.begin() + n, g.end()) - (g.begin() + n), 140);
  const AudioEncoder spec(AudioEncoding::Spectrogram, n);
  EXPECT_EQ(spec.shape(), (std::vector<int>{2, 257, 201}));
  EXPECT_EQ(spec.encode(w).size(), 2u * 257 * 201);
  EXPECT_EQ(parseAudioEncoding("gcc_phat", "x"), AudioEncoding::GccPhat);
  EXPECT_THROW(parseAudioEncoding("mfcc", "x"), InputError);
}

TEST(GccPhat, LinearCorrelationDoesNotWrapNegativeLags) {
  const int n = 3200;
  const GccPhat circular(n, chirp()), linear(n, chirp(), GccPhat::kDefaultRelativeEpsilon, true);
  EXPECT_TRUE(linear.linear());
  EXPECT_EQ(linear.windowSamples(), n);
  // A delayed chirp peaks at its lag with a unit peak in both forms.
  for (int k : {0, 37, 500, 2500}) {
    const std::vector<float> g = linear.compute(recording(n, {{k, 1.0}}));
    ASSERT_EQ(static_cast<int>(g.size()), n);
    EXPECT_EQ(std::max_element(g.begin(), g.end()) - g.begin(), k);
    EXPECT_GT(g[k], 0.9f) << k;
  }
  // A window that starts 60 samples after the sound began (lag -60): the circular form puts a
  // peak at n - 60, where it reads as an echo from 13 m; the linear one has nothing there.
  const std::vector<float> late = recording(n, {{-60, 1.0}, {800, 0.5}});
  const std::vector<float> c = circular.compute(late), l = linear.compute(late);
  EXPECT_GT(c[n - 60], 0.2f);
  EXPECT_LT(std::abs(l[n - 60]), 0.05f);
  EXPECT_EQ(std::max_element(l.begin() + 100, l.end()) - l.begin(), 800) << "the echo is still where it was";
}

TEST(Window, SnrNoiseFollowsTheRecordingsLevel) {
  // Two recordings 30 dB apart get noise 30 dB apart: the SNR is drawn, not the variance.
  AugmentationConfig aug;
  aug.enabled = true;
  aug.seed = 4;
  aug.startJitterFraction = 0;
  aug.noise = NoiseModel::Snr;
  aug.minSnrDb = 20;
  aug.maxSnrDb = 40;
  const sim::AudioBuffer loud = stereo(20000, 2000);
  sim::AudioBuffer quiet = loud;
  for (auto& ch : quiet.channels)
    for (float& v : ch) v *= static_cast<float>(std::pow(10.0, -30.0 / 20));
  double lo = 1e9, hi = -1e9, sum = 0;
  const int count = 400;
  for (int i = 0; i < count; ++i) {
    const AudioWindow a = cutWindow(loud, 3200, {}, aug, 0, i), b = cutWindow(quiet, 3200, {}, aug, 0, i);
    const AudioWindow clean = cutWindow(loud, 3200, {}, {}, 0, 0);
    double e = 0;
    for (const auto* ch : {&clean.left, &clean.right})
      for (float v : *ch) e += double(v) * v;
    const double snr = 10 * std::log10(e / 6400 / a.noiseVariance);
    lo = std::min(lo, snr), hi = std::max(hi, snr), sum += snr;
    EXPECT_NEAR(10 * std::log10(a.noiseVariance / b.noiseVariance), 30.0, 1e-3) << i;
  }
  EXPECT_GE(lo, 20.0 - 1e-9);
  EXPECT_LE(hi, 40.0 + 1e-9);
  EXPECT_LT(lo, 20.5);
  EXPECT_GT(hi, 39.5);
  // Mean of U[20, 40] dB over 400 draws: 30 +- 3 sigma (sigma = 20 / sqrt(12 * 400) = 0.29 dB).
  EXPECT_NEAR(sum / count, 30.0, 0.87);
}

TEST(Window, KeepDirectSoundNeverStartsAfterTheOnset) {
  const sim::AudioBuffer rec = stereo(20000, 2000);
  const int onset = onsetSample(rec, 0.05);
  AugmentationConfig aug;
  aug.enabled = true;
  aug.seed = 8;
  aug.startJitterFraction = 0.05;  // +-160 samples: more than the 32-sample pre-roll
  aug.keepDirectSound = true;
  int lo = 1 << 30, hi = -1;
  for (int i = 0; i < 500; ++i) {
    const AudioWindow w = cutWindow(rec, 3200, {}, aug, 1, i);
    lo = std::min(lo, w.start), hi = std::max(hi, w.start);
  }
  EXPECT_EQ(hi, onset) << "later draws are held at the onset";
  EXPECT_LE(lo, onset - 32 - 150) << "earlier draws use the whole range";
  aug.keepDirectSound = false;
  int later = 0;
  for (int i = 0; i < 500; ++i) later += cutWindow(rec, 3200, {}, aug, 1, i).start > onset;
  EXPECT_GT(later, 150) << "without the rule a third of the draws cut the direct sound";
}

TEST(AudioEncoder, MuLawCompressesEveryEncodingAndKeepsSignAndZero) {
  EXPECT_EQ(compressValue(0.0f, Compression::MuLaw, 255), 0.0f);
  EXPECT_NEAR(compressValue(1.0f, Compression::MuLaw, 255), 1.0f, 1e-6);
  EXPECT_NEAR(compressValue(-1.0f, Compression::MuLaw, 255), -1.0f, 1e-6);
  // 40 dB below full scale: ln(1 + 2.55) / ln(256) = 0.2284.
  EXPECT_NEAR(compressValue(0.01f, Compression::MuLaw, 255), std::log(3.55) / std::log(256.0), 1e-6);
  EXPECT_EQ(compressValue(0.3f, Compression::None, 255), 0.3f);
  const int n = 3200;
  AudioWindow w;
  w.left = recording(n, {{100, 0.5}, {900, 0.01}});
  w.right = recording(n, {{140, 0.5}});
  EncodingOptions mu;
  mu.compression = Compression::MuLaw;
  for (AudioEncoding e : {AudioEncoding::Waveform, AudioEncoding::GccPhat, AudioEncoding::Spectrogram}) {
    const AudioEncoder plain(e, n, chirp()), compressed(e, n, chirp(), mu);
    const std::vector<float> a = plain.encode(w), b = compressed.encode(w);
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i) ASSERT_EQ(b[i], compressValue(a[i], Compression::MuLaw, 255)) << i;
  }
  EXPECT_EQ(parseCompression("mu_law", "x"), Compression::MuLaw);
  EXPECT_THROW(parseCompression("log", "x"), InputError);
  EXPECT_EQ(parseNoiseModel("snr", "x"), NoiseModel::Snr);
  EXPECT_THROW(parseNoiseModel("white", "x"), InputError);
}

TEST(AudioEncoder, EnvelopeIsTheBinsEnergyInDecibels) {
  const int n = 3200;
  AudioWindow w;
  w.left.assign(n, 0.0f);
  w.right.assign(n, 0.0f);
  for (int i = 0; i < 16; ++i) w.left[160 + i] = 0.1f;  // bin 10: mean square 0.01, -20 dB
  for (int i = 0; i < 8; ++i) w.right[320 + i] = 1.0f;  // bin 20: mean square 0.5, -3.01 dB
  EncodingOptions o;
  o.compression = Compression::MuLaw;  // not applied to the envelope
  const AudioEncoder env(AudioEncoding::Envelope, n, {}, o);
  EXPECT_EQ(env.shape(), (std::vector<int>{2, 200}));
  const std::vector<float> e = env.encode(w);
  EXPECT_NEAR(e[10], (-20.0 + 100) / 100, 1e-5);
  EXPECT_NEAR(e[200 + 20], (10 * std::log10(0.5) + 100) / 100, 1e-5);
  EXPECT_NEAR(e[11], 0.0, 1e-6) << "silence sits at the -100 dB floor";
  EXPECT_EQ(parseAudioEncoding("envelope", "x"), AudioEncoding::Envelope);
}

}  // namespace
}  // namespace bv::dataset

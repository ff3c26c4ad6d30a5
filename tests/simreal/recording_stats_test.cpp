// The sim-vs-real statistics recover what was put into signals with known answers.
#include "bv/simreal/recording_stats.h"

#include <gtest/gtest.h>

#include <cmath>

#include "bv/core/rng.h"
#include "bv/dataset/encoding.h"
#include "bv/sim/signal.h"

namespace bv::simreal {
namespace {

using namespace bv::dataset;

sim::AudioBuffer silence(int frames) {
  sim::AudioBuffer a;
  a.sampleRate = 44100;
  a.channels.assign(2, std::vector<float>(frames, 0.0f));
  return a;
}

TEST(RecordingStats, KnownOnsetAndDirectToEchoRatio) {
  sim::AudioBuffer a = silence(20000);
  // A unit click at 700 (the direct sound) and one of amplitude 0.1 at 700 + 10 ms (an echo).
  for (auto& ch : a.channels) {
    ch[700] = 1.0f;
    ch[700 + 441] = 0.1f;
  }
  const RecordingStats s = analyseRecording(a);
  EXPECT_EQ(s.onsetSample, 700);
  EXPECT_NEAR(s.onsetMs, 700 / 44.1, 1e-9);
  EXPECT_NEAR(s.directToEchoDb, 20.0, 1e-6);  // energy ratio 1 / 0.01
  EXPECT_NEAR(s.peakDbfs, 0.0, 1e-9);
}

TEST(RecordingStats, KnownExponentialDecayInTheEnvelope) {
  sim::AudioBuffer a = silence(20000);
  Rng rng = Rng::keyed(1, 2);
  const double tau = 0.010;  // amplitude time constant: energy falls 8.686 x 5 ms / 10 ms = 4.34 dB per 5 ms bin
  for (int n = 0; n < 4000; ++n) {
    const double env = std::exp(-n / 44100.0 / tau);
    a.channels[0][300 + n] = static_cast<float>(env * rng.normal() * 0.3);
    a.channels[1][300 + n] = static_cast<float>(env * rng.normal() * 0.3);
  }
  a.channels[0][300] = 1.0f;  // a clear onset
  const RecordingStats s = analyseRecording(a);
  ASSERT_EQ(s.envelopeDb.size(), 12u);
  // Fitted slope over bins 1..8 (bin 0 holds the onset click).
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (int k = 1; k <= 8; ++k) sx += k, sy += s.envelopeDb[k], sxx += k * k, sxy += k * s.envelopeDb[k];
  const double slope = (8 * sxy - sx * sy) / (8 * sxx - sx * sx);
  EXPECT_NEAR(slope, -10 * std::log10(std::exp(1.0)) * 2 * 0.005 / tau, 0.3);
}

TEST(RecordingStats, KnownInterauralTimeAndLevelDifference) {
  sim::AudioBuffer a = silence(20000);
  Rng rng = Rng::keyed(3, 4);
  const int delay = 20;  // samples: 0.4535 ms, the right ear later
  for (int n = 0; n < 3000; ++n) {
    const float v = static_cast<float>(rng.normal() * 0.2);
    a.channels[0][500 + n] = v;
    a.channels[1][500 + delay + n] = 0.5f * v;  // 6.02 dB quieter
  }
  const RecordingStats s = analyseRecording(a);
  EXPECT_NEAR(s.itdMs, delay / 44.1, 1e-9);
  EXPECT_NEAR(s.ildDb, 20 * std::log10(2.0), 0.2);  // the window edges cut 20 samples of 882
  EXPECT_GT(s.interauralCorrelation, 0.95);
  // Independent ears do not correlate.
  sim::AudioBuffer b = silence(20000);
  for (int n = 0; n < 3000; ++n)
    b.channels[0][500 + n] = static_cast<float>(rng.normal()),
                        b.channels[1][500 + n] = static_cast<float>(rng.normal());
  EXPECT_LT(analyseRecording(b).interauralCorrelation, 0.2);
}

TEST(RecordingStats, KnownNoiseLevelAndWhiteSpectrum) {
  sim::AudioBuffer a = silence(20000);
  Rng rng = Rng::keyed(5, 6);
  for (auto& ch : a.channels)
    for (float& v : ch) v = static_cast<float>(0.01 * rng.normal());
  // A direct sound of RMS 0.5 for 3 ms from sample 500: the noise floor is 0.01 / 0.5, -33.98 dB.
  // The pre-onset window, 456 samples a channel, estimates the noise's power within 4.34 x
  // sqrt(2 / 912) = 0.2 dB (one sd); the direct window within 4.34 x sqrt(2 / 264) = 0.38 dB.
  const double directRms = 0.5;
  for (auto& ch : a.channels)
    for (int n = 500; n < 500 + 132; ++n) ch[n] = static_cast<float>(directRms * rng.normal());
  const RecordingStats s = analyseRecording(a);
  ASSERT_NEAR(s.onsetSample, 500, 3);
  EXPECT_NEAR(s.noiseFloorDb, 20 * std::log10(0.01 / directRms), 1.3);
  // Twice the noise before the chirp: 6.02 dB more, whatever the rest of the recording holds.
  sim::AudioBuffer louder = a;
  for (auto& ch : louder.channels)
    for (int n = 0; n < 500; ++n) ch[n] *= 2.0f;
  for (auto& ch : louder.channels)
    for (int n = 10000; n < 20000; ++n) ch[n] *= 10.0f;
  ASSERT_EQ(analyseRecording(louder).onsetSample, s.onsetSample);
  EXPECT_NEAR(analyseRecording(louder).noiseFloorDb - s.noiseFloorDb, 20 * std::log10(2.0), 1e-6);
  // A recording that starts at its chirp has no noise floor to measure.
  sim::AudioBuffer early = silence(20000);
  for (auto& ch : early.channels)
    for (int n = 50; n < 182; ++n) ch[n] = static_cast<float>(directRms * rng.normal());
  EXPECT_TRUE(std::isnan(analyseRecording(early).noiseFloorDb));
  // White noise: each octave's share is its bandwidth over the whole band's (Nyquist). The band
  // energy of 5000 noise samples per ear is a chi-square sum over about width x 5000 / 44100 x 2
  // independent components, so its spread in dB is 4.34 / sqrt(that): judged within 4 of those.
  for (int b = 1; b < scenes::kNumBands - 1; ++b) {
    const double width = scenes::kBandCentresHz[b] * (std::sqrt(2.0) - 1 / std::sqrt(2.0));
    const double lowest = scenes::kBandCentresHz[0] / std::sqrt(2.0);
    const double sigmaDb = 10 * std::log10(std::exp(1.0)) / std::sqrt(width * 5000.0 / 44100.0 * 2);
    EXPECT_NEAR(s.noiseBandDb[b], 10 * std::log10(width / (22050.0 - lowest)), 4 * sigmaDb) << "band " << b;
  }
}

TEST(RecordingStats, KnownGccPeak) {
  const std::vector<float> chirp = sim::makeSourceSignal(sim::SourceSignalConfig{}, 44100);
  std::vector<float> x(3200, 0.0f);
  const int delay = 411;  // 2 m of range at 343 m/s there and back is 514 samples; any delay will do
  for (std::size_t i = 0; i < chirp.size(); ++i) x[delay + i] += chirp[i], x[delay + 300 + i] += 0.3f * chirp[i];
  const GccPhat gcc(3200, chirp);
  const std::vector<int> peaks = strongestPeaks(gcc.compute(x), 2, 20);
  ASSERT_EQ(peaks.size(), 2u);
  EXPECT_EQ(peaks[0], delay);
  EXPECT_EQ(peaks[1], delay + 300);
}

}  // namespace
}  // namespace bv::simreal

#include "bv/simreal/recording_stats.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "bv/core/check.h"
#include "bv/dataset/encoding.h"
#include "bv/sim/fft.h"

namespace bv::simreal {

using namespace dataset;  // the readers, depth and encodings this module works on

namespace {

double energy(const std::vector<float>& x, std::size_t begin, std::size_t end) {
  double e = 0;
  for (std::size_t i = std::min(begin, x.size()); i < std::min(end, x.size()); ++i) e += double(x[i]) * x[i];
  return e;
}

double db(double energyValue) {
  return energyValue > 0 ? 10.0 * std::log10(energyValue) : -std::numeric_limits<double>::infinity();
}

std::vector<float> slice(const std::vector<float>& x, std::size_t begin, std::size_t end) {
  begin = std::min(begin, x.size());
  end = std::min(std::max(begin, end), x.size());
  return std::vector<float>(x.begin() + static_cast<std::ptrdiff_t>(begin),
                            x.begin() + static_cast<std::ptrdiff_t>(end));
}

// Per-band energy of a segment (octave bands of kBandCentresHz), from one zero-padded FFT.
OctaveArray bandEnergies(const std::vector<float>& segment, int sampleRate) {
  OctaveArray e{};
  if (segment.empty()) return e;
  int n = 64;
  while (n < static_cast<int>(segment.size())) n *= 2;
  sim::RealFft fft(n);
  std::vector<float> padded(n, 0.0f);
  std::copy(segment.begin(), segment.end(), padded.begin());
  const auto spectrum = fft.forward(padded);
  const double binHz = static_cast<double>(sampleRate) / n;
  for (std::size_t k = 1; k < spectrum.size(); ++k) {
    const double f = k * binHz;
    const double p = std::norm(spectrum[k]);
    for (int b = 0; b < scenes::kNumBands; ++b) {
      const double lo = scenes::kBandCentresHz[b] / std::sqrt(2.0), hi = scenes::kBandCentresHz[b] * std::sqrt(2.0);
      if (f >= lo && f < hi) {
        e[b] += p;
        break;
      }
    }
  }
  return e;
}

OctaveArray shares(const OctaveArray& e) {
  const double total = std::accumulate(e.begin(), e.end(), 0.0);
  OctaveArray out{};
  for (int b = 0; b < scenes::kNumBands; ++b)
    out[b] = total > 0 ? db(e[b] / total) : -std::numeric_limits<double>::infinity();
  return out;
}

OctaveArray stereoShares(const sim::AudioBuffer& a, std::size_t begin, std::size_t end) {
  OctaveArray sum{};
  for (const auto& ch : a.channels) {
    const OctaveArray e = bandEnergies(slice(ch, begin, end), a.sampleRate);
    for (int b = 0; b < scenes::kNumBands; ++b) sum[b] += e[b];
  }
  return shares(sum);
}

}  // namespace

OctaveArray octaveBandShares(const std::vector<float>& segment, int sampleRate) {
  return shares(bandEnergies(segment, sampleRate));
}

RecordingStats analyseRecording(const sim::AudioBuffer& a, const RecordingAnalysisConfig& c) {
  BV_CHECK_EQ(a.channelCount(), 2);
  RecordingStats s;
  const double rate = a.sampleRate;
  const std::size_t frames = a.frameCount();
  auto samples = [&](double ms) { return static_cast<std::size_t>(std::llround(ms * 1e-3 * rate)); };
  double peak = 0;
  for (const auto& ch : a.channels)
    for (float v : ch) peak = std::max(peak, static_cast<double>(std::abs(v)));
  s.peakDbfs = 20.0 * std::log10(peak > 0 ? peak : 1e-300);
  s.onsetSample = onsetSample(a, c.onsetThreshold);
  s.onsetMs = s.onsetSample * 1e3 / rate;
  const std::size_t onset = static_cast<std::size_t>(s.onsetSample);
  const std::size_t directEnd = onset + samples(c.directMs), earlyEnd = onset + samples(c.earlyMs);
  const auto both = [&](std::size_t b, std::size_t e) {
    return energy(a.channels[0], b, e) + energy(a.channels[1], b, e);
  };
  s.directDb = db(both(onset, directEnd));
  s.echoDb = db(both(directEnd, earlyEnd));
  s.directToEchoDb = s.directDb - s.echoDb;

  const std::size_t bin = std::max<std::size_t>(1, samples(c.envelopeBinMs));
  const std::size_t bins = static_cast<std::size_t>(std::llround(c.envelopeMs / c.envelopeBinMs));
  std::vector<double> env(bins);
  for (std::size_t k = 0; k < bins; ++k) env[k] = both(onset + k * bin, onset + (k + 1) * bin);
  const double loudest = env.empty() ? 0 : *std::max_element(env.begin(), env.end());
  for (double e : env) s.envelopeDb.push_back(loudest > 0 ? db(e / loudest) : -std::numeric_limits<double>::infinity());

  const std::size_t noiseStart = static_cast<std::size_t>(std::llround(frames * (1.0 - c.noiseFraction)));
  s.earlyBandDb = stereoShares(a, onset, earlyEnd);
  s.tailBandDb = stereoShares(a, earlyEnd, std::max(earlyEnd, noiseStart));
  s.noiseBandDb = stereoShares(a, noiseStart, frames);
  const std::size_t guard = samples(c.noiseGuardMs);
  const std::size_t noiseEnd = onset > guard ? onset - guard : 0;
  const std::size_t directFrames = std::min(directEnd, frames) - std::min(onset, frames);
  const double directEnergy = both(onset, directEnd);
  if (noiseEnd < std::max<std::size_t>(1, samples(c.minNoiseMs)) || directFrames == 0)
    s.noiseFloorDb = std::numeric_limits<double>::quiet_NaN();
  else
    s.noiseFloorDb =
        db(both(0, noiseEnd) / static_cast<double>(noiseEnd)) - db(directEnergy / static_cast<double>(directFrames));

  const std::vector<float> l = slice(a.channels[0], onset, earlyEnd), r = slice(a.channels[1], onset, earlyEnd);
  const double el = energy(l, 0, l.size()), er = energy(r, 0, r.size());
  s.ildDb = db(el) - db(er);
  const int maxLag = static_cast<int>(samples(c.maxItdMs));
  double best = -2;
  int bestLag = 0;
  if (el > 0 && er > 0) {
    const double norm = std::sqrt(el * er);
    for (int k = -maxLag; k <= maxLag; ++k) {
      double sum = 0;
      for (int n = 0; n < static_cast<int>(l.size()); ++n) {
        const int m = n + k;
        if (m >= 0 && m < static_cast<int>(r.size())) sum += double(l[n]) * r[m];
      }
      if (sum / norm > best) best = sum / norm, bestLag = k;
    }
  }
  s.interauralCorrelation = best > -2 ? best : 0;
  s.itdMs = bestLag * 1e3 / rate;
  return s;
}

std::vector<int> strongestPeaks(const std::vector<float>& x, int count, int minSeparation) {
  std::vector<int> candidates;
  for (int i = 0; i < static_cast<int>(x.size()); ++i) {
    const float v = std::abs(x[i]);
    const bool left = i == 0 || v >= std::abs(x[i - 1]);
    const bool right = i + 1 == static_cast<int>(x.size()) || v > std::abs(x[i + 1]);
    if (left && right && v > 0) candidates.push_back(i);
  }
  std::stable_sort(candidates.begin(), candidates.end(), [&](int a, int b) { return std::abs(x[a]) > std::abs(x[b]); });
  std::vector<int> out;
  for (int c : candidates) {
    if (static_cast<int>(out.size()) >= count) break;
    bool far = true;
    for (int o : out) far &= std::abs(o - c) >= minSeparation;
    if (far) out.push_back(c);
  }
  return out;
}

}  // namespace bv::simreal

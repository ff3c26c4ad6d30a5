// Band-limited resampling and onset detection of impulse responses (hrir_set.h).
#include <algorithm>
#include <cmath>
#include <vector>

#include "bv/core/check.h"
#include "bv/core/math.h"
#include "bv/hrtf/hrir_set.h"

namespace bv::hrtf {

namespace {

constexpr int kSincZeroCrossings = 32;  // one side
constexpr double kKaiserBeta = 8.6;     // about -90 dB side lobes

// The window tabulated over |t| in [0, 1] and interpolated linearly: the error (about 1e-7 of
// the peak) is below float resolution, and it saves a Bessel series per filter tap.
double kaiser(double t) {
  constexpr int kTable = 8192;
  static const std::vector<double> table = [] {
    std::vector<double> v(kTable + 2);
    for (int i = 0; i <= kTable + 1; ++i) v[i] = kaiserWindow(std::min(1.0, double(i) / kTable), kKaiserBeta);
    return v;
  }();
  const double x = std::abs(t) * kTable;
  if (x >= kTable) return 0.0;
  const int i = static_cast<int>(x);
  const double f = x - i;
  return table[i] + f * (table[i + 1] - table[i]);
}

double sinc(double x) {
  if (std::abs(x) < 1e-12) return 1.0;
  const double px = kPi * x;
  return std::sin(px) / px;
}

}  // namespace

void resampleImpulseResponse(const float* in, int inCount, double inputRateHz, double outputRateHz,
                             double delayInputSamples, float* out, int outCount) {
  BV_CHECK_GT(inputRateHz, 0.0);
  BV_CHECK_GT(outputRateHz, 0.0);
  const double step = inputRateHz / outputRateHz;                   // input samples per output sample
  const double cutoff = std::min(1.0, outputRateHz / inputRateHz);  // of the input Nyquist
  const double halfWidth = kSincZeroCrossings / cutoff;             // input samples
  // Keeping the frequency response: each output sample stands for `step` input samples.
  const double gain = step * cutoff;
  // With one input sample per output sample every output uses the same taps: compute them once.
  const bool sameGrid = step == 1.0;
  const double frac0 = -delayInputSamples - std::floor(-delayInputSamples);
  std::vector<double> taps;
  if (sameGrid && frac0 > 1e-9 && frac0 < 1.0 - 1e-9) {
    for (int j = -kSincZeroCrossings; j <= kSincZeroCrossings; ++j) {
      const double x = frac0 - j;  // t - k for k = floor(t) + j
      taps.push_back(sinc(x) * kaiser(x / halfWidth));
    }
  }
  for (int m = 0; m < outCount; ++m) {
    const double t = m * step - delayInputSamples;
    if (!taps.empty()) {
      // The taps that fall inside the input, in the same order as the full sum (the others add nothing).
      const long base = static_cast<long>(std::floor(t));
      const long jlo = std::max<long>(-kSincZeroCrossings, -base);
      const long jhi = std::min<long>(kSincZeroCrossings, inCount - 1 - base);
      double acc = 0.0;
      for (long j = jlo; j <= jhi; ++j) acc += in[base + j] * taps[j + kSincZeroCrossings];
      out[m] = static_cast<float>(acc * gain);
      continue;
    }
    const double nearest = std::round(t);
    if (std::abs(t - nearest) < 1e-9 && cutoff == 1.0) {
      // On the input grid the sinc is a unit impulse: copy exactly.
      const long k = static_cast<long>(nearest);
      out[m] = (k >= 0 && k < inCount) ? static_cast<float>(in[k] * gain) : 0.0f;
      continue;
    }
    const long lo = std::max<long>(0, static_cast<long>(std::ceil(t - halfWidth)));
    const long hi = std::min<long>(inCount - 1, static_cast<long>(std::floor(t + halfWidth)));
    double acc = 0.0;
    for (long k = lo; k <= hi; ++k) {
      const double x = t - double(k);
      acc += in[k] * sinc(cutoff * x) * kaiser(x / halfWidth);
    }
    out[m] = static_cast<float>(acc * gain);
  }
}

double onsetSamples(const float* h, int count, double fractionOfPeak) {
  double peak = 0.0;
  for (int n = 0; n < count; ++n) peak = std::max(peak, double(std::abs(h[n])));
  if (peak == 0.0) return 0.0;
  const double threshold = fractionOfPeak * peak;
  for (int n = 0; n < count; ++n) {
    const double a = std::abs(h[n]);
    if (a >= threshold) {
      if (n == 0) return 0.0;
      const double b = std::abs(h[n - 1]);
      return (n - 1) + (threshold - b) / (a - b);
    }
  }
  return 0.0;
}

}  // namespace bv::hrtf

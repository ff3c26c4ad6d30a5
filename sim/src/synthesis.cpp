#include "bv/sim/synthesis.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <map>
#include <memory>
#include <mutex>
#include <utility>

#include "bv/core/check.h"
#include "bv/core/error.h"
#include "bv/core/rng.h"
#include "bv/sim/fft.h"

namespace bv::sim {
namespace {

constexpr int kBands = scenes::kNumBands;
constexpr std::uint64_t kLateStream = 0x6c61746500000002ull;

// Raised-cosine low-pass on a log2-frequency axis, one octave wide, centred at fc.
double lowPass(double f, double fc) {
  if (f <= 0) return 1.0;
  const double x = std::log2(f / fc);
  if (x <= -0.5) return 1.0;
  if (x >= 0.5) return 0.0;
  return 0.5 * (1.0 + std::cos(kPi * (x + 0.5)));
}

double crossover(int k) {
  return std::sqrt(scenes::kBandCentresHz[k] * scenes::kBandCentresHz[k + 1]);
}

}  // namespace

BandFilterBank::BandFilterBank(int sampleRate, int length) : sampleRate_(sampleRate), length_(length) {
  BV_CHECK_GT(sampleRate, 0);
  BV_CHECK(length > 0 && length % 2 == 1);
  // Sample the zero-phase targets densely, back to time, window to `length` taps. The targets sum
  // to 1 at every frequency and all bands share one window, so the taps sum to a unit impulse.
  int n = 1;
  while (n < 8 * length) n *= 2;
  const RealFft fft(n);
  const int half = latency();
  std::vector<std::complex<float>> spectrum(static_cast<std::size_t>(fft.bins()));
  std::vector<float> impulse(static_cast<std::size_t>(n));
  bands_.assign(kBands, std::vector<float>(static_cast<std::size_t>(length), 0.0f));
  constexpr double kBeta = 6.0;
  std::vector<double> window(static_cast<std::size_t>(length));
  for (int i = -half; i <= half; ++i) window[i + half] = kaiserWindow(static_cast<double>(i) / (half + 1), kBeta);
  for (int b = 0; b < kBands; ++b) {
    for (int k = 0; k < fft.bins(); ++k)
      spectrum[k] = static_cast<float>(targetResponse(b, static_cast<double>(k) * sampleRate / n));
    fft.inverse(spectrum.data(), impulse.data());
    for (int i = -half; i <= half; ++i)
      bands_[b][i + half] = static_cast<float>(window[i + half] * impulse[(i + n) % n] / n);
  }
}

double BandFilterBank::targetResponse(int b, double f) const {
  const double below = b == 0 ? 0.0 : lowPass(f, crossover(b - 1));
  const double upTo = b == kBands - 1 ? 1.0 : lowPass(f, crossover(b));
  return upTo - below;
}

constexpr int kMaxHalfWidth = 256;  // as validate() allows
constexpr int kMaxTaps = 2 * kMaxHalfWidth + 1;

// Window table resolution (entries per tap); linear interpolation error < 1e-7.
constexpr int kTableStep = 1024;

namespace {

// One design per key for the whole process. The cache is never destroyed (not even at exit), so
// the references it hands out stay valid for as long as anything can hold them.
template <class Design, class Key>
struct DesignCache {
  std::mutex mutex;
  std::map<Key, std::unique_ptr<const Design>> designs;
  static DesignCache& instance() {
    static DesignCache* cache = new DesignCache;
    return *cache;
  }
};

template <class Design, class Key, class Make>
const Design& sharedDesign(const Key& key, Make make) {
  DesignCache<Design, Key>& cache = DesignCache<Design, Key>::instance();
  const std::lock_guard<std::mutex> lock(cache.mutex);
  std::unique_ptr<const Design>& d = cache.designs[key];
  if (!d) d = std::make_unique<const Design>(make());
  return *d;
}

}  // namespace

const BandFilterBank& BandFilterBank::shared(int sampleRate, int length) {
  return sharedDesign<BandFilterBank>(std::pair<int, int>(sampleRate, length),
                                      [&] { return BandFilterBank(sampleRate, length); });
}

const FractionalDelay& FractionalDelay::shared(int halfWidth) {
  return sharedDesign<FractionalDelay>(halfWidth, [&] { return FractionalDelay(halfWidth); });
}

FractionalDelay::FractionalDelay(int halfWidth) : halfWidth_(halfWidth) {
  BV_CHECK(halfWidth > 0 && halfWidth <= kMaxHalfWidth);
  constexpr double kBeta = 8.0;  // sidelobes near -80 dB
  window_.resize(static_cast<std::size_t>((halfWidth + 1) * kTableStep + 2));
  for (std::size_t i = 0; i < window_.size(); ++i)
    window_[i] = kaiserWindow(std::min(1.0, static_cast<double>(i) / kTableStep / (halfWidth + 1)), kBeta);

  // Mean power response on an n-point grid (n >> 4 halfWidth + 1, so the cosine series of the
  // autocorrelation is sampled without aliasing, and sqrt(P)'s impulse response, which decays
  // exponentially over a few halfWidths, is not aliased either).
  const int T = taps();
  int n = 1;
  while (n < 64 * T) n *= 2;
  const RealFft fft(n);
  const std::size_t bins = static_cast<std::size_t>(fft.bins());
  constexpr int kFractions = 128;
  std::vector<double> power(bins, 0.0), k(static_cast<std::size_t>(T));
  std::vector<float> buffer(static_cast<std::size_t>(n), 0.0f);
  std::vector<std::complex<float>> spectrum(bins);
  for (int m = 0; m < kFractions; ++m) {
    kernel((m + 0.5) / kFractions, k.data());
    for (int j = 0; j < T; ++j)
      buffer[static_cast<std::size_t>(j)] = static_cast<float>(k[static_cast<std::size_t>(j)]);
    fft.forward(buffer.data(), spectrum.data());
    for (std::size_t q = 0; q < bins; ++q) power[q] += std::norm(std::complex<double>(spectrum[q])) / kFractions;
  }
  // Autocorrelation (lags 0 .. 2 halfWidth) and the zero-phase sqrt(P) taps, both by inverse FFT.
  for (std::size_t q = 0; q < bins; ++q) spectrum[q] = static_cast<float>(power[q]);
  fft.inverse(spectrum.data(), buffer.data());
  correlation_.resize(static_cast<std::size_t>(2 * halfWidth + 1));
  for (std::size_t l = 0; l < correlation_.size(); ++l) correlation_[l] = static_cast<double>(buffer[l]) / n;
  for (std::size_t q = 0; q < bins; ++q) spectrum[q] = static_cast<float>(std::sqrt(std::max(0.0, power[q])));
  fft.inverse(spectrum.data(), buffer.data());
  std::vector<double> g(static_cast<std::size_t>(n / 2));  // g[i] = g[-i]
  for (std::size_t i = 0; i < g.size(); ++i) g[i] = static_cast<double>(buffer[i]) / n;
  // The shortest truncation within tolerance on the grid: |G_h|^2 is a cosine series of degree
  // 2h << n, so the grid resolves it. Doubling, then bisection (every accepted h was checked).
  std::vector<std::complex<float>> truncated(bins);
  auto fits = [&](int h) {
    std::fill(buffer.begin(), buffer.end(), 0.0f);
    buffer[0] = static_cast<float>(g[0]);
    for (int i = 1; i <= h; ++i)
      buffer[static_cast<std::size_t>(i)] = buffer[static_cast<std::size_t>(n - i)] =
          static_cast<float>(g[static_cast<std::size_t>(i)]);
    fft.forward(buffer.data(), truncated.data());
    for (std::size_t q = 0; q < bins; ++q)
      if (!(std::abs(std::norm(std::complex<double>(truncated[q])) - power[q]) <= 0.5 * kNoiseShapingTolerance))
        return false;
    return true;
  };
  int hi = 1;
  while (!fits(hi)) {
    hi *= 2;
    BV_CHECK_LT(hi, n / 4);
  }
  int lo = hi / 2;  // fails (or 0)
  while (hi - lo > 1) {
    const int mid = (lo + hi) / 2;
    (fits(mid) ? hi : lo) = mid;
  }
  shaping_.resize(static_cast<std::size_t>(2 * hi + 1));
  for (int i = -hi; i <= hi; ++i) shaping_[static_cast<std::size_t>(i + hi)] = g[static_cast<std::size_t>(std::abs(i))];
}

double FractionalDelay::meanPowerResponse(double f) const {
  double p = correlation_[0];
  for (std::size_t l = 1; l < correlation_.size(); ++l)
    p += 2.0 * correlation_[l] * std::cos(2.0 * kPi * f * static_cast<double>(l));
  return p;
}

void FractionalDelay::kernel(double fraction, double* out) const {
  BV_CHECK(fraction >= 0.0 && fraction < 1.0);
  const double s = std::sin(kPi * fraction);
  const double limit = static_cast<double>(halfWidth_);
  for (int j = 0; j <= 2 * halfWidth_; ++j) {
    const int m = j - halfWidth_;
    const double x = static_cast<double>(m) - fraction;  // exactly n - position
    if (x < -limit) {
      out[j] = 0.0;
      continue;
    }
    const double sinc = std::abs(x) < 1e-12 ? 1.0 : ((m & 1) ? s : -s) / (kPi * x);
    const double u = std::abs(x) * kTableStep;
    const auto k = static_cast<std::size_t>(u);
    out[j] = sinc * (window_[k] + (u - k) * (window_[k + 1] - window_[k]));
  }
}

void FractionalDelay::add(float* out, std::size_t size, double position, float amplitude) const {
  const double base = std::floor(position);
  std::array<double, kMaxTaps> k;
  kernel(position - base, k.data());
  const double first = base - halfWidth_;
  const long lo = static_cast<long>(std::max(0.0, first));
  const long hi = static_cast<long>(std::min(first + 2 * halfWidth_, static_cast<double>(size) - 1.0));
  const long j0 = static_cast<long>(first);
  for (long i = lo; i <= hi; ++i) out[i] += static_cast<float>(amplitude * k[static_cast<std::size_t>(i - j0)]);
}

BandTrains::BandTrains(const BandFilterBank& bank, const FractionalDelay& delay, std::size_t frames)
    : bank_(&bank), delay_(&delay), frames_(frames) {
  lead_ = static_cast<std::size_t>(bank.latency() + delay.halfWidth() + 1);
  const std::size_t tail = static_cast<std::size_t>(bank.latency() + delay.halfWidth() + 1);
  trains_.assign(kBands, std::vector<float>(lead_ + frames_ + tail, 0.0f));
}

void BandTrains::addArrival(const Arrival& a) {
  const double position = a.delaySeconds * bank_->sampleRate() + static_cast<double>(lead_);
  const double base = std::floor(position);
  const int taps = delay_->taps();
  std::array<double, kMaxTaps> k;
  delay_->kernel(position - base, k.data());
  // Taps at [first, first + taps), clipped to the train.
  const long first = static_cast<long>(base) - delay_->halfWidth();
  const long size = static_cast<long>(trains_[0].size());
  const long j0 = std::max(0L, -first), j1 = std::min(static_cast<long>(taps), size - first);
  for (int b = 0; b < kBands; ++b) {
    if (!(a.energy[b] > 0)) continue;
    const double amplitude = a.sign * std::sqrt(a.energy[b]);
    float* t = trains_[b].data();
    for (long j = j0; j < j1; ++j) t[first + j] += static_cast<float>(amplitude * k[static_cast<std::size_t>(j)]);
  }
}

void BandTrains::addLate(const LateField& late, int directionBin, std::uint64_t seed) {
  BV_CHECK(directionBin >= -1 && directionBin < LateField::kDirectionBins);
  const double fs = bank_->sampleRate();
  const std::vector<double>& g = delay_->noiseShaping();
  const int H = delay_->noiseShapingHalfWidth();
  std::vector<double> y;
  for (int bin = 0; bin < late.binCount; ++bin) {
    const double t0 = late.startSeconds + bin * late.binSeconds, t1 = t0 + late.binSeconds;
    const auto n0 = static_cast<std::int64_t>(std::ceil(t0 * fs));
    const auto n1 = std::min(static_cast<std::int64_t>(std::ceil(t1 * fs)), static_cast<std::int64_t>(frames_));
    if (n1 <= n0) continue;
    // One noise sequence shared by all bands (a dense train of arrivals, each with the bin's band
    // energies): the bands then sum flat, as for the early arrivals.
    std::array<double, kBands> sigma{};
    bool any = false;
    for (int b = 0; b < kBands; ++b) {
      double energy = 0;
      for (int d = 0; d < LateField::kDirectionBins; ++d)
        if (directionBin < 0 || d == directionBin) energy += late.at(bin, d, b);
      // Per-sample variance such that the bin's white noise has the field's expected energy (the
      // shaping then keeps sum g^2 of it, as the sinc keeps of each arrival's energy). sigma_b is
      // constant over the bin, so scaling after the shaping filter is scaling before it.
      sigma[b] = energy > 0 ? std::sqrt(energy / static_cast<double>(n1 - n0)) : 0.0;
      any = any || energy > 0;
    }
    if (!any) continue;
    // White noise on the bin's samples through the shaping filter: y[m] at sample n0 - H + m.
    Rng rng = Rng::keyed(seed, kLateStream, directionBin + 1, bin);
    const std::size_t count = static_cast<std::size_t>(n1 - n0);
    y.assign(count + static_cast<std::size_t>(2 * H), 0.0);
    for (std::size_t i = 0; i < count; ++i) {
      const double z = rng.normal();
      double* out = y.data() + i;
      for (std::size_t j = 0; j < g.size(); ++j) out[j] += z * g[j];
    }
    // Clipped to the train (the lead and tail leave room for H samples unless the field starts
    // before time 0 or the shaping is wider than the sinc and band filter together).
    const long first = static_cast<long>(n0) - H + static_cast<long>(lead_);
    const long size = static_cast<long>(trains_[0].size());
    const long m0 = std::max(0L, -first), m1 = std::min(static_cast<long>(y.size()), size - first);
    for (int b = 0; b < kBands; ++b) {
      if (!(sigma[b] > 0)) continue;
      float* t = trains_[b].data() + (first + m0);
      for (long m = m0; m < m1; ++m) t[m - m0] += static_cast<float>(sigma[b] * y[static_cast<std::size_t>(m)]);
    }
  }
}

std::vector<float> BandTrains::render() const {
  const std::size_t trainLength = trains_[0].size();
  const std::size_t L = static_cast<std::size_t>(bank_->length());
  const int n = fastFftSize(static_cast<int>(trainLength + L - 1));
  const RealFft fft(n);
  std::vector<std::complex<float>> sum(static_cast<std::size_t>(fft.bins()), 0.0f), x(sum.size()), h(sum.size());
  std::vector<float> buffer(static_cast<std::size_t>(n));
  for (int b = 0; b < kBands; ++b) {
    const std::vector<float>& t = trains_[b];
    if (std::all_of(t.begin(), t.end(), [](float v) { return v == 0.0f; })) continue;
    std::fill(buffer.begin(), buffer.end(), 0.0f);
    std::copy(t.begin(), t.end(), buffer.begin());
    fft.forward(buffer.data(), x.data());
    std::fill(buffer.begin(), buffer.end(), 0.0f);
    std::copy(bank_->band(b).begin(), bank_->band(b).end(), buffer.begin());
    fft.forward(buffer.data(), h.data());
    for (std::size_t k = 0; k < sum.size(); ++k) sum[k] += x[k] * h[k];
  }
  fft.inverse(sum.data(), buffer.data());
  std::vector<float> out(frames_);
  const std::size_t offset = lead_ + static_cast<std::size_t>(bank_->latency());
  const float scale = 1.0f / static_cast<float>(n);
  for (std::size_t i = 0; i < frames_; ++i) out[i] = buffer[i + offset] * scale;
  return out;
}

void validate(const SynthesisConfig& c) {
  if (c.sampleRate < 8000 || c.sampleRate > 384000)
    throw InputError("invalid synthesis setting", {"", "sample_rate_hz", "8000 ... 384000"});
  // 65535 taps are 1.5 s at 44.1 kHz, hundreds of periods of the lowest octave (125 Hz): longer
  // banks only cost memory (about 330 bytes a tap) and time.
  if (c.filterLength < 65 || c.filterLength > 65535 || c.filterLength % 2 == 0)
    throw InputError("is " + std::to_string(c.filterLength) + ", out of range",
                     {"", "filter_length", "an odd number, 65 ... 65535"});
  if (c.sincHalfWidth < 2 || c.sincHalfWidth > 256)
    throw InputError("invalid synthesis setting", {"", "sinc_half_width", "2 ... 256"});
}

AudioBuffer synthesizeImpulseResponse(const Propagation& propagation, const SynthesisConfig& config, std::size_t frames,
                                      std::uint64_t seed) {
  validate(config);
  const BandFilterBank& bank = BandFilterBank::shared(config.sampleRate, config.filterLength);
  const FractionalDelay& delay = FractionalDelay::shared(config.sincHalfWidth);
  BandTrains trains(bank, delay, frames);
  for (const Arrival& a : propagation.arrivals) trains.addArrival(a);
  if (config.latePart) trains.addLate(propagation.late, -1, seed);
  AudioBuffer ir;
  ir.sampleRate = config.sampleRate;
  ir.channels.push_back(trains.render());
  return ir;
}

}  // namespace bv::sim

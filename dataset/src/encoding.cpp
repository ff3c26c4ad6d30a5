#include "bv/dataset/encoding.h"

#include <algorithm>
#include <cmath>

#include "bv/core/check.h"
#include "bv/core/error.h"
#include "bv/core/rng.h"

namespace bv::dataset {
namespace {

// Stream id of the window augmentation in bv::Rng::keyed(seed, id, epoch, index) ("window").
constexpr std::uint64_t kWindowStream = 0x77696e646f77ull;

}  // namespace

int windowSamplesForDepth(double maxDepthM, int sampleRate, double speedOfSoundMps) {
  BV_CHECK_GT(maxDepthM, 0.0);
  BV_CHECK_GT(sampleRate, 0);
  BV_CHECK_GT(speedOfSoundMps, 0.0);
  return static_cast<int>(2.0 * maxDepthM / speedOfSoundMps * sampleRate);
}

int WindowConfig::resolve(double maxDepthM, int sampleRate) const {
  BV_CHECK_GE(samples, 0);
  const int n = samples > 0 ? samples : windowSamplesForDepth(maxDepthM, sampleRate, speedOfSoundMps);
  BV_CHECK_GT(n, 0);
  return n;
}

int onsetSample(const sim::AudioBuffer& recording, double threshold) {
  float peak = 0;
  for (const auto& ch : recording.channels)
    for (float v : ch) peak = std::max(peak, std::abs(v));
  if (peak <= 0) return 0;
  const float level = static_cast<float>(threshold) * peak;
  std::size_t onset = recording.frameCount();
  for (const auto& ch : recording.channels)
    for (std::size_t i = 0; i < ch.size() && i < onset; ++i)
      if (std::abs(ch[i]) >= level) {
        onset = i;
        break;
      }
  return static_cast<int>(onset);
}

AudioWindow cutWindow(const sim::AudioBuffer& recording, int windowSamples, const WindowConfig& window,
                      const AugmentationConfig& aug, std::uint64_t epoch, std::uint64_t sampleIndex) {
  BV_CHECK_EQ(recording.channelCount(), 2);
  BV_CHECK_GT(windowSamples, 0);
  const long frames = static_cast<long>(recording.frameCount());
  const long centre =
      std::max(0L, static_cast<long>(onsetSample(recording, window.onsetThreshold)) - window.prerollSamples);
  AudioWindow out;
  long start = centre;
  Rng rng(0);
  double noiseDraw = 0;  // uniform in [0, 1): the variance's or the SNR's position in its range
  if (aug.enabled) {
    BV_CHECK(aug.startJitterFraction >= 0 && aug.maxNoiseVariance >= 0 && aug.minSnrDb <= aug.maxSnrDb);
    rng = Rng::keyed(aug.seed, kWindowStream, epoch, sampleIndex);
    const long jitter = std::lround(aug.startJitterFraction * windowSamples);
    start = centre - jitter + static_cast<long>(rng.below(static_cast<std::uint32_t>(2 * jitter + 1)));
    noiseDraw = rng.uniform();
    if (aug.keepDirectSound) start = std::min(start, centre + window.prerollSamples);  // <= the onset
  }
  start = std::clamp(start, 0L, std::max(0L, frames - windowSamples));
  out.start = static_cast<int>(start);
  out.left.assign(windowSamples, 0.0f);
  out.right.assign(windowSamples, 0.0f);
  const long n = std::min<long>(windowSamples, frames - start);
  std::copy_n(recording.channels[0].begin() + start, n, out.left.begin());
  std::copy_n(recording.channels[1].begin() + start, n, out.right.begin());
  if (aug.enabled) {
    if (aug.noise == NoiseModel::FullScaleVariance) {
      out.noiseVariance = noiseDraw * aug.maxNoiseVariance;
    } else {
      double energy = 0;
      for (float v : out.left) energy += static_cast<double>(v) * v;
      for (float v : out.right) energy += static_cast<double>(v) * v;
      const double meanSquare = energy / (2.0 * windowSamples);
      const double snrDb = aug.minSnrDb + noiseDraw * (aug.maxSnrDb - aug.minSnrDb);
      out.noiseVariance = meanSquare * std::pow(10.0, -snrDb / 10.0);
    }
  }
  if (out.noiseVariance > 0) {
    const double sd = std::sqrt(out.noiseVariance);
    for (float& v : out.left) v += static_cast<float>(sd * rng.normal());
    for (float& v : out.right) v += static_cast<float>(sd * rng.normal());
  }
  return out;
}

GccPhat::GccPhat(int windowSamples, const std::vector<float>& chirp, double relativeEpsilon, bool linear)
    : windowSamples_(windowSamples),
      fft_(linear ? 2 * windowSamples : windowSamples),
      relativeEpsilon_(relativeEpsilon) {
  BV_CHECK_MSG(!chirp.empty() && static_cast<int>(chirp.size()) <= windowSamples,
               "the chirp (" + std::to_string(chirp.size()) + " samples) must fit in the window (" +
                   std::to_string(windowSamples) + ")");
  BV_CHECK(relativeEpsilon >= 0);
  std::vector<float> padded(fft_.size(), 0.0f);
  std::copy(chirp.begin(), chirp.end(), padded.begin());
  chirpConj_ = fft_.forward(padded);
  for (auto& c : chirpConj_) c = std::conj(c);
}

void GccPhat::compute(const float* x, float* out) const {
  thread_local std::vector<std::complex<float>> spectrum;
  thread_local std::vector<float> padded, lags;
  spectrum.resize(fft_.bins());
  const bool pad = linear();
  if (pad) {
    padded.assign(fft_.size(), 0.0f);
    std::copy_n(x, windowSamples_, padded.begin());
    lags.resize(fft_.size());
  }
  fft_.forward(pad ? padded.data() : x, spectrum.data());
  float peak = 0;
  for (int k = 0; k < fft_.bins(); ++k) {
    spectrum[k] *= chirpConj_[k];
    peak = std::max(peak, std::abs(spectrum[k]));
  }
  const float eps = static_cast<float>(relativeEpsilon_ * peak + 1e-30);
  for (auto& c : spectrum) c /= std::abs(c) + eps;
  fft_.inverse(spectrum.data(), pad ? lags.data() : out);
  const float scale = 1.0f / static_cast<float>(fft_.size());
  const float* from = pad ? lags.data() : out;
  for (int i = 0; i < windowSamples_; ++i) out[i] = from[i] * scale;
}

std::vector<float> GccPhat::compute(const std::vector<float>& x) const {
  BV_CHECK_EQ(static_cast<int>(x.size()), windowSamples());
  std::vector<float> out(windowSamples());
  compute(x.data(), out.data());
  return out;
}

namespace {

// The trigonometric interpolant of a periodic sequence (what the inverse DFT implies between the
// samples) at time t: sum_m g[m] D(t - m), D the periodic sinc (Dirichlet kernel) of length n.
double trigInterpolate(const std::vector<float>& g, double t) {
  const int n = static_cast<int>(g.size());
  const double nearest = std::round(t);
  if (std::abs(t - nearest) < 1e-12) return g[((static_cast<long>(nearest) % n) + n) % n];
  double sum = 0;
  for (int m = 0; m < n; ++m) {
    const double x = t - m;
    const double numerator = std::sin(M_PI * x);
    const double kernel =
        n % 2 == 0 ? numerator / (n * std::tan(M_PI * x / n)) : numerator / (n * std::sin(M_PI * x / n));
    sum += g[m] * kernel;
  }
  return sum;
}

}  // namespace

double peakLag(const std::vector<float>& correlation) {
  BV_CHECK(!correlation.empty());
  const int n = static_cast<int>(correlation.size());
  const int k = static_cast<int>(std::max_element(correlation.begin(), correlation.end()) - correlation.begin());
  if (n < 3) return k;
  // Golden-section search for the maximum of the interpolant between the neighbours of the
  // largest sample (the peak of a band-limited correlation lies within half a sample of it).
  const double phi = 0.5 * (std::sqrt(5.0) - 1.0);
  double a = k - 1.0, b = k + 1.0;
  double c = b - phi * (b - a), d = a + phi * (b - a);
  double fc = trigInterpolate(correlation, c), fd = trigInterpolate(correlation, d);
  while (b - a > 1e-6) {
    if (fc > fd) {
      b = d;
      d = c;
      fd = fc;
      c = b - phi * (b - a);
      fc = trigInterpolate(correlation, c);
    } else {
      a = c;
      c = d;
      fc = fd;
      d = a + phi * (b - a);
      fd = trigInterpolate(correlation, d);
    }
  }
  return std::fmod(0.5 * (a + b) + n, static_cast<double>(n));
}

Spectrogram::Spectrogram(int windowSamples, const SpectrogramConfig& config)
    : windowSamples_(windowSamples), config_(config), fft_(config.nFft) {
  BV_CHECK_GT(config.hop, 0);
  BV_CHECK(config.windowLength > 0 && config.windowLength <= config.nFft);
  // Reflect padding by n_fft / 2 needs more samples than that (torch.stft's own condition).
  BV_CHECK_GT(windowSamples, config.nFft / 2);
  window_.assign(config.nFft, 0.0f);
  const int offset = (config.nFft - config.windowLength) / 2;
  for (int n = 0; n < config.windowLength; ++n)
    window_[offset + n] = static_cast<float>(0.5 - 0.5 * std::cos(2.0 * M_PI * n / config.windowLength));
}

void Spectrogram::compute(const float* x, float* out) const {
  const int nFft = config_.nFft;
  const int half = nFft / 2;
  const int offset = (nFft - config_.windowLength) / 2;
  const int n = windowSamples_;
  thread_local std::vector<float> frame;
  thread_local std::vector<std::complex<float>> spectrum;
  frame.assign(nFft, 0.0f);
  spectrum.resize(fft_.bins());
  const int frameCount = frames();
  for (int t = 0; t < frameCount; ++t) {
    for (int m = offset; m < offset + config_.windowLength; ++m) {
      int i = t * config_.hop + m - half;
      if (i < 0) i = -i;
      if (i >= n) i = 2 * (n - 1) - i;
      frame[m] = x[i] * window_[m];
    }
    fft_.forward(frame.data(), spectrum.data());
    for (int b = 0; b < fft_.bins(); ++b) out[static_cast<std::size_t>(b) * frameCount + t] = std::abs(spectrum[b]);
  }
}

AudioEncoding parseAudioEncoding(const std::string& name, const std::string& source) {
  if (name == "waveform") return AudioEncoding::Waveform;
  if (name == "spectrogram") return AudioEncoding::Spectrogram;
  if (name == "gcc_phat") return AudioEncoding::GccPhat;
  if (name == "envelope") return AudioEncoding::Envelope;
  throw InputError("unknown audio encoding '" + name + "'",
                   {source, "encoding", "waveform, spectrogram, gcc_phat or envelope"});
}

NoiseModel parseNoiseModel(const std::string& name, const std::string& source) {
  if (name == "full_scale_variance") return NoiseModel::FullScaleVariance;
  if (name == "snr") return NoiseModel::Snr;
  throw InputError("unknown noise model '" + name + "'", {source, "noise", "full_scale_variance or snr"});
}

const char* noiseModelName(NoiseModel model) {
  return model == NoiseModel::FullScaleVariance ? "full_scale_variance" : "snr";
}

Compression parseCompression(const std::string& name, const std::string& source) {
  if (name == "none") return Compression::None;
  if (name == "mu_law") return Compression::MuLaw;
  throw InputError("unknown compression '" + name + "'", {source, "compression", "none or mu_law"});
}

const char* compressionName(Compression compression) {
  return compression == Compression::None ? "none" : "mu_law";
}

float compressValue(float x, Compression compression, double mu) {
  if (compression == Compression::None) return x;
  const double y = std::log1p(mu * std::abs(static_cast<double>(x))) / std::log1p(mu);
  return static_cast<float>(x < 0 ? -y : y);
}

const char* audioEncodingName(AudioEncoding encoding) {
  switch (encoding) {
    case AudioEncoding::Waveform:
      return "waveform";
    case AudioEncoding::Spectrogram:
      return "spectrogram";
    case AudioEncoding::GccPhat:
      return "gcc_phat";
    case AudioEncoding::Envelope:
      return "envelope";
  }
  return "?";
}

AudioEncoder::AudioEncoder(AudioEncoding encoding, int windowSamples, const std::vector<float>& chirp,
                           const EncodingOptions& options)
    : encoding_(encoding), windowSamples_(windowSamples), options_(options) {
  BV_CHECK_GT(windowSamples, 0);
  BV_CHECK(options.mu > 0);
  if (encoding == AudioEncoding::Envelope)
    BV_CHECK_MSG(options.envelopeBin >= 1 && options.envelopeBin <= windowSamples,
                 "the envelope bin (" + std::to_string(options.envelopeBin) + " samples) must fit in the window");
  if (encoding == AudioEncoding::GccPhat)
    gcc_.emplace(windowSamples, chirp, GccPhat::kDefaultRelativeEpsilon, options.gccLinear);
  if (encoding == AudioEncoding::Spectrogram) spectrogram_.emplace(windowSamples, options.spectrogram);
}

std::vector<int> AudioEncoder::shape() const {
  if (spectrogram_) return {2, spectrogram_->bins(), spectrogram_->frames()};
  if (encoding_ == AudioEncoding::Envelope) return {2, windowSamples_ / options_.envelopeBin};
  return {2, windowSamples_};
}

std::size_t AudioEncoder::size() const {
  std::size_t n = 1;
  for (int d : shape()) n *= static_cast<std::size_t>(d);
  return n;
}

void AudioEncoder::encode(const AudioWindow& window, float* out) const {
  BV_CHECK_EQ(static_cast<int>(window.left.size()), windowSamples_);
  BV_CHECK_EQ(static_cast<int>(window.right.size()), windowSamples_);
  const std::size_t perEar = size() / 2;
  switch (encoding_) {
    case AudioEncoding::Waveform:
      std::copy(window.left.begin(), window.left.end(), out);
      std::copy(window.right.begin(), window.right.end(), out + perEar);
      break;
    case AudioEncoding::GccPhat:
      gcc_->compute(window.left.data(), out);
      gcc_->compute(window.right.data(), out + perEar);
      break;
    case AudioEncoding::Spectrogram:
      spectrogram_->compute(window.left.data(), out);
      spectrogram_->compute(window.right.data(), out + perEar);
      break;
    case AudioEncoding::Envelope: {
      const int bin = options_.envelopeBin;
      for (int ear = 0; ear < 2; ++ear) {
        const float* x = ear == 0 ? window.left.data() : window.right.data();
        for (std::size_t b = 0; b < perEar; ++b) {
          double e = 0;
          for (int k = 0; k < bin; ++k) e += static_cast<double>(x[b * bin + k]) * x[b * bin + k];
          const double db = std::max(-100.0, 10.0 * std::log10(e / bin + 1e-10));
          out[ear * perEar + b] = static_cast<float>((db + 100.0) / 100.0);
        }
      }
      return;  // already logarithmic: no compression
    }
  }
  if (options_.compression != Compression::None)
    for (std::size_t i = 0; i < 2 * perEar; ++i) out[i] = compressValue(out[i], options_.compression, options_.mu);
}

std::vector<float> AudioEncoder::encode(const AudioWindow& window) const {
  std::vector<float> out(size());
  encode(window, out.data());
  return out;
}

}  // namespace bv::dataset

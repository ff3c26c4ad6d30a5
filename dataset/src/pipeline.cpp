#include "bv/dataset/pipeline.h"

#include <nlohmann/json.hpp>

#include <cmath>

#include "bv/core/check.h"
#include "bv/core/config.h"
#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/sim/defaults.h"
#include "bv/sim/signal.h"
#include "bv/sim/simulator.h"

namespace bv::dataset {

namespace {

// Real data carry no chirp: the shipped calibration's is the best estimate of the real rig's.
std::vector<float> realChirp(int sampleRate) {
  const sim::SimulationConfig shipped = sim::SimulationConfig::fromConfig(
      ConfigNode::parseString(sim::shippedCalibratedConfig(), sim::kShippedCalibratedConfigName));
  return sim::makeSourceSignal(shipped.recording.source, sampleRate);
}

}  // namespace

std::vector<float> datasetChirp(const std::string& root, int sampleRate) {
  const std::string manifest = root + "/dataset.json";
  if (!fileExists(manifest)) return realChirp(sampleRate);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(readFile(manifest));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(std::string("not valid JSON: ") + e.what(), {manifest});
  }
  if (!j.is_object() || !j.contains("config")) return realChirp(sampleRate);
  const ConfigNode config = ConfigNode::parseString(j["config"].dump(), manifest + " (config)");
  const sim::SimulationConfig sim = sim::SimulationConfig::fromConfig(config);
  const int rate = sim.acoustics.synthesis.sampleRate;
  if (rate != sampleRate)
    throw InputError("the dataset was made at " + std::to_string(rate) + " Hz, the reader expects " +
                         std::to_string(sampleRate) + " Hz",
                     {manifest, "config.synthesis.sample_rate"});
  return sim::makeSourceSignal(sim.recording.source, rate);
}

std::vector<float> directSoundTemplate(const std::vector<const sim::AudioBuffer*>& recordings,
                                       const WindowConfig& window, int length, int lead, const std::string& source) {
  BV_CHECK(length > 0 && lead >= 0);
  std::vector<double> sum(static_cast<std::size_t>(length), 0.0);
  std::size_t used = 0;
  for (const sim::AudioBuffer* audio : recordings)
    for (const auto& channel : audio->channels) {
      sim::AudioBuffer one;
      one.channels = {channel};
      const long onset = onsetSample(one, window.onsetThreshold);
      std::vector<double> piece(static_cast<std::size_t>(length), 0.0);
      double energy = 0;
      for (int i = 0; i < length; ++i) {
        const long t = onset - lead + i;
        if (t >= 0 && t < static_cast<long>(channel.size())) piece[i] = channel[static_cast<std::size_t>(t)];
        energy += piece[i] * piece[i];
      }
      if (!(energy > 0) || !std::isfinite(energy)) continue;
      const double scale = 1.0 / std::sqrt(energy);
      for (int i = 0; i < length; ++i) sum[i] += piece[i] * scale;
      ++used;
    }
  if (used == 0) throw InputError("no recording with sound to estimate the direct sound from", {source});
  std::vector<float> out(static_cast<std::size_t>(length));
  for (int i = 0; i < length; ++i) out[i] = static_cast<float>(sum[i] / static_cast<double>(used));
  return out;
}

std::vector<float> directSoundTemplate(const DatasetReader& reader, const WindowConfig& window, int length, int lead,
                                       std::size_t maxRecordings) {
  BV_CHECK(maxRecordings > 0);
  const std::size_t n = reader.size();
  const std::size_t count = std::min(n, maxRecordings);
  std::vector<sim::AudioBuffer> audio;
  audio.reserve(count);
  for (std::size_t k = 0; k < count; ++k) audio.push_back(reader.readRaw(k * n / count).audio);  // evenly spaced
  std::vector<const sim::AudioBuffer*> pointers;
  for (const auto& a : audio) pointers.push_back(&a);
  return directSoundTemplate(pointers, window, length, lead, reader.root());
}

PipelineConfig PipelineConfig::fromConfig(const ConfigNode& node, const PipelineConfig& base) {
  PipelineConfig c = base;
  if (node.has("encoding")) {
    try {
      c.encoding = parseAudioEncoding(node.require<std::string>("encoding"), node.file());
    } catch (const InputError& e) {
      node.fail("encoding", e.message(), e.context().expected);  // at this node's path in the file
    }
  }
  c.window.samples = node.get("window_samples", c.window.samples);
  c.window.speedOfSoundMps = node.get("speed_of_sound_m_s", c.window.speedOfSoundMps);
  c.window.prerollSamples = node.get("preroll_samples", c.window.prerollSamples);
  c.window.onsetThreshold = node.get("onset_threshold", c.window.onsetThreshold);
  c.augmentation.enabled = node.get("augment", c.augmentation.enabled);
  c.augmentation.startJitterFraction = node.get("start_jitter_fraction", c.augmentation.startJitterFraction);
  c.augmentation.maxNoiseVariance = node.get("max_noise_variance", c.augmentation.maxNoiseVariance);
  c.augmentation.seed = node.get("seed", c.augmentation.seed);
  c.augmentation.keepDirectSound = node.get("keep_direct_sound", c.augmentation.keepDirectSound);
  if (node.has("noise")) {
    try {
      c.augmentation.noise = parseNoiseModel(node.require<std::string>("noise"), node.file());
    } catch (const InputError& e) {
      node.fail("noise", e.message(), e.context().expected);
    }
  }
  if (node.has("snr_db")) {
    const std::vector<double> r = node.require<std::vector<double>>("snr_db");
    if (r.size() != 2 || !(r[0] >= -20 && r[0] <= r[1] && r[1] <= 120))
      node.fail("snr_db", "must be [min, max] dB with -20 <= min <= max <= 120", "e.g. [20, 40]");
    c.augmentation.minSnrDb = r[0];
    c.augmentation.maxSnrDb = r[1];
  }
  c.encodingOptions.gccLinear = node.get("gcc_linear", c.encodingOptions.gccLinear);
  if (node.has("gcc_reference")) {
    const std::string v = node.require<std::string>("gcc_reference");
    if (v == "source")
      c.gccReference = GccReference::Source;
    else if (v == "direct_sound")
      c.gccReference = GccReference::DirectSound;
    else
      node.fail("gcc_reference", "unknown reference '" + v + "'", "source or direct_sound");
  }
  if (node.has("compression")) {
    try {
      c.encodingOptions.compression = parseCompression(node.require<std::string>("compression"), node.file());
    } catch (const InputError& e) {
      node.fail("compression", e.message(), e.context().expected);
    }
  }
  c.encodingOptions.mu = node.get("mu", c.encodingOptions.mu);
  c.encodingOptions.envelopeBin = node.get("envelope_bin", c.encodingOptions.envelopeBin);
  if (c.encodingOptions.envelopeBin < 1 || c.encodingOptions.envelopeBin > 4096)
    node.fail("envelope_bin", "out of range", "samples per bin in [1, 4096]");
  if (!(c.encodingOptions.mu > 0 && c.encodingOptions.mu <= 1e6)) node.fail("mu", "out of range", "(0, 1e6]");
  if (c.window.samples < 0) node.fail("window_samples", "must not be negative", "samples > 0, or 0 for max_depth's");
  // Air from -50 to 60 C (sim's range) carries sound at 300-370 m/s; 200-400 leaves room for a user's own.
  if (!(c.window.speedOfSoundMps >= 200 && c.window.speedOfSoundMps <= 400))
    node.fail("speed_of_sound_m_s", "is " + std::to_string(c.window.speedOfSoundMps) + " m/s, out of range",
              "200 ... 400 m/s");
  if (c.window.prerollSamples < 0) node.fail("preroll_samples", "must not be negative", "samples >= 0");
  if (!(c.window.onsetThreshold > 0 && c.window.onsetThreshold <= 1))
    node.fail("onset_threshold", "out of range", "a fraction of the peak in (0, 1]");
  if (!(c.augmentation.startJitterFraction >= 0 && c.augmentation.startJitterFraction <= 1))
    node.fail("start_jitter_fraction", "out of range", "a fraction of the window in [0, 1]");
  if (!(c.augmentation.maxNoiseVariance >= 0 && c.augmentation.maxNoiseVariance <= 1))
    node.fail("max_noise_variance", "out of range", "a variance in full-scale units in [0, 1]");
  return c;
}

SamplePipeline::SamplePipeline(const DatasetReader& reader, const PipelineConfig& config,
                               const std::vector<float>& chirp)
    : reader_(reader),
      config_(config),
      encoder_(config.encoding, config.window.resolve(reader.maxDepthM(), reader.sampleRate()), chirp,
               config.encodingOptions) {}

TrainingItem SamplePipeline::get(std::size_t index, std::uint64_t epoch) const {
  Sample sample = reader_.read(index);
  const AudioWindow window =
      cutWindow(sample.audio, encoder_.windowSamples(), config_.window, config_.augmentation, epoch, index);
  TrainingItem item;
  item.audioShape = encoder_.shape();
  item.audio = encoder_.encode(window);
  item.depth = std::move(sample.depthNormalised);
  item.mask.assign(sample.depth.valid.begin(), sample.depth.valid.end());
  item.depthMetres = std::move(sample.depth.metres);
  item.grayscale = std::move(sample.grayscale.pixels);
  item.targetWidth = sample.depth.width;
  item.targetHeight = sample.depth.height;
  item.windowStart = window.start;
  item.noiseVariance = window.noiseVariance;
  item.info = std::move(sample.info);
  return item;
}

}  // namespace bv::dataset

// TrainConfig: reading, checking and writing the training configuration (training.h).
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>

#include "bv/core/error.h"
#include "bv/model/training.h"

namespace bv::model {

using Json = nlohmann::json;

TrainConfig TrainConfig::recipeDefaults(const std::string& name, const std::string& source) {
  TrainConfig c;
  c.recipe = name;
  if (name == "paper") return c;  // the struct's own defaults are the paper's
  if (name != "echoes") throw InputError("unknown recipe '" + name + "'", {source, "recipe", "echoes or paper"});
  dataset::AugmentationConfig& a = c.pipeline.augmentation;
  a.startJitterFraction = 0.015;  // +-48 samples of 3200: +-1.1 ms, +-0.19 m of range
  a.keepDirectSound = true;
  a.noise = dataset::NoiseModel::Snr;
  a.minSnrDb = 20.0;
  a.maxSnrDb = 40.0;
  c.pipeline.encodingOptions.gccLinear = true;
  c.pipeline.encodingOptions.compression = dataset::Compression::MuLaw;
  c.lr = c.lrD = 5e-4;
  c.lrSchedule = LrSchedule::Cosine;
  // The seed table's best input on this recipe, for every seed (docs/results/seed-table-small).
  c.model.input = dataset::AudioEncoding::Spectrogram;
  return c;
}

double learningRateFactor(const TrainConfig& config, std::int64_t step) {
  if (config.lrSchedule == LrSchedule::Constant || config.lrDecaySteps <= 0) return 1.0;
  const double t = std::clamp(static_cast<double>(step) / static_cast<double>(config.lrDecaySteps), 0.0, 1.0);
  return config.lrMinFraction + (1.0 - config.lrMinFraction) * 0.5 * (1.0 + std::cos(M_PI * t));
}

namespace {

// The network: the recipe's, then the "model" object, "input" and "arch".
void readModelKeys(const ConfigNode& node, TrainConfig& c) {
  c.model = ModelSpec::fromConfig(node.child("model"), c.model);
  c.modelSet = node.has("model");
  c.inputSet = node.has("input");
  c.archSet = node.has("arch");
  if (node.has("input")) {
    try {
      c.model.input = parseInputName(node.require<std::string>("input"), node.file());
    } catch (const ConfigError&) {
      throw;
    } catch (const InputError& e) {
      node.fail("input", e.message(), e.context().expected);
    }
  }
  if (node.has("arch")) {
    try {
      c.model.arch = parseArch(node.require<std::string>("arch"), node.file());
    } catch (const InputError& e) {
      node.fail("arch", e.message(), e.context().expected);
    }
  }
}

void readPipeline(const ConfigNode& node, TrainConfig& c) {
  const ConfigNode pipeline = node.child("pipeline");
  if (pipeline.has("encoding")) pipeline.fail("encoding", "set by the top-level \"input\"", "no encoding key here");
  if (pipeline.has("augment")) pipeline.fail("augment", "set by the top-level \"augment\"", "no augment key here");
  if (pipeline.has("seed")) pipeline.fail("seed", "set by the top-level \"seed\"", "no seed key here");
  c.pipeline = dataset::PipelineConfig::fromConfig(pipeline, c.pipeline);
}

void readLoopKeys(const ConfigNode& node, TrainConfig& c) {
  c.gan = node.get("gan", c.gan);
  c.lambdaGan = node.get("lambda_gan", c.lambdaGan);
  c.grayWeight = node.get("gray_weight", c.grayWeight);
  c.lr = node.get("lr", c.lr);
  c.lrD = node.get("lr_d", c.lrD);
  c.beta1 = node.get("beta1", c.beta1);
  c.beta2 = node.get("beta2", c.beta2);
  c.weightDecay = node.get("weight_decay", c.weightDecay);
  if (node.has("lr_schedule")) {
    const std::string v = node.require<std::string>("lr_schedule");
    if (v == "constant")
      c.lrSchedule = LrSchedule::Constant;
    else if (v == "cosine")
      c.lrSchedule = LrSchedule::Cosine;
    else
      node.fail("lr_schedule", "unknown schedule '" + v + "'", "constant or cosine");
  }
  c.lrMinFraction = node.get("lr_min_fraction", c.lrMinFraction);
  c.lrDecaySteps = node.get("lr_decay_steps", c.lrDecaySteps);
  c.batchSize = node.get("batch_size", c.batchSize);
  c.epochs = node.get("epochs", c.epochs);
  c.maxSteps = node.get("max_steps", c.maxSteps);
  c.patience = node.get("patience", c.patience);
  c.minDelta = node.get("min_delta", c.minDelta);
  c.seed = node.get("seed", c.seed);
  c.threads = node.get("threads", c.threads);
  c.workers = node.get("workers", c.workers);
  c.prefetch = node.get("prefetch", c.prefetch);
  c.augment = node.get("augment", c.augment);
  c.swapEars = node.get("swap_ears", c.swapEars);
  c.checkpointEverySteps = node.get("checkpoint_every_steps", c.checkpointEverySteps);
  c.logEverySteps = node.get("log_every_steps", c.logEverySteps);
  c.valPictures = node.get("val_pictures", c.valPictures);
  c.valBatches = node.get("val_batches", c.valBatches);
  c.valEverySteps = node.get("val_every_steps", c.valEverySteps);
  c.fraction = node.get("fraction", c.fraction);
  c.freezeEncoder = node.get("freeze_encoder", c.freezeEncoder);
  c.maxDepthM = node.get("max_depth_m", c.maxDepthM);
}

void checkRanges(const ConfigNode& node, const TrainConfig& c) {
  auto positive = [&](const char* key, double v) {
    if (!(v > 0)) node.fail(key, "must be positive", "a number > 0");
  };
  auto nonNegative = [&](const char* key, double v) {
    if (!(v >= 0)) node.fail(key, "must not be negative", "a number >= 0");
  };
  // Practical ranges: an Adam step above 1, a loss weight above 1e4 or a depth past 1 km trains
  // nothing a user meant.
  auto within = [&](const char* key, double v, double lo, double hi, const char* expected) {
    if (!(v >= lo && v <= hi)) node.fail(key, "is " + std::to_string(v) + ", out of range", expected);
  };
  positive("lr", c.lr);
  positive("lr_d", c.lrD);
  within("lr", c.lr, 0, 1, "(0, 1]");
  within("lr_d", c.lrD, 0, 1, "(0, 1]");
  within("weight_decay", c.weightDecay, 0, 1, "0 ... 1");
  within("lambda_gan", c.lambdaGan, 0, 1e4, "0 ... 1e4");
  within("gray_weight", c.grayWeight, 0, 1e4, "0 ... 1e4");
  within("min_delta", c.minDelta, 0, 1, "0 ... 1 (of the normalised L1)");
  within("max_depth_m", c.maxDepthM, 0, 1000, "0 (the dataset's) ... 1000 m");
  if (!(c.beta1 >= 0 && c.beta1 < 1)) node.fail("beta1", "out of range", "[0, 1)");
  if (!(c.beta2 >= 0 && c.beta2 < 1)) node.fail("beta2", "out of range", "[0, 1)");
  nonNegative("weight_decay", c.weightDecay);
  nonNegative("lambda_gan", c.lambdaGan);
  nonNegative("gray_weight", c.grayWeight);
  if (c.batchSize < 2) node.fail("batch_size", "must be at least 2 (BatchNorm needs two samples)", "an integer >= 2");
  if (c.epochs < 1) node.fail("epochs", "must be at least 1", "an integer >= 1");
  nonNegative("max_steps", static_cast<double>(c.maxSteps));
  nonNegative("patience", c.patience);
  nonNegative("min_delta", c.minDelta);
  nonNegative("threads", c.threads);
  if (c.workers < 1) node.fail("workers", "must be at least 1", "an integer >= 1");
  if (c.prefetch < 1) node.fail("prefetch", "must be at least 1", "an integer >= 1");
  nonNegative("checkpoint_every_steps", c.checkpointEverySteps);
  if (c.logEverySteps < 1) node.fail("log_every_steps", "must be at least 1", "an integer >= 1");
  nonNegative("val_pictures", c.valPictures);
  nonNegative("val_batches", c.valBatches);
  nonNegative("val_every_steps", c.valEverySteps);
  if (!(c.lrMinFraction > 0 && c.lrMinFraction <= 1)) node.fail("lr_min_fraction", "out of range", "(0, 1]");
  nonNegative("lr_decay_steps", static_cast<double>(c.lrDecaySteps));
  if (!(c.fraction > 0 && c.fraction <= 1)) node.fail("fraction", "out of range", "(0, 1]");
  nonNegative("max_depth_m", c.maxDepthM);
}

}  // namespace

TrainConfig TrainConfig::fromConfig(const ConfigNode& node) {
  TrainConfig c = recipeDefaults(node.get("recipe", std::string("echoes")), node.file());
  readModelKeys(node, c);
  readPipeline(node, c);
  readLoopKeys(node, c);
  node.finish();
  checkRanges(node, c);
  c.model.validate(node.file());
  return c;
}

TrainConfig TrainConfig::fromFile(const std::string& path) {
  return fromConfig(ConfigNode::parseFile(path));
}

TrainConfig TrainConfig::defaults() {
  return fromConfig(ConfigNode::empty("<defaults>"));
}

std::string TrainConfig::toJson() const {
  Json j;
  Json m = Json::parse(model.toJson());
  j["input"] = m["input"];
  j["arch"] = m["arch"];
  m.erase("input");
  m.erase("arch");
  m.erase("input_shape");
  j["model"] = m;
  const dataset::AugmentationConfig& a = pipeline.augmentation;
  j["recipe"] = recipe;
  j["pipeline"] = {
      {"window_samples", pipeline.window.samples},
      {"speed_of_sound_m_s", pipeline.window.speedOfSoundMps},
      {"preroll_samples", pipeline.window.prerollSamples},
      {"onset_threshold", pipeline.window.onsetThreshold},
      {"start_jitter_fraction", a.startJitterFraction},
      {"keep_direct_sound", a.keepDirectSound},
      {"noise", dataset::noiseModelName(a.noise)},
      {"max_noise_variance", a.maxNoiseVariance},
      {"snr_db", {a.minSnrDb, a.maxSnrDb}},
      {"gcc_linear", pipeline.encodingOptions.gccLinear},
      {"gcc_reference", pipeline.gccReference == dataset::GccReference::DirectSound ? "direct_sound" : "source"},
      {"compression", dataset::compressionName(pipeline.encodingOptions.compression)},
      {"mu", pipeline.encodingOptions.mu},
      {"envelope_bin", pipeline.encodingOptions.envelopeBin}};
  j["gan"] = gan;
  j["lambda_gan"] = lambdaGan;
  j["gray_weight"] = grayWeight;
  j["lr"] = lr;
  j["lr_d"] = lrD;
  j["beta1"] = beta1;
  j["beta2"] = beta2;
  j["weight_decay"] = weightDecay;
  j["lr_schedule"] = lrSchedule == LrSchedule::Cosine ? "cosine" : "constant";
  j["lr_min_fraction"] = lrMinFraction;
  j["lr_decay_steps"] = lrDecaySteps;
  j["batch_size"] = batchSize;
  j["epochs"] = epochs;
  j["max_steps"] = maxSteps;
  j["patience"] = patience;
  j["min_delta"] = minDelta;
  j["seed"] = seed;
  j["threads"] = threads;
  j["workers"] = workers;
  j["prefetch"] = prefetch;
  j["augment"] = augment;
  j["swap_ears"] = swapEars;
  j["checkpoint_every_steps"] = checkpointEverySteps;
  j["log_every_steps"] = logEverySteps;
  j["val_pictures"] = valPictures;
  j["val_batches"] = valBatches;
  j["val_every_steps"] = valEverySteps;
  j["fraction"] = fraction;
  j["freeze_encoder"] = freezeEncoder;
  j["max_depth_m"] = maxDepthM;
  return j.dump(2);
}

}  // namespace bv::model

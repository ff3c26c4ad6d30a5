// The learning experiments (experiment.h): plans, resumable execution, tables and pictures.
// libtorch-free: training and evaluation go through training.h, the probe through probe.h.
#include "bv/model/experiment.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <numeric>
#include <optional>
#include <set>
#include <sstream>
#include <tuple>

#include "bv/core/config.h"
#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/core/log.h"
#include "bv/core/plot.h"
#include "bv/core/stop.h"
#include "bv/sim/defaults.h"
#include "bv/simreal/calibrate.h"
#include "bv/dataset/generator.h"
#include "bv/dataset/reader.h"
#include "bv/simreal/report.h"
#include "bv/model/metrics.h"
#include "bv/model/probe.h"
#include "bv/model/training.h"

namespace bv::model {

using Json = nlohmann::json;
namespace fs = std::filesystem;

ExperimentKind parseExperimentKind(const std::string& name, const std::string& source) {
  if (name == "learning-curve") return ExperimentKind::LearningCurve;
  if (name == "transfer") return ExperimentKind::Transfer;
  if (name == "seed-table") return ExperimentKind::SeedTable;
  if (name == "ablation") return ExperimentKind::Ablation;
  throw InputError("unknown experiment '" + name + "'", {source, "", "learning-curve, transfer, seed-table or ablation"});
}

ExperimentScale parseExperimentScale(const std::string& name, const std::string& source) {
  if (name == "smoke") return ExperimentScale::Smoke;
  if (name == "small") return ExperimentScale::Small;
  if (name == "paper") return ExperimentScale::Paper;
  throw InputError("unknown scale '" + name + "'", {source, "", "smoke, small or paper"});
}

const char* experimentName(ExperimentKind kind) {
  switch (kind) {
    case ExperimentKind::LearningCurve: return "learning-curve";
    case ExperimentKind::Transfer: return "transfer";
    case ExperimentKind::SeedTable: return "seed-table";
    case ExperimentKind::Ablation: return "ablation";
  }
  return "?";
}

const char* scaleName(ExperimentScale scale) {
  switch (scale) {
    case ExperimentScale::Smoke: return "smoke";
    case ExperimentScale::Small: return "small";
    case ExperimentScale::Paper: return "paper";
  }
  return "?";
}

namespace {

// ---------------------------------------------------------------------------------------------
// The scales.

struct Scale {
  Json simOverlay;                 // merged into each domain's simulation config
  Json model;                      // the training config's "model" section
  Json train;                      // the other training keys every run shares
  std::vector<std::string> scenes; // the source dataset's scenes (seed table, transfer source)
  std::uint64_t samples = 0;       // ... and its size
  std::size_t sourceSamples = 0;   // the training subset of every source run
  std::vector<std::string> curveScenes;  // the learning curve's own dataset, large enough for its
  std::uint64_t curveSamples = 0;        // largest training subset
  int curveValEvery = 0;                 // its runs' validation interval (0: the scale's training keys')
  std::vector<std::size_t> sizes;  // learning-curve training subsets
  std::int64_t steps = 0;          // step budget of a source run (learning curve, pretrain, seed table)
  std::int64_t transferSteps = 0;  // step budget of a finetune or target-only run
  std::vector<double> fractions;
  std::vector<std::uint64_t> seeds;
  std::vector<std::string> targetScenes;
  std::uint64_t targetSamples = 0;
  // The ablation: its dataset (presets stratified into the splits), the out-of-domain preset's
  // scenes (all test), the step budget and validation interval of every run, the seeds of the
  // finalists.
  std::vector<std::string> abScenes, oodScenes;
  std::uint64_t abSamples = 0, oodSamples = 0;
  std::int64_t abSteps = 0;
  int abValEvery = 0;
  std::vector<std::uint64_t> abSeeds;
  std::string expected;            // the expected time, in words
};

std::vector<std::string> sceneList(const std::vector<std::pair<std::string, int>>& presets, int firstSeed,
                                   const std::string& extra = "") {
  std::vector<std::string> out;
  int seed = firstSeed;
  for (const auto& [preset, count] : presets)
    for (int i = 0; i < count; ++i) out.push_back("preset:" + preset + "?seed=" + std::to_string(seed++) + extra);
  return out;
}

Scale scaleFor(ExperimentScale s) {
  Scale c;
  const Json sensorFrames = {{"sensor", {{"frames", 6000}}}};
  c.fractions = {0.1, 0.3, 1.0};
  switch (s) {
    case ExperimentScale::Smoke:
      c.simOverlay = {{"rays", 400}, {"camera", {{"width", 96}, {"height", 54}}}, {"recording", sensorFrames}};
      c.model = {{"output_size", 32}, {"latent_dim", 64}, {"encoder_channels", {8, 8, 16, 16, 32, 32, 32, 64}},
                 {"spectrogram_channels", {4, 8, 8, 16, 16, 32, 32, 32}}, {"rrdb_low_res", 8}, {"rrdb_nf", 8},
                 {"rrdb_gc", 4}, {"rrdb_blocks", 1}, {"direct_channels", {16, 16, 8, 8}}, {"disc_ndf", 8},
                 {"disc_layers", 3}};
      c.train = {{"recipe", "echoes"}, {"batch_size", 4}, {"epochs", 1}, {"patience", 0}, {"val_batches", 1}, {"workers", 1},
                 {"prefetch", 2}, {"log_every_steps", 1}, {"val_pictures", 1}};
      c.scenes = sceneList({{"office", 3}, {"hallway", 1}, {"conference", 1}}, 301);
      c.samples = 30;
      c.sourceSamples = 8;
      c.curveScenes = c.scenes;
      c.curveSamples = 30;
      c.sizes = {4, 8};
      c.steps = c.transferSteps = 1;
      c.seeds = {0};
      c.targetScenes = sceneList({{"hallway", 2}, {"conference", 2}, {"office", 1}}, 401, "&jitter=2.5");
      c.targetSamples = 25;
      c.abScenes = sceneList({{"office", 3}, {"hallway", 3}}, 501);
      c.abSamples = 24;
      c.oodScenes = sceneList({{"open-plan", 1}}, 601);
      c.oodSamples = 4;
      c.abSteps = 2;
      c.abValEvery = 1;
      c.abSeeds = {0, 1};
      c.expected = "about a minute on 2 cores";
      break;
    case ExperimentScale::Small:
      c.simOverlay = {{"rays", 4000}, {"camera", {{"width", 320}, {"height", 180}}}, {"recording", sensorFrames}};
      c.model = {{"output_size", 64}, {"latent_dim", 256}, {"encoder_channels", {16, 16, 32, 32, 64, 64, 128, 256}},
                 {"spectrogram_channels", {8, 16, 16, 32, 32, 64, 64, 128}}, {"rrdb_low_res", 16}, {"rrdb_nf", 16},
                 {"rrdb_gc", 8}, {"rrdb_blocks", 2}, {"direct_channels", {64, 64, 32, 32, 16}}, {"disc_ndf", 16},
                 {"disc_layers", 3}};
      // Every run: the echoes recipe, validated on every val scene every 100 steps, the best of those
      // validations kept (the step budget is the stop, not a plateau).
      c.train = {{"recipe", "echoes"}, {"batch_size", 16}, {"epochs", 1000}, {"lr", 5e-4}, {"patience", 0},
                 {"val_batches", 0}, {"val_every_steps", 100}, {"log_every_steps", 50}};
      c.scenes = sceneList({{"office", 24}, {"hallway", 6}, {"conference", 6}}, 301);
      c.samples = 10400;  // 0.8 of 36 scenes for training: about 8 100 samples
      c.sourceSamples = 8000;
      // The curve's dataset has twice the scenes and samples, so that its largest subset is 16k
      // (0.8 of 72 scenes: about 16 600 training samples).
      c.curveScenes = sceneList({{"office", 48}, {"hallway", 12}, {"conference", 12}}, 701);
      c.curveSamples = 20800;
      c.curveValEvery = 200;  // its val split is 2 080 samples: 37 s a validation on 2 cores
      c.sizes = {1000, 2000, 4000, 8000, 16000};
      c.steps = 800;          // 12 800 samples seen: about 8 minutes a run on 2 cores
      c.transferSteps = 400;  // about 4 minutes
      c.seeds = {0, 1, 2};
      c.targetScenes = sceneList({{"hallway", 5}, {"conference", 5}, {"office", 2}}, 401, "&jitter=2.5");
      c.targetSamples = 1500;
      c.abScenes = sceneList({{"office", 16}, {"hallway", 8}, {"conference", 8}, {"mixed", 8}}, 501);
      c.abSamples = 4000;  // 30 training scenes: about 3 000 samples; 5 val and 5 test scenes
      c.oodScenes = sceneList({{"open-plan", 4}}, 601);
      c.oodSamples = 400;
      c.abSteps = 800;
      c.abValEvery = 100;
      c.abSeeds = {0, 1, 2};
      c.expected =
          "on 2 CPU cores: datasets about 15 minutes each (10 400 samples; the learning curve's 20 800 about 30), a source "
          "run about 8 minutes (15 at 3 x the steps), a finetune or target-only run about 4 minutes; learning curve "
          "about 3 hours (10 runs at 3 x the steps, the larger the longer its validations), transfer about 2 hours "
          "more, seed table about 5 hours more (1.5 at the step budget, 3 at 3 x the steps); ablation: its datasets about 10 minutes, 20 runs of about 8 minutes";
      break;
    case ExperimentScale::Paper:
      c.simOverlay = Json::object();
      c.model = Json::object();  // the seed's sizes: 128 x 128, full widths
      c.train = {{"batch_size", 16}, {"epochs", 100}, {"patience", 10}};
      c.scenes = sceneList({{"office", 24}, {"hallway", 6}, {"conference", 6}}, 301);
      c.samples = 10400;
      c.sourceSamples = 8000;
      c.curveScenes = sceneList({{"office", 48}, {"hallway", 12}, {"conference", 12}}, 701);
      c.curveSamples = 20800;
      c.sizes = {1000, 2000, 4000, 8000, 16000};
      c.steps = 0;  // the epoch schedule with early stopping
      c.transferSteps = 0;
      c.seeds = {0, 1, 2};
      c.targetScenes = sceneList({{"hallway", 5}, {"conference", 5}, {"office", 2}}, 401, "&jitter=2.5");
      c.targetSamples = 3000;
      c.abScenes = sceneList({{"office", 16}, {"hallway", 8}, {"conference", 8}, {"mixed", 8}}, 501);
      c.abSamples = 10400;
      c.oodScenes = sceneList({{"open-plan", 4}}, 601);
      c.oodSamples = 1000;
      c.abSteps = 0;  // the epoch schedule
      c.abValEvery = 0;
      c.abSeeds = {0, 1, 2};
      c.expected =
          "for a GPU or a cluster (the c10d launcher): up to 100 epochs a run with early stopping; on one GPU "
          "expect hours per run at 128 x 128 and the full widths; the ETA printed after the first run is measured";
      break;
  }
  return c;
}

// ---------------------------------------------------------------------------------------------
// Plan items.

struct DataSpec {
  std::string key;
  std::string externalDir;  // a user's dataset (read only); otherwise made under data/<key>
  dataset::GeneratorOptions options;
  std::string description;
};

struct RunSpec {
  std::string id;
  std::string data;  // DataSpec key
  std::string from;  // finetune: the run whose best.ckpt starts it
  Json config;       // the training config (resources are added at run time)
  std::size_t samples = 0;  // > 0: train on this many samples of the split (the fraction follows from its size)
  std::string description;
};

struct ProbeSpec {
  std::string id, data;
  std::size_t samples = 0;
  std::uint64_t seed = 0;
  dataset::AudioEncoding input = dataset::AudioEncoding::Waveform;  // the envelope, or GCC-PHAT's lag energy
};

// The keyed fraction that keeps n samples of a split of `size`.
double fractionFor(std::size_t n, std::size_t size) {
  return size > 0 ? std::min(1.0, static_cast<double>(n) / static_cast<double>(size)) : 1.0;
}

struct Metrics {
  bool done = false;
  std::map<std::string, double> norm, metres;
  std::size_t images = 0;
};

Metrics metricsFromJson(const Json& row, const std::string& source) {
  Metrics m;
  m.done = true;
  try {
    for (const auto& name : metricNames()) {
      m.norm[name] = row.at("normalised").at(name).get<double>();
      m.metres[name] = row.at("metres").at(name).get<double>();
    }
    m.images = row.value("images", std::size_t{0});
  } catch (const Json::exception& e) {
    throw InputError(std::string("damaged metrics (delete it to redo that step): ") + e.what(), {source});
  }
  return m;
}

Json metricsJson(const Metrics& m) {
  if (!m.done) return nullptr;
  Json j{{"normalised", m.norm}, {"metres", m.metres}, {"images", m.images}};
  return j;
}

Metrics metricsFrom(const DepthMetrics& norm, const DepthMetrics& metres, std::size_t images) {
  Metrics m;
  m.done = true;
  for (const auto& name : metricNames()) m.norm[name] = metricValue(norm, name), m.metres[name] = metricValue(metres, name);
  m.images = images;
  return m;
}

// What evaluating one run on one dataset gave: the model and the two baselines of its training split.
struct Evaluation {
  Metrics model, meanImage, perRow;
};

// A JSON file the experiment wrote earlier; damage is an InputError naming it.
Json readJson(const std::string& path) {
  try {
    return Json::parse(readFile(path));
  } catch (const Json::exception& e) {
    throw InputError(std::string("not valid JSON (delete it to redo that step): ") + e.what(), {path});
  }
}

std::string fmt(double v, int digits = 3) {
  if (!std::isfinite(v)) return "nan";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string percent(double fraction) { return std::to_string(static_cast<int>(std::lround(fraction * 100))); }

// ---------------------------------------------------------------------------------------------
// The engine: one root, its datasets, runs and probes.

class Engine {
 public:
  Engine(const ExperimentRequest& request, Scale scale)
      : request_(request), scale_(std::move(scale)), root_(request.outDir) {}

  const Scale& scale() const { return scale_; }
  const std::string& root() const { return root_; }

  std::string dataDir(const DataSpec& d) const { return d.externalDir.empty() ? root_ + "/data/" + d.key : d.externalDir; }
  std::string runDir(const std::string& id) const { return root_ + "/runs/" + id; }

  bool dataReady(const DataSpec& d) const {
    return d.externalDir.empty() ? fileExists(dataDir(d) + "/dataset.json") : true;
  }

  // Makes (or resumes) a dataset; a user's is only opened.
  void ensureData(const DataSpec& d) {
    if (!d.externalDir.empty()) {
      if (!fs::is_directory(d.externalDir)) throw InputError("no such dataset folder", {d.externalDir, "--target"});
      return;
    }
    if (dataReady(d)) {
      // A finished dataset is reused only if it is the one the plan asks for.
      dataset::checkGenerationRecord(d.options, dataDir(d));
      return;
    }
    log::info("experiment: making dataset {} ({} samples from {} scenes: {})", d.key, d.options.samples,
              d.options.scenes.size(), d.description);
    dataset::GeneratorOptions o = d.options;
    o.threads = request_.threads;
    dataset::generateShard(o, dataDir(d), dataset::Shard{});
    dataset::mergeDataset(dataDir(d));
  }

  // The training split's size (0 while the dataset is still to make).
  std::size_t trainSize(const DataSpec& d) {
    if (!dataReady(d)) return 0;
    auto it = trainSizes_.find(d.key);
    if (it == trainSizes_.end())
      it = trainSizes_.emplace(d.key, dataset::openDataset(dataDir(d), dataset::Split::Train, readerConfig())->size()).first;
    return it->second;
  }
  double maxDepth(const DataSpec& d) const {
    return dataset::openDataset(dataDir(d), dataset::Split::Train, readerConfig())->maxDepthM();
  }

  bool runDone(const RunSpec& r) const { return fileExists(runDir(r.id) + "/done.json"); }

  // The plan's record of a run: what must match for a folder to be reused.
  Json runRecord(const RunSpec& r, const std::map<std::string, DataSpec>& data) {
    const DataSpec& d = data.at(r.data);
    Json config = r.config;
    if (r.samples > 0) config["fraction"] = fractionFor(r.samples, trainSize(d));
    return Json{{"data", d.externalDir.empty() ? "data/" + d.key : d.externalDir},
                {"from", r.from.empty() ? Json(nullptr) : Json("runs/" + r.from)},
                {"config", config}};
  }

  // Trains (or resumes, or reuses) one run; returns whether it trained now.
  bool ensureRun(const RunSpec& r, const std::map<std::string, DataSpec>& data) {
    const std::string dir = runDir(r.id);
    if (runDone(r)) return false;
    ensureData(data.at(r.data));
    const Json record = runRecord(r, data);
    const std::string planPath = dir + "/plan.json";
    if (fileExists(planPath)) {
      const Json saved = readJson(planPath);
      if (saved != record)
        throw InputError("this run folder was made by another plan (its plan.json differs): use another --out",
                         {planPath});
    }
    makeDirectories(dir);
    if (!fileExists(planPath)) writeFileAtomic(planPath, record.dump(2) + "\n");
    Json config = record.at("config");
    config["threads"] = request_.threads;
    TrainRequest t;
    t.dataDir = dataDir(data.at(r.data));
    t.outDir = dir;
    t.resume = fileExists(dir + "/last.ckpt");
    if (!r.from.empty()) t.fromCheckpoint = runDir(r.from) + "/best.ckpt";
    t.config = TrainConfig::fromConfig(ConfigNode::parseString(config.dump(), planPath));
    log::info("experiment: {} run {} ({})", t.resume ? "resuming" : "training", r.id, r.description);
    const auto start = std::chrono::steady_clock::now();
    const TrainResult result = train(t);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    Json done{{"epochs", result.epochs}, {"steps", result.steps}, {"best_val_l1", result.bestValL1},
              {"best_epoch", result.bestEpoch}, {"stopped_early", result.stoppedEarly}, {"seconds_this_call", seconds}};
    writeFileAtomic(dir + "/done.json", done.dump(2) + "\n");
    secondsTrained_ += seconds;
    ++trainedNow_;
    return true;
  }

  // The test-split evaluation of a finished run on a dataset (made once, then read back).
  std::optional<Evaluation> evaluation(const RunSpec& r, const DataSpec& d, bool compute) {
    if (!runDone(r)) return std::nullopt;
    const std::string dir = runDir(r.id) + "/eval_" + d.key;
    if (!fileExists(dir + "/eval.json")) {
      if (!compute) return std::nullopt;
      ensureData(d);
      EvaluateRequest e;
      e.checkpoints = {runDir(r.id) + "/best.ckpt"};
      e.dataDir = dataDir(d);
      e.split = dataset::Split::Test;
      e.outDir = dir;
      e.threads = request_.threads;
      evaluate(e);
    }
    const std::string path = dir + "/eval.json";
    const Json j = readJson(path);
    if (!j.contains("rows") || !j["rows"].is_array() || j["rows"].size() < 3)
      throw InputError("damaged evaluation: expected the model's row and two baseline rows (delete it to redo it)", {path});
    const Json& rows = j.at("rows");
    Evaluation ev;
    ev.model = metricsFromJson(rows.at(0), path);
    ev.meanImage = metricsFromJson(rows.at(1), path);
    ev.perRow = metricsFromJson(rows.at(2), path);
    return ev;
  }

  // The probe's test metrics; with `ood`, also its metrics on that dataset's test split.
  Metrics probe(const ProbeSpec& p, const DataSpec& d, bool compute, const DataSpec* ood = nullptr,
                Metrics* oodMetrics = nullptr) {
    const std::string dir = root_ + "/probes/" + p.id;
    const std::string path = dir + "/probe.json";
    if (!fileExists(path)) {
      if (!compute) return {};
      ProbeRequest q;
      q.dataDir = dataDir(d);
      if (ood) q.outOfDomainDir = dataDir(*ood);
      q.outputSize = scale_.model.value("output_size", 128);
      q.fraction = fractionFor(p.samples, trainSize(d));
      q.seed = p.seed;
      q.input = p.input;
      q.workers = 2;
      const ProbeResult r = ridgeProbe(q);
      Json j{{"data", q.dataDir}, {"fraction", q.fraction}, {"seed", p.seed}, {"train_samples", r.trainSamples},
             {"lambda", r.lambda}, {"val_l1", r.valL1}, {"val_l1_by_lambda", r.valL1ByLambda},
             {"lambdas", q.lambdas}, {"envelope_bins", q.envelopeBins}, {"max_depth_m", r.maxDepthM},
             {"features", p.input == dataset::AudioEncoding::GccPhat ? "gcc_phat_lag_energy" : "echo_envelope"},
             {"test", metricsJson(metricsFrom(r.testNorm, r.testMetres, r.testImages))}};
      if (ood) j["out_of_domain"] = metricsJson(metricsFrom(r.oodNorm, r.oodMetres, r.oodImages));
      makeDirectories(dir);
      writeFileAtomic(path, j.dump(2) + "\n");
    }
    const Json j = readJson(path);
    if (oodMetrics) {
      if (!j.contains("out_of_domain")) throw InputError("damaged probe: no out_of_domain metrics (delete it to redo it)", {path});
      *oodMetrics = metricsFromJson(j["out_of_domain"], path);
    }
    return metricsFromJson(j.contains("test") ? j["test"] : Json(nullptr), path);
  }

  int trainedNow() const { return trainedNow_; }
  double secondsTrained() const { return secondsTrained_; }

 private:
  dataset::ReaderConfig readerConfig() const {
    dataset::ReaderConfig c;
    c.checkFilesExist = false;
    return c;
  }

  const ExperimentRequest& request_;
  Scale scale_;
  std::string root_;
  int trainedNow_ = 0;
  double secondsTrained_ = 0;
  std::map<std::string, std::size_t> trainSizes_;
};

// ---------------------------------------------------------------------------------------------
// Domains.

std::string mergedConfig(const std::string& baseText, const Json& overlay) {
  Json j = Json::parse(baseText);
  j.merge_patch(overlay);
  return j.dump(2) + "\n";
}

DataSpec sourceData(const Scale& s) {
  DataSpec d;
  d.key = "lc_calibrated";
  d.options.scenes = s.scenes;
  d.options.samples = s.samples;
  d.options.seed = 11;
  d.options.splits = {0.8, 0.1, 0.1};
  d.options.configText = mergedConfig(sim::shippedCalibratedConfig(), s.simOverlay);
  d.options.configSource = "experiment: the calibrated defaults";
  d.description = "the calibrated defaults (bv2_sample_calibrated.json)";
  return d;
}

// The learning curve's dataset: the calibrated defaults over its own, larger scene list.
DataSpec curveData(const Scale& s) {
  DataSpec d = sourceData(s);
  d.key = "lc_curve";
  d.options.scenes = s.curveScenes;
  d.options.samples = s.curveSamples;
  d.options.seed = 13;
  d.description = "the calibrated defaults (bv2_sample_calibrated.json), " + std::to_string(s.curveScenes.size()) +
                  " scenes of offices, hallways and conference rooms";
  return d;
}

// The real-like target: how real data differs from the simulator, beyond the training jitter.
DataSpec realLikeTarget(const Scale& s) {
  DataSpec d;
  d.key = "reallike";
  d.options.scenes = s.targetScenes;
  d.options.samples = s.targetSamples;
  d.options.seed = 21;
  d.options.splits = {0.6, 0.2, 0.2};
  Json config = Json::parse(sim::shippedCalibratedConfig());
  Json& sensor = config["recording"]["sensor"];
  // Another speaker: the calibrated equaliser tilted by -4 .. +4 dB over the octaves.
  Json& eq = sensor["speaker"]["eq_db"];
  for (std::size_t b = 0; b < eq.size(); ++b) eq[b] = eq[b].get<double>() + (static_cast<double>(b) - 3.5) * 8.0 / 7.0;
  sensor["microphone"] = {{"type", "bandpass"}, {"low_hz", 150}, {"high_hz", 14000}, {"order", 2}};
  sensor["latency_samples"] = sensor.value("latency_samples", 218) + 30;
  sensor["ear_gain_db"] = {0.0, 1.5};
  sensor["noise"]["ambient_noise_dbfs"] = sensor["noise"].value("ambient_noise_dbfs", -46.43) + 5.0;
  config["camera"]["sensor"]["enabled"] = true;
  d.options.configText = mergedConfig(config.dump(), s.simOverlay);
  d.options.configSource = "experiment: the real-like target domain";
  d.description =
      "real-like: hallways and conference rooms of other seeds with materials at 2.5 x the training jitter; the "
      "calibrated sensor with the speaker equaliser tilted by +-4 dB, a 150 Hz - 14 kHz microphone, 30 samples more "
      "latency, a 1.5 dB right-ear gain, 5 dB more ambient noise; the depth-sensor model on";
  return d;
}

Json modelConfig(const Scale& s, const std::string& input, const std::string& arch, bool gan) {
  Json c = s.train;
  c["model"] = s.model;
  c["input"] = input;
  c["arch"] = arch;
  c["gan"] = gan;
  return c;
}

const char* inputLabel(const std::string& input) {
  return input == "gcc" ? "GCC-PHAT" : input == "waveform" ? "waveform" : input == "envelope" ? "log envelope" : "spectrogram";
}

// A dataset made with the calibrated defaults and the scale's overlay.
DataSpec calibratedData(const std::string& key, const std::vector<std::string>& scenes, std::uint64_t samples,
                        std::uint64_t seed, dataset::SplitRatios splits, const std::string& description) {
  DataSpec d;
  d.key = key;
  d.options.scenes = scenes;
  d.options.samples = samples;
  d.options.seed = seed;
  d.options.splits = splits;
  d.options.configSource = "experiment: the calibrated defaults";
  d.description = description;
  return d;
}

// The ablation's dataset: four presets, their held-out scenes stratified by preset.
DataSpec ablationData(const Scale& s) {
  DataSpec d = calibratedData("ab_calibrated", s.abScenes, s.abSamples, 31, {0.8, 0.1, 0.1},
                              "the calibrated defaults (bv2_sample_calibrated.json), offices, hallways, conference rooms "
                              "and mixed floors, val and test scenes stratified by preset");
  d.options.configText = mergedConfig(sim::shippedCalibratedConfig(), s.simOverlay);
  return d;
}

// A preset never trained on, all test: the out-of-domain column.
DataSpec outOfDomainData(const Scale& s) {
  DataSpec d = calibratedData("ood_open_plan", s.oodScenes, s.oodSamples, 32, {0.0, 0.0, 1.0},
                              "open-plan floors (a preset no run trains on), the calibrated defaults, every scene test");
  d.options.configText = mergedConfig(sim::shippedCalibratedConfig(), s.simOverlay);
  return d;
}

// One row of the ablation: a training config over the scale's keys.
struct AblationRow {
  std::string id, label;
  std::string input = "gcc";
  Json overrides;  // merged into the row's training config, last (a row may change the step budget)
  bool finalist = false;  // run with every seed of the scale
  std::string seedsAfter;  // a finalist whose other seeds run right after this row (not at the end)
};

std::vector<AblationRow> ablationRows() {
  const Json paper = {{"recipe", "paper"}}, echoes = {{"recipe", "echoes"}};
  auto with = [](Json base, const Json& patch) {
    base.merge_patch(patch);
    return base;
  };
  const Json snr = {{"pipeline", {{"noise", "snr"}, {"snr_db", {20, 40}}}}};
  const Json smallJitter = {{"pipeline", {{"start_jitter_fraction", 0.015}, {"keep_direct_sound", true}}}};
  // In the order they run: the two recipes, the additions to the new recipe, the inputs, the
  // candidate for the best (with its seeds), then each factor taken out of the new one and each put
  // into the old one.
  const Json prior = {{"model", {{"depth_prior", true}}}};
  const Json longer = {{"max_steps_factor", 3}};  // read by ablationRun: 3 x the scale's step budget
  // The temporal encoder for the envelope's 200 bins: short kernels, stride 2 down to one step.
  const Json envelopeEncoder = {
      {"model", {{"encoder_kernels", {9, 7, 5, 5, 3, 3, 3, 3}}, {"encoder_strides", {2, 2, 2, 2, 2, 2, 2, 2}}}}};
  return {
      {"paper", "the paper's recipe", "gcc", paper, true},
      {"echoes", "the echoes recipe (every fix)", "gcc", echoes, true},
      {"echoes_prior_3x", "echoes, depth prior and 3 x the steps", "gcc", with(with(echoes, prior), longer)},
      {"echoes_depth_prior", "echoes, depth as a residual over the training mean image", "gcc", with(echoes, prior)},
      {"echoes_3x", "echoes, 3 x the steps", "gcc", with(echoes, longer)},
      {"echoes_waveform", "echoes, waveform input", "waveform", echoes},
      {"echoes_spectrogram", "echoes, spectrogram input", "spectrogram", echoes},
      {"echoes_envelope", "echoes, log envelope input (16-sample bins)", "envelope", with(echoes, envelopeEncoder)},
      // The candidate for the best network (the spectrogram led the 800-step screen), with its seeds.
      {"echoes_spectrogram_3x", "echoes, spectrogram input, 3 x the steps", "spectrogram", with(echoes, longer), true,
       "echoes_spectrogram_3x"},
      {"echoes_fullscale_noise", "echoes, but the paper's full-scale noise (variance [0, 0.1))", "gcc",
       with(echoes, {{"pipeline", {{"noise", "full_scale_variance"}}}})},
      {"echoes_wide_jitter", "echoes, but the paper's +-30 % start jitter (the direct sound may be cut)", "gcc",
       with(echoes, {{"pipeline", {{"start_jitter_fraction", 0.3}, {"keep_direct_sound", false}}}})},
      {"echoes_circular_gcc", "echoes, but the circular GCC", "gcc", with(echoes, {{"pipeline", {{"gcc_linear", false}}}})},
      {"echoes_linear_amplitude", "echoes, but no compression (linear amplitudes)", "gcc",
       with(echoes, {{"pipeline", {{"compression", "none"}}}})},
      {"echoes_constant_lr", "echoes, but a constant learning rate", "gcc", with(echoes, {{"lr_schedule", "constant"}})},
      {"echoes_no_augmentation", "echoes, augmentation off", "gcc", with(echoes, {{"augment", false}})},
      {"echoes_direct_sound_reference", "echoes, GCC against the recordings' direct sound instead of the source", "gcc",
       with(echoes, {{"pipeline", {{"gcc_reference", "direct_sound"}}}})},
      {"echoes_gray_0.1", "echoes, grayscale weight 0.1", "gcc", with(echoes, {{"gray_weight", 0.1}})},
      {"paper_snr_noise", "paper, with the noise at 20-40 dB SNR", "gcc", with(paper, snr)},
      {"paper_small_jitter", "paper, with +-1.5 % jitter keeping the direct sound", "gcc", with(paper, smallJitter)},
      {"paper_fixed_augmentation", "paper, with both augmentation fixes", "gcc", with(with(paper, snr), smallJitter)},
      {"paper_linear_gcc", "paper, with the linear GCC", "gcc", with(paper, {{"pipeline", {{"gcc_linear", true}}}})},
      {"paper_mu_law", "paper, with mu-law compression", "gcc", with(paper, {{"pipeline", {{"compression", "mu_law"}}}})},
  };
}

RunSpec ablationRun(const Scale& s, const DataSpec& d, const AblationRow& row, std::uint64_t seed) {
  RunSpec r;
  r.id = "ab_" + row.id + "_s" + std::to_string(seed);
  r.data = d.key;
  r.config = modelConfig(s, row.input, "rrdb", false);
  r.config["seed"] = seed;
  r.config["max_steps"] = s.abSteps;
  r.config["val_batches"] = 0;  // every val scene
  r.config["val_every_steps"] = s.abValEvery;
  r.config["patience"] = 0;  // the same budget for every row: the best of its validations
  Json overrides = row.overrides;
  if (overrides.contains("max_steps_factor")) {
    r.config["max_steps"] = s.abSteps * overrides["max_steps_factor"].get<std::int64_t>();
    overrides.erase("max_steps_factor");
  }
  r.config.merge_patch(overrides);
  r.description = row.label + " (" + inputLabel(row.input) + "), seed " + std::to_string(seed);
  return r;
}

// ---------------------------------------------------------------------------------------------
// Output helpers.

struct Output {
  std::ostringstream md, csv;
  Json json = Json::object();
  Json cells = Json::array();
  std::vector<std::string> pictures;  // file stems under the experiment folder
  int pending = 0;

  void cell(const Json& keys, const Metrics& m) {
    Json c = keys;
    c["status"] = m.done ? "done" : "pending";
    c["metrics"] = metricsJson(m);
    cells.push_back(c);
    if (!m.done) ++pending;
    csv << keys.value("group", "") << "," << keys.value("row", "") << "," << keys.value("x", 0.0) << ","
        << keys.value("seed", -1) << "," << (m.done ? "done" : "pending");
    for (const auto& name : metricNames()) csv << "," << (m.done ? fmt(m.norm.at(name), 6) : "");
    for (const auto& name : metricNames()) csv << "," << (m.done ? fmt(m.metres.at(name), 6) : "");
    csv << "\n";
  }
};

std::string csvHeader() {
  std::string h = "group,row,x,seed,status";
  for (const auto& name : metricNames()) h += "," + name;
  for (const auto& name : metricNames()) h += "," + name + "_m";
  return h + "\n";
}

bool anyFinite(const std::vector<std::vector<double>>& rows) {
  for (const auto& r : rows)
    for (std::size_t c = 1; c < r.size(); ++c)
      if (std::isfinite(r[c])) return true;
  return false;
}

// The plot of a panel with nothing finished yet.
constexpr const char* kPendingPanel = "set label 1 'pending' at graph 0.5, 0.5 center\nplot [1:2] [0:1] NaN notitle\nunset label 1\n";

// Writes a picture as PNG and SVG (the SVG is what the report embeds); with no data yet, a
// "pending" placeholder.
void writePicture(const std::string& dir, const std::string& stem, std::string script, int w = 900, int h = 520,
                  bool hasData = true) {
  if (!hasData) script = std::string("unset logscale\n") + kPendingPanel;
  plot::Figure f(w, h);
  f << script;
  f.writePng(dir + "/" + stem + ".png");
  plot::Figure g(w, h);
  g << script;
  writeFileAtomic(dir + "/" + stem + ".svg", g.svg(dir));
}

std::string cellText(const Metrics& m, const std::string& name, bool metres, int digits = 3) {
  return m.done ? fmt((metres ? m.metres : m.norm).at(name), digits) : "pending";
}

struct Spread {
  double mean = 0, sd = 0, lo = 0, hi = 0;
  int n = 0;
};

Spread spreadOf(const std::vector<double>& v) {
  Spread s;
  s.n = static_cast<int>(v.size());
  if (v.empty()) return s;
  s.mean = std::accumulate(v.begin(), v.end(), 0.0) / v.size();
  s.lo = *std::min_element(v.begin(), v.end());
  s.hi = *std::max_element(v.begin(), v.end());
  double ss = 0;
  for (double x : v) ss += (x - s.mean) * (x - s.mean);
  s.sd = v.size() > 1 ? std::sqrt(ss / (v.size() - 1)) : 0.0;
  return s;
}

// An L1 against a baseline's, in per cent ("-12.3 %": lower, better).
std::string relativeL1(double v, const Metrics& base) {
  if (!base.done) return "pending";
  const double b = base.metres.at("l1");
  return (v <= b ? "-" : "+") + fmt(100 * std::abs(v - b) / b, 1) + " %";
}

std::string spreadText(const Spread& s, int digits = 3) {
  if (s.n == 0) return "pending";
  std::string t = fmt(s.mean, digits);
  if (s.n > 1) t += " ± " + fmt(s.sd, digits) + " (" + fmt(s.lo, digits) + "-" + fmt(s.hi, digits) + ")";
  return t;
}

void writeOutputs(const std::string& dir, const ExperimentRequest& request, Output& out, const std::string& planMd) {
  makeDirectories(dir);
  out.json["experiment"] = experimentName(request.kind);
  out.json["scale"] = scaleName(request.scale);
  out.json["cells"] = out.cells;
  out.json["pending"] = out.pending;
  out.json["pictures"] = out.pictures;
  writeFileAtomic(dir + "/table.md", out.md.str());
  writeFileAtomic(dir + "/table.csv", csvHeader() + out.csv.str());
  writeFileAtomic(dir + "/table.json", out.json.dump(2) + "\n");
  writeFileAtomic(dir + "/plan.md", planMd);
}

// A table's first line: whether the best network (mean L1 over its seeds) beats the ridge probe
// and the mean image, by how much, and whether the gap to the probe exceeds 2 sd of the seeds.
std::string headline(Output& out, const std::string& id, const std::string& label, const Spread& b, const Metrics& probe,
                     const Metrics& meanImage, const std::string& testSet = "in-domain") {
  std::ostringstream head;
  if (b.n == 0 || !probe.done || !meanImage.done) {
    out.json["headline"] = nullptr;
    return "**Best network: pending.**";
  }
  const double p = probe.metres.at("l1"), m = meanImage.metres.at("l1");
  const double gainP = (p - b.mean) / p, gainM = (m - b.mean) / m;
  head << "**Best network: " << label << ", " << spreadText(b) << " m " << testSet << " L1 over " << b.n << " seed(s): "
       << (gainP > 0 ? "beats the ridge probe (" + fmt(p) + " m) by " + fmt(100 * gainP, 1) + " %"
                     : "does not beat the ridge probe (" + fmt(p) + " m; " + fmt(-100 * gainP, 1) + " % worse)")
       << " and " << (gainM > 0 ? "the mean image (" + fmt(m) + " m) by " + fmt(100 * gainM, 1) + " %"
                                : "not the mean image (" + fmt(m) + " m)");
  if (b.n > 1)
    head << "; the gap to the probe is " << fmt(std::abs(p - b.mean) / std::max(b.sd, 1e-12), 1) << " sd of the seeds ("
         << (std::abs(p - b.mean) > 2 * b.sd ? "more" : "less") << " than 2 sd)";
  else
    head << "; one seed so far: no spread";
  head << ".**";
  out.json["headline"] = {{"best_row", id}, {"l1_m", b.mean}, {"sd_m", b.sd}, {"seeds", b.n}, {"probe_l1_m", p},
                          {"mean_image_l1_m", m}, {"gain_vs_probe", gainP}, {"gain_vs_mean_image", gainM}};
  return head.str();
}

// ---------------------------------------------------------------------------------------------
// The learning curve.

// A source run's id; stepsFactor > 1 names a run with that multiple of the scale's step budget.
std::string lcRunId(const DataSpec& d, const std::string& input, std::size_t n, std::uint64_t seed, int stepsFactor = 1) {
  return d.key + "_" + input + "_n" + std::to_string(n) + (stepsFactor > 1 ? "_x" + std::to_string(stepsFactor) : "") +
         "_s" + std::to_string(seed);
}

RunSpec lcRun(const Scale& s, const DataSpec& d, const std::string& input, std::size_t n, std::uint64_t seed,
              const std::string& arch = "rrdb", bool gan = false, int stepsFactor = 1) {
  RunSpec r;
  r.id = arch == "rrdb" && !gan ? lcRunId(d, input, n, seed, stepsFactor)
                                : "st_" + d.key + "_" + arch + "_" + input + (gan ? "_gan" : "_gen") + "_n" +
                                      std::to_string(n) + "_s" + std::to_string(seed);
  r.data = d.key;
  r.config = modelConfig(s, input, arch, gan);
  r.samples = n;
  r.config["seed"] = seed;
  r.config["max_steps"] = s.steps * stepsFactor;
  r.description = std::string(arch) + " + " + inputLabel(input) + (gan ? " + GAN" : "") + " on " +
                  std::to_string(n) + " samples of " + d.key +
                  (stepsFactor > 1 ? ", " + std::to_string(stepsFactor) + " x the steps" : "") + ", seed " + std::to_string(seed);
  return r;
}

ProbeSpec lcProbe(const DataSpec& d, std::size_t n, std::uint64_t seed) {
  ProbeSpec p;
  p.id = d.key + "_n" + std::to_string(n) + "_s" + std::to_string(seed);
  p.data = d.key;
  p.samples = n;
  p.seed = seed;
  return p;
}

std::string sizeLabel(std::size_t n) {
  return n >= 1000 && n % 1000 == 0 ? std::to_string(n / 1000) + "k" : std::to_string(n);
}

// The seed table's inputs, ranked with every seed on the RRDB generator.
const std::vector<std::string>& seedTableInputs() {
  static const std::vector<std::string> inputs{"gcc", "spectrogram", "waveform"};
  return inputs;
}

// ... and again with 3 x the step budget (nearer convergence: the ablation's 3 x rows moved the
// spectrogram from 0.601 to 0.514 m), the ablation's best input first.
constexpr int kSeedTableLongFactor = 3;
// The transfer study's source networks: the seed table's best row, spectrogram input at 3 x the
// steps (docs/results/seed-table-small-3x); target-only runs take the same input.
constexpr const char* kTransferInput = "spectrogram";
constexpr int kTransferSourceFactor = kSeedTableLongFactor;
const std::vector<std::string>& seedTableLongInputs() {
  static const std::vector<std::string> inputs{"spectrogram", "gcc", "waveform"};
  return inputs;
}

// The learning curve's inputs, each at every size with 3 x the step budget: the seed table's best
// input first (a plan cut short has its curve), then the seed paper's.
constexpr int kCurveFactor = kSeedTableLongFactor;
const std::vector<std::string>& curveInputs() {
  static const std::vector<std::string> inputs{"spectrogram", "gcc"};
  return inputs;
}

// The seed paper's Table 1 rows (architecture, input), in its order.
const std::vector<std::pair<std::string, std::string>>& tableOneRows() {
  static const std::vector<std::pair<std::string, std::string>> rows{
      {"direct", "waveform"}, {"direct", "spectrogram"}, {"direct", "gcc"}, {"rrdb", "waveform"}, {"rrdb", "gcc"}};
  return rows;
}

// The ablation's table: in-domain and out-of-domain columns per row (mean ± sd over the seeds
// done), the baselines, the headline against the probe, and the picture.
void ablationTable(Engine& engine, Output& out, const Scale& sc, const DataSpec& abData, const DataSpec& ood,
                   const std::function<const std::optional<Evaluation>&(const std::string&, const std::string&)>& evalOf,
                   bool computeMissing, const std::string& figDir) {
  const bool ready = computeMissing && engine.dataReady(abData) && engine.dataReady(ood);
  Metrics probeOod;
  const bool haveProbeFile = fileExists(engine.root() + "/probes/ab_calibrated_probe/probe.json");
  ProbeSpec ps;
  ps.id = "ab_calibrated_probe";
  ps.data = abData.key;
  ps.samples = std::numeric_limits<std::size_t>::max();  // the whole training split, as every run
  const Metrics probe = (ready || haveProbeFile) ? engine.probe(ps, abData, ready, &ood, &probeOod) : Metrics{};
  std::optional<Evaluation> anyIn, anyOod;
  struct RowStats {
    AblationRow row;
    std::vector<double> l1, d1, rmse, oodL1, oodD1;
    std::vector<std::uint64_t> seeds;
  };
  std::vector<RowStats> stats;
  for (const AblationRow& row : ablationRows()) {
    RowStats st;
    st.row = row;
    for (std::uint64_t seed : row.finalist ? sc.abSeeds : std::vector<std::uint64_t>{sc.abSeeds.front()}) {
      const RunSpec r = ablationRun(sc, abData, row, seed);
      const Metrics none;
      const auto& ei = evalOf(r.id, abData.key);
      const auto& eo = evalOf(r.id, ood.key);
      out.cell({{"group", "in_domain"}, {"row", row.id}, {"x", 0}, {"seed", seed}}, ei ? ei->model : none);
      out.cell({{"group", "out_of_domain"}, {"row", row.id}, {"x", 0}, {"seed", seed}}, eo ? eo->model : none);
      if (ei && !anyIn) anyIn = ei;
      if (eo && !anyOod) anyOod = eo;
      if (ei && eo) {
        st.seeds.push_back(seed);
        st.l1.push_back(ei->model.metres.at("l1"));
        st.d1.push_back(ei->model.norm.at("d1"));
        st.rmse.push_back(ei->model.metres.at("rmse"));
        st.oodL1.push_back(eo->model.metres.at("l1"));
        st.oodD1.push_back(eo->model.norm.at("d1"));
      }
    }
    stats.push_back(std::move(st));
  }
  const Metrics none;
  const Metrics& meanIn = anyIn ? anyIn->meanImage : none;
  const Metrics& meanOod = anyOod ? anyOod->meanImage : none;
  out.cell({{"group", "in_domain"}, {"row", "mean_image"}, {"x", 0}, {"seed", 0}}, meanIn);
  out.cell({{"group", "out_of_domain"}, {"row", "mean_image"}, {"x", 0}, {"seed", 0}}, meanOod);
  out.cell({{"group", "in_domain"}, {"row", "ridge_probe"}, {"x", 0}, {"seed", 0}}, probe);
  out.cell({{"group", "out_of_domain"}, {"row", "ridge_probe"}, {"x", 0}, {"seed", 0}}, probeOod);

  // The headline: the best row (by its mean in-domain L1) against the probe and the mean image.
  const RowStats* best = nullptr;
  for (const RowStats& st : stats)
    if (!st.l1.empty() && (!best || spreadOf(st.l1).mean < spreadOf(best->l1).mean)) best = &st;
  out.md << headline(out, best ? best->row.id : "", best ? best->row.label + " (" + inputLabel(best->row.input) + ")" : "",
                    best ? spreadOf(best->l1) : Spread{}, probe, meanIn)
         << "\n\n";
  out.md << "RRDB generator without the GAN, " << (sc.abSteps > 0 ? std::to_string(sc.abSteps) + " steps" : "the epoch schedule")
         << " a run, validated on every val scene " << (sc.abValEvery > 0 ? "every " + std::to_string(sc.abValEvery) + " steps" : "at epoch ends")
         << " (the best checkpoint by val L1; never chosen on test); the training keys `" << [&] {
              Json shared = sc.train;
              shared.merge_patch({{"val_batches", 0}, {"val_every_steps", sc.abValEvery}, {"patience", 0}, {"max_steps", sc.abSteps}});
              return shared.dump();
            }() << "` under each row's recipe (training.h). Dataset: " << abData.description << " (" << engine.dataDir(abData)
         << "). In-domain: its held-out test scenes (every preset trained on). Out-of-domain: " << ood.description
         << ". L1 and RMSE in metres; d1 = share of pixels within 1.25x. Rows with several seeds: mean ± sd (min-max).\n\n"
         << "| row | input | seeds | in-domain L1 (m) | vs probe | vs mean image | d1 | RMSE (m) | out-of-domain L1 (m) | OOD d1 |\n"
            "|---|---|---|---|---|---|---|---|---|---|\n";
  std::vector<std::vector<double>> bars;
  std::vector<std::string> labels;
  for (const RowStats& st : stats) {
    const Spread l1 = spreadOf(st.l1);
    out.md << "| " << st.row.label << " | " << inputLabel(st.row.input) << " | " << st.l1.size() << " | " << spreadText(l1)
           << " | " << (l1.n ? relativeL1(l1.mean, probe) : "pending") << " | " << (l1.n ? relativeL1(l1.mean, meanIn) : "pending") << " | "
           << spreadText(spreadOf(st.d1)) << " | " << spreadText(spreadOf(st.rmse)) << " | " << spreadText(spreadOf(st.oodL1))
           << " | " << spreadText(spreadOf(st.oodD1)) << " |\n";
    std::string tick = st.row.id;  // gnuplot's enhanced text reads '_' as a subscript
    std::replace(tick.begin(), tick.end(), '_', '-');
    labels.push_back(tick);
    const Spread o = spreadOf(st.oodL1);
    bars.push_back({static_cast<double>(bars.size()), l1.n ? l1.mean : std::nan(""), o.n ? o.mean : std::nan("")});
  }
  for (const auto& [label, in, oo] : std::vector<std::tuple<std::string, const Metrics*, const Metrics*>>{
           {"baseline: mean depth image of the training split", &meanIn, &meanOod},
           {"baseline: ridge probe on the log echo envelope", &probe, &probeOod}})
    out.md << "| " << label << " | - | - | " << cellText(*in, "l1", true) << " | | | " << cellText(*in, "d1", false) << " | "
           << cellText(*in, "rmse", true) << " | " << cellText(*oo, "l1", true) << " | " << cellText(*oo, "d1", false) << " |\n";
  out.md << "\n";
  // What moved the numbers: each factor's effect on the echoes recipe (taken out) and on the
  // paper's (put in), seed 0 against seed 0.
  auto seed0 = [&](const std::string& id) {
    for (const RowStats& st : stats)
      if (st.row.id == id && !st.seeds.empty() && st.seeds.front() == sc.abSeeds.front()) return st.l1.front();
    return std::nan("");
  };
  const double e0 = seed0("echoes"), p0 = seed0("paper");
  out.md << "Each factor, seed " << sc.abSeeds.front() << " (in-domain L1 in metres; positive: the factor helps):\n\n"
         << "| factor | taken out of echoes | put into paper |\n|---|---|---|\n";
  for (const auto& [factor, outId, inId] : std::vector<std::tuple<std::string, std::string, std::string>>{
           {"noise at 20-40 dB SNR instead of full-scale variance", "echoes_fullscale_noise", "paper_snr_noise"},
           {"+-1.5 % start jitter keeping the direct sound instead of +-30 %", "echoes_wide_jitter", "paper_small_jitter"},
           {"both augmentation fixes", "", "paper_fixed_augmentation"},
           {"linear GCC instead of circular", "echoes_circular_gcc", "paper_linear_gcc"},
           {"mu-law compression", "echoes_linear_amplitude", "paper_mu_law"},
           {"cosine learning-rate schedule", "echoes_constant_lr", ""},
           {"augmentation at all (echoes' own)", "echoes_no_augmentation", ""}}) {
    auto effect = [&](double with, double without) {
      return std::isfinite(with) && std::isfinite(without) ? (without >= with ? "+" : "-") + fmt(std::abs(without - with)) + " m"
                                                           : std::string(outId.empty() && inId.empty() ? "-" : "pending");
    };
    out.md << "| " << factor << " | " << (outId.empty() ? "-" : effect(e0, seed0(outId))) << " | "
           << (inId.empty() ? "-" : effect(seed0(inId), p0)) << " |\n";
  }
  // The factors added to the echoes recipe rather than taken out of it.
  out.md << "\nAdded to the echoes recipe, seed " << sc.abSeeds.front() << " (positive: it helps):\n\n| addition | effect |\n|---|---|\n";
  for (const auto& [label, id] : std::vector<std::pair<std::string, std::string>>{
           {"GCC against the recordings' direct sound instead of the source", "echoes_direct_sound_reference"},
           {"grayscale weight 0.1 instead of 1", "echoes_gray_0.1"},
           {"depth prior (a residual over the mean image)", "echoes_depth_prior"},
           {"3 x the steps", "echoes_3x"},
           {"depth prior and 3 x the steps", "echoes_prior_3x"},
           {"waveform input instead of GCC-PHAT", "echoes_waveform"},
           {"spectrogram input instead of GCC-PHAT", "echoes_spectrogram"},
           {"log-envelope input instead of GCC-PHAT", "echoes_envelope"},
           {"spectrogram input and 3 x the steps", "echoes_spectrogram_3x"}}) {
    const double v = seed0(id);
    out.md << "| " << label << " | "
           << (std::isfinite(v) && std::isfinite(e0) ? (v <= e0 ? "+" : "-") + fmt(std::abs(e0 - v)) + " m" : std::string("pending"))
           << " |\n";
  }
  out.md << "\n";
  std::string xt;
  for (std::size_t i = 0; i < labels.size(); ++i) xt += (i ? ", " : "") + plot::quoted(labels[i]) + " " + std::to_string(i);
  std::string lines;
  if (probe.done) lines += ", " + plot::number(probe.metres.at("l1")) + " with lines dt 2 lw 2 lc rgb '#2a9d3a' title 'ridge probe (in-domain)'";
  if (meanIn.done) lines += ", " + plot::number(meanIn.metres.at("l1")) + " with lines dt 3 lw 2 lc rgb '#555555' title 'mean image (in-domain)'";
  writePicture(figDir, "ablation",
               plot::dataBlock("b", bars) + "set style fill solid 0.8 border -1\nset boxwidth 0.35\nset grid ytics\n"
               "set ylabel 'test depth L1 (m)'\nset xtics (" + xt + ") rotate by -35 font ',9'\nset xrange [-0.6:" +
               std::to_string(labels.size() - 0.4) + "]\nset yrange [0:*]\nset key outside top center horizontal\nset bmargin 9\n"
               "plot $b using ($1-0.18):2 with boxes lc rgb '#1f5fa8' title 'in-domain (held-out scenes)', "
               "$b using ($1+0.18):3 with boxes lc rgb '#c03020' title 'out-of-domain (open-plan)'" + lines + "\n",
               1300, 620, anyFinite(bars));
  out.pictures.push_back("ablation");
  out.md << "![ablation](ablation.png)\n";
}

void tableOneSection(Output& out, const Scale& sc, const DataSpec& calibrated, const Metrics& probe,
                     const std::function<const std::optional<Evaluation>&(const std::string&, const std::string&)>& evalOf,
                     const std::string& figDir);

// The seed table: the three inputs ranked with every seed (in- and out-of-domain, against the
// probe and the mean image), then the seed paper's Table 1 rows at the first seed.
void seedTable(Engine& engine, Output& out, const Scale& sc, const DataSpec& calibrated, const DataSpec& ood,
               const std::function<const std::optional<Evaluation>&(const std::string&, const std::string&)>& evalOf,
               bool computeMissing, const std::string& figDir) {
  const std::size_t largest = sc.sourceSamples;
  const bool ready = computeMissing && engine.dataReady(calibrated) && engine.dataReady(ood);
  const ProbeSpec ps = lcProbe(calibrated, largest, 0);
  const bool haveProbeFile = fileExists(engine.root() + "/probes/" + ps.id + "/probe.json");
  Metrics probeOod;
  const Metrics probe = (ready || haveProbeFile) ? engine.probe(ps, calibrated, ready, &ood, &probeOod) : Metrics{};
  // The same probe on GCC-PHAT's lag energy: what a linear map still reads after the phase transform.
  ProbeSpec gps = ps;
  gps.id += "_gcc";
  gps.input = dataset::AudioEncoding::GccPhat;
  Metrics gccProbeOod;
  const Metrics gccProbe = (ready || fileExists(engine.root() + "/probes/" + gps.id + "/probe.json"))
                               ? engine.probe(gps, calibrated, ready, &ood, &gccProbeOod)
                               : Metrics{};
  out.cell({{"group", "in_domain"}, {"row", "ridge_probe_gcc"}, {"x", 0}, {"seed", 0}}, gccProbe);
  out.cell({{"group", "out_of_domain"}, {"row", "ridge_probe_gcc"}, {"x", 0}, {"seed", 0}}, gccProbeOod);
  const Metrics none;
  struct InputStats {
    std::string input;
    int factor = 1;  // the step budget's multiple
    std::map<std::uint64_t, double> l1BySeed;
    std::vector<double> l1, d1, rmse, oodL1, oodD1;
    std::string row() const { return factor > 1 ? input + "_x" + std::to_string(factor) : input; }
    std::string label() const {
      return inputLabel(input) + (factor > 1 ? ", " + std::to_string(factor) + " x the steps" : std::string());
    }
  };
  std::vector<InputStats> stats;
  std::optional<Evaluation> anyIn, anyOod;
  std::vector<std::pair<std::string, int>> rows;
  for (const std::string& input : seedTableInputs()) rows.emplace_back(input, 1);
  for (const std::string& input : seedTableLongInputs()) rows.emplace_back(input, kSeedTableLongFactor);
  for (const auto& [input, factor] : rows) {
    InputStats st;
    st.input = input;
    st.factor = factor;
    for (std::uint64_t seed : sc.seeds) {
      const std::string id = lcRunId(calibrated, input, largest, seed, factor);
      const auto& ei = evalOf(id, calibrated.key);
      const auto& eo = evalOf(id, ood.key);
      out.cell({{"group", "in_domain"}, {"row", st.row()}, {"x", 0}, {"seed", seed}}, ei ? ei->model : none);
      out.cell({{"group", "out_of_domain"}, {"row", st.row()}, {"x", 0}, {"seed", seed}}, eo ? eo->model : none);
      if (ei && !anyIn) anyIn = ei;
      if (eo && !anyOod) anyOod = eo;
      if (!ei || !eo) continue;
      st.l1BySeed[seed] = ei->model.metres.at("l1");
      st.l1.push_back(ei->model.metres.at("l1"));
      st.d1.push_back(ei->model.norm.at("d1"));
      st.rmse.push_back(ei->model.metres.at("rmse"));
      st.oodL1.push_back(eo->model.metres.at("l1"));
      st.oodD1.push_back(eo->model.norm.at("d1"));
    }
    stats.push_back(std::move(st));
  }
  const Metrics& meanIn = anyIn ? anyIn->meanImage : none;
  const Metrics& meanOod = anyOod ? anyOod->meanImage : none;
  out.cell({{"group", "out_of_domain"}, {"row", "mean_image"}, {"x", 0}, {"seed", 0}}, meanOod);
  out.cell({{"group", "out_of_domain"}, {"row", "ridge_probe"}, {"x", 0}, {"seed", 0}}, probeOod);

  // Ranked by the mean over the seeds done (an input with fewer seeds is ranked, and says so), among
  // the rows of one step budget; the headline's best network is the best row of any budget.
  auto rankedAt = [&](int factor) {
    std::vector<const InputStats*> r;
    for (const InputStats& st : stats)
      if (!st.l1.empty() && st.factor == factor) r.push_back(&st);
    std::sort(r.begin(), r.end(), [](const InputStats* a, const InputStats* b) { return spreadOf(a->l1).mean < spreadOf(b->l1).mean; });
    return r;
  };
  const std::vector<const InputStats*> ranked = rankedAt(1), rankedLong = rankedAt(kSeedTableLongFactor);
  const InputStats* best = nullptr;
  for (const InputStats* st : {ranked.empty() ? nullptr : ranked.front(), rankedLong.empty() ? nullptr : rankedLong.front()})
    if (st && (!best || spreadOf(st->l1).mean < spreadOf(best->l1).mean)) best = st;
  out.md << headline(out, best ? best->row() : "", best ? "RRDB + " + best->label() : "", best ? spreadOf(best->l1) : Spread{},
                     probe, meanIn)
         << "\n\n";
  out.md << "## The three inputs, " << sc.seeds.size() << " seeds\n\nRRDB generator without the GAN, the `echoes` recipe, "
         << sizeLabel(largest) << " training samples of " << calibrated.description << ", "
         << (sc.steps > 0 ? std::to_string(sc.steps) + " steps a run (and " + std::to_string(kSeedTableLongFactor * sc.steps) +
                                " in the rows with " + std::to_string(kSeedTableLongFactor) + " x the steps; the learning rate's"
                                " cosine spans each run's budget)"
                          : "the epoch schedule a run")
         << ", the best checkpoint by"
         << " val L1 (never chosen on test); training keys `" << sc.train.dump() << "`. In-domain: the dataset's held-out"
         << " test scenes (stratified: every preset trained on). Out-of-domain: " << ood.description
         << ". L1 and RMSE in metres; d1 = share of pixels within 1.25x; mean ± sd (min-max) over seeds.\n\n"
         << "| input | seeds | in-domain L1 (m) | vs probe | vs mean image | d1 | RMSE (m) | out-of-domain L1 (m) | OOD d1 |\n"
            "|---|---|---|---|---|---|---|---|---|\n";
  std::vector<std::vector<double>> bars;
  std::vector<std::string> labels;
  for (const InputStats& st : stats) {
    const Spread l1 = spreadOf(st.l1), o = spreadOf(st.oodL1);
    out.md << "| " << st.label() << " | " << st.l1.size() << " | " << spreadText(l1) << " | "
           << (l1.n ? relativeL1(l1.mean, probe) : "pending") << " | " << (l1.n ? relativeL1(l1.mean, meanIn) : "pending") << " | "
           << spreadText(spreadOf(st.d1)) << " | " << spreadText(spreadOf(st.rmse)) << " | " << spreadText(o) << " | "
           << spreadText(spreadOf(st.oodD1)) << " |\n";
    labels.push_back(st.factor > 1 ? std::string(inputLabel(st.input)) + ", " + std::to_string(st.factor) + "x" : inputLabel(st.input));
    bars.push_back({static_cast<double>(bars.size()), l1.n ? l1.mean : std::nan(""), l1.sd, o.n ? o.mean : std::nan(""), o.sd});
  }
  for (const auto& [label, in, oo] : std::vector<std::tuple<std::string, const Metrics*, const Metrics*>>{
           {"baseline: mean depth image of the training split", &meanIn, &meanOod},
           {"baseline: ridge probe on the log echo envelope", &probe, &probeOod},
           {"baseline: ridge probe on GCC-PHAT's lag energy", &gccProbe, &gccProbeOod}})
    out.md << "| " << label << " | - | " << cellText(*in, "l1", true) << " | | | " << cellText(*in, "d1", false) << " | "
           << cellText(*in, "rmse", true) << " | " << cellText(*oo, "l1", true) << " | " << cellText(*oo, "d1", false) << " |\n";
  // The ranking, each neighbour pair compared seed by seed.
  if (probe.done && gccProbe.done && meanIn.done)
    out.md << "\nWhat a linear map reads from each representation (in-domain L1): the echo envelope "
           << fmt(probe.metres.at("l1")) << " m, GCC-PHAT's lag energy " << fmt(gccProbe.metres.at("l1"))
           << " m, the mean image " << fmt(meanIn.metres.at("l1")) << " m (the same " << sizeLabel(largest)
           << " samples, bins and ridge grid; features probe.h).\n";
  auto rankingText = [&](const std::vector<const InputStats*>& r, const std::string& budget) {
    out.md << "\nRanking by mean in-domain L1, " << budget << ": ";
    if (r.empty()) out.md << "pending";
    for (std::size_t i = 0; i < r.size(); ++i)
      out.md << (i ? " < " : "") << inputLabel(r[i]->input) << " (" << fmt(spreadOf(r[i]->l1).mean) << " m)";
    out.md << ".\n";
    for (std::size_t i = 0; i + 1 < r.size(); ++i) {
      std::vector<double> diff;
      for (const auto& [seed, l] : r[i]->l1BySeed)
        if (r[i + 1]->l1BySeed.count(seed)) diff.push_back(r[i + 1]->l1BySeed.at(seed) - l);
      const Spread d = spreadOf(diff);
      out.md << "- " << inputLabel(r[i]->input) << " against " << inputLabel(r[i + 1]->input) << ": ";
      if (d.n == 0) {
        out.md << "no seed done by both\n";
        continue;
      }
      out.md << fmt(d.mean) << " m better in L1 paired by seed";
      if (d.n > 1)
        out.md << " (per seed " << fmt(d.lo) << " to " << fmt(d.hi) << " m; "
               << (d.lo > 0 ? "better for every seed" : "the order changes between seeds") << ")";
      else
        out.md << " (one seed)";
      out.md << "\n";
    }
  };
  rankingText(ranked, std::to_string(sc.steps) + " steps");
  rankingText(rankedLong, std::to_string(kSeedTableLongFactor * sc.steps) + " steps");
  for (const auto& [key, r] : {std::pair{"ranking", &ranked}, std::pair{"ranking_long", &rankedLong}}) {
    Json ranking = Json::array();
    for (const InputStats* st : *r) ranking.push_back(st->input);
    out.json[key] = ranking;
  }
  out.md << "\n";
  std::string xt;
  for (std::size_t i = 0; i < labels.size(); ++i) xt += (i ? ", " : "") + plot::quoted(labels[i]) + " " + std::to_string(i);
  std::string lines;
  if (probe.done) lines += ", " + plot::number(probe.metres.at("l1")) + " with lines dt 2 lw 2 lc rgb '#2a9d3a' title 'ridge probe (in-domain)'";
  if (meanIn.done) lines += ", " + plot::number(meanIn.metres.at("l1")) + " with lines dt 3 lw 2 lc rgb '#555555' title 'mean image (in-domain)'";
  writePicture(figDir, "seed_inputs",
               plot::dataBlock("b", bars) + "set style fill solid 0.8 border -1\nset boxwidth 0.35\nset grid ytics\n"
               "set ylabel 'test depth L1 (m), mean and sd over seeds'\nset xtics (" + xt + ")\nset xrange [-0.6:" +
               std::to_string(labels.size() - 0.4) + "]\nset yrange [0:*]\nset key outside top center horizontal\n"
               "plot $b using ($1-0.18):2 with boxes lc rgb '#1f5fa8' title 'in-domain (held-out scenes)', "
               "$b using ($1-0.18):2:3 with yerrorbars lc rgb '#000000' pt 0 notitle, "
               "$b using ($1+0.18):4 with boxes lc rgb '#c03020' title 'out-of-domain (open-plan)', "
               "$b using ($1+0.18):4:5 with yerrorbars lc rgb '#000000' pt 0 notitle" + lines + "\n",
               900, 560, anyFinite(bars));
  out.pictures.push_back("seed_inputs");
  out.md << "![the three inputs](seed_inputs.png)\n\n";

  tableOneSection(out, sc, calibrated, probe, evalOf, figDir);
}

// The seed paper's Table 1 rows at the first seed (the RRDB generator's rows are the inputs' runs).
void tableOneSection(Output& out, const Scale& sc, const DataSpec& calibrated, const Metrics& probe,
                     const std::function<const std::optional<Evaluation>&(const std::string&, const std::string&)>& evalOf,
                     const std::string& figDir) {
  const std::size_t largest = sc.sourceSamples;
  const Metrics none;
  out.md << "## The seed paper's Table 1 rows\n\nSeed " << sc.seeds.front() << ", on the held-out test scenes of " << calibrated.description << ", "
         << sizeLabel(largest) << " training samples, " << (sc.steps > 0 ? std::to_string(sc.steps) + " steps" : "the epoch schedule")
         << " per run. Metrics on normalised depth (depth / max depth, Table 1's scale) for the GAN rows as in"
            " Table 1; L1 of both variants as Table 2; L1 and RMSE in metres for orientation.\n\n"
         << "| model | Abs Rel | Sq Rel | RMSE | RMSE log | d<1.25 | d<1.25^2 | d<1.25^3 | L1 gen-only | L1 GAN | L1 gen-only (m) | L1 GAN (m) | RMSE GAN (m) |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  std::vector<std::vector<double>> bars;
  std::vector<std::string> labels;
  std::optional<Evaluation> baseline;
  for (const auto& [arch, input] : tableOneRows()) {
    const RunSpec gen = lcRun(sc, calibrated, input, largest, sc.seeds.front(), arch, false);
    const RunSpec gan = lcRun(sc, calibrated, input, largest, sc.seeds.front(), arch, true);
    const auto& eg = evalOf(gen.id, calibrated.key);
    const auto& ea = evalOf(gan.id, calibrated.key);
    if (!baseline && eg) baseline = eg;
    const Metrics& mg = eg ? eg->model : none;
    const Metrics& ma = ea ? ea->model : none;
    const std::string label = std::string(arch == "direct" ? "BatVision" : "Ours (RRDB)") + " + " + inputLabel(input);
    out.md << "| " << label;
    for (const auto& metric : {"abs_rel", "sq_rel", "rmse", "rmse_log", "d1", "d2", "d3"}) out.md << " | " << cellText(ma, metric, false);
    out.md << " | " << cellText(mg, "l1", false, 4) << " | " << cellText(ma, "l1", false, 4) << " | " << cellText(mg, "l1", true)
           << " | " << cellText(ma, "l1", true) << " | " << cellText(ma, "rmse", true) << " |\n";
    out.cell({{"group", "seed_table"}, {"row", arch + "_" + input + "_gen"}, {"x", 0}, {"seed", 0}}, mg);
    out.cell({{"group", "seed_table"}, {"row", arch + "_" + input + "_gan"}, {"x", 0}, {"seed", 0}}, ma);
    labels.push_back(label);
    bars.push_back({static_cast<double>(bars.size()), mg.done ? mg.metres.at("l1") : std::nan(""), ma.done ? ma.metres.at("l1") : std::nan("")});
  }
  for (const auto& [label, row, m] : std::vector<std::tuple<std::string, std::string, Metrics>>{
           {"baseline: mean depth image", "mean_image", baseline ? baseline->meanImage : none},
           {"baseline: per-row mean", "per_row", baseline ? baseline->perRow : none},
           {"baseline: ridge probe on the log echo envelope", "ridge_probe", probe}}) {
    out.md << "| " << label;
    for (const auto& metric : {"abs_rel", "sq_rel", "rmse", "rmse_log", "d1", "d2", "d3"}) out.md << " | " << cellText(m, metric, false);
    out.md << " | " << cellText(m, "l1", false, 4) << " | " << cellText(m, "l1", false, 4) << " | " << cellText(m, "l1", true) << " | "
           << cellText(m, "l1", true) << " | " << cellText(m, "rmse", true) << " |\n";
    out.cell({{"group", "seed_table"}, {"row", row}, {"x", 0}, {"seed", 0}}, m);
  }
  // Which row is best, and does any beat every baseline?
  std::string best;
  double bestL1 = 1e300;
  for (std::size_t i = 0; i < labels.size(); ++i)
    for (int v : {1, 2})
      if (std::isfinite(bars[i][v]) && bars[i][v] < bestL1) bestL1 = bars[i][v], best = labels[i] + (v == 1 ? " (gen-only)" : " (GAN)");
  const double baseL1 = baseline && probe.done ? std::min({baseline->meanImage.metres.at("l1"), baseline->perRow.metres.at("l1"), probe.metres.at("l1")}) : std::nan("");
  out.md << "\n- Best row by L1 (m): **" << (best.empty() ? "pending" : best + ", " + fmt(bestL1) + " m") << "**; best baseline: "
         << (std::isfinite(baseL1) ? fmt(baseL1) + " m" : "pending") << "\n";
  if (!best.empty() && std::isfinite(baseL1))
    out.md << "- " << (bestL1 < baseL1 ? "It beats every baseline by " + fmt(baseL1 - bestL1) + " m (" + fmt(100 * (baseL1 - bestL1) / baseL1, 1) + " %)."
                                       : "No row beats every baseline (the best is " + fmt(bestL1 - baseL1) + " m worse).")
           << "\n";
  out.json["best_row"] = best;
  out.md << "\nThe seed paper's Table 1 (GAN models, its real data; normalised depth) and Table 2's L1, for orientation only:\n\n"
            "| model | Abs Rel | Sq Rel | RMSE | RMSE log | d<1.25 | d<1.25^2 | d<1.25^3 | L1 gen-only | L1 GAN |\n|---|---|---|---|---|---|---|---|---|---|\n"
            "| BatVision + waveforms | 1.670 | 0.488 | 0.259 | 3.118 | 0.249 | 0.359 | 0.484 | 0.0880 | 0.0930 |\n"
            "| BatVision + spectrograms | 1.544 | 0.398 | 0.241 | 3.177 | 0.256 | 0.369 | 0.521 | 0.0742 | 0.0878 |\n"
            "| BatVision + GCC | 1.782 | 0.464 | 0.252 | 3.231 | 0.236 | 0.330 | 0.454 | 0.0678 | 0.0758 |\n"
            "| Ours + waveforms | 1.839 | 0.472 | 0.245 | 3.253 | 0.252 | 0.357 | 0.471 | 0.0698 | 0.0773 |\n"
            "| Ours + GCC | 1.542 | 0.454 | 0.235 | 3.168 | 0.290 | 0.424 | 0.556 | 0.0645 | 0.0732 |\n\n";
  std::string xt;
  for (std::size_t i = 0; i < labels.size(); ++i) xt += (i ? ", " : "") + plot::quoted(labels[i]) + " " + std::to_string(i);
  const double baseLine = std::isfinite(baseL1) ? baseL1 : 0;
  writePicture(figDir, "seed_table",
               plot::dataBlock("b", bars) + "set style data histograms\nset style histogram clustered gap 1\n"
               "set style fill solid 0.8 border -1\nset boxwidth 0.35\nset grid ytics\nset ylabel 'test depth L1 (m)'\n"
               "set xtics (" + xt + ") rotate by -20\nset xrange [-0.6:" + std::to_string(labels.size() - 0.4) + "]\nset yrange [0:*]\n"
               "plot $b using ($1-0.18):2 with boxes lc rgb '#1f5fa8' title 'generator only', "
               "$b using ($1+0.18):3 with boxes lc rgb '#c03020' title 'with the GAN', " +
               plot::number(baseLine) + " with lines dt 2 lw 2 lc rgb '#555555' title 'best baseline'\n",
               1100, 520, anyFinite(bars));
  out.pictures.push_back("seed_table");
  out.md << "![seed table](seed_table.png)\n";
}

// The transfer study: per target fraction, target-only against pretrain + finetune (paired by seed),
// the source network zero-shot, the target's mean image and a ridge probe on the same subset.
void transferTable(Engine& engine, Output& out, const Scale& sc, const DataSpec& calibrated, const DataSpec& target,
                   const DataSpec& ood,
                   const std::function<const std::optional<Evaluation>&(const std::string&, const std::string&)>& evalOf,
                   bool computeMissing, const std::string& figDir) {
  const std::size_t largest = sc.sourceSamples;
  std::ostringstream tbl;
  tbl << "Target: " << target.description << " (" << engine.dataDir(target) << "). Source: " << calibrated.description
         << ". Metrics on the target's test split; mean ± sd (min-max) over seeds " << sc.seeds.size()
         << ". Pretrain: RRDB + " << inputLabel(kTransferInput) << " on " << sizeLabel(largest) << " source samples, "
         << (sc.steps > 0 ? std::to_string(kTransferSourceFactor * sc.steps) + " steps" : std::string("the epoch schedule"))
         << " (the seed table's best row); finetune and target-only (the same input): "
         << (sc.transferSteps > 0 ? std::to_string(sc.transferSteps) + " steps" : "the epoch schedule")
         << " each, best checkpoint on the target's val split; every run the `echoes` recipe, training keys `" << sc.train.dump()
         << "`. The ridge probe is fitted on the same target subset. Out-of-domain: each network on " << ood.description
         << " (the source's sensor).\n\n"
         << "| target fraction | target samples | method | L1 (m) | RMSE (m) | Abs Rel | d1 | out-of-domain L1 (m) | seeds |\n"
            "|---|---|---|---|---|---|---|---|---|\n";
  const std::size_t targetTrain = engine.trainSize(target);
  std::vector<std::vector<double>> curve;
  std::ostringstream gains;
  const bool ready = computeMissing && engine.dataReady(target) && engine.dataReady(ood) && targetTrain > 0;
  struct AtFraction {
    std::string method, label;
    Spread l1;
    Metrics probe, mean;
  };
  std::optional<AtFraction> first;  // the best network at the smallest fraction, for the first line
  for (double f : sc.fractions) {
    std::map<std::string, std::map<std::string, std::vector<double>>> values;  // method -> metric -> per seed
    std::map<std::uint64_t, double> ftL1, scratchL1;
    for (std::uint64_t seed : sc.seeds) {
      const std::string pre = lcRunId(calibrated, kTransferInput, largest, seed, kTransferSourceFactor);
      const std::string ft = "tr_" + target.key + "_finetune_f" + percent(f) + "_s" + std::to_string(seed);
      const std::string scratch = "tr_" + target.key + "_scratch_f" + percent(f) + "_s" + std::to_string(seed);
      const Metrics none;
      const auto& ez = evalOf(pre, target.key);
      const auto& ef = evalOf(ft, target.key);
      const auto& es = evalOf(scratch, target.key);
      const auto& ozs = evalOf(pre, ood.key);
      const auto& ofs = evalOf(ft, ood.key);
      const auto& oss = evalOf(scratch, ood.key);
      const Json keys{{"group", "fraction_" + percent(f)}, {"x", f}, {"seed", seed}};
      auto add = [&](const std::string& method, const Metrics& m, const Metrics* oodM) {
        Json k = keys;
        k["row"] = method;
        out.cell(k, m);
        if (m.done)
          for (const char* metric : {"l1", "rmse", "abs_rel", "d1"})
            values[method][metric].push_back(std::string(metric) == "abs_rel" || std::string(metric) == "d1" ? m.norm.at(metric) : m.metres.at(metric));
        if (!oodM) return;
        k["group"] = "fraction_" + percent(f) + "_ood";
        out.cell(k, *oodM);
        if (oodM->done) values[method]["ood_l1"].push_back(oodM->metres.at("l1"));
      };
      add("target_only", es ? es->model : none, oss ? &oss->model : &none);
      add("pretrain_finetune", ef ? ef->model : none, ofs ? &ofs->model : &none);
      add("source_only", ez ? ez->model : none, ozs ? &ozs->model : &none);
      add("target_mean_image", es ? es->meanImage : none, nullptr);
      if (ef) ftL1[seed] = ef->model.metres.at("l1");
      if (es) scratchL1[seed] = es->model.metres.at("l1");
    }
    const std::size_t n = targetTrain ? std::max<std::size_t>(2, std::llround(f * targetTrain)) : 0;
    // The ridge probe on the same share of the target's training split.
    Metrics probe, probeOod;
    const ProbeSpec ps = lcProbe(target, n, 0);
    if (n > 0 && (ready || fileExists(engine.root() + "/probes/" + ps.id + "/probe.json")))
      probe = engine.probe(ps, target, ready, &ood, &probeOod);
    out.cell({{"group", "fraction_" + percent(f)}, {"row", "ridge_probe"}, {"x", f}, {"seed", 0}}, probe);
    out.cell({{"group", "fraction_" + percent(f) + "_ood"}, {"row", "ridge_probe"}, {"x", f}, {"seed", 0}}, probeOod);
    std::vector<double> row{f};
    for (const auto& [method, label] : std::vector<std::pair<std::string, std::string>>{
             {"target_only", "target-only (from scratch)"}, {"pretrain_finetune", "pretrain + finetune"},
             {"source_only", "source-only (zero-shot)"}, {"target_mean_image", "baseline: mean image of the target subset"}}) {
      auto& v = values[method];
      tbl << "| " << percent(f) << " % | " << (n ? std::to_string(n) : "-") << " | " << label << " | "
          << spreadText(spreadOf(v["l1"])) << " | " << spreadText(spreadOf(v["rmse"])) << " | "
          << spreadText(spreadOf(v["abs_rel"])) << " | " << spreadText(spreadOf(v["d1"])) << " | "
          << (method == "target_mean_image" ? "-" : spreadText(spreadOf(v["ood_l1"]))) << " | " << v["l1"].size() << " |\n";
      const Spread s = spreadOf(v["l1"]);
      row.insert(row.end(), {s.n ? s.mean : std::nan(""), s.n ? s.lo : std::nan(""), s.n ? s.hi : std::nan("")});
      const bool network = method == "target_only" || method == "pretrain_finetune" || method == "source_only";
      if (f == sc.fractions.front() && network && s.n && (!first || s.mean < first->l1.mean)) {
        Metrics mean;
        if (!values["target_mean_image"]["l1"].empty()) {
          mean.done = true;
          mean.metres["l1"] = spreadOf(values["target_mean_image"]["l1"]).mean;
        }
        first = AtFraction{method,
                           method == "source_only" ? label + ", no target data (against the baselines of " + percent(f) +
                                                         " % of the target)"
                                                   : label + " at " + percent(f) + " % of the target",
                           s, probe, mean};
      }
    }
    tbl << "| " << percent(f) << " % | " << (n ? std::to_string(n) : "-") << " | baseline: ridge probe on the target subset | "
        << cellText(probe, "l1", true) << " | " << cellText(probe, "rmse", true) << " | " << cellText(probe, "abs_rel", false) << " | "
        << cellText(probe, "d1", false) << " | " << cellText(probeOod, "l1", true) << " | - |\n";
    curve.push_back(row);
    std::vector<double> diff;
    for (const auto& [seed, l] : ftL1)
      if (scratchL1.count(seed)) diff.push_back(scratchL1[seed] - l);
    const Spread g = spreadOf(diff);
    gains << "- " << percent(f) << " %: pretrain + finetune is ";
    if (g.n == 0) {
      gains << "pending\n";
    } else {
      const bool consistent = g.lo > 0 || g.hi < 0;
      const double scratchMean = spreadOf(values["target_only"]["l1"]).mean;
      gains << fmt(std::abs(g.mean)) << " m (" << fmt(100 * std::abs(g.mean) / scratchMean, 1) << " %) "
            << (g.mean > 0 ? "better" : "worse") << " than target-only in L1"
            << (g.n > 1 ? " (per-seed differences " + fmt(g.lo) + " to " + fmt(g.hi) + " m; " +
                              (consistent ? "the same sign for every seed" : "inside the spread: the sign changes between seeds") + ")"
                        : " (one seed: no spread)")
            << "\n";
    }
    out.json["gain_m"][percent(f)] = g.n ? Json{{"mean", g.mean}, {"sd", g.sd}, {"min", g.lo}, {"max", g.hi}, {"seeds", g.n}} : Json(nullptr);
  }
  out.md << (first ? headline(out, first->method, first->label, first->l1, first->probe, first->mean, "target-test")
                    : headline(out, "", "", Spread{}, Metrics{}, Metrics{}))
         << "\n\n" << tbl.str();
  out.md << "\nGain of pretraining (target-only L1 minus pretrain + finetune L1, paired by seed; the share of target-only's L1):\n\n"
         << gains.str() << "\n";
  writePicture(figDir, "transfer_curve",
               plot::dataBlock("t", curve) +
                   "set logscale x\nset grid\nset xlabel 'target fraction of its training split'\nset ylabel 'test depth L1 (m)'\n"
                   "set xtics (" + [&] {
                     std::string t;
                     for (double f : sc.fractions) t += (t.empty() ? "" : ", ") + plot::quoted(percent(f) + " %%") + " " + plot::number(f);  // tic labels are formats
                     return t;
                   }() + ")\nset key top right\nset offsets graph 0.05, graph 0.05, 0, 0\n"
                   "plot $t using 1:2:3:4 with yerrorlines lw 2 pt 7 lc rgb '#c03020' title 'target-only', "
                   "$t using 1:5:6:7 with yerrorlines lw 2 pt 5 lc rgb '#1f5fa8' title 'pretrain + finetune', "
                   "$t using 1:8:9:10 with yerrorlines lw 2 pt 9 lc rgb '#2a9d3a' title 'source-only (zero-shot)', "
                   "$t using 1:11 with lines dt 2 lw 2 lc rgb '#555555' title 'mean image of the target subset'\n",
               900, 520, anyFinite(curve));
  out.pictures.push_back("transfer_curve");
  // Validation L1 against the optimiser step (seed 0): how fast each starts and where it ends.
  std::string loss, lossCmd;
  int k = 0;
  for (double f : sc.fractions)
    for (const std::string method : {"finetune", "scratch"}) {
      const std::string id = "tr_" + target.key + "_" + method + "_f" + percent(f) + "_s" + std::to_string(sc.seeds.front());
      std::vector<std::vector<double>> pts;
      const std::string path = engine.runDir(id) + "/metrics.jsonl";
      if (fileExists(path)) {
        std::istringstream in(readFile(path));
        for (std::string line; std::getline(in, line);)
          if (!line.empty()) {
            const Json j = Json::parse(line);
            if (j.contains("val_l1_m")) pts.push_back({j.at("step").get<double>(), j.at("val_l1_m").get<double>()});
          }
      }
      if (pts.empty()) continue;
      const std::string b = "loss" + std::to_string(k++);
      loss += plot::dataBlock(b, pts);
      lossCmd += std::string(lossCmd.empty() ? "plot " : ", ") + "$" + b + " using 1:2 with linespoints lw 2 " +
                 (method == std::string("finetune") ? "dt 1 lc rgb '#1f5fa8'" : "dt 2 lc rgb '#c03020'") +
                 " title " + plot::quoted((method == std::string("finetune") ? "finetune " : "target-only ") + percent(f) + " %");
    }
  if (!lossCmd.empty()) {
    writePicture(figDir, "transfer_loss",
                 loss + "set grid\nset xlabel 'optimiser step'\nset ylabel 'val depth L1 (m)'\nset key top right\n" + lossCmd + "\n");
    out.pictures.push_back("transfer_loss");
  }
  out.md << "![transfer](transfer_curve.png)\n";
  if (!lossCmd.empty()) out.md << "![validation L1 by step](transfer_loss.png)\n";
}

// The learning curve: per training-set size, each input against the three baselines fitted on the
// same subset, in domain and out of domain.
void learningCurveTable(Engine& engine, Output& out, const Scale& sc, const DataSpec& curve, const DataSpec& ood,
                        const std::function<const std::optional<Evaluation>&(const std::string&, const std::string&)>& evalOf,
                        bool computeMissing, const std::string& figDir) {
  const std::size_t largest = sc.sizes.back();
  const std::vector<std::string>& inputs = curveInputs();
  std::ostringstream tbl;
  tbl << "Depth L1 and RMSE in metres on the held-out test scenes of " << curve.description
      << " (whole scenes never seen in training, stratified by preset). Networks: RRDB generator, no GAN, "
      << (sc.steps > 0 ? std::to_string(kCurveFactor * sc.steps) + " steps" : std::string("the epoch schedule"))
      << " per run at every size, best checkpoint on the val split"
      << (sc.curveValEvery > 0 ? " (validated every " + std::to_string(sc.curveValEvery) + " steps)" : std::string())
      << "; the `echoes` recipe, training keys `" << sc.train.dump()
      << "`. Baselines, fitted on the same training subset: the mean depth image, the per-row mean, and a ridge probe on"
         " the log echo envelope (its strength chosen on the val split). Out-of-domain: " << ood.description << ".\n\n";
  tbl << "| samples |";
  for (const std::string& input : inputs) tbl << " " << inputLabel(input) << " L1 (m) |";
  tbl << " mean image L1 | per-row L1 | ridge probe L1 |";
  for (const std::string& input : inputs) tbl << " " << inputLabel(input) << " RMSE | " << inputLabel(input) << " d1 |";
  for (const std::string& input : inputs) tbl << " " << inputLabel(input) << " OOD L1 |";
  tbl << " mean image OOD L1 | probe OOD L1 |\n|---|";
  for (std::size_t k = 0; k < 4 * inputs.size() + 5; ++k) tbl << "---|";
  tbl << "\n";
  out.json["first_beats_baselines"] = Json::object();
  struct Best {
    std::string input;
    double l1 = 0;
    Metrics probe, mean;
  };
  std::optional<Best> best;  // the best network at the largest size
  std::vector<std::vector<double>> rows;
  std::map<std::string, std::string> firstBeat;
  std::map<std::string, bool> pendingFor;
  const Metrics none;
  auto l1 = [](const Metrics& m) { return m.done ? m.metres.at("l1") : std::nan(""); };
  for (std::size_t n : sc.sizes) {
    const ProbeSpec ps = lcProbe(curve, n, 0);
    const bool ready = computeMissing && engine.dataReady(curve) && engine.dataReady(ood);
    Metrics probeOod;
    const Metrics probe = engine.probe(ps, curve, ready, &ood, &probeOod);
    std::vector<const Metrics*> in, outOf;
    const Metrics *mean = &none, *perRow = &none, *meanOod = &none;
    for (const std::string& input : inputs) {
      const auto& e = evalOf(lcRunId(curve, input, n, 0, kCurveFactor), curve.key);
      const auto& o = evalOf(lcRunId(curve, input, n, 0, kCurveFactor), ood.key);
      in.push_back(e ? &e->model : &none);
      outOf.push_back(o ? &o->model : &none);
      if (e && !mean->done) mean = &e->meanImage, perRow = &e->perRow;
      if (o && !meanOod->done) meanOod = &o->meanImage;
    }
    const std::size_t size = engine.trainSize(curve);
    const std::size_t actual = size ? std::min(n, size) : n;
    tbl << "| " << actual << " |";
    for (const Metrics* m : in) tbl << " " << cellText(*m, "l1", true) << " |";
    tbl << " " << cellText(*mean, "l1", true) << " | " << cellText(*perRow, "l1", true) << " | " << cellText(probe, "l1", true) << " |";
    for (const Metrics* m : in) tbl << " " << cellText(*m, "rmse", true) << " | " << cellText(*m, "d1", false) << " |";
    for (const Metrics* m : outOf) tbl << " " << cellText(*m, "l1", true) << " |";
    tbl << " " << cellText(*meanOod, "l1", true) << " | " << cellText(probeOod, "l1", true) << " |\n";
    const double x = static_cast<double>(actual);
    std::vector<double> row{x};
    for (std::size_t k = 0; k < inputs.size(); ++k) {
      out.cell({{"group", curve.key}, {"row", inputs[k]}, {"x", x}, {"seed", 0}}, *in[k]);
      out.cell({{"group", curve.key + "_ood"}, {"row", inputs[k]}, {"x", x}, {"seed", 0}}, *outOf[k]);
      row.push_back(l1(*in[k]));
      if (n == largest && in[k]->done && (!best || l1(*in[k]) < best->l1)) best = Best{inputs[k], l1(*in[k]), probe, *mean};
      const bool complete = in[k]->done && mean->done && perRow->done && probe.done;
      if (!complete) pendingFor[inputs[k]] = true;
      if (complete && firstBeat[inputs[k]].empty() && l1(*in[k]) < std::min({l1(*mean), l1(*perRow), l1(probe)}))
        firstBeat[inputs[k]] = std::to_string(actual);
    }
    out.cell({{"group", curve.key}, {"row", "mean_image"}, {"x", x}, {"seed", 0}}, *mean);
    out.cell({{"group", curve.key}, {"row", "per_row"}, {"x", x}, {"seed", 0}}, *perRow);
    out.cell({{"group", curve.key}, {"row", "ridge_probe"}, {"x", x}, {"seed", 0}}, probe);
    out.cell({{"group", curve.key + "_ood"}, {"row", "mean_image"}, {"x", x}, {"seed", 0}}, *meanOod);
    out.cell({{"group", curve.key + "_ood"}, {"row", "ridge_probe"}, {"x", x}, {"seed", 0}}, probeOod);
    for (double v : {l1(*mean), l1(*perRow), l1(probe)}) row.push_back(v);
    rows.push_back(row);
  }
  tbl << "\n";
  for (const std::string& input : inputs) {
    const std::string text = !firstBeat[input].empty() ? firstBeat[input] + " samples"
                             : pendingFor[input]     ? "not at the sizes done so far (others pending)"
                                                     : "no tested size (up to " + sizeLabel(largest) + ")";
    tbl << "- " << inputLabel(input) << " first beats every baseline (L1 in metres) at: **" << text << "**\n";
    out.json["first_beats_baselines"][input] = firstBeat[input].empty() ? Json(nullptr) : Json(std::stoul(firstBeat[input]));
  }
  tbl << "\n";
  std::string plotCmd;
  if (!anyFinite(rows)) {
    plotCmd = kPendingPanel;
  } else {
    static const char* const colours[] = {"#c03020", "#1f5fa8", "#8a4fb0", "#d08a10"};
    static const int points[] = {5, 7, 11, 13};
    plotCmd = "plot ";
    for (std::size_t k = 0; k < inputs.size(); ++k)
      plotCmd += "$lc using 1:" + std::to_string(k + 2) + " with linespoints lw 2 pt " + std::to_string(points[k % 4]) +
                 " lc rgb '" + colours[k % 4] + "' title " + plot::quoted(inputLabel(inputs[k])) + ", ";
    const std::size_t b = inputs.size() + 2;
    plotCmd += "$lc using 1:" + std::to_string(b) + " with lines dt 2 lw 2 lc rgb '#555555' title 'mean image', $lc using 1:" +
               std::to_string(b + 1) + " with lines dt 3 lw 2 lc rgb '#888888' title 'per-row mean', $lc using 1:" +
               std::to_string(b + 2) + " with linespoints dt 4 lw 2 pt 9 lc rgb '#2a9d3a' title 'ridge probe'\n";
  }
  Spread spread;
  if (best) spread.n = 1, spread.mean = spread.lo = spread.hi = best->l1;
  out.md << headline(out, best ? best->input : "",
                     best ? "RRDB + " + std::string(inputLabel(best->input)) + " on " + sizeLabel(largest) + " samples" : "",
                     spread, best ? best->probe : Metrics{}, best ? best->mean : Metrics{})
         << "\n\n" << tbl.str();
  std::string ticks;
  for (std::size_t n : sc.sizes) ticks += (ticks.empty() ? "" : ", ") + plot::quoted(sizeLabel(n)) + " " + std::to_string(n);
  writePicture(figDir, "learning_curve",
               plot::dataBlock("lc", rows) + "set logscale x 2\nset grid\nset xlabel 'training samples'\n"
                   "set xtics (" + ticks + ")\nset offsets graph 0.05, graph 0.05, 0, 0\n"
                   "set ylabel 'test depth L1 (m)'\nset key below\nset title " + plot::quoted(curve.key) + " noenhanced\n" + plotCmd,
               800, 560);
  out.pictures.push_back("learning_curve");
  out.md << "![learning curve](learning_curve.png)\n";
}

}  // namespace

// ---------------------------------------------------------------------------------------------

ExperimentSummary runExperiment(const ExperimentRequest& request) {
  if (request.outDir.empty()) throw InputError("no output folder given", {"--out"});
  if (!request.targetDir.empty() && request.kind != ExperimentKind::Transfer)
    throw InputError("--target is for the transfer experiment", {request.targetDir, "--target"});
  makeDirectories(request.outDir);
  DirectoryLock lock(request.outDir);
  installStopHandlers();  // a signal during an evaluation or a probe stops before the next run
  Engine engine(request, scaleFor(request.scale));
  const Scale& sc = engine.scale();
  const std::string name = experimentName(request.kind);
  const std::string expDir = request.outDir + "/" + name;
  const bool compute = !request.planOnly;
  const auto started = std::chrono::steady_clock::now();

  const DataSpec calibrated = sourceData(sc), curve = curveData(sc);
  DataSpec target;
  if (request.kind == ExperimentKind::Transfer) {
    if (request.targetDir.empty()) {
      target = realLikeTarget(sc);
    } else {
      target.key = "target";
      target.externalDir = request.targetDir;
      target.description = "the dataset given with --target";
    }
  }
  std::map<std::string, DataSpec> data{{calibrated.key, calibrated}, {curve.key, curve}};
  if (!target.key.empty()) data[target.key] = target;
  const DataSpec abData = ablationData(sc), ood = outOfDomainData(sc);
  data[ood.key] = ood;  // every experiment's out-of-domain column
  if (request.kind == ExperimentKind::Ablation) data[abData.key] = abData;

  std::vector<DataSpec> needed;
  if (request.kind == ExperimentKind::LearningCurve) needed = {curve, ood};
  if (request.kind == ExperimentKind::Transfer) needed = {calibrated, target, ood};
  if (request.kind == ExperimentKind::SeedTable) needed = {calibrated, ood};
  if (request.kind == ExperimentKind::Ablation) needed = {abData, ood};
  // The learning curve makes its dataset when its first run needs it; the others need theirs
  // before planning.
  if (compute && request.kind != ExperimentKind::LearningCurve)
    for (const DataSpec& d : needed) engine.ensureData(d);
  const std::size_t largest = sc.sourceSamples;

  // The plan: every run and evaluation, in the order they run (the probes go with the tables).
  std::vector<RunSpec> runs;
  std::vector<std::pair<std::string, std::string>> evals;  // (run id, data key)
  if (request.kind == ExperimentKind::LearningCurve) {
    for (const std::string& input : curveInputs())
      for (std::size_t n : sc.sizes) {
        runs.push_back(lcRun(sc, curve, input, n, 0, "rrdb", false, kCurveFactor));
        if (sc.curveValEvery > 0) runs.back().config["val_every_steps"] = sc.curveValEvery;
        evals.emplace_back(runs.back().id, curve.key);
        evals.emplace_back(runs.back().id, ood.key);
      }
  } else if (request.kind == ExperimentKind::Transfer) {
    const std::size_t targetTrain = engine.trainSize(target);
    const double sourceDepth = engine.dataReady(calibrated) ? engine.maxDepth(calibrated) : 0;
    // The source networks first (the seed table's best runs, in a shared root), then each
    // fraction with every seed, the smallest first: a plan cut short has its hardest case complete.
    for (std::uint64_t seed : sc.seeds) {
      runs.push_back(lcRun(sc, calibrated, kTransferInput, largest, seed, "rrdb", false, kTransferSourceFactor));
      evals.emplace_back(runs.back().id, target.key);
      evals.emplace_back(runs.back().id, ood.key);
    }
    for (double f : sc.fractions)
      for (std::uint64_t seed : sc.seeds) {
        const std::string pretrain = lcRunId(calibrated, kTransferInput, largest, seed, kTransferSourceFactor);
        RunSpec ft;
        ft.id = "tr_" + target.key + "_finetune_f" + percent(f) + "_s" + std::to_string(seed);
        ft.data = target.key;
        ft.from = pretrain;
        ft.config = sc.train;
        ft.config["fraction"] = f;
        ft.config["seed"] = seed;
        ft.config["max_steps"] = sc.transferSteps;
        ft.description = "finetune " + pretrain + " on " + percent(f) + " % of the target (" +
                         std::to_string(static_cast<std::size_t>(std::llround(f * targetTrain))) + " samples)";
        runs.push_back(ft);
        evals.emplace_back(ft.id, target.key);
        evals.emplace_back(ft.id, ood.key);
        RunSpec scratch;
        scratch.id = "tr_" + target.key + "_scratch_f" + percent(f) + "_s" + std::to_string(seed);
        scratch.data = target.key;
        scratch.config = modelConfig(sc, kTransferInput, "rrdb", false);
        scratch.config["fraction"] = f;
        scratch.config["seed"] = seed;
        scratch.config["max_steps"] = sc.transferSteps;
        scratch.config["max_depth_m"] = sourceDepth;  // the source's depth scale, as the finetune has
        scratch.description = "target-only from scratch on " + percent(f) + " % of the target";
        runs.push_back(scratch);
        evals.emplace_back(scratch.id, target.key);
        evals.emplace_back(scratch.id, ood.key);
      }
  } else if (request.kind == ExperimentKind::Ablation) {
    // The screen (one seed each), then the finalists' other seeds.
    auto add = [&](const AblationRow& row, std::uint64_t seed) {
      runs.push_back(ablationRun(sc, abData, row, seed));
      evals.emplace_back(runs.back().id, abData.key);
      evals.emplace_back(runs.back().id, ood.key);
    };
    const std::vector<AblationRow> rows = ablationRows();
    for (const AblationRow& row : rows) {
      add(row, sc.abSeeds.front());
      for (const AblationRow& early : rows)
        if (early.finalist && early.seedsAfter == row.id)
          for (std::size_t k = 1; k < sc.abSeeds.size(); ++k) add(early, sc.abSeeds[k]);
    }
    for (const AblationRow& row : rows)
      if (row.finalist && row.seedsAfter.empty())
        for (std::size_t k = 1; k < sc.abSeeds.size(); ++k) {
          runs.push_back(ablationRun(sc, abData, row, sc.abSeeds[k]));
          evals.emplace_back(runs.back().id, abData.key);
          evals.emplace_back(runs.back().id, ood.key);
        }
  } else {
    // The three inputs on the RRDB generator with every seed, seed by seed (a plan cut short has a
    // full ranking first); then the same with 3 x the steps; then the rest of the seed paper's
    // Table 1 (the BatVision network, the GAN) at the first seed.
    for (std::uint64_t seed : sc.seeds)
      for (const std::string& input : seedTableInputs()) {
        runs.push_back(lcRun(sc, calibrated, input, largest, seed));
        evals.emplace_back(runs.back().id, calibrated.key);
        evals.emplace_back(runs.back().id, ood.key);
      }
    // The three inputs again with 3 x the steps, every seed of the best input first.
    for (const std::string& input : seedTableLongInputs())
      for (std::uint64_t seed : sc.seeds) {
        runs.push_back(lcRun(sc, calibrated, input, largest, seed, "rrdb", false, kSeedTableLongFactor));
        evals.emplace_back(runs.back().id, calibrated.key);
        evals.emplace_back(runs.back().id, ood.key);
      }
    for (const auto& [arch, input] : tableOneRows())
      for (bool gan : {false, true}) {
        if (arch == "rrdb" && !gan) continue;  // above
        runs.push_back(lcRun(sc, calibrated, input, largest, sc.seeds.front(), arch, gan));
        evals.emplace_back(runs.back().id, calibrated.key);
      }
  }
  std::map<std::string, RunSpec> runById;
  for (const RunSpec& r : runs) runById[r.id] = r;

  // plan.md: the scale, the datasets and every run with its state.
  auto planText = [&]() {
    std::ostringstream p;
    p << "# Plan: " << name << " at scale " << scaleName(request.scale) << "\n\n"
      << "Expected time: " << sc.expected << ".\n\n## Datasets\n\n| key | folder | samples | scenes | state | what |\n|---|---|---|---|---|---|\n";
    for (const DataSpec& d : needed)
      p << "| " << d.key << " | " << engine.dataDir(d) << " | " << (d.externalDir.empty() ? std::to_string(d.options.samples) : "-")
        << " | " << (d.externalDir.empty() ? std::to_string(d.options.scenes.size()) : "-") << " | "
        << (engine.dataReady(d) ? "ready" : "to make") << " | " << d.description << " |\n";
    p << "\n## Runs (" << runs.size() << ")\n\n| run | state | what |\n|---|---|---|\n";
    for (const RunSpec& r : runs)
      p << "| " << r.id << " | " << (engine.runDone(r) ? "done" : fileExists(engine.runDir(r.id) + "/last.ckpt") ? "started" : "pending")
        << " | " << r.description << " |\n";
    p << "\nEvery run's training config is its folder's plan.json (and config.json once it ran). Training configs"
         " share: `" << sc.train.dump() << "`; model: `" << sc.model.dump() << "`.\n";
    return p.str();
  };

  // The tables, from whatever is finished (computing evaluations and probes when asked).
  auto tables = [&](bool computeMissing) {
    Output out;
    out.md << "# " << name << " (scale " << scaleName(request.scale) << ")\n\n";
    std::map<std::pair<std::string, std::string>, std::optional<Evaluation>> ev;
    for (const auto& [id, key] : evals) ev[{id, key}] = engine.evaluation(runById.at(id), data.at(key), computeMissing);
    auto evalOf = [&](const std::string& id, const std::string& key) -> const std::optional<Evaluation>& { return ev.at({id, key}); };
    const std::string figDir = expDir;
    makeDirectories(figDir);

    if (request.kind == ExperimentKind::LearningCurve) {
      learningCurveTable(engine, out, sc, curve, ood, evalOf, computeMissing, figDir);
    } else if (request.kind == ExperimentKind::Transfer) {
      transferTable(engine, out, sc, calibrated, target, ood, evalOf, computeMissing, figDir);
    } else if (request.kind == ExperimentKind::Ablation) {
      ablationTable(engine, out, sc, abData, ood, evalOf, computeMissing, figDir);
    } else {
      seedTable(engine, out, sc, calibrated, ood, evalOf, computeMissing, figDir);
    }
    out.md << "\n" << (out.pending ? std::to_string(out.pending) + " cell(s) pending: run the command again to continue.\n" : "All cells done.\n");
    writeOutputs(expDir, request, out, planText());
    return out;
  };

  // --only: the selected runs, each with its source done or selected too (checked before any work).
  auto selected = [&](const RunSpec& r) {
    if (request.only.empty()) return true;
    for (const std::string& text : request.only)
      if (r.id.find(text) != std::string::npos) return true;
    return false;
  };
  for (const std::string& text : request.only) {
    bool any = false;
    for (const RunSpec& r : runs) any = any || r.id.find(text) != std::string::npos;
    if (!any)
      throw InputError("--only '" + text + "' names no run of this plan (plan.md lists the " + std::to_string(runs.size()) +
                           " run ids)",
                       {expDir});
  }
  if (compute)
    for (const RunSpec& r : runs)
      if (selected(r) && !engine.runDone(r) && !r.from.empty() && !selected(runById.at(r.from)) &&
          !engine.runDone(runById.at(r.from)))
        throw InputError("run " + r.id + " starts from run " + r.from + ", which is not done: add it to --only", {expDir});

  ExperimentSummary summary;
  summary.runs = static_cast<int>(runs.size());
  if (compute) {
    // The evaluations and probes of what is already trained come before more training, so a
    // table resumed for a short while gains its baselines first.
    tables(true);
    std::size_t k = 0;
    for (const RunSpec& r : runs) {
      ++k;
      if (engine.runDone(r) || !selected(r)) continue;
      if (stopRequested())
        throw Interrupted("experiment " + name + " stopped before run " + r.id + "; run it again to continue");
      if (!r.from.empty() && !engine.runDone(runById.at(r.from)))
        throw InputError("internal plan order: " + r.from + " must run before " + r.id, {expDir});
      const bool trained = engine.ensureRun(r, data);
      if (trained) {
        const double perRun = engine.secondsTrained() / engine.trainedNow();
        std::size_t left = 0;
        for (const RunSpec& q : runs) left += engine.runDone(q) || !selected(q) ? 0 : 1;
        log::info("experiment {}: run {}/{} done ({}); {} left, about {:.0f} min at this pace", name, k, runs.size(), r.id,
                  left, left * perRun / 60.0);
        tables(true);  // the tables so far (evaluations of finished runs included)
      }
    }
  }
  const Output out = tables(compute);
  for (const RunSpec& r : runs) summary.runsDone += engine.runDone(r) ? 1 : 0;
  summary.runsTrainedNow = engine.trainedNow();
  summary.markdown = out.md.str();

  // The transfer study's domains side by side (the sim-vs-real report, the target as "real"), with
  // every experiment table of this root.
  if (compute && out.pending == 0 && request.kind == ExperimentKind::Transfer) {
    simreal::ReportRequest rr;
    rr.simDir = engine.dataDir(calibrated);
    rr.realDir = engine.dataDir(target);
    for (const char* e : {"learning-curve", "transfer", "seed-table"})
      if (fileExists(request.outDir + "/" + e + "/table.md")) rr.experiments.push_back(request.outDir + "/" + e);
    rr.runs.push_back(engine.runDir(runs.front().id));
    rr.outDir = expDir + "/report";
    simreal::writeReport(rr);
  }
  log::info("experiment {}: {} of {} runs done ({} trained now) in {:.0f} s; tables in {}/table.md", name,
            summary.runsDone, summary.runs, summary.runsTrainedNow,
            std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count(), expDir);
  return summary;
}

}  // namespace bv::model

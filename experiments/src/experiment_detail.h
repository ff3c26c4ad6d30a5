#pragma once
// What the parts of the experiments share (experiments/src): the scales, the plan items, the
// engine that makes datasets, trains runs and fits probes under one root, the output helpers.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <initializer_list>
#include <limits>
#include <map>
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
#include "bv/dataset/generator.h"
#include "bv/dataset/reader.h"
#include "bv/experiments/experiment.h"
#include "bv/io/attachment.h"
#include "bv/model/metrics.h"
#include "bv/model/probe.h"
#include "bv/model/training.h"
#include "bv/sim/defaults.h"
#include "bv/simreal/calibrate.h"
#include "bv/simreal/report.h"

namespace bv::experiments::detail {

using namespace model;  // training, evaluation and the probe go through the model's libtorch-free headers
using Json = nlohmann::json;
namespace fs = std::filesystem;

struct Scale {
  Json simOverlay;                       // merged into each domain's simulation config
  Json model;                            // the training config's "model" section
  Json train;                            // the other training keys every run shares
  std::vector<std::string> scenes;       // the source dataset's scenes (seed table, transfer source)
  std::uint64_t samples = 0;             // ... and its size
  std::size_t sourceSamples = 0;         // the training subset of every source run
  std::vector<std::string> curveScenes;  // the learning curve's own dataset, large enough for its
  std::uint64_t curveSamples = 0;        // largest training subset
  int curveValEvery = 0;                 // its runs' validation interval (0: the scale's training keys')
  std::vector<std::size_t> sizes;        // learning-curve training subsets
  std::int64_t steps = 0;                // step budget of a source run (learning curve, pretrain, seed table)
  std::int64_t transferSteps = 0;        // step budget of a finetune or target-only run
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
  std::string expected;  // the expected time, in words
};

struct DataSpec {
  std::string key;
  std::string externalDir;  // a user's dataset (read only); otherwise made under data/<key>
  dataset::GeneratorOptions options;
  std::string description;
};

struct RunSpec {
  std::string id;
  std::string data;         // DataSpec key
  std::string from;         // finetune: the run whose best.ckpt starts it
  Json config;              // the training config (resources are added at run time)
  std::size_t samples = 0;  // > 0: train on this many samples of the split (the fraction follows from its size)
  std::string description;
};

struct ProbeSpec {
  std::string id, data;
  std::size_t samples = 0;
  std::uint64_t seed = 0;
  dataset::AudioEncoding input = dataset::AudioEncoding::Waveform;  // the envelope, or GCC-PHAT's lag energy
};

struct Metrics {
  bool done = false;
  std::map<std::string, double> norm, metres;
  std::size_t images = 0;
};

// What evaluating one run on one dataset gave: the model and the two baselines of its training split.
struct Evaluation {
  Metrics model, meanImage, perRow;
};

// One row of the ablation: a training config over the scale's keys.
struct AblationRow {
  std::string id, label;
  std::string input = "gcc";
  Json overrides;          // merged into the row's training config, last (a row may change the step budget)
  bool finalist = false;   // run with every seed of the scale
  std::string seedsAfter;  // a finalist whose other seeds run right after this row (not at the end)

  AblationRow() = default;
  AblationRow(std::string id_, std::string label_, std::string input_, Json overrides_, bool finalist_ = false,
              std::string seedsAfter_ = "")
      : id(std::move(id_)),
        label(std::move(label_)),
        input(std::move(input_)),
        overrides(std::move(overrides_)),
        finalist(finalist_),
        seedsAfter(std::move(seedsAfter_)) {}
};

struct Spread {
  double mean = 0, sd = 0, lo = 0, hi = 0;
  int n = 0;
};

// The plot of a panel with nothing finished yet.
inline constexpr const char* kPendingPanel =
    "set label 1 'pending' at graph 0.5, 0.5 center\nplot [1:2] [0:1] NaN notitle\nunset label 1\n";

// ... and again with 3 x the step budget (nearer convergence: the ablation's 3 x rows moved the
// spectrogram from 0.601 to 0.514 m), the ablation's best input first.
inline constexpr int kSeedTableLongFactor = 3;
// The transfer study's source networks: the seed table's best row, spectrogram input at 3 x the
// steps (docs/results/seed-table-small-3x); target-only runs take the same input.
inline constexpr const char* kTransferInput = "spectrogram";
inline constexpr int kTransferSourceFactor = kSeedTableLongFactor;
// The learning curve's inputs, each at every size with 3 x the step budget: the seed table's best
// input first (a plan cut short has its curve), then the seed paper's.
inline constexpr int kCurveFactor = kSeedTableLongFactor;

class Engine;
struct Output;
// A run's evaluation on a dataset (by run id and data key), when it exists.
using EvalOf = std::function<const std::optional<Evaluation>&(const std::string&, const std::string&)>;
// The in-domain baselines as horizontal lines of a bar picture's plot command (", ..." each).
std::string baselineLines(const Metrics& probe, const Metrics& meanIn);

std::vector<std::string> sceneList(const std::vector<std::pair<std::string, int>>& presets, int firstSeed,
                                   const std::string& extra = "");
Scale scaleFor(ExperimentScale s);

// The keyed fraction that keeps n samples of a split of `size`.
double fractionFor(std::size_t n, std::size_t size);
Metrics metricsFromJson(const Json& row, const std::string& source);
Json metricsJson(const Metrics& m);
Metrics metricsFrom(const DepthMetrics& norm, const DepthMetrics& metres, std::size_t images);
// A JSON file the experiment wrote earlier; damage is an InputError naming it.
Json readJson(const std::string& path);
std::string fmt(double v, int digits = 3);
std::string percent(double fraction);

std::string mergedConfig(const std::string& baseText, const Json& overlay);
DataSpec sourceData(const Scale& s);
// The learning curve's dataset: the calibrated defaults over its own, larger scene list.
DataSpec curveData(const Scale& s);
// The real-like target: how real data differs from the simulator, beyond the training jitter.
DataSpec realLikeTarget(const Scale& s);
Json modelConfig(const Scale& s, const std::string& input, const std::string& arch, bool gan);
const char* inputLabel(const std::string& input);
// A dataset made with the calibrated defaults and the scale's overlay.
DataSpec calibratedData(const std::string& key, const std::vector<std::string>& scenes, std::uint64_t samples,
                        std::uint64_t seed, dataset::SplitRatios splits, const std::string& description);
// The ablation's dataset: four presets, their held-out scenes stratified by preset.
DataSpec ablationData(const Scale& s);
// A preset never trained on, all test: the out-of-domain column.
DataSpec outOfDomainData(const Scale& s);
std::vector<AblationRow> ablationRows();
RunSpec ablationRun(const Scale& s, const DataSpec& d, const AblationRow& row, std::uint64_t seed);

std::string csvHeader();
bool anyFinite(const std::vector<std::vector<double>>& rows);
// Writes a picture as PNG and SVG (the SVG is what the report embeds); with no data yet, a
// "pending" placeholder.
void writePicture(const std::string& dir, const std::string& stem, std::string script, int w = 900, int h = 520,
                  bool hasData = true);
std::string cellText(const Metrics& m, const std::string& name, bool metres, int digits = 3);
Spread spreadOf(const std::vector<double>& v);
// An L1 against a baseline's, in per cent ("-12.3 %": lower, better).
std::string relativeL1(double v, const Metrics& base);
std::string spreadText(const Spread& s, int digits = 3);
void writeOutputs(const std::string& dir, const ExperimentRequest& request, Output& out, const std::string& planMd);
// A table's first line: whether the best network (mean L1 over its seeds) beats the ridge probe
// and the mean image, by how much, and whether the gap to the probe exceeds 2 sd of the seeds.
std::string headline(Output& out, const std::string& id, const std::string& label, const Spread& b,
                     const Metrics& probe, const Metrics& meanImage, const std::string& testSet = "in-domain");

// A source run's id; stepsFactor > 1 names a run with that multiple of the scale's step budget.
std::string lcRunId(const DataSpec& d, const std::string& input, std::size_t n, std::uint64_t seed,
                    int stepsFactor = 1);
RunSpec lcRun(const Scale& s, const DataSpec& d, const std::string& input, std::size_t n, std::uint64_t seed,
              const std::string& arch = "rrdb", bool gan = false, int stepsFactor = 1);
ProbeSpec lcProbe(const DataSpec& d, std::size_t n, std::uint64_t seed);
std::string sizeLabel(std::size_t n);
// The seed table's inputs, ranked with every seed on the RRDB generator.
const std::vector<std::string>& seedTableInputs();
const std::vector<std::string>& seedTableLongInputs();
const std::vector<std::string>& curveInputs();
// The seed paper's Table 1 rows (architecture, input), in its order.
const std::vector<std::pair<std::string, std::string>>& tableOneRows();

void ablationTable(
    Engine& engine, Output& out, const Scale& sc, const DataSpec& abData, const DataSpec& ood,
    const std::function<const std::optional<Evaluation>&(const std::string&, const std::string&)>& evalOf,
    bool computeMissing, const std::string& figDir);

// The seed table: the three inputs ranked with every seed (in- and out-of-domain, against the
// probe and the mean image), then the seed paper's Table 1 rows at the first seed.
void seedTable(Engine& engine, Output& out, const Scale& sc, const DataSpec& calibrated, const DataSpec& ood,
               const std::function<const std::optional<Evaluation>&(const std::string&, const std::string&)>& evalOf,
               bool computeMissing, const std::string& figDir);
// The seed paper's Table 1 rows at the first seed (the RRDB generator's rows are the inputs' runs).
void tableOneSection(
    Output& out, const Scale& sc, const DataSpec& calibrated, const Metrics& probe,
    const std::function<const std::optional<Evaluation>&(const std::string&, const std::string&)>& evalOf,
    const std::string& figDir);

void transferTable(
    Engine& engine, Output& out, const Scale& sc, const DataSpec& calibrated, const DataSpec& target,
    const DataSpec& ood,
    const std::function<const std::optional<Evaluation>&(const std::string&, const std::string&)>& evalOf,
    bool computeMissing, const std::string& figDir);

void learningCurveTable(
    Engine& engine, Output& out, const Scale& sc, const DataSpec& curve, const DataSpec& ood,
    const std::function<const std::optional<Evaluation>&(const std::string&, const std::string&)>& evalOf,
    bool computeMissing, const std::string& figDir);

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

class Engine {
 public:
  Engine(const ExperimentRequest& request, Scale scale)
      : request_(request), scale_(std::move(scale)), root_(request.outDir) {}

  const Scale& scale() const { return scale_; }
  const std::string& root() const { return root_; }

  std::string dataDir(const DataSpec& d) const {
    return d.externalDir.empty() ? root_ + "/data/" + d.key : d.externalDir;
  }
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
      it = trainSizes_.emplace(d.key, dataset::openDataset(dataDir(d), dataset::Split::Train, readerConfig())->size())
               .first;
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
    Json done{{"epochs", result.epochs},
              {"steps", result.steps},
              {"best_val_l1", result.bestValL1},
              {"best_epoch", result.bestEpoch},
              {"stopped_early", result.stoppedEarly},
              {"seconds_this_call", seconds}};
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
      throw InputError("damaged evaluation: expected the model's row and two baseline rows (delete it to redo it)",
                       {path});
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
      Json j{{"data", q.dataDir},
             {"fraction", q.fraction},
             {"seed", p.seed},
             {"train_samples", r.trainSamples},
             {"lambda", r.lambda},
             {"val_l1", r.valL1},
             {"val_l1_by_lambda", r.valL1ByLambda},
             {"lambdas", q.lambdas},
             {"envelope_bins", q.envelopeBins},
             {"max_depth_m", r.maxDepthM},
             {"features", p.input == dataset::AudioEncoding::GccPhat ? "gcc_phat_lag_energy" : "echo_envelope"},
             {"test", metricsJson(metricsFrom(r.testNorm, r.testMetres, r.testImages))}};
      if (ood) j["out_of_domain"] = metricsJson(metricsFrom(r.oodNorm, r.oodMetres, r.oodImages));
      makeDirectories(dir);
      writeFileAtomic(path, j.dump(2) + "\n");
    }
    const Json j = readJson(path);
    if (oodMetrics) {
      if (!j.contains("out_of_domain"))
        throw InputError("damaged probe: no out_of_domain metrics (delete it to redo it)", {path});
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

// A plan: its datasets and every run and evaluation, in the order they run (the probes go with
// the tables).
struct Plan {
  DataSpec calibrated, curve, target, abData, ood;
  std::map<std::string, DataSpec> data;  // by key
  std::vector<DataSpec> needed;          // this experiment's, in the plan's order
  std::vector<RunSpec> runs;
  std::vector<std::pair<std::string, std::string>> evals;  // (run id, data key)
  std::map<std::string, RunSpec> runById;

  // A run, evaluated on the data of these keys.
  void add(RunSpec run, std::initializer_list<const DataSpec*> evaluatedOn) {
    for (const DataSpec* d : evaluatedOn) evals.emplace_back(run.id, d->key);
    runs.push_back(std::move(run));
  }
};

// Each kind's runs (in its own file beside its table).
void planLearningCurve(Plan& plan, const Scale& sc);
void planTransfer(Plan& plan, Engine& engine, const Scale& sc);
void planAblation(Plan& plan, const Scale& sc);
void planSeedTable(Plan& plan, const Scale& sc);

}  // namespace bv::experiments::detail

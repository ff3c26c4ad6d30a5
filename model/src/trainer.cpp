// The training loop (training.h): pretrain and finetune.
#include <torch/nn/functional/loss.h>
#include <torch/optim/adam.h>
#include <torch/cuda.h>
#include <torch/utils.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "bv/core/check.h"
#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/core/log.h"
#include "bv/core/progress.h"
#include "bv/core/rng.h"
#include "bv/core/stop.h"
#include "bv/model/metrics.h"
#include "bv/model/torch/checkpoint.h"
#include "bv/model/torch/step.h"
#include "bv/model/training.h"
#include "distributed.h"
#include "pictures.h"
#include "session.h"

namespace bv::model {

using Json = nlohmann::json;
namespace fs = std::filesystem;

namespace {

// Mean normalised depth per pixel and per row over the valid pixels of the training samples: the
// baselines every evaluation table shows. Pixels (rows) never valid get the global mean.
CheckpointTensors baselines(const dataset::DatasetReader& reader, const std::vector<std::size_t>& subset,
                            int size, int workers) {
  const std::size_t pixels = static_cast<std::size_t>(size) * size;
  std::vector<double> sum(pixels, 0.0), count(pixels, 0.0);
  std::vector<std::vector<double>> partSum(workers, std::vector<double>(pixels, 0.0)),
      partCount(workers, std::vector<double>(pixels, 0.0));
  std::vector<std::thread> threads;
  std::vector<std::exception_ptr> errors(workers);
  for (int w = 0; w < workers; ++w)
    threads.emplace_back([&, w] {
      try {
        for (std::size_t k = w; k < subset.size(); k += workers) {
          const dataset::Sample s = reader.read(subset[k]);
          for (std::size_t i = 0; i < pixels; ++i)
            if (s.depth.valid[i]) {
              partSum[w][i] += s.depthNormalised[i];
              partCount[w][i] += 1;
            }
        }
      } catch (...) {
        errors[w] = std::current_exception();
      }
    });
  for (auto& t : threads) t.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
  for (int w = 0; w < workers; ++w)  // fixed order: the same sums for any scheduling
    for (std::size_t i = 0; i < pixels; ++i) sum[i] += partSum[w][i], count[i] += partCount[w][i];
  double total = 0, totalCount = 0;
  for (std::size_t i = 0; i < pixels; ++i) total += sum[i], totalCount += count[i];
  const double global = totalCount > 0 ? total / totalCount : 0.5;
  CheckpointTensors t;
  t.baselineMean = torch::empty({size, size});
  t.baselineRows = torch::empty({size});
  auto mean = t.baselineMean.accessor<float, 2>();
  auto rows = t.baselineRows.accessor<float, 1>();
  for (int y = 0; y < size; ++y) {
    double rs = 0, rc = 0;
    for (int x = 0; x < size; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * size + x;
      mean[y][x] = static_cast<float>(count[i] > 0 ? sum[i] / count[i] : global);
      rs += sum[i], rc += count[i];
    }
    rows[y] = static_cast<float>(rc > 0 ? rs / rc : global);
  }
  return t;
}

struct EpochRow {
  int epoch = 0;
  std::int64_t step = 0;
  double lossG = 0, l1Depth = 0, l1Gray = 0, ganG = 0, lossD = 0;
  double valL1 = 0, valGrayL1 = 0;
  DepthMetrics valNorm, valMetres;
  double samplesPerSecond = 0, waitFraction = 0, seconds = 0;
  bool validated = true;  // false without a val split: no val columns at all
  Json json() const {
    Json j{{"epoch", epoch},         {"step", step},         {"loss_g", lossG},     {"l1_depth", l1Depth},
           {"l1_gray", l1Gray},      {"gan_g", ganG},        {"loss_d", lossD},
           {"samples_per_s", samplesPerSecond}, {"loader_wait_fraction", waitFraction}, {"seconds", seconds}};
    if (!validated) return j;
    j["val_l1"] = valL1;
    j["val_gray_l1"] = valGrayL1;
    for (const auto& name : metricNames()) {
      j["val_" + name] = metricValue(valNorm, name);
      j["val_" + name + "_m"] = metricValue(valMetres, name);
    }
    return j;
  }
};

void writeLogs(const std::string& dir, const Json& history) {
  std::ostringstream jsonl, csv;
  std::vector<std::string> columns;
  for (const auto& row : history) {
    if (columns.empty())
      for (auto it = row.begin(); it != row.end(); ++it) columns.push_back(it.key());
    jsonl << row.dump() << "\n";
  }
  for (std::size_t i = 0; i < columns.size(); ++i) csv << (i ? "," : "") << columns[i];
  csv << "\n";
  for (const auto& row : history) {
    for (std::size_t i = 0; i < columns.size(); ++i) {
      if (i) csv << ",";
      const Json& v = row.at(columns[i]);
      if (v.is_number_float()) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%.9g", v.get<double>());
        csv << buf;
      } else {
        csv << v.dump();
      }
    }
    csv << "\n";
  }
  writeFileAtomic(dir + "/metrics.jsonl", jsonl.str());
  writeFileAtomic(dir + "/metrics.csv", csv.str());
}

std::string pipelineJson(const dataset::PipelineConfig& p, int windowSamples) {
  const dataset::EncodingOptions& e = p.encodingOptions;
  return Json{{"encoding", dataset::audioEncodingName(p.encoding)},
              {"window_samples", windowSamples},
              {"preroll_samples", p.window.prerollSamples},
              {"onset_threshold", p.window.onsetThreshold},
              {"n_fft", e.spectrogram.nFft},
              {"stft_window", e.spectrogram.windowLength},
              {"hop", e.spectrogram.hop},
              {"gcc_linear", e.gccLinear},
              {"gcc_reference", p.gccReference == dataset::GccReference::DirectSound ? "direct_sound" : "source"},
              {"compression", dataset::compressionName(e.compression)},
              {"mu", e.mu},
              {"envelope_bin", e.envelopeBin}}
      .dump();
}

}  // namespace

StepLosses trainingStep(SoundToVisionImpl& net, PatchDiscriminatorImpl* disc, torch::optim::Optimizer& optG,
                        torch::optim::Optimizer* optD, const std::vector<torch::Tensor>& gParams,
                        const torch::Tensor& audio, const torch::Tensor& depth, const torch::Tensor& mask,
                        const torch::Tensor& grayscale, const StepOptions& options) {
  namespace F = torch::nn::functional;
  StepLosses out;
  Images fake = net.forward(audio);
  if (disc) {
    optD->zero_grad();
    const torch::Tensor real = disc->forward(depth);
    const torch::Tensor fakeScore = disc->forward((fake.depth * mask).detach());
    const torch::Tensor lossD =
        0.5 * (F::mse_loss(real, torch::ones_like(real)) + F::mse_loss(fakeScore, torch::zeros_like(fakeScore)));
    lossD.backward();
    if (options.afterBackward) options.afterBackward(disc->parameters());
    optD->step();
    out.lossD = lossD.item<double>();
  }
  optG.zero_grad();
  const torch::Tensor l1 = maskedL1(fake.depth, depth, mask);
  const torch::Tensor l1Gray = (fake.grayscale - grayscale).abs().mean();
  torch::Tensor lossG = l1 + options.grayWeight * l1Gray;
  if (disc) {
    const torch::Tensor score = disc->forward(fake.depth * mask);
    const torch::Tensor gan = F::mse_loss(score, torch::ones_like(score));
    lossG = lossG + options.lambdaGan * gan;
    out.ganG = gan.item<double>();
  }
  lossG.backward();
  if (options.afterBackward) options.afterBackward(gParams);
  optG.step();
  out.lossG = lossG.item<double>();
  out.l1 = l1.item<double>();
  out.l1Gray = l1Gray.item<double>();
  return out;
}

TrainResult train(const TrainRequest& request) {
  TrainConfig cfg = request.config;
  const std::string& out = request.outDir;
  if (out.empty()) throw InputError("no output folder given", {"--out"});
  // Rank 0 (or the only process) writes the run folder; the other ranks only read it (resume).
  const std::unique_ptr<Distributed> dist = Distributed::fromEnvironment();
  const bool writer = !dist || dist->rank() == 0;
  std::optional<DirectoryLock> lock;
  installStopHandlers();
  if (writer) {
    lock.emplace(out);
    // A run killed while writing a checkpoint left its temporary: gone before anything else.
    removeStaleTemporaries(out);
  }
  const std::string lastPath = out + "/last.ckpt", bestPath = out + "/best.ckpt";
  if (!request.resume && fileExists(lastPath))
    throw InputError("the run folder already holds a run (last.ckpt): pass --resume to continue it, or another --out",
                     {out});
  if (request.resume && !fileExists(lastPath))
    throw InputError("nothing to resume: no last.ckpt in the run folder", {out});

  // A finetune starts from another run's weights: its network, encoding and chirp.
  std::optional<LoadedCheckpoint> from;
  if (!request.fromCheckpoint.empty()) {
    from = readCheckpoint(request.fromCheckpoint);
    const ModelSpec& s = from->meta.spec;
    if (cfg.inputSet && cfg.model.input != s.input)
      throw InputError(std::string("the checkpoint was trained on ") + inputName(s.input) + " input, not " +
                           inputName(cfg.model.input),
                       {request.fromCheckpoint, "input"});
    if (cfg.archSet && cfg.model.arch != s.arch)
      throw InputError(std::string("the checkpoint is a ") + archName(s.arch) + " network, not " + archName(cfg.model.arch),
                       {request.fromCheckpoint, "arch"});
    if (cfg.modelSet) {
      auto widths = [](const ModelSpec& m) {
        Json j = Json::parse(m.toJson());
        for (const char* k : {"input", "arch", "input_shape"}) j.erase(k);
        return j;
      };
      const Json a = widths(cfg.model), b = widths(s);
      for (auto it = a.begin(); it != a.end(); ++it)
        if (b.contains(it.key()) && b[it.key()] != it.value())
          throw InputError("the config's model." + it.key() + " (" + it.value().dump() + ") differs from the checkpoint's (" +
                               b[it.key()].dump() + "); a finetune keeps the checkpoint's network",
                           {request.fromCheckpoint, "model." + it.key()});
    }
    cfg.model = s;
    // The input's encoding is the network's too: a finetune keeps the checkpoint's (checkpoints
    // from before these keys had the circular GCC and linear amplitudes).
    {
      const Json p = Json::parse(from->meta.pipelineJson.empty() ? "{}" : from->meta.pipelineJson);
      dataset::EncodingOptions& e = cfg.pipeline.encodingOptions;
      e.gccLinear = p.value("gcc_linear", false);
      e.compression = dataset::parseCompression(p.value("compression", std::string("none")), request.fromCheckpoint);
      e.mu = p.value("mu", 255.0);
    }
    // The network's output is depth / max_depth of its first training: keep that scale.
    if (cfg.maxDepthM == 0) cfg.maxDepthM = from->meta.maxDepthM;
  }
  std::optional<LoadedCheckpoint> resumed;
  if (request.resume) {
    resumed = readCheckpoint(lastPath);
    // Stopping rules and resources may change on resume (train longer, on more threads); what
    // shapes the computation may not.
    auto shaping = [](Json j) {
      for (const char* key : {"epochs", "max_steps", "patience", "min_delta", "threads", "workers", "prefetch",
                              "log_every_steps", "checkpoint_every_steps", "val_pictures"})
        j.erase(key);
      return j;
    };
    const Json savedConfig = Json::parse(resumed->meta.trainConfigJson);
    // The schedule's length was fixed at the first start.
    if (cfg.lrDecaySteps == 0 && savedConfig.contains("lr_decay_steps"))
      cfg.lrDecaySteps = savedConfig.at("lr_decay_steps").get<std::int64_t>();
    const Json saved = shaping(savedConfig);
    const Json now = shaping(Json::parse(cfg.toJson()));
    if (saved != now) {
      std::string keys;
      for (const auto& patch : Json::diff(saved, now)) keys += (keys.empty() ? "" : ", ") + patch.at("path").get<std::string>().substr(1);
      throw InputError("the run was started with another training configuration (" + keys + " differ; see its config.json): "
                       "resume it with the same options, or start a new run in another folder",
                       {lastPath, "train_config"});
    }
  }
  useThreads(cfg.threads);
  const torch::Device device = torch::cuda::is_available() ? torch::Device(torch::kCUDA) : torch::Device(torch::kCPU);

  // Data.
  const auto readerConfig = readerConfigFor(cfg.model, cfg.maxDepthM);
  auto trainReader = dataset::openDataset(request.dataDir, dataset::Split::Train, readerConfig);
  auto valReader = dataset::openDataset(request.dataDir, dataset::Split::Val, readerConfig);
  if (trainReader->size() < 2)
    throw InputError("the training split has " + std::to_string(trainReader->size()) +
                         " sample(s); training needs at least 2",
                     {request.dataDir, "train.csv", "a dataset with training samples"});
  const bool haveVal = valReader->size() > 0;
  if (!haveVal)
    log::warn("{}: the val split is empty: no validation, early stopping or best checkpoint by validation; the best "
              "checkpoint is the last",
              request.dataDir);
  const double maxDepthM = trainReader->maxDepthM();
  std::vector<float> chirp;
  if (from)
    chirp.assign(from->tensors.chirp.data_ptr<float>(), from->tensors.chirp.data_ptr<float>() + from->tensors.chirp.numel());
  else if (cfg.model.input == dataset::AudioEncoding::GccPhat && cfg.pipeline.gccReference == dataset::GccReference::DirectSound)
    chirp = dataset::directSoundTemplate(*trainReader, cfg.pipeline.window, dataset::kDirectSoundSamples,
                                         dataset::kDirectSoundLead);
  else if (cfg.model.input == dataset::AudioEncoding::GccPhat)
    chirp = dataset::datasetChirp(request.dataDir, trainReader->sampleRate());

  dataset::PipelineConfig pipe = cfg.pipeline;
  pipe.encoding = cfg.model.input;
  pipe.augmentation.enabled = cfg.augment;
  pipe.augmentation.seed = cfg.seed;
  dataset::PipelineConfig valPipe = pipe;
  valPipe.augmentation.enabled = false;
  const int window = pipe.window.resolve(maxDepthM, trainReader->sampleRate());
  if (cfg.model.input == dataset::AudioEncoding::GccPhat && window < static_cast<int>(chirp.size()))
    throw ConfigError("the window (" + std::to_string(window) + " samples) is shorter than the chirp GCC-PHAT correlates with (" +
                          std::to_string(chirp.size()) + " samples)",
                      {"training config", "pipeline.window_samples", ">= " + std::to_string(chirp.size())});
  const int halfFft = pipe.encodingOptions.spectrogram.nFft / 2;
  if (cfg.model.input == dataset::AudioEncoding::Spectrogram && window <= halfFft)
    throw ConfigError("the window (" + std::to_string(window) + " samples) is too short for the spectrogram's reflect padding of " +
                          std::to_string(halfFft) + " samples (n_fft / 2)",
                      {"training config", "pipeline.window_samples", "> " + std::to_string(halfFft)});
  const dataset::SamplePipeline trainPipeline(*trainReader, pipe, chirp);
  const dataset::SamplePipeline valPipeline(*valReader, valPipe, chirp);
  const std::vector<int> shape = trainPipeline.encoder().shape();
  if (from && shape != from->meta.spec.inputShape)
    throw InputError("this data encodes to another input shape than the checkpoint's (window length or spectrogram "
                     "settings differ)",
                     {request.fromCheckpoint, "input_shape"});
  cfg.model.inputShape = shape;
  cfg.model.validate("training config");

  const std::vector<std::size_t> subset = trainingSubset(trainReader->size(), cfg.fraction, cfg.seed);
  LoaderConfig lc;
  lc.batchSize = cfg.batchSize;
  lc.workers = cfg.workers;
  lc.prefetch = cfg.prefetch;
  lc.shuffle = true;
  lc.swapEars = cfg.swapEars;
  lc.seed = cfg.seed;
  if (dist) {
    lc.rank = dist->rank();
    lc.worldSize = dist->worldSize();
    if (subset.size() < static_cast<std::size_t>(cfg.batchSize) * dist->worldSize())
      throw InputError("the training split has " + std::to_string(subset.size()) + " samples, fewer than one global batch (" +
                           std::to_string(cfg.batchSize) + " x " + std::to_string(dist->worldSize()) + " ranks)",
                       {request.dataDir, "train.csv"});
  }
  BatchLoader loader(trainPipeline, subset, lc);
  if (cfg.lrSchedule == LrSchedule::Cosine && cfg.lrDecaySteps == 0) {
    const std::int64_t planned = static_cast<std::int64_t>(loader.batchesPerEpoch()) * cfg.epochs;
    cfg.lrDecaySteps = cfg.maxSteps > 0 ? std::min<std::int64_t>(cfg.maxSteps, planned) : planned;
  }
  std::vector<std::size_t> valSamples(valReader->size());
  for (std::size_t i = 0; i < valSamples.size(); ++i) valSamples[i] = i;
  LoaderConfig vc = lc;
  vc.shuffle = false;
  vc.swapEars = false;
  vc.dropLast = false;
  vc.rank = 0;
  vc.worldSize = 1;  // every rank validates on the whole split (identical networks, identical numbers)
  BatchLoader valLoader(valPipeline, valSamples, vc);

  // Networks and optimisers.
  torch::manual_seed(cfg.seed);
  SoundToVision net = buildSoundToVision(cfg.model);
  PatchDiscriminator disc = cfg.gan ? buildDiscriminator(cfg.model) : nullptr;
  if (from) loadWeights(*from, *net, nullptr);
  if (resumed) loadWeights(*resumed, *net, cfg.gan ? disc.get() : nullptr);
  net->to(device);
  if (disc) disc->to(device);
  if (dist) {  // the same start everywhere, whatever each rank's generator did
    dist->broadcastParameters(*net);
    dist->broadcastBuffers(*net);
    if (disc) dist->broadcastParameters(*disc), dist->broadcastBuffers(*disc);
  }
  // A frozen encoder also keeps its BatchNorm statistics: it runs in eval mode.
  auto setTrainMode = [&] {
    net->train();
    if (cfg.freezeEncoder) net->encoder->eval();
    if (disc) disc->train();
  };
  std::vector<torch::Tensor> gParams;
  for (auto& p : (cfg.freezeEncoder ? net->generator->parameters() : net->parameters())) gParams.push_back(p);
  if (cfg.freezeEncoder)
    for (auto& p : net->encoder->parameters()) p.set_requires_grad(false);
  torch::optim::Adam optG(gParams, torch::optim::AdamOptions(cfg.lr).betas({cfg.beta1, cfg.beta2}).weight_decay(cfg.weightDecay));
  std::unique_ptr<torch::optim::Adam> optD;
  if (disc)
    optD = std::make_unique<torch::optim::Adam>(
        disc->parameters(), torch::optim::AdamOptions(cfg.lrD).betas({cfg.beta1, cfg.beta2}).weight_decay(cfg.weightDecay));
  if (resumed) loadOptimisers(*resumed, optG, optD.get());

  CheckpointMeta meta;
  CheckpointTensors tensors;
  if (resumed) {
    meta = resumed->meta;
    meta.trainConfigJson = cfg.toJson();
    tensors = resumed->tensors;
  } else {
    meta.spec = cfg.model;
    meta.trainConfigJson = cfg.toJson();
    meta.datasetRoot = fs::absolute(request.dataDir).lexically_normal().string();
    meta.datasetFormat = dataset::datasetFormatName(trainReader->format());
    meta.datasetDigest = datasetDigest(*trainReader);
    meta.maxDepthM = maxDepthM;
    meta.sampleRate = trainReader->sampleRate();
    meta.pipelineJson = pipelineJson(pipe, trainPipeline.windowSamples());
    meta.gan = cfg.gan;
    log::info("baselines: mean depth image and per-row mean over {} training samples", subset.size());
    tensors = baselines(*trainReader, subset, cfg.model.outputSize, cfg.workers);
    if (net->depthPrior.defined() && !from) {  // a finetune keeps its checkpoint's prior (loaded with the weights)
      torch::NoGradGuard noGrad;
      const int size = cfg.model.outputSize;
      net->depthPrior.copy_(tensors.baselineMean.view({1, 1, size, size}).to(net->depthPrior.device()));
    }
    tensors.chirp = torch::from_blob(chirp.data(), {static_cast<std::int64_t>(chirp.size())}, torch::kFloat32).clone();
  }
  if (writer) {
    writeFileAtomic(out + "/config.json", cfg.toJson() + "\n");
    writeFileAtomic(out + "/model.json", cfg.model.toJson() + "\n");  // for Python: bench/reference_model.py load
  }
  if (resumed && meta.datasetDigest != datasetDigest(*trainReader))
    throw InputError("the training data changed since the run started (dataset digest differs)", {request.dataDir});

  auto save = [&](const std::string& path) {
    if (!writer) return;
    saveCheckpoint(path, meta, tensors, *net, disc ? disc.get() : nullptr, &optG, optD.get());
  };

  Json history = Json::parse(meta.historyJson);
  TrainResult result;
  result.steps = meta.step;
  const std::size_t batches = loader.batchesPerEpoch();
  const std::int64_t totalSteps = cfg.maxSteps > 0 ? std::min<std::int64_t>(cfg.maxSteps, static_cast<std::int64_t>(batches) * cfg.epochs)
                                                   : static_cast<std::int64_t>(batches) * cfg.epochs;
  log::info("training {} {} ({}{}): {} parameters (G), {} training samples{}, {} val, {} batches of {} per epoch, "
            "max depth {} m, on {}",
            archName(cfg.model.arch), inputName(cfg.model.input), cfg.gan ? "GAN" : "L1 only",
            cfg.freezeEncoder ? ", encoder frozen" : "", parameterCount(*net), subset.size(),
            cfg.fraction < 1 ? " (fraction " + std::to_string(cfg.fraction) + ")" : "", valReader->size(), batches,
            cfg.batchSize, maxDepthM, device.is_cuda() ? "CUDA" : "CPU");

  StepOptions stepOptions;
  stepOptions.lambdaGan = cfg.lambdaGan;
  stepOptions.grayWeight = cfg.grayWeight;
  if (dist) stepOptions.afterBackward = [&](const std::vector<torch::Tensor>& p) { dist->averageGradients(p); };
  // The learning rate of step s (0-based): a function of the step alone, so a resumed run follows
  // the same schedule.
  auto setLearningRates = [&](std::int64_t s) {
    const double f = learningRateFactor(cfg, s);
    for (auto& group : optG.param_groups()) static_cast<torch::optim::AdamOptions&>(group.options()).lr(cfg.lr * f);
    if (optD)
      for (auto& group : optD->param_groups()) static_cast<torch::optim::AdamOptions&>(group.options()).lr(cfg.lrD * f);
  };
  const bool byStep = cfg.valEverySteps > 0;
  // The validation pictures are spread over the validated samples (which come scene by scene).
  const std::size_t validatedCount =
      cfg.valBatches > 0 ? std::min<std::size_t>(valReader->size(), static_cast<std::size_t>(cfg.valBatches) * cfg.batchSize)
                         : valReader->size();
  const std::size_t pictureStride = std::max<std::size_t>(1, validatedCount / std::max(1, cfg.valPictures));
  const auto runStart = std::chrono::steady_clock::now();
  double stepSeconds = 0;
  bool stop = false;
  std::int64_t stepsThisCall = 0;
  // The training losses of the period in progress (an epoch, or val_every_steps steps), restored
  // from a checkpoint written inside one.
  double sumG = 0, sumL1 = 0, sumGray = 0, sumGan = 0, sumD = 0;
  std::size_t seen = 0, steps = 0, seenHere = 0;  // seenHere: this call's samples of the period (for the rate)
  {
    const Json p = Json::parse(meta.epochPartialJson);
    sumG = p.value("sum_g", 0.0), sumL1 = p.value("sum_l1", 0.0), sumGray = p.value("sum_gray", 0.0);
    sumGan = p.value("sum_gan", 0.0), sumD = p.value("sum_d", 0.0);
    seen = p.value("seen", std::size_t{0}), steps = p.value("steps", std::size_t{0});
  }
  auto partial = [&] {
    return Json{{"sum_g", sumG}, {"sum_l1", sumL1}, {"sum_gray", sumGray}, {"sum_gan", sumGan}, {"sum_d", sumD},
                {"seen", seen}, {"steps", steps}}
        .dump();
  };
  auto periodStart = std::chrono::steady_clock::now();
  double waitBefore = loader.waitSeconds();

  // The end of a period: validation, the metrics row, the best checkpoint, last.ckpt and the
  // early-stopping rule. `epochDone`: the epoch's batches are all done. Returns whether to stop.
  auto endPeriod = [&](int epoch, bool epochDone) {
    EpochRow row;
    row.validated = haveVal;
    row.epoch = epoch + 1;
    row.step = meta.step;
    const double n = std::max<std::size_t>(steps, 1);
    row.lossG = sumG / n, row.l1Depth = sumL1 / n, row.l1Gray = sumGray / n, row.ganG = sumGan / n, row.lossD = sumD / n;
    if (haveVal) {
      torch::NoGradGuard noGrad;
      net->eval();
      MetricsAccumulator acc(maxDepthM);
      std::vector<PictureRow> pictures;
      double graySum = 0;
      std::size_t grayCount = 0;
      valLoader.startEpoch(0);
      std::size_t vb = 0;
      while (auto batch = valLoader.next()) {
        if (cfg.valBatches > 0 && vb++ >= static_cast<std::size_t>(cfg.valBatches)) break;
        const BatchTensors t = toTensors(*batch, device);
        const Images pred = net->forward(t.audio);
        const torch::Tensor depth = pred.depth.to(torch::kCPU).contiguous();
        const torch::Tensor gray = pred.grayscale.to(torch::kCPU).contiguous();
        const std::size_t pixels = static_cast<std::size_t>(batch->height) * batch->width;
        for (int i = 0; i < batch->size; ++i) {
          const float* p = depth.data_ptr<float>() + i * pixels;
          acc.add(p, batch->depth.data() + i * pixels, batch->mask.data() + i * pixels, pixels);
          const float* gp = gray.data_ptr<float>() + i * pixels;
          for (std::size_t k = 0; k < pixels; ++k) graySum += std::abs(gp[k] - batch->grayscale[i * pixels + k]);
          grayCount += pixels;
          if (static_cast<int>(pictures.size()) < cfg.valPictures && (batch->samples[i] % pictureStride) == 0) {
            PictureRow r;
            r.label = fs::path(valReader->info(batch->samples[i]).audioPath).filename().string();
            r.camera.assign(batch->grayscale.begin() + i * pixels, batch->grayscale.begin() + (i + 1) * pixels);
            for (std::size_t k = 0; k < pixels; ++k) {
              r.depthTruth.push_back(batch->mask[i * pixels + k] > 0.5f ? batch->depth[i * pixels + k] * maxDepthM : 0.0f);
              r.depthPredicted.push_back(std::clamp(p[k], 1e-3f, 1.0f) * static_cast<float>(maxDepthM));
            }
            r.grayPredicted.assign(gp, gp + pixels);
            pictures.push_back(std::move(r));
          }
        }
      }
      row.valNorm = acc.normalised();
      row.valMetres = acc.metres();
      row.valL1 = row.valNorm.l1;
      row.valGrayL1 = grayCount ? graySum / grayCount : 0;
      if (!pictures.empty() && writer) {
        // The colour bar spans what the pictures hold (rooms sit at 1-4 m, max_depth may be 30 m).
        float shown = 1.0f;
        for (const auto& p : pictures)
          for (float v : p.depthTruth) shown = std::max(shown, v);
        const double displayM = std::min(maxDepthM, std::ceil(static_cast<double>(shown)));
        char name[40];
        if (byStep)
          std::snprintf(name, sizeof name, "/val_step%07lld.png", static_cast<long long>(meta.step));
        else
          std::snprintf(name, sizeof name, "/val_%03d.png", epoch + 1);
        writePredictionGrid(out + name,
                            fmt::format("epoch {} (step {}): val L1 {:.4f} = {:.3f} m, RMSE {:.3f} m", epoch + 1, meta.step,
                                        row.valL1, row.valMetres.l1, row.valMetres.rmse),
                            pictures, cfg.model.outputSize, cfg.model.outputSize, displayM);
      }
      setTrainMode();
    }
    const double periodSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - periodStart).count();
    row.seconds = periodSeconds;
    row.samplesPerSecond = seenHere / std::max(periodSeconds, 1e-9);
    row.waitFraction = (loader.waitSeconds() - waitBefore) / std::max(periodSeconds, 1e-9);

    // Best checkpoint by validation (never by test); early stopping.
    const double score = haveVal ? row.valL1 : row.l1Depth;
    const bool better = meta.bestEpoch < 0 || score < meta.bestValL1 - cfg.minDelta;
    if (epochDone) {
      meta.epoch = epoch + 1;
      meta.batchInEpoch = 0;
    }
    if (byStep || epochDone) {  // an epoch cut short by max_steps keeps its sums for a resumed run
      sumG = sumL1 = sumGray = sumGan = sumD = 0;
      seen = steps = 0;
      meta.epochPartialJson = "{}";
    }
    seenHere = 0;
    if (better) {
      meta.bestValL1 = score;
      meta.bestEpoch = byStep ? static_cast<int>(meta.step) : epoch + 1;
      meta.epochsWithoutImprovement = 0;
    } else {
      ++meta.epochsWithoutImprovement;
    }
    history.push_back(row.json());
    meta.historyJson = history.dump();
    if (writer) writeLogs(out, history);
    if (better) {
      save(bestPath);
      if (writer) saveStateDictForPython(out + "/best.weights.pt", *net);
    }
    save(lastPath);
    const std::string when = byStep ? "step " + std::to_string(meta.step) : "epoch " + std::to_string(epoch + 1);
    if (haveVal)
      log::info("{} validated after {}: train L1 {:.5f}, val L1 {:.5f} ({:.3f} m), val RMSE {:.3f} m, d1 {:.3f}{}; loader "
                "wait {:.1f} %",
                when, Progress::formatDuration(periodSeconds), row.l1Depth, row.valL1, row.valMetres.l1, row.valMetres.rmse,
                row.valNorm.delta1, better ? " (best so far)" : "", 100 * row.waitFraction);
    else
      log::info("{} done in {}: train L1 {:.5f}{} (no val split); loader wait {:.1f} %", when,
                Progress::formatDuration(periodSeconds), row.l1Depth, better ? " (best so far)" : "", 100 * row.waitFraction);
    periodStart = std::chrono::steady_clock::now();
    waitBefore = loader.waitSeconds();
    if (haveVal && cfg.patience > 0 && meta.epochsWithoutImprovement >= cfg.patience) {
      log::info("early stop: no better val L1 for {} validations (best {:.5f} at {} {})", cfg.patience, meta.bestValL1,
                byStep ? "step" : "epoch", meta.bestEpoch);
      result.stoppedEarly = true;
      return true;
    }
    return false;
  };

  for (int epoch = meta.epoch; epoch < cfg.epochs && !stop; ++epoch) {
    const std::size_t first = epoch == meta.epoch ? static_cast<std::size_t>(meta.batchInEpoch) : 0;
    meta.epoch = epoch;
    loader.startEpoch(static_cast<std::uint64_t>(epoch), first);
    setTrainMode();
    std::size_t b = first;
    bool validatedNow = false;  // the last step of the loop ended a period
    while (auto batch = loader.next()) {
      validatedNow = false;
      const auto t0 = std::chrono::steady_clock::now();
      const BatchTensors t = toTensors(*batch, device);
      if (dist) {  // DistributedDataParallel's broadcast_buffers: BatchNorm statistics and u, v of rank 0
        dist->broadcastBuffers(*net);
        if (disc) dist->broadcastBuffers(*disc);
      }
      setLearningRates(meta.step);
      const StepLosses losses = trainingStep(*net, disc ? disc.get() : nullptr, optG, optD.get(), gParams, t.audio,
                                             t.depth, t.mask, t.grayscale, stepOptions);
      const double g = losses.lossG;
      if (!std::isfinite(g))
        throw InputError("the generator loss is not finite at step " + std::to_string(meta.step + 1) +
                             " (diverged: lower lr, or check the data for NaN)",
                         {request.dataDir});
      result.trainLosses.push_back(g);
      stepSeconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      sumG += g, sumL1 += losses.l1, sumGray += losses.l1Gray, sumGan += losses.ganG, sumD += losses.lossD;
      seen += static_cast<std::size_t>(batch->size);
      seenHere += static_cast<std::size_t>(batch->size);
      ++steps;
      ++b;
      ++meta.step;
      ++stepsThisCall;
      meta.batchInEpoch = static_cast<std::int64_t>(b);
      if (meta.step % cfg.logEverySteps == 0 || b == batches) {
        const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - runStart).count();
        const double rate = stepsThisCall / std::max(elapsed, 1e-9);
        const double eta = (totalSteps - meta.step) / std::max(rate, 1e-9);
        log::info("epoch {}/{} step {}/{} (batch {}/{}): loss_g {:.5f} l1 {:.5f} gray {:.5f}{} lr {:.3g} | {:.1f} samples/s, ETA {}",
                  epoch + 1, cfg.epochs, meta.step, totalSteps, b, batches, g, losses.l1, losses.l1Gray,
                  disc ? fmt::format(" gan {:.4f} loss_d {:.4f}", losses.ganG, losses.lossD) : std::string(),
                  cfg.lr * learningRateFactor(cfg, meta.step - 1), rate * cfg.batchSize,
                  Progress::formatDuration(std::max(0.0, eta)));
      }
      meta.epochPartialJson = partial();
      const bool lastStep = cfg.maxSteps > 0 && meta.step >= cfg.maxSteps;
      if (byStep && (meta.step % cfg.valEverySteps == 0 || lastStep)) {
        validatedNow = true;
        if (endPeriod(epoch, b >= batches)) {
          stop = true;
          break;
        }
      } else if (cfg.checkpointEverySteps > 0 && meta.step % cfg.checkpointEverySteps == 0) {
        meta.historyJson = history.dump();
        save(lastPath);
      }
      if (lastStep) {
        stop = true;
        break;
      }
      // SIGTERM or SIGINT (on any rank): last.ckpt at this step, so a resumed run loses nothing.
      if (dist ? dist->anyRank(stopRequested()) : stopRequested()) {
        meta.historyJson = history.dump();
        save(lastPath);
        throw Interrupted("training stopped after step " + std::to_string(meta.step) + " with last.ckpt written; run it " +
                          "again with --resume to continue (" + out + ")");
      }
    }
    const bool epochDone = b >= batches;
    if (!byStep) {
      if (endPeriod(epoch, epochDone)) stop = true;
    } else if (epochDone && !validatedNow) {
      meta.epoch = epoch + 1;
      meta.batchInEpoch = 0;
      meta.historyJson = history.dump();
      save(lastPath);
    }
  }
  if (dist) {
    double diff = dist->maxParameterDifference(*net);
    if (disc) diff = std::max(diff, dist->maxParameterDifference(*disc));
    result.rankParameterDifference = diff;
    BV_CHECK_MSG(diff == 0.0, "data-parallel ranks ended with different parameters (max |difference| " + std::to_string(diff) + ")");
    log::info("data-parallel: the {} ranks end with identical parameters", dist->worldSize());
  }
  result.validated = haveVal;
  result.epochs = meta.epoch;
  result.steps = meta.step;
  result.bestValL1 = meta.bestValL1;
  result.bestEpoch = meta.bestEpoch;
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - runStart).count();
  result.loaderWaitFraction = loader.waitSeconds() / std::max(loader.waitSeconds() + stepSeconds, 1e-9);
  log::info("done: {} steps, best val L1 {:.5f} at {} {}; {} in {}; the loader stalled the step {:.1f} % of the time",
            result.steps, result.bestValL1, cfg.valEverySteps > 0 ? "step" : "epoch", result.bestEpoch, out,
            Progress::formatDuration(wall),
            100 * result.loaderWaitFraction);
  return result;
}

}  // namespace bv::model

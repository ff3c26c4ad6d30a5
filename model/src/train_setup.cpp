// train()'s setup (training_run.h): the run folder, the configuration a finetune or a resume
// settles, the data, the networks and optimisers, and the state a checkpoint restores.
#include <torch/cuda.h>
#include <torch/utils.h>

#include <filesystem>
#include <thread>

#include "bv/core/error.h"
#include "bv/core/log.h"
#include "bv/core/stop.h"

#include "session.h"
#include "training_run.h"

namespace bv::model {

using Json = nlohmann::json;
namespace fs = std::filesystem;

CheckpointTensors baselines(const dataset::DatasetReader& reader, const std::vector<std::size_t>& subset, int size,
                            int workers) {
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

namespace {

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

// The model keys a finetune's config sets against the checkpoint's network: all must agree.
void checkSameNetwork(const TrainConfig& cfg, const ModelSpec& s, const std::string& checkpoint) {
  if (cfg.inputSet && cfg.model.input != s.input)
    throw InputError(std::string("the checkpoint was trained on ") + inputName(s.input) + " input, not " +
                         inputName(cfg.model.input),
                     {checkpoint, "input"});
  if (cfg.archSet && cfg.model.arch != s.arch)
    throw InputError(
        std::string("the checkpoint is a ") + archName(s.arch) + " network, not " + archName(cfg.model.arch),
        {checkpoint, "arch"});
  if (!cfg.modelSet) return;
  auto widths = [](const ModelSpec& m) {
    Json j = Json::parse(m.toJson());
    for (const char* k : {"input", "arch", "input_shape"}) j.erase(k);
    return j;
  };
  const Json a = widths(cfg.model), b = widths(s);
  for (auto it = a.begin(); it != a.end(); ++it)
    if (b.contains(it.key()) && b[it.key()] != it.value())
      throw InputError("the config's model." + it.key() + " (" + it.value().dump() +
                           ") differs from the checkpoint's (" + b[it.key()].dump() +
                           "); a finetune keeps the checkpoint's network",
                       {checkpoint, "model." + it.key()});
}

// The window the encoding needs: GCC-PHAT correlates with the whole chirp, the spectrogram pads by
// half its FFT.
void checkWindow(const TrainConfig& cfg, const dataset::PipelineConfig& pipe, int window, std::size_t chirpSamples) {
  if (cfg.model.input == dataset::AudioEncoding::GccPhat && window < static_cast<int>(chirpSamples))
    throw ConfigError("the window (" + std::to_string(window) +
                          " samples) is shorter than the chirp GCC-PHAT correlates with (" +
                          std::to_string(chirpSamples) + " samples)",
                      {"training config", "pipeline.window_samples", ">= " + std::to_string(chirpSamples)});
  const int halfFft = pipe.encodingOptions.spectrogram.nFft / 2;
  if (cfg.model.input == dataset::AudioEncoding::Spectrogram && window <= halfFft)
    throw ConfigError("the window (" + std::to_string(window) +
                          " samples) is too short for the spectrogram's reflect padding of " + std::to_string(halfFft) +
                          " samples (n_fft / 2)",
                      {"training config", "pipeline.window_samples", "> " + std::to_string(halfFft)});
}

}  // namespace

TrainingRun::TrainingRun(const TrainRequest& request)
    : request_(request),
      cfg_(request.config),
      out_(request.outDir),
      lastPath_(request.outDir + "/last.ckpt"),
      bestPath_(request.outDir + "/best.ckpt") {}

void TrainingRun::openRunFolder() {
  if (out_.empty()) throw InputError("no output folder given", {"--out"});
  // Rank 0 (or the only process) writes the run folder; the other ranks only read it (resume).
  dist_ = Distributed::fromEnvironment();
  writer_ = !dist_ || dist_->rank() == 0;
  installStopHandlers();
  if (writer_) {
    lock_.emplace(out_);
    // A run killed while writing a checkpoint left its temporary: gone before anything else.
    removeStaleTemporaries(out_);
  }
  if (!request_.resume && fileExists(lastPath_))
    throw InputError("the run folder already holds a run (last.ckpt): pass --resume to continue it, or another --out",
                     {out_});
  if (request_.resume && !fileExists(lastPath_))
    throw InputError("nothing to resume: no last.ckpt in the run folder", {out_});
}

void TrainingRun::adoptCheckpoint() {
  if (request_.fromCheckpoint.empty()) return;
  from_ = readCheckpoint(request_.fromCheckpoint);
  const ModelSpec& s = from_->meta.spec;
  checkSameNetwork(cfg_, s, request_.fromCheckpoint);
  cfg_.model = s;
  // The input's encoding is the network's too: a finetune keeps the checkpoint's (checkpoints
  // from before these keys had the circular GCC and linear amplitudes).
  const Json p = Json::parse(from_->meta.pipelineJson.empty() ? "{}" : from_->meta.pipelineJson);
  dataset::EncodingOptions& e = cfg_.pipeline.encodingOptions;
  e.gccLinear = p.value("gcc_linear", false);
  e.compression = dataset::parseCompression(p.value("compression", std::string("none")), request_.fromCheckpoint);
  e.mu = p.value("mu", 255.0);
  // The network's output is depth / max_depth of its first training: keep that scale.
  if (cfg_.maxDepthM == 0) cfg_.maxDepthM = from_->meta.maxDepthM;
}

void TrainingRun::checkResumable() {
  if (!request_.resume) return;
  resumed_ = readCheckpoint(lastPath_);
  // Stopping rules and resources may change on resume (train longer, on more threads); what
  // shapes the computation may not.
  auto shaping = [](Json j) {
    for (const char* key : {"epochs", "max_steps", "patience", "min_delta", "threads", "workers", "prefetch",
                            "log_every_steps", "checkpoint_every_steps", "val_pictures"})
      j.erase(key);
    return j;
  };
  const Json savedConfig = Json::parse(resumed_->meta.trainConfigJson);
  // The schedule's length was fixed at the first start.
  if (cfg_.lrDecaySteps == 0 && savedConfig.contains("lr_decay_steps"))
    cfg_.lrDecaySteps = savedConfig.at("lr_decay_steps").get<std::int64_t>();
  const Json saved = shaping(savedConfig);
  const Json now = shaping(Json::parse(cfg_.toJson()));
  if (saved != now) {
    std::string keys;
    for (const auto& patch : Json::diff(saved, now))
      keys += (keys.empty() ? "" : ", ") + patch.at("path").get<std::string>().substr(1);
    throw InputError("the run was started with another training configuration (" + keys +
                         " differ; see its config.json): "
                         "resume it with the same options, or start a new run in another folder",
                     {lastPath_, "train_config"});
  }
}

void TrainingRun::openData() {
  const auto readerConfig = readerConfigFor(cfg_.model, cfg_.maxDepthM);
  trainReader_ = dataset::openDataset(request_.dataDir, dataset::Split::Train, readerConfig);
  valReader_ = dataset::openDataset(request_.dataDir, dataset::Split::Val, readerConfig);
  if (trainReader_->size() < 2)
    throw InputError(
        "the training split has " + std::to_string(trainReader_->size()) + " sample(s); training needs at least 2",
        {request_.dataDir, "train.csv", "a dataset with training samples"});
  haveVal_ = valReader_->size() > 0;
  if (!haveVal_)
    log::warn(
        "{}: the val split is empty: no validation, early stopping or best checkpoint by validation; the best "
        "checkpoint is the last",
        request_.dataDir);
  maxDepthM_ = trainReader_->maxDepthM();
  if (from_)
    chirp_.assign(from_->tensors.chirp.data_ptr<float>(),
                  from_->tensors.chirp.data_ptr<float>() + from_->tensors.chirp.numel());
  else if (cfg_.model.input == dataset::AudioEncoding::GccPhat &&
           cfg_.pipeline.gccReference == dataset::GccReference::DirectSound)
    chirp_ = dataset::directSoundTemplate(*trainReader_, cfg_.pipeline.window, dataset::kDirectSoundSamples,
                                          dataset::kDirectSoundLead);
  else if (cfg_.model.input == dataset::AudioEncoding::GccPhat)
    chirp_ = dataset::datasetChirp(request_.dataDir, trainReader_->sampleRate());

  pipe_ = cfg_.pipeline;
  pipe_.encoding = cfg_.model.input;
  pipe_.augmentation.enabled = cfg_.augment;
  pipe_.augmentation.seed = cfg_.seed;
  dataset::PipelineConfig valPipe = pipe_;
  valPipe.augmentation.enabled = false;
  checkWindow(cfg_, pipe_, pipe_.window.resolve(maxDepthM_, trainReader_->sampleRate()), chirp_.size());
  trainPipeline_ = std::make_unique<dataset::SamplePipeline>(*trainReader_, pipe_, chirp_);
  valPipeline_ = std::make_unique<dataset::SamplePipeline>(*valReader_, valPipe, chirp_);
  const std::vector<int> shape = trainPipeline_->encoder().shape();
  if (from_ && shape != from_->meta.spec.inputShape)
    throw InputError(
        "this data encodes to another input shape than the checkpoint's (window length or spectrogram "
        "settings differ)",
        {request_.fromCheckpoint, "input_shape"});
  cfg_.model.inputShape = shape;
  cfg_.model.validate("training config");
}

void TrainingRun::buildLoaders() {
  subset_ = trainingSubset(trainReader_->size(), cfg_.fraction, cfg_.seed);
  LoaderConfig lc;
  lc.batchSize = cfg_.batchSize;
  lc.workers = cfg_.workers;
  lc.prefetch = cfg_.prefetch;
  lc.shuffle = true;
  lc.swapEars = cfg_.swapEars;
  lc.seed = cfg_.seed;
  if (dist_) {
    lc.rank = dist_->rank();
    lc.worldSize = dist_->worldSize();
    if (subset_.size() < static_cast<std::size_t>(cfg_.batchSize) * dist_->worldSize())
      throw InputError("the training split has " + std::to_string(subset_.size()) +
                           " samples, fewer than one global batch (" + std::to_string(cfg_.batchSize) + " x " +
                           std::to_string(dist_->worldSize()) + " ranks)",
                       {request_.dataDir, "train.csv"});
  }
  loader_ = std::make_unique<BatchLoader>(*trainPipeline_, subset_, lc);
  if (cfg_.lrSchedule == LrSchedule::Cosine && cfg_.lrDecaySteps == 0) {
    const std::int64_t planned = static_cast<std::int64_t>(loader_->batchesPerEpoch()) * cfg_.epochs;
    cfg_.lrDecaySteps = cfg_.maxSteps > 0 ? std::min<std::int64_t>(cfg_.maxSteps, planned) : planned;
  }
  std::vector<std::size_t> valSamples(valReader_->size());
  for (std::size_t i = 0; i < valSamples.size(); ++i) valSamples[i] = i;
  LoaderConfig vc = lc;
  vc.shuffle = false;
  vc.swapEars = false;
  vc.dropLast = false;
  vc.rank = 0;
  vc.worldSize = 1;  // every rank validates on the whole split (identical networks, identical numbers)
  valLoader_ = std::make_unique<BatchLoader>(*valPipeline_, valSamples, vc);
}

void TrainingRun::buildNetworks() {
  torch::manual_seed(cfg_.seed);
  net_ = buildSoundToVision(cfg_.model);
  disc_ = cfg_.gan ? buildDiscriminator(cfg_.model) : nullptr;
  if (from_) loadWeights(*from_, *net_, nullptr);
  if (resumed_) loadWeights(*resumed_, *net_, cfg_.gan ? disc_.get() : nullptr);
  net_->to(device_);
  if (disc_) disc_->to(device_);
  if (dist_) {  // the same start everywhere, whatever each rank's generator did
    dist_->broadcastParameters(*net_);
    dist_->broadcastBuffers(*net_);
    if (disc_) dist_->broadcastParameters(*disc_), dist_->broadcastBuffers(*disc_);
  }
  for (auto& p : (cfg_.freezeEncoder ? net_->generator->parameters() : net_->parameters())) gParams_.push_back(p);
  if (cfg_.freezeEncoder)
    for (auto& p : net_->encoder->parameters()) p.set_requires_grad(false);
  optG_ = std::make_unique<torch::optim::Adam>(
      gParams_, torch::optim::AdamOptions(cfg_.lr).betas({cfg_.beta1, cfg_.beta2}).weight_decay(cfg_.weightDecay));
  if (disc_)
    optD_ = std::make_unique<torch::optim::Adam>(
        disc_->parameters(),
        torch::optim::AdamOptions(cfg_.lrD).betas({cfg_.beta1, cfg_.beta2}).weight_decay(cfg_.weightDecay));
  if (resumed_) loadOptimisers(*resumed_, *optG_, optD_.get());
}

void TrainingRun::restoreState() {
  if (resumed_) {
    meta_ = resumed_->meta;
    meta_.trainConfigJson = cfg_.toJson();
    tensors_ = resumed_->tensors;
  } else {
    meta_.spec = cfg_.model;
    meta_.trainConfigJson = cfg_.toJson();
    meta_.datasetRoot = fs::absolute(request_.dataDir).lexically_normal().string();
    meta_.datasetFormat = dataset::datasetFormatName(trainReader_->format());
    meta_.datasetDigest = datasetDigest(*trainReader_);
    meta_.maxDepthM = maxDepthM_;
    meta_.sampleRate = trainReader_->sampleRate();
    meta_.pipelineJson = pipelineJson(pipe_, trainPipeline_->windowSamples());
    meta_.gan = cfg_.gan;
    log::info("baselines: mean depth image and per-row mean over {} training samples", subset_.size());
    tensors_ = baselines(*trainReader_, subset_, cfg_.model.outputSize, cfg_.workers);
    if (net_->depthPrior.defined() && !from_) {  // a finetune keeps its checkpoint's prior (loaded with the weights)
      torch::NoGradGuard noGrad;
      const int size = cfg_.model.outputSize;
      net_->depthPrior.copy_(tensors_.baselineMean.view({1, 1, size, size}).to(net_->depthPrior.device()));
    }
    tensors_.chirp =
        torch::from_blob(chirp_.data(), {static_cast<std::int64_t>(chirp_.size())}, torch::kFloat32).clone();
  }
  if (writer_) {
    writeFileAtomic(out_ + "/config.json", cfg_.toJson() + "\n");
    writeFileAtomic(out_ + "/model.json", cfg_.model.toJson() + "\n");  // for Python: bench/reference_model.py load
  }
  if (resumed_ && meta_.datasetDigest != datasetDigest(*trainReader_))
    throw InputError("the training data changed since the run started (dataset digest differs)", {request_.dataDir});
  history_ = Json::parse(meta_.historyJson);
  result_.steps = meta_.step;
}

void TrainingRun::planLoop() {
  batches_ = loader_->batchesPerEpoch();
  const auto planned = static_cast<std::int64_t>(batches_) * cfg_.epochs;
  totalSteps_ = cfg_.maxSteps > 0 ? std::min<std::int64_t>(cfg_.maxSteps, planned) : planned;
  log::info(
      "training {} {} ({}{}): {} parameters (G), {} training samples{}, {} val, {} batches of {} per epoch, "
      "max depth {} m, on {}",
      archName(cfg_.model.arch), inputName(cfg_.model.input), cfg_.gan ? "GAN" : "L1 only",
      cfg_.freezeEncoder ? ", encoder frozen" : "", parameterCount(*net_), subset_.size(),
      cfg_.fraction < 1 ? " (fraction " + std::to_string(cfg_.fraction) + ")" : "", valReader_->size(), batches_,
      cfg_.batchSize, maxDepthM_, device_.is_cuda() ? "CUDA" : "CPU");
  stepOptions_.lambdaGan = cfg_.lambdaGan;
  stepOptions_.grayWeight = cfg_.grayWeight;
  if (dist_) stepOptions_.afterBackward = [this](const std::vector<torch::Tensor>& p) { dist_->averageGradients(p); };
  byStep_ = cfg_.valEverySteps > 0;
  // The validation pictures are spread over the validated samples (which come scene by scene).
  const std::size_t validatedCount =
      cfg_.valBatches > 0
          ? std::min<std::size_t>(valReader_->size(), static_cast<std::size_t>(cfg_.valBatches) * cfg_.batchSize)
          : valReader_->size();
  pictureStride_ = std::max<std::size_t>(1, validatedCount / std::max(1, cfg_.valPictures));
  runStart_ = Clock::now();
  sums_ = PeriodSums::fromJson(meta_.epochPartialJson);
  periodStart_ = Clock::now();
  waitBefore_ = loader_->waitSeconds();
}

TrainResult TrainingRun::run() {
  openRunFolder();
  adoptCheckpoint();
  checkResumable();
  useThreads(cfg_.threads);
  device_ = torch::cuda::is_available() ? torch::Device(torch::kCUDA) : torch::Device(torch::kCPU);
  openData();
  buildLoaders();
  buildNetworks();
  restoreState();
  planLoop();
  for (int epoch = meta_.epoch; epoch < cfg_.epochs && !stop_; ++epoch) trainEpoch(epoch);
  return finish();
}

}  // namespace bv::model

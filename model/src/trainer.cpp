// The training loop (training.h, training_run.h): epochs of steps, and the end of each period
// (validation, the metrics row, the best and last checkpoints, early stopping).
#include <torch/nn/functional/loss.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "bv/core/check.h"
#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/core/log.h"
#include "bv/core/progress.h"
#include "bv/core/stop.h"
#include "bv/io/attachment.h"

#include "prediction_grid.h"
#include "session.h"
#include "training_run.h"

namespace bv::model {

using Json = nlohmann::json;
namespace fs = std::filesystem;

namespace {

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

// What `batvision report --attach RUN` shows of a run: its validation curve and, once evaluated
// into the run folder, its eval.md.
void writeRunAttachment(const std::string& dir, const Json& history) {
  const std::string name = fs::path(dir).lexically_normal().filename().string();
  io::AttachmentCurve curve{name, "epoch", "val L1 (normalised depth)", {}};
  for (const auto& row : history)
    curve.points.emplace_back(row.at("epoch").get<double>(),
                              row.contains("val_l1") && row["val_l1"].is_number() ? row["val_l1"].get<double>() : NAN);
  io::writeAttachment(dir, {"Run " + name, {"eval.md"}, {}, {curve}});
}

// One validation picture: the camera, the truth and the prediction of sample i of a batch.
PictureRow pictureRow(const Batch& batch, int i, const float* depth, const float* gray, double maxDepthM,
                      std::string label) {
  const std::size_t pixels = static_cast<std::size_t>(batch.height) * batch.width;
  PictureRow r;
  r.label = std::move(label);
  r.camera.assign(batch.grayscale.begin() + i * pixels, batch.grayscale.begin() + (i + 1) * pixels);
  for (std::size_t k = 0; k < pixels; ++k) {
    r.depthTruth.push_back(batch.mask[i * pixels + k] > 0.5f ? batch.depth[i * pixels + k] * maxDepthM : 0.0f);
    r.depthPredicted.push_back(std::clamp(depth[k], 1e-3f, 1.0f) * static_cast<float>(maxDepthM));
  }
  r.grayPredicted.assign(gray, gray + pixels);
  return r;
}

}  // namespace

PeriodSums PeriodSums::fromJson(const std::string& text) {
  const Json p = Json::parse(text);
  PeriodSums s;
  s.g = p.value("sum_g", 0.0), s.l1 = p.value("sum_l1", 0.0), s.gray = p.value("sum_gray", 0.0);
  s.gan = p.value("sum_gan", 0.0), s.d = p.value("sum_d", 0.0);
  s.seen = p.value("seen", std::size_t{0}), s.steps = p.value("steps", std::size_t{0});
  return s;
}

std::string PeriodSums::json() const {
  return Json{{"sum_g", g}, {"sum_l1", l1}, {"sum_gray", gray}, {"sum_gan", gan},
              {"sum_d", d}, {"seen", seen}, {"steps", steps}}
      .dump();
}

void PeriodSums::add(const StepLosses& losses, std::size_t samples) {
  g += losses.lossG, l1 += losses.l1, gray += losses.l1Gray, gan += losses.ganG, d += losses.lossD;
  seen += samples;
  ++steps;
}

Json EpochRow::json() const {
  Json j{{"epoch", epoch},
         {"step", step},
         {"loss_g", lossG},
         {"l1_depth", l1Depth},
         {"l1_gray", l1Gray},
         {"gan_g", ganG},
         {"loss_d", lossD},
         {"samples_per_s", samplesPerSecond},
         {"loader_wait_fraction", waitFraction},
         {"seconds", seconds}};
  if (!validated) return j;
  j["val_l1"] = valL1;
  j["val_gray_l1"] = valGrayL1;
  for (const auto& name : metricNames()) {
    j["val_" + name] = metricValue(valNorm, name);
    j["val_" + name + "_m"] = metricValue(valMetres, name);
  }
  return j;
}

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

void TrainingRun::trainEpoch(int epoch) {
  const std::size_t first = epoch == meta_.epoch ? static_cast<std::size_t>(meta_.batchInEpoch) : 0;
  meta_.epoch = epoch;
  loader_->startEpoch(static_cast<std::uint64_t>(epoch), first);
  setTrainMode();
  std::size_t b = first;
  bool validatedNow = false;  // the last step of the loop ended a period
  while (auto batch = loader_->next()) {
    validatedNow = false;
    const StepLosses losses = takeStep(*batch);
    ++b;
    meta_.batchInEpoch = static_cast<std::int64_t>(b);
    if (meta_.step % cfg_.logEverySteps == 0 || b == batches_) logStep(epoch, b, losses);
    meta_.epochPartialJson = sums_.json();
    const bool lastStep = cfg_.maxSteps > 0 && meta_.step >= cfg_.maxSteps;
    if (byStep_ && (meta_.step % cfg_.valEverySteps == 0 || lastStep)) {
      validatedNow = true;
      if (endPeriod(epoch, b >= batches_)) {
        stop_ = true;
        break;
      }
    } else if (cfg_.checkpointEverySteps > 0 && meta_.step % cfg_.checkpointEverySteps == 0) {
      meta_.historyJson = history_.dump();
      save(lastPath_);
    }
    if (lastStep) {
      stop_ = true;
      break;
    }
    // SIGTERM or SIGINT (on any rank): last.ckpt at this step, so a resumed run loses nothing.
    if (dist_ ? dist_->anyRank(stopRequested()) : stopRequested()) {
      meta_.historyJson = history_.dump();
      save(lastPath_);
      throw Interrupted("training stopped after step " + std::to_string(meta_.step) +
                        " with last.ckpt written; run it " + "again with --resume to continue (" + out_ + ")");
    }
  }
  const bool epochDone = b >= batches_;
  if (!byStep_) {
    if (endPeriod(epoch, epochDone)) stop_ = true;
  } else if (epochDone && !validatedNow) {
    meta_.epoch = epoch + 1;
    meta_.batchInEpoch = 0;
    meta_.historyJson = history_.dump();
    save(lastPath_);
  }
}

StepLosses TrainingRun::takeStep(const Batch& batch) {
  const auto t0 = Clock::now();
  const BatchTensors t = toTensors(batch, device_);
  if (dist_) {  // DistributedDataParallel's broadcast_buffers: BatchNorm statistics and u, v of rank 0
    dist_->broadcastBuffers(*net_);
    if (disc_) dist_->broadcastBuffers(*disc_);
  }
  setLearningRates(meta_.step);
  const StepLosses losses = trainingStep(*net_, disc_ ? disc_.get() : nullptr, *optG_, optD_.get(), gParams_, t.audio,
                                         t.depth, t.mask, t.grayscale, stepOptions_);
  if (!std::isfinite(losses.lossG))
    throw InputError("the generator loss is not finite at step " + std::to_string(meta_.step + 1) +
                         " (diverged: lower lr, or check the data for NaN)",
                     {request_.dataDir});
  result_.trainLosses.push_back(losses.lossG);
  stepSeconds_ += std::chrono::duration<double>(Clock::now() - t0).count();
  sums_.add(losses, static_cast<std::size_t>(batch.size));
  seenHere_ += static_cast<std::size_t>(batch.size);
  ++meta_.step;
  ++stepsThisCall_;
  return losses;
}

void TrainingRun::logStep(int epoch, std::size_t b, const StepLosses& losses) const {
  const double elapsed = std::chrono::duration<double>(Clock::now() - runStart_).count();
  const double rate = stepsThisCall_ / std::max(elapsed, 1e-9);
  const double eta = (totalSteps_ - meta_.step) / std::max(rate, 1e-9);
  log::info(
      "epoch {}/{} step {}/{} (batch {}/{}): loss_g {:.5f} l1 {:.5f} gray {:.5f}{} lr {:.3g} | {:.1f} samples/s, ETA "
      "{}",
      epoch + 1, cfg_.epochs, meta_.step, totalSteps_, b, batches_, losses.lossG, losses.l1, losses.l1Gray,
      disc_ ? fmt::format(" gan {:.4f} loss_d {:.4f}", losses.ganG, losses.lossD) : std::string(),
      cfg_.lr * learningRateFactor(cfg_, meta_.step - 1), rate * cfg_.batchSize,
      Progress::formatDuration(std::max(0.0, eta)));
}

// The end of a period: validation, the metrics row, the best checkpoint, last.ckpt and the
// early-stopping rule. `epochDone`: the epoch's batches are all done.
bool TrainingRun::endPeriod(int epoch, bool epochDone) {
  EpochRow row;
  row.validated = haveVal_;
  row.epoch = epoch + 1;
  row.step = meta_.step;
  const double n = std::max<std::size_t>(sums_.steps, 1);
  row.lossG = sums_.g / n, row.l1Depth = sums_.l1 / n, row.l1Gray = sums_.gray / n, row.ganG = sums_.gan / n,
  row.lossD = sums_.d / n;
  if (haveVal_) validate(epoch, row);
  const double periodSeconds = std::chrono::duration<double>(Clock::now() - periodStart_).count();
  row.seconds = periodSeconds;
  row.samplesPerSecond = seenHere_ / std::max(periodSeconds, 1e-9);
  row.waitFraction = (loader_->waitSeconds() - waitBefore_) / std::max(periodSeconds, 1e-9);

  // Best checkpoint by validation (never by test); early stopping.
  const double score = haveVal_ ? row.valL1 : row.l1Depth;
  const bool better = meta_.bestEpoch < 0 || score < meta_.bestValL1 - cfg_.minDelta;
  closePeriod(epoch, epochDone, better, score);
  history_.push_back(row.json());
  meta_.historyJson = history_.dump();
  if (writer_) {
    writeLogs(out_, history_);
    writeRunAttachment(out_, history_);
  }
  if (better) {
    save(bestPath_);
    if (writer_) saveStateDictForPython(out_ + "/best.weights.pt", *net_);
  }
  save(lastPath_);
  logPeriod(row, periodSeconds, better);
  periodStart_ = Clock::now();
  waitBefore_ = loader_->waitSeconds();
  if (haveVal_ && cfg_.patience > 0 && meta_.epochsWithoutImprovement >= cfg_.patience) {
    log::info("early stop: no better val L1 for {} validations (best {:.5f} at {} {})", cfg_.patience, meta_.bestValL1,
              byStep_ ? "step" : "epoch", meta_.bestEpoch);
    result_.stoppedEarly = true;
    return true;
  }
  return false;
}

void TrainingRun::validate(int epoch, EpochRow& row) {
  torch::NoGradGuard noGrad;
  net_->eval();
  MetricsAccumulator acc(maxDepthM_);
  std::vector<PictureRow> pictures;
  double graySum = 0;
  std::size_t grayCount = 0;
  valLoader_->startEpoch(0);
  std::size_t vb = 0;
  while (auto batch = valLoader_->next()) {
    if (cfg_.valBatches > 0 && vb++ >= static_cast<std::size_t>(cfg_.valBatches)) break;
    const BatchTensors t = toTensors(*batch, device_);
    const Images pred = net_->forward(t.audio);
    const torch::Tensor depth = pred.depth.to(torch::kCPU).contiguous();
    const torch::Tensor gray = pred.grayscale.to(torch::kCPU).contiguous();
    const std::size_t pixels = static_cast<std::size_t>(batch->height) * batch->width;
    for (int i = 0; i < batch->size; ++i) {
      const float* p = depth.data_ptr<float>() + i * pixels;
      acc.add(p, batch->depth.data() + i * pixels, batch->mask.data() + i * pixels, pixels);
      const float* gp = gray.data_ptr<float>() + i * pixels;
      for (std::size_t k = 0; k < pixels; ++k) graySum += std::abs(gp[k] - batch->grayscale[i * pixels + k]);
      grayCount += pixels;
      if (static_cast<int>(pictures.size()) < cfg_.valPictures && (batch->samples[i] % pictureStride_) == 0)
        pictures.push_back(pictureRow(*batch, i, p, gp, maxDepthM_,
                                      fs::path(valReader_->info(batch->samples[i]).audioPath).filename().string()));
    }
  }
  row.valNorm = acc.normalised();
  row.valMetres = acc.metres();
  row.valL1 = row.valNorm.l1;
  row.valGrayL1 = grayCount ? graySum / grayCount : 0;
  if (!pictures.empty() && writer_) {
    // The colour bar spans what the pictures hold (rooms sit at 1-4 m, max_depth may be 30 m).
    float shown = 1.0f;
    for (const auto& p : pictures)
      for (float v : p.depthTruth) shown = std::max(shown, v);
    const double displayM = std::min(maxDepthM_, std::ceil(static_cast<double>(shown)));
    char name[40];
    if (byStep_)
      std::snprintf(name, sizeof name, "/val_step%07lld.png", static_cast<long long>(meta_.step));
    else
      std::snprintf(name, sizeof name, "/val_%03d.png", epoch + 1);
    writePredictionGrid(out_ + name,
                        fmt::format("epoch {} (step {}): val L1 {:.4f} = {:.3f} m, RMSE {:.3f} m", epoch + 1,
                                    meta_.step, row.valL1, row.valMetres.l1, row.valMetres.rmse),
                        pictures, cfg_.model.outputSize, cfg_.model.outputSize, displayM);
  }
  setTrainMode();
}

// The period's bookkeeping in the checkpoint: the epoch position, the sums, the best score.
void TrainingRun::closePeriod(int epoch, bool epochDone, bool better, double score) {
  if (epochDone) {
    meta_.epoch = epoch + 1;
    meta_.batchInEpoch = 0;
  }
  if (byStep_ || epochDone) {  // an epoch cut short by max_steps keeps its sums for a resumed run
    sums_ = PeriodSums{};
    meta_.epochPartialJson = "{}";
  }
  seenHere_ = 0;
  if (better) {
    meta_.bestValL1 = score;
    meta_.bestEpoch = byStep_ ? static_cast<int>(meta_.step) : epoch + 1;
    meta_.epochsWithoutImprovement = 0;
  } else {
    ++meta_.epochsWithoutImprovement;
  }
}

void TrainingRun::logPeriod(const EpochRow& row, double periodSeconds, bool better) const {
  const std::string when = byStep_ ? "step " + std::to_string(meta_.step) : "epoch " + std::to_string(row.epoch);
  if (haveVal_)
    log::info(
        "{} validated after {}: train L1 {:.5f}, val L1 {:.5f} ({:.3f} m), val RMSE {:.3f} m, d1 {:.3f}{}; loader "
        "wait {:.1f} %",
        when, Progress::formatDuration(periodSeconds), row.l1Depth, row.valL1, row.valMetres.l1, row.valMetres.rmse,
        row.valNorm.delta1, better ? " (best so far)" : "", 100 * row.waitFraction);
  else
    log::info("{} done in {}: train L1 {:.5f}{} (no val split); loader wait {:.1f} %", when,
              Progress::formatDuration(periodSeconds), row.l1Depth, better ? " (best so far)" : "",
              100 * row.waitFraction);
}

// A frozen encoder also keeps its BatchNorm statistics: it runs in eval mode.
void TrainingRun::setTrainMode() {
  net_->train();
  if (cfg_.freezeEncoder) net_->encoder->eval();
  if (disc_) disc_->train();
}

// The learning rate of step s (0-based): a function of the step alone, so a resumed run follows the
// same schedule.
void TrainingRun::setLearningRates(std::int64_t s) {
  const double f = learningRateFactor(cfg_, s);
  for (auto& group : optG_->param_groups()) static_cast<torch::optim::AdamOptions&>(group.options()).lr(cfg_.lr * f);
  if (optD_)
    for (auto& group : optD_->param_groups()) static_cast<torch::optim::AdamOptions&>(group.options()).lr(cfg_.lrD * f);
}

void TrainingRun::save(const std::string& path) {
  if (!writer_) return;
  saveCheckpoint(path, meta_, tensors_, *net_, disc_ ? disc_.get() : nullptr, optG_.get(), optD_.get());
}

void TrainingRun::checkRanksAgree() {
  if (!dist_) return;
  double diff = dist_->maxParameterDifference(*net_);
  if (disc_) diff = std::max(diff, dist_->maxParameterDifference(*disc_));
  result_.rankParameterDifference = diff;
  BV_CHECK_MSG(diff == 0.0,
               "data-parallel ranks ended with different parameters (max |difference| " + std::to_string(diff) + ")");
  log::info("data-parallel: the {} ranks end with identical parameters", dist_->worldSize());
}

TrainResult TrainingRun::finish() {
  checkRanksAgree();
  result_.validated = haveVal_;
  result_.epochs = meta_.epoch;
  result_.steps = meta_.step;
  result_.bestValL1 = meta_.bestValL1;
  result_.bestEpoch = meta_.bestEpoch;
  const double wall = std::chrono::duration<double>(Clock::now() - runStart_).count();
  result_.loaderWaitFraction = loader_->waitSeconds() / std::max(loader_->waitSeconds() + stepSeconds_, 1e-9);
  log::info("done: {} steps, best val L1 {:.5f} at {} {}; {} in {}; the loader stalled the step {:.1f} % of the time",
            result_.steps, result_.bestValL1, cfg_.valEverySteps > 0 ? "step" : "epoch", result_.bestEpoch, out_,
            Progress::formatDuration(wall), 100 * result_.loaderWaitFraction);
  return result_;
}

TrainResult train(const TrainRequest& request) {
  return TrainingRun(request).run();
}

}  // namespace bv::model

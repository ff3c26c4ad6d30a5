// batvision pretrain | finetune | evaluate | predict: the network's commands (model/training.h).
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "bv/core/error.h"
#include "bv/dataset/reader.h"
#include "bv/model/spec.h"
#include "bv/model/training.h"

#include "commands.h"

namespace bv::app {
namespace {

struct TrainOptions {
  std::string data, out, config, from, input, arch;
  bool gan = false, resume = false, freezeEncoder = false;
  double fraction = 0, lr = 0;
  int epochs = 0, threads = -1;
  long long maxSteps = -1;
  std::uint64_t seed = 0;
  bool seedGiven = false;
};

void addCommonTrainOptions(CLI::App* cli, TrainOptions* o) {
  cli->add_option("--data", o->data, "dataset folder (synthetic, BatVision V1 or V2)")->required();
  cli->add_option("--out", o->out, "run folder (checkpoints, logs, pictures)")->required();
  cli->add_option("--config", o->config, "training config (JSON; see model/include/bv/model/training.h)");
  cli->add_flag("--resume", o->resume, "continue the run in --out exactly where its last.ckpt left it");
  cli->add_option("--epochs", o->epochs, "epochs (overrides the config)")->check(CLI::Range(1, 1000000000));
  cli->add_option("--max-steps", o->maxSteps, "stop after this many optimiser steps")->check(nonNegativeInteger());
  cli->add_option("--threads", o->threads, "libtorch threads (0: OMP_NUM_THREADS if set, else all cores)")
      ->check(CLI::Range(0, 4096));
  cli->add_option_function<std::uint64_t>(
         "--seed", [o](const std::uint64_t& s) { o->seed = s, o->seedGiven = true; }, "seed (overrides the config)")
      ->check(nonNegativeInteger());
}

model::TrainConfig loadConfig(const TrainOptions& o) {
  const ConfigNode node = o.config.empty() ? ConfigNode::empty("<defaults>") : ConfigNode::parseFile(o.config);
  model::TrainConfig c = model::TrainConfig::fromConfig(node);
  if (!o.input.empty()) c.model.input = model::parseInputName(o.input, "--input"), c.inputSet = true;
  if (!o.arch.empty()) c.model.arch = model::parseArch(o.arch, "--arch"), c.archSet = true;
  if (o.gan) c.gan = true;
  if (o.epochs > 0) c.epochs = o.epochs;
  if (o.maxSteps >= 0) c.maxSteps = o.maxSteps;
  if (o.threads >= 0) c.threads = o.threads;
  if (o.seedGiven) c.seed = o.seed;
  if (o.fraction > 0) c.fraction = o.fraction;
  if (o.lr > 0) c.lr = o.lr;
  if (o.freezeEncoder) c.freezeEncoder = true;
  c.model.validate(o.config.empty() ? "<defaults>" : o.config);
  return c;
}

int runTrain(const TrainOptions& o) {
  model::TrainRequest r;
  r.dataDir = o.data;
  r.outDir = o.out;
  r.fromCheckpoint = o.from;
  r.resume = o.resume;
  r.config = loadConfig(o);
  const model::TrainResult result = model::train(r);
  std::printf("%s: %d epoch(s) completed, %lld steps, best %s L1 %.5f at epoch %d%s; checkpoints in %s\n",
              o.from.empty() ? "pretrain" : "finetune", result.epochs, static_cast<long long>(result.steps),
              result.validated ? "val" : "train (no val split)", result.bestValL1, result.bestEpoch,
              result.stoppedEarly ? " (stopped early)" : "", o.out.c_str());
  return 0;
}

}  // namespace

Command addPretrainCommand(CLI::App& app) {
  auto o = std::make_shared<TrainOptions>();
  CLI::App* cli = app.add_subcommand("pretrain", "Train the network from scratch (typically on synthetic data)");
  addCommonTrainOptions(cli, o.get());
  cli->add_option("--input", o->input,
                  "audio encoding: gcc, waveform, spectrogram or envelope (default: the config's; the echoes recipe's "
                  "is spectrogram, the paper's gcc)")
      ->check(CLI::IsMember({"gcc", "gcc_phat", "waveform", "spectrogram", "envelope"}));
  cli->add_option("--arch", o->arch, "generator: rrdb (the seed's), unet or direct (BatVision's)")
      ->check(CLI::IsMember({"rrdb", "unet", "direct"}));
  cli->add_flag("--gan", o->gan, "train with the spectral-norm PatchGAN (least squares, lambda 0.1)");
  return {cli, [o] { return runTrain(*o); }};
}

Command addFinetuneCommand(CLI::App& app) {
  auto o = std::make_shared<TrainOptions>();
  CLI::App* cli =
      app.add_subcommand("finetune", "Continue training a checkpoint on other data (typically real recordings)");
  addCommonTrainOptions(cli, o.get());
  cli->add_option("--from", o->from, "the checkpoint to start from (its network, input encoding and chirp)")
      ->required();
  cli->add_option("--fraction", o->fraction, "keep this keyed fraction of the training split, in (0, 1]")
      ->check(positiveNumber(1.0));
  cli->add_option("--lr", o->lr, "generator learning rate (> 0)")->check(positiveNumber(1e6));
  cli->add_flag("--freeze-encoder", o->freezeEncoder, "train the generator only");
  cli->add_flag("--gan", o->gan, "finetune with the discriminator (a new one)");
  // The network, input encoding and depth scale are the checkpoint's (model::train checks the config).
  return {cli, [o] { return runTrain(*o); }};
}

Command addEvaluateCommand(CLI::App& app) {
  auto r = std::make_shared<model::EvaluateRequest>();
  auto split = std::make_shared<std::string>("test");
  CLI::App* cli =
      app.add_subcommand("evaluate", "The seed's depth metrics of checkpoints on a dataset split, with baselines");
  cli->add_option("--ckpt", r->checkpoints, "checkpoints (one table row each)")->required();
  cli->add_option("--data", r->dataDir, "dataset folder")->required();
  cli->add_option("--split", *split, "train, val or test")
      ->capture_default_str()
      ->check(CLI::IsMember({"train", "val", "test"}));
  cli->add_option("--out", r->outDir, "folder for eval.md, eval.csv, eval.json")->required();
  cli->add_option("--batch-size", r->batchSize, "samples per forward pass")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  cli->add_option("--threads", r->threads, "libtorch threads (0: OMP_NUM_THREADS if set, else all cores)")
      ->check(CLI::Range(0, 4096));
  return {cli, [r, split] {
            r->split = dataset::parseSplit(*split, "--split");
            std::fputs(model::evaluate(*r).c_str(), stdout);
            return 0;
          }};
}

Command addPredictCommand(CLI::App& app) {
  auto r = std::make_shared<model::PredictRequest>();
  CLI::App* cli = app.add_subcommand(
      "predict", "One two-ear recording to a depth map (EXR in metres, coloured PNG) and a grayscale image");
  cli->add_option("--ckpt", r->checkpoint, "checkpoint")->required();
  cli->add_option("--audio", r->audioPath, "stereo wav at the checkpoint's sample rate")->required();
  cli->add_option("--out", r->outPath, "the depth PNG (beside it: .exr and _gray.png)")->capture_default_str();
  cli->add_option(
      "--depth", r->depthPath,
      "the recording's true depth (BatVision V2 .npy in mm, or .exr in m): prints L1 and RMSE, writes _truth.png");
  r->outPath = "depth.png";
  return {cli, [r] {
            const model::PredictResult result = model::predict(*r);
            if (result.haveTruth)
              std::printf("depth L1 %.4f m, RMSE %.4f m (mean image: L1 %.4f m, RMSE %.4f m)\n", result.metres.l1,
                          result.metres.rmse, result.meanImageMetres.l1, result.meanImageMetres.rmse);
            return 0;
          }};
}

}  // namespace bv::app

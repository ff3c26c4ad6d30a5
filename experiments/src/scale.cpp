// The scales: smoke, small and paper, their datasets' sizes and their training budgets.
#include "experiment_detail.h"

namespace bv::experiments::detail {

// ---------------------------------------------------------------------------------------------
// The scales.

std::vector<std::string> sceneList(const std::vector<std::pair<std::string, int>>& presets, int firstSeed,
                                   const std::string& extra) {
  std::vector<std::string> out;
  int seed = firstSeed;
  for (const auto& [preset, count] : presets)
    for (int i = 0; i < count; ++i) out.push_back("preset:" + preset + "?seed=" + std::to_string(seed++) + extra);
  return out;
}

namespace {

// Every scale's training fractions and sensor length.
Scale baseScale() {
  Scale c;
  c.fractions = {0.1, 0.3, 1.0};
  return c;
}

const Json kSensorFrames = {{"sensor", {{"frames", 6000}}}};

// A few samples and one step per run: every cell of every table, in about a minute.
Scale smokeScale() {
  Scale c = baseScale();
  const Json& sensorFrames = kSensorFrames;
  c.simOverlay = {{"rays", 400}, {"camera", {{"width", 96}, {"height", 54}}}, {"recording", sensorFrames}};
  c.model = {{"output_size", 32},
             {"latent_dim", 64},
             {"encoder_channels", {8, 8, 16, 16, 32, 32, 32, 64}},
             {"spectrogram_channels", {4, 8, 8, 16, 16, 32, 32, 32}},
             {"rrdb_low_res", 8},
             {"rrdb_nf", 8},
             {"rrdb_gc", 4},
             {"rrdb_blocks", 1},
             {"direct_channels", {16, 16, 8, 8}},
             {"disc_ndf", 8},
             {"disc_layers", 3}};
  c.train = {{"recipe", "echoes"}, {"batch_size", 4}, {"epochs", 1},          {"patience", 0},    {"val_batches", 1},
             {"workers", 1},       {"prefetch", 2},   {"log_every_steps", 1}, {"val_pictures", 1}};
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
  return c;
}

// The 2-core development machine's scale: small networks at 64 x 64, minutes a run.
Scale smallScale() {
  Scale c = baseScale();
  const Json& sensorFrames = kSensorFrames;
  c.simOverlay = {{"rays", 4000}, {"camera", {{"width", 320}, {"height", 180}}}, {"recording", sensorFrames}};
  c.model = {{"output_size", 64},
             {"latent_dim", 256},
             {"encoder_channels", {16, 16, 32, 32, 64, 64, 128, 256}},
             {"spectrogram_channels", {8, 16, 16, 32, 32, 64, 64, 128}},
             {"rrdb_low_res", 16},
             {"rrdb_nf", 16},
             {"rrdb_gc", 8},
             {"rrdb_blocks", 2},
             {"direct_channels", {64, 64, 32, 32, 16}},
             {"disc_ndf", 16},
             {"disc_layers", 3}};
  // Every run: the echoes recipe, validated on every val scene every 100 steps, the best of those
  // validations kept (the step budget is the stop, not a plateau).
  c.train = {{"recipe", "echoes"}, {"batch_size", 16}, {"epochs", 1000},         {"lr", 5e-4},
             {"patience", 0},      {"val_batches", 0}, {"val_every_steps", 100}, {"log_every_steps", 50}};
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
      "more, seed table about 5 hours more (1.5 at the step budget, 3 at 3 x the steps); ablation: its datasets about "
      "10 minutes, 20 runs of about 8 minutes";
  return c;
}

// The seed paper's sizes, for a GPU or a cluster.
Scale paperScale() {
  Scale c = baseScale();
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
  return c;
}

}  // namespace

Scale scaleFor(ExperimentScale s) {
  switch (s) {
    case ExperimentScale::Smoke:
      return smokeScale();
    case ExperimentScale::Small:
      return smallScale();
    case ExperimentScale::Paper:
      return paperScale();
  }
  return baseScale();
}

}  // namespace bv::experiments::detail

// Training end to end on a tiny generated dataset: overfitting one batch, exact resume, the loader's
// determinism, evaluation's baselines, and bad input.
#include "bv/model/training.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "bv/core/config.h"
#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/dataset/generator.h"
#include "bv/dataset/pipeline.h"
#include "bv/model/loader.h"
#include "bv/model/torch/checkpoint.h"
#include "bv/model/torch/networks.h"
#include "bv/sim/audio.h"

#include "../dataset/fast_config.h"
#include "../temp_dir.h"
#include "tiny_dataset.h"

namespace bv::model {
namespace {

using bv::testing::TempDir;

constexpr const char* kTinyModel = R"({
  "model": {"output_size": 32, "latent_dim": 64,
            "encoder_channels": [8, 8, 16, 16, 32, 32, 32, 64],
            "spectrogram_channels": [4, 8, 8, 16, 16, 32, 32, 32],
            "rrdb_low_res": 8, "rrdb_nf": 8, "rrdb_gc": 4, "rrdb_blocks": 1,
            "unet_width": 4, "unet_levels": 2, "direct_channels": [16, 16, 8, 8],
            "disc_ndf": 8, "disc_layers": 2},
  "batch_size": 4, "epochs": 3, "lr": 0.001, "log_every_steps": 1000, "val_pictures": 2
})";

// 24 samples of three small offices, one scene per split (8 samples each). Made once per process.
const std::string& tinyDataset() {
  static const std::string dir = [] {
    const std::string d =
        (std::filesystem::temp_directory_path() / ("bv_model_tiny_" + std::to_string(::getpid()))).string();
    std::filesystem::remove_all(d);
    testing::makeTinyOffices(d);
    static const std::string removeAtExit = d;
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(removeAtExit, ec);
    });
    return d;
  }();
  return dir;
}

TrainConfig tinyConfig(const std::string& extra = "{}") {
  nlohmann::json j = nlohmann::json::parse(kTinyModel);
  j.merge_patch(nlohmann::json::parse(extra));
  return TrainConfig::fromConfig(ConfigNode::parseString(j.dump(), "<test>"));
}

TEST(Training, TinyModelOverfitsOneTinyBatch) {
  TempDir tmp;
  TrainRequest r;
  r.dataDir = tinyDataset();
  r.outDir = tmp.file("run");
  // Two fixed samples, no augmentation, depth L1 only: the loss must fall far below its start.
  r.config = tinyConfig(R"({"batch_size": 2, "fraction": 0.25, "augment": false, "swap_ears": false,
                            "gray_weight": 0, "epochs": 150, "lr": 0.005, "patience": 0, "val_batches": 1,
                            "val_pictures": 0})");
  const TrainResult result = train(r);
  ASSERT_EQ(result.trainLosses.size(), 150u);
  const double first = result.trainLosses.front();
  double last = 0;
  for (std::size_t i = result.trainLosses.size() - 10; i < result.trainLosses.size(); ++i)
    last += result.trainLosses[i] / 10;
  EXPECT_GT(first, 0.03);  // normalised depth L1 of an untrained net (about 0.6 m of 12 m)
  EXPECT_LT(last, 0.03);   // below 0.36 m (measured: 0.10 at step 1, 0.021 at steps 141-150)
  std::printf("overfit: L1 %.4f at step 1, %.4f over steps 141-150\n", first, last);
  EXPECT_LT(last, 0.3 * first);
}

TEST(Training, ResumedRunMatchesTheUninterruptedOneBitForBit) {
  TempDir tmp;
  // The cosine schedule's length is set, so that the part run (first started with max_steps 3)
  // and the whole one follow one schedule.
  const std::string extra = R"({"gan": true, "epochs": 3, "patience": 0, "lr_decay_steps": 6})";
  TrainRequest whole;
  whole.dataDir = tinyDataset();
  whole.outDir = tmp.file("whole");
  whole.config = tinyConfig(extra);
  const TrainResult a = train(whole);
  ASSERT_EQ(a.trainLosses.size(), 6u);  // 8 training samples, batch 4, 3 epochs

  TrainRequest part = whole;
  part.outDir = tmp.file("part");
  part.config.maxSteps = 3;  // stops in the middle of epoch 2
  const TrainResult b1 = train(part);
  ASSERT_EQ(b1.trainLosses.size(), 3u);
  EXPECT_THROW(train(part), InputError);  // a second fresh start into the same folder is refused
  part.resume = true;
  part.config.maxSteps = 0;
  const TrainResult b2 = train(part);
  ASSERT_EQ(b2.trainLosses.size(), 3u);
  std::vector<double> joined = b1.trainLosses;
  joined.insert(joined.end(), b2.trainLosses.begin(), b2.trainLosses.end());
  for (std::size_t i = 0; i < joined.size(); ++i) EXPECT_EQ(joined[i], a.trainLosses[i]) << "step " << i + 1;
  // The per-epoch log agrees too, the resumed epoch's train means included (its sums were checkpointed).
  auto rows = [](const std::string& dir) {
    std::vector<nlohmann::json> out;
    std::istringstream in(readFile(dir + "/metrics.jsonl"));
    for (std::string line; std::getline(in, line);) out.push_back(nlohmann::json::parse(line));
    return out;
  };
  const auto ra = rows(whole.outDir), rb = rows(part.outDir);
  ASSERT_EQ(rb.size(), ra.size() + 1);  // the stop in epoch 2 logged that epoch's first half as well
  for (const char* key : {"loss_g", "l1_depth", "l1_gray", "loss_d", "val_l1", "val_rmse_m"}) {
    EXPECT_EQ(ra[0][key], rb[0][key]) << key;
    EXPECT_EQ(ra[1][key], rb[2][key]) << key;  // epoch 2: all of its steps, half before and half after the stop
    EXPECT_EQ(ra[2][key], rb[3][key]) << key;
  }
  // The checkpoints end equal too.
  const LoadedCheckpoint ca = readCheckpoint(whole.outDir + "/last.ckpt");
  const LoadedCheckpoint cb = readCheckpoint(part.outDir + "/last.ckpt");
  EXPECT_EQ(ca.meta.step, cb.meta.step);
  EXPECT_EQ(ca.meta.epoch, 3);
  // A resume with another learning rate is another run: refused.
  part.config.lr = 0.01;
  EXPECT_THROW(train(part), InputError);
}

TEST(Training, RunFolderHoldsLogsPicturesCheckpointsAndPythonWeights) {
  TempDir tmp;
  TrainRequest r;
  r.dataDir = tinyDataset();
  r.outDir = tmp.file("run");
  r.config = tinyConfig(R"({"epochs": 2})");
  train(r);
  for (const char* f : {"config.json", "model.json", "best.ckpt", "last.ckpt", "best.weights.pt", "metrics.csv",
                        "metrics.jsonl", "val_001.png", "val_002.png"})
    EXPECT_TRUE(fileExists(tmp.file(std::string("run/") + f))) << f;
  std::ifstream jsonl(tmp.file("run/metrics.jsonl"));
  std::string line;
  int rows = 0;
  while (std::getline(jsonl, line)) {
    const auto j = nlohmann::json::parse(line);
    EXPECT_TRUE(j.contains("val_l1") && j.contains("val_rmse_m") && j.contains("samples_per_s"));
    ++rows;
  }
  EXPECT_EQ(rows, 2);
  // The weights open in PyTorch: the reference network built from model.json loads them strictly.
  const std::string load = std::string("/usr/bin/python3 ") + BV_SOURCE_DIR + "/bench/reference_model.py load " +
                           tmp.file("run") + " > " + tmp.file("load.log") + " 2>&1";
  EXPECT_EQ(std::system(load.c_str()), 0) << readFile(tmp.file("load.log"));
  EXPECT_NE(readFile(tmp.file("load.log")).find("depth (1, 1, 32, 32)"), std::string::npos)
      << readFile(tmp.file("load.log"));
  // config.json is a valid training config that reproduces the run's settings.
  // The cosine's length is fixed at the start: 2 epochs of 2 batches.
  const TrainConfig back = TrainConfig::fromFile(tmp.file("run/config.json"));
  TrainConfig effective = r.config;
  effective.lrDecaySteps = 4;
  EXPECT_EQ(back.toJson(), effective.toJson());
}

TEST(TrainConfig, RecipesSetTheDefaultsAndKeysOverrideThem) {
  const TrainConfig paper = TrainConfig::fromConfig(ConfigNode::parseString(R"({"recipe": "paper"})", "<t>"));
  EXPECT_EQ(paper.recipe, "paper");
  EXPECT_EQ(paper.lr, 1e-4);
  EXPECT_EQ(paper.lrSchedule, LrSchedule::Constant);
  EXPECT_EQ(paper.pipeline.augmentation.startJitterFraction, 0.3);
  EXPECT_EQ(paper.pipeline.augmentation.noise, dataset::NoiseModel::FullScaleVariance);
  EXPECT_EQ(paper.pipeline.augmentation.maxNoiseVariance, 0.1);
  EXPECT_FALSE(paper.pipeline.augmentation.keepDirectSound);
  EXPECT_FALSE(paper.pipeline.encodingOptions.gccLinear);
  EXPECT_EQ(paper.pipeline.encodingOptions.compression, dataset::Compression::None);
  EXPECT_EQ(paper.model.input, dataset::AudioEncoding::GccPhat);
  const TrainConfig echoes = TrainConfig::defaults();
  EXPECT_EQ(echoes.recipe, "echoes");
  EXPECT_EQ(echoes.lr, 5e-4);
  EXPECT_EQ(echoes.lrSchedule, LrSchedule::Cosine);
  EXPECT_EQ(echoes.pipeline.augmentation.noise, dataset::NoiseModel::Snr);
  EXPECT_TRUE(echoes.pipeline.augmentation.keepDirectSound);
  EXPECT_TRUE(echoes.pipeline.encodingOptions.gccLinear);
  EXPECT_EQ(echoes.pipeline.encodingOptions.compression, dataset::Compression::MuLaw);
  EXPECT_EQ(echoes.model.input, dataset::AudioEncoding::Spectrogram);
  // A key overrides its recipe's value; the round trip through toJson keeps every key.
  const TrainConfig mixed = TrainConfig::fromConfig(ConfigNode::parseString(
      R"({"recipe": "paper", "lr_schedule": "cosine", "pipeline": {"noise": "snr", "snr_db": [10, 30], "gcc_linear": true}})",
      "<t>"));
  EXPECT_EQ(mixed.lrSchedule, LrSchedule::Cosine);
  EXPECT_EQ(mixed.pipeline.augmentation.minSnrDb, 10);
  EXPECT_EQ(mixed.pipeline.augmentation.startJitterFraction, 0.3);
  EXPECT_TRUE(mixed.pipeline.encodingOptions.gccLinear);
  EXPECT_EQ(TrainConfig::fromConfig(ConfigNode::parseString(mixed.toJson(), "<t>")).toJson(), mixed.toJson());
  auto message = [](const std::string& text) {
    try {
      (void)TrainConfig::fromConfig(ConfigNode::parseString(text, "t.json"));
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message(R"({"recipe": "fast"})").find("recipe"), std::string::npos) << message(R"({"recipe": "fast"})");
  EXPECT_NE(message(R"({"pipeline": {"snr_db": [40, 20]}})").find("pipeline.snr_db"), std::string::npos);
  EXPECT_NE(message(R"({"pipeline": {"compression": "log"}})").find("compression"), std::string::npos);
  EXPECT_NE(message(R"({"lr_schedule": "step"})").find("lr_schedule"), std::string::npos);
  EXPECT_NE(message(R"({"lr_min_fraction": 0})").find("lr_min_fraction"), std::string::npos);
}

TEST(TrainConfig, CosineScheduleRunsFromTheRateToItsFloor) {
  TrainConfig c = TrainConfig::defaults();
  c.lrDecaySteps = 100;
  EXPECT_DOUBLE_EQ(learningRateFactor(c, 0), 1.0);
  EXPECT_NEAR(learningRateFactor(c, 50), 0.02 + 0.98 * 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(learningRateFactor(c, 100), 0.02);
  EXPECT_DOUBLE_EQ(learningRateFactor(c, 1000), 0.02);
  for (int s = 1; s <= 100; ++s) EXPECT_LT(learningRateFactor(c, s), learningRateFactor(c, s - 1));
  c.lrSchedule = LrSchedule::Constant;
  EXPECT_EQ(learningRateFactor(c, 70), 1.0);
}

TEST(Training, GccAgainstTheDirectSoundPutsItAtTheLeadAndKeepsEchoes) {
  // The template is estimated from the training recordings and travels in the checkpoint; a
  // training window correlated with it peaks at lag preroll - lead, the direct sound's place.
  const auto reader = dataset::openDataset(tinyDataset(), dataset::Split::Train);
  const dataset::WindowConfig window;
  const std::vector<float> t =
      dataset::directSoundTemplate(*reader, window, dataset::kDirectSoundSamples, dataset::kDirectSoundLead);
  ASSERT_EQ(t.size(), static_cast<std::size_t>(dataset::kDirectSoundSamples));
  for (std::size_t i = 0; i < reader->size(); ++i) {
    const dataset::AudioWindow w = dataset::cutWindow(reader->read(i).audio, 3200, window, {}, 0, 0);
    const dataset::GccPhat gcc(3200, t, dataset::GccPhat::kDefaultRelativeEpsilon, true);
    // The window starts at the earlier ear's onset less the pre-roll; the later ear's direct
    // sound follows by its interaural delay (at most about 30 samples).
    const int expected = window.prerollSamples - dataset::kDirectSoundLead;
    long first = 1 << 30;
    for (const auto* ear : {&w.left, &w.right}) {
      const std::vector<float> g = gcc.compute(*ear);
      const long peak = std::max_element(g.begin(), g.end()) - g.begin();
      EXPECT_GE(peak, expected - 2) << i;
      EXPECT_LE(peak, expected + 40) << i;
      first = std::min(first, peak);
    }
    EXPECT_NEAR(static_cast<double>(first), expected, 2.0) << i;
  }
  TempDir tmp;
  TrainRequest r;
  r.dataDir = tinyDataset();
  r.outDir = tmp.file("run");
  r.config =
      tinyConfig(R"({"epochs": 1, "max_steps": 1, "input": "gcc", "pipeline": {"gcc_reference": "direct_sound"}})");
  train(r);
  const LoadedCheckpoint c = readCheckpoint(tmp.file("run/best.ckpt"));
  ASSERT_EQ(c.tensors.chirp.numel(), dataset::kDirectSoundSamples);
  for (int i = 0; i < dataset::kDirectSoundSamples; ++i) ASSERT_EQ(c.tensors.chirp.data_ptr<float>()[i], t[i]) << i;
}

TEST(Training, DepthPriorIsTheTrainingMeanImageAndStartsTheNetworkThere) {
  TempDir tmp;
  TrainRequest r;
  r.dataDir = tinyDataset();
  r.outDir = tmp.file("run");
  r.config = tinyConfig(R"({"epochs": 1, "max_steps": 1, "lr": 1e-9, "input": "gcc", "model": {"depth_prior": true}})");
  train(r);
  const LoadedCheckpoint c = readCheckpoint(tmp.file("run/best.ckpt"));
  ASSERT_TRUE(c.meta.spec.depthPrior);
  SoundToVision net = buildSoundToVision(c.meta.spec);
  loadWeights(c, *net, nullptr);
  ASSERT_TRUE(net->depthPrior.defined());
  EXPECT_TRUE(torch::equal(net->depthPrior.view({32, 32}), c.tensors.baselineMean.view({32, 32})));
  // With the generator's output subtracted, the network's depth is the prior exactly.
  net->eval();
  torch::NoGradGuard noGrad;
  const torch::Tensor audio = torch::randn({2, c.meta.spec.inputShape[0], c.meta.spec.inputShape[1]});
  const Images withPrior = net->forward(audio);
  const Images bare = net->generator->forward(net->encoder->forward(audio));
  EXPECT_TRUE(torch::allclose(withPrior.depth - bare.depth, net->depthPrior.expand_as(bare.depth), 0, 1e-6));
}

TEST(Training, ValidatesEveryNStepsAndAfterTheLast) {
  TempDir tmp;
  TrainRequest r;
  r.dataDir = tinyDataset();
  r.outDir = tmp.file("run");
  // 8 training samples, batch 4: 2 steps an epoch, 3 epochs; validation at steps 2 and 4, and
  // after the last step (5, the max_steps cut).
  r.config = tinyConfig(R"({"epochs": 3, "max_steps": 5, "val_every_steps": 2, "patience": 0})");
  const TrainResult result = train(r);
  EXPECT_EQ(result.steps, 5);
  std::vector<std::int64_t> steps;
  std::istringstream in(readFile(tmp.file("run/metrics.jsonl")));
  for (std::string line; std::getline(in, line);)
    steps.push_back(nlohmann::json::parse(line).at("step").get<std::int64_t>());
  EXPECT_EQ(steps, (std::vector<std::int64_t>{2, 4, 5}));
  for (const char* f : {"val_step0000002.png", "val_step0000004.png", "val_step0000005.png"})
    EXPECT_TRUE(fileExists(tmp.file(std::string("run/") + f))) << f;
  EXPECT_TRUE(result.bestEpoch == 2 || result.bestEpoch == 4 || result.bestEpoch == 5) << result.bestEpoch;
  // The schedule's length was fixed at the start (max_steps 5) and is in config.json.
  EXPECT_EQ(TrainConfig::fromFile(tmp.file("run/config.json")).lrDecaySteps, 5);
}

TEST(Training, EvaluateWritesTablesWithBaselines) {
  TempDir tmp;
  TrainRequest r;
  r.dataDir = tinyDataset();
  r.outDir = tmp.file("run");
  r.config = tinyConfig(R"({"epochs": 1})");
  train(r);
  EvaluateRequest e;
  e.checkpoints = {tmp.file("run/best.ckpt")};
  e.dataDir = tinyDataset();
  e.outDir = tmp.file("eval");
  const std::string md = evaluate(e);
  EXPECT_NE(md.find("baseline: mean depth image"), std::string::npos);
  EXPECT_NE(md.find("baseline: per-row mean depth"), std::string::npos);
  const auto j = nlohmann::json::parse(readFile(tmp.file("eval/eval.json")));
  ASSERT_EQ(j["rows"].size(), 3u);
  EXPECT_EQ(j["rows"][0]["images"].get<int>(), 8);
  // Metres and normalised agree through max_depth (12 m) where they scale linearly.
  EXPECT_NEAR(j["rows"][1]["metres"]["rmse"].get<double>(), 12 * j["rows"][1]["normalised"]["rmse"].get<double>(),
              1e-4);
  EXPECT_NEAR(j["rows"][1]["metres"]["abs_rel"].get<double>(), j["rows"][1]["normalised"]["abs_rel"].get<double>(),
              1e-6);
  EXPECT_TRUE(fileExists(tmp.file("eval/eval.csv")) && fileExists(tmp.file("eval/eval.md")));
}

TEST(Loader, SameBatchesForAnyWorkerCountAndKeyedSwap) {
  const auto reader = dataset::openDataset(tinyDataset(), dataset::Split::Train);
  dataset::PipelineConfig pc;
  pc.encoding = dataset::AudioEncoding::Waveform;
  pc.augmentation.enabled = true;
  const dataset::SamplePipeline pipeline(*reader, pc, {});
  std::vector<std::size_t> all(reader->size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = i;
  auto collect = [&](int workers, bool swap) {
    LoaderConfig c;
    c.batchSize = 3;
    c.workers = workers;
    c.prefetch = 2;
    c.swapEars = swap;
    c.seed = 9;
    BatchLoader loader(pipeline, all, c);
    std::vector<Batch> out;
    loader.startEpoch(4);
    while (auto b = loader.next()) out.push_back(std::move(*b));
    return out;
  };
  const auto one = collect(1, true), three = collect(3, true), plain = collect(2, false);
  ASSERT_EQ(one.size(), 2u);  // 8 samples, batch 3, the last partial batch dropped
  bool anySwapped = false;
  for (std::size_t b = 0; b < one.size(); ++b) {
    EXPECT_EQ(one[b].samples, three[b].samples);
    EXPECT_EQ(one[b].audio, three[b].audio);
    EXPECT_EQ(one[b].depth, three[b].depth);
    anySwapped |= one[b].audio != plain[b].audio;
    // A swapped sample is the plain one with the ears exchanged and the images mirrored.
    const std::size_t a = one[b].audio.size() / one[b].size, p = static_cast<std::size_t>(one[b].height) * one[b].width;
    for (int i = 0; i < one[b].size; ++i) {
      std::vector<float> audio(plain[b].audio.begin() + i * a, plain[b].audio.begin() + (i + 1) * a);
      std::vector<float> depth(plain[b].depth.begin() + i * p, plain[b].depth.begin() + (i + 1) * p);
      if (!std::equal(audio.begin(), audio.end(), one[b].audio.begin() + i * a)) {
        swapEarChannels(audio.data(), audio.size());
        mirrorRows(depth.data(), one[b].height, one[b].width);
        EXPECT_TRUE(std::equal(audio.begin(), audio.end(), one[b].audio.begin() + i * a));
        EXPECT_TRUE(std::equal(depth.begin(), depth.end(), one[b].depth.begin() + i * p));
      }
    }
  }
  EXPECT_TRUE(anySwapped);
  // Two ranks of batch 2 split each global batch of 4 between them.
  LoaderConfig c;
  c.batchSize = 2;
  c.worldSize = 2;
  c.seed = 1;
  c.rank = 0;
  BatchLoader r0(pipeline, all, c);
  c.rank = 1;
  BatchLoader r1(pipeline, all, c);
  const auto order = r0.epochOrder(0);
  r0.startEpoch(0);
  r1.startEpoch(0);
  const Batch b0 = *r0.next(), b1 = *r1.next();
  EXPECT_EQ(b0.samples, (std::vector<std::size_t>{order[0], order[1]}));
  EXPECT_EQ(b1.samples, (std::vector<std::size_t>{order[2], order[3]}));
}

TEST(Training, FinetuneTakesTheCheckpointsNetworkAndDepthScale) {
  TempDir tmp;
  TrainRequest r;
  r.dataDir = tinyDataset();
  r.outDir = tmp.file("wave");
  r.config = tinyConfig(R"({"epochs": 1, "input": "waveform", "arch": "direct", "val_pictures": 0})");
  train(r);
  // A finetune with the default config (spectrogram, rrdb) takes the checkpoint's waveform + direct network.
  TrainRequest f;
  f.dataDir = tinyDataset();
  f.outDir = tmp.file("ft");
  f.fromCheckpoint = tmp.file("wave/best.ckpt");
  f.config = TrainConfig::fromConfig(
      ConfigNode::parseString(R"({"epochs": 1, "batch_size": 4, "val_pictures": 0})", "<test>"));
  train(f);
  const LoadedCheckpoint c = readCheckpoint(tmp.file("ft/last.ckpt"));
  EXPECT_EQ(c.meta.spec.input, dataset::AudioEncoding::Waveform);
  EXPECT_EQ(c.meta.spec.arch, Arch::Direct);
  EXPECT_EQ(c.meta.maxDepthM, readCheckpoint(tmp.file("wave/best.ckpt")).meta.maxDepthM);
  // A config that names another architecture for the finetune is refused, naming the key.
  f.outDir = tmp.file("ft2");
  f.config = tinyConfig(R"({"epochs": 1, "arch": "rrdb"})");
  try {
    train(f);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("arch"), std::string::npos) << e.what();
  }
}

TEST(TrainingBadInput, WindowShorterThanTheChirpIsAConfigError) {
  TempDir tmp;
  TrainRequest r;
  r.dataDir = tinyDataset();
  r.outDir = tmp.file("run");
  // GCC-PHAT needs the chirp inside the window; the spectrogram needs more than n_fft / 2 samples.
  for (const char* input : {"gcc", "spectrogram"}) {
    r.outDir = tmp.file(std::string("run_") + input);
    r.config = tinyConfig(std::string(R"({"pipeline": {"window_samples": 10}, "input": ")") + input + "\"}");
    try {
      train(r);
      FAIL() << input << ": expected a ConfigError";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("pipeline.window_samples"), std::string::npos) << e.what();
    }
  }
}

TEST(TrainingBadInput, NonFiniteRecordingNamesItsFile) {
  TempDir tmp;
  std::filesystem::copy(tinyDataset(), tmp.file("ds"), std::filesystem::copy_options::recursive);
  const auto reader = dataset::openDataset(tmp.file("ds"), dataset::Split::Train);
  const std::string wav = reader->info(3).audioPath;
  sim::AudioBuffer a = sim::readWav(wav);
  a.channels[1][1000] = std::numeric_limits<float>::quiet_NaN();
  sim::writeWav(wav, a);
  TrainRequest r;
  r.dataDir = tmp.file("ds");
  r.outDir = tmp.file("run");
  r.config = tinyConfig(R"({"epochs": 1, "augment": false})");
  try {
    train(r);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(wav), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("non-finite"), std::string::npos) << e.what();
  }
}

TEST(TrainingBadInput, NoTrainingSamplesIsOneClearError) {
  TempDir tmp;
  // A generated dataset whose train.csv files keep only their header.
  dataset::GeneratorOptions o;
  o.scenes = {"preset:office?seed=1", "preset:office?seed=2", "preset:office?seed=3"};
  o.samples = 3;
  o.splits = {0.34, 0.33, 0.33};
  o.configText = bv::testing::kFastConfig;
  dataset::generateShard(o, tmp.file("ds"), {});
  dataset::mergeDataset(tmp.file("ds"));
  for (const auto& entry : std::filesystem::directory_iterator(tmp.file("ds"))) {
    const std::string csv = entry.path().string() + "/train.csv";
    if (!entry.is_directory() || !fileExists(csv)) continue;
    const std::string text = readFile(csv);
    writeFileAtomic(csv, text.substr(0, text.find('\n') + 1));
  }
  TrainRequest r;
  r.dataDir = tmp.file("ds");
  r.outDir = tmp.file("run");
  r.config = tinyConfig();
  try {
    train(r);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("training split has 0 sample"), std::string::npos) << e.what();
  }
}

TEST(TrainingBadInput, CheckpointOfAnotherEncodingCorruptOrTruncatedAndWrongRate) {
  TempDir tmp;
  TrainRequest r;
  r.dataDir = tinyDataset();
  r.outDir = tmp.file("run");
  r.config = tinyConfig(R"({"epochs": 1, "val_pictures": 0, "input": "gcc"})");
  train(r);
  const std::string ckpt = tmp.file("run/best.ckpt");

  // Finetuning a GCC checkpoint on waveforms.
  TrainRequest f = r;
  f.outDir = tmp.file("ft");
  f.fromCheckpoint = ckpt;
  f.config.model.input = dataset::AudioEncoding::Waveform;
  f.config.inputSet = true;  // as "input" in the config or --input would
  try {
    train(f);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("trained on gcc input"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(ckpt), std::string::npos) << e.what();
  }

  // Damaged files: truncated, one flipped byte, not a checkpoint at all.
  const std::string bytes = readFile(ckpt);
  const std::vector<std::pair<std::string, std::string>> damaged = {
      {"truncated.ckpt", bytes.substr(0, bytes.size() / 2)},
      {"flipped.ckpt",
       [&] {
         std::string b = bytes;
         b[b.size() / 2] ^= 0x20;
         return b;
       }()},
      {"empty.ckpt", ""},
      {"text.ckpt", "hello, I am not a checkpoint\n"}};
  for (const auto& [name, content] : damaged) {
    writeFileAtomic(tmp.file(name), content);
    try {
      readCheckpoint(tmp.file(name));
      FAIL() << name << ": expected an InputError";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(tmp.file(name)), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("checkpoint"), std::string::npos) << e.what();
    }
  }

  // predict on a wav at 48 kHz.
  sim::AudioBuffer wav;
  wav.sampleRate = 48000;
  wav.channels.assign(2, std::vector<float>(6000, 0.01f));
  sim::writeWav(tmp.file("48k.wav"), wav);
  PredictRequest p{ckpt, tmp.file("48k.wav"), tmp.file("out/depth.png")};
  EXPECT_THROW(predict(p), InputError);
  // ... and at the right rate it writes the three files.
  wav.sampleRate = 44100;
  sim::writeWav(tmp.file("ok.wav"), wav);
  p.audioPath = tmp.file("ok.wav");
  EXPECT_FALSE(predict(p).haveTruth);
  for (const char* out : {"out/depth.png", "out/depth.exr", "out/depth_gray.png"})
    EXPECT_TRUE(fileExists(tmp.file(out))) << out;
  // With the true depth: its own prediction (an EXR in metres) scores L1 0, and the truth picture
  // is written; a depth of another kind is refused, naming it.
  p.depthPath = tmp.file("out/depth.exr");
  p.outPath = tmp.file("out2/depth.png");
  const PredictResult same = predict(p);
  ASSERT_TRUE(same.haveTruth);
  EXPECT_LT(same.metres.l1, 1e-4);
  EXPECT_TRUE(fileExists(tmp.file("out2/depth_truth.png")));
  writeFileAtomic(tmp.file("depth.txt"), "1 2 3\n");
  p.depthPath = tmp.file("depth.txt");
  try {
    predict(p);
    FAIL() << "a text depth was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("depth.txt"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace bv::model

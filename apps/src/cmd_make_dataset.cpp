// batvision make-dataset --scenes S... --samples N --out DIR [--seed S] [--shard K/N] [--threads T]
//                        [--format synthetic|bv2] [--config sim.json] [--splits 0.8,0.1,0.1]
// batvision merge-dataset DIR
#include <cstdio>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/dataset/generator.h"

#include "commands.h"

namespace bv::app {
namespace {

dataset::SplitRatios parseSplits(const std::string& text) {
  std::vector<double> v;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) {
    try {
      std::size_t used = 0;
      v.push_back(std::stod(item, &used));
      if (used != item.size()) v.clear(), v.resize(9);
    } catch (const std::exception&) {
      v.resize(9);
    }
  }
  if (v.size() != 3)
    throw InputError("bad split ratios '" + text + "'", {"", "--splits", "train,val,test e.g. 0.8,0.1,0.1"});
  return {v[0], v[1], v[2]};
}

}  // namespace

Command addMakeDatasetCommand(CLI::App& app) {
  struct Options {
    std::vector<std::string> scenes = {"preset:office?seed=1", "preset:office?seed=2", "preset:office?seed=3"};
    std::uint64_t samples = 30, seed = 1;
    std::string out, shard, format = "synthetic", config, splits = "0.8,0.1,0.1";
    int threads = 0;
    double maxDepthM = 12.0;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cli = app.add_subcommand("make-dataset", "Generate a synthetic dataset in the BatVision V2 layout");
  cli->add_option("--scenes", o->scenes, "scene specs (as for simulate); whole scenes go to train/val/test")
      ->capture_default_str();
  cli->add_option("--samples", o->samples, "number of samples in the whole dataset")
      ->capture_default_str()
      ->check(nonNegativeInteger());
  cli->add_option("--out", o->out, "output folder")->required();
  cli->add_option("--seed", o->seed, "seed of every random choice")->capture_default_str()->check(nonNegativeInteger());
  cli->add_option("--shard", o->shard, "K/N: make only samples i with i mod N == K (then run merge-dataset)");
  cli->add_option("--threads", o->threads, "worker threads (0: all); the output does not depend on it")
      ->check(nonNegativeInteger());
  cli->add_option("--format", o->format, "synthetic (float wav, EXR, PNG) or bv2 (int32 wav, uint16 mm npy, JPEG)")
      ->capture_default_str();
  cli->add_option("--config", o->config, kConfigHelp);
  cli->add_option("--splits", o->splits, "train,val,test shares of the scenes")->capture_default_str();
  cli->add_option("--max-depth", o->maxDepthM, "max depth recorded for readers and training, metres")
      ->capture_default_str();
  Run run = [o]() {
    dataset::GeneratorOptions g;
    g.scenes = o->scenes;
    g.samples = o->samples;
    g.seed = o->seed;
    g.format = dataset::parseDatasetFormat(o->format, "--format");
    if (g.format == dataset::DatasetFormat::BatVisionV1)
      throw InputError("cannot generate this format", {"", "--format", "synthetic or bv2"});
    g.splits = parseSplits(o->splits);
    g.maxDepthM = o->maxDepthM;
    g.threads = o->threads;
    const ConfigText config = resolveConfig(o->config);
    g.configText = config.text;
    g.configSource = config.source;
    const dataset::Shard shard = o->shard.empty() ? dataset::Shard{} : dataset::parseShard(o->shard);
    const dataset::GeneratorTimings t = dataset::generateShard(g, o->out, shard);
    const double work = t.propagationSeconds + t.synthesisSeconds + t.recordingSeconds + t.cameraSeconds + t.ioSeconds;
    auto share = [&](double s) { return work > 0 ? 100.0 * s / work : 0.0; };
    std::printf(
        "made %llu samples, kept %llu (%llu redone) in %.1f s (%.2f samples/s); per-sample work: propagation %.0f %%, "
        "binaural %.0f %%, recording %.0f %%, camera %.0f %%, I/O %.0f %%; scene setup %.2f s\n",
        static_cast<unsigned long long>(t.generated), static_cast<unsigned long long>(t.kept),
        static_cast<unsigned long long>(t.redone), t.wallSeconds, t.wallSeconds > 0 ? t.generated / t.wallSeconds : 0.0,
        share(t.propagationSeconds), share(t.synthesisSeconds), share(t.recordingSeconds), share(t.cameraSeconds),
        share(t.ioSeconds), t.sceneSeconds);
    if (shard.count == 1) {
      dataset::mergeDataset(o->out);
      std::printf("wrote %s/dataset.json and the split CSVs\n", o->out.c_str());
    } else {
      std::printf("shard %u/%u done; run 'batvision merge-dataset %s' once every shard is\n", shard.index, shard.count,
                  o->out.c_str());
    }
    return 0;
  };
  return {cli, run};
}

Command addMergeDatasetCommand(CLI::App& app) {
  auto dir = std::make_shared<std::string>();
  CLI::App* cli = app.add_subcommand(
      "merge-dataset", "Join the shards of a dataset: verify every sample, write the CSVs and dataset.json");
  cli->add_option("dir", *dir, "the dataset folder given to make-dataset --out")->required();
  Run run = [dir]() {
    dataset::mergeDataset(*dir);
    std::printf("wrote %s/dataset.json and the split CSVs\n", dir->c_str());
    return 0;
  };
  return {cli, run};
}

}  // namespace bv::app

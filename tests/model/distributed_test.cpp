// Data-parallel training: two `batvision pretrain` processes on loopback with c10d Gloo against one
// process stepping on the union of their batches.
#include <gtest/gtest.h>
#include <torch/torch.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "bv/core/fs.h"
#include "bv/dataset/generator.h"
#include "bv/model/torch/checkpoint.h"
#include "bv/model/torch/networks.h"

#include "../dataset/fast_config.h"
#include "../temp_dir.h"

namespace bv::model {
namespace {

using bv::testing::TempDir;

std::vector<torch::Tensor> weights(const std::string& checkpoint, bool withDisc) {
  const LoadedCheckpoint c = readCheckpoint(checkpoint);
  SoundToVision net = buildSoundToVision(c.meta.spec);
  PatchDiscriminator disc = buildDiscriminator(c.meta.spec);
  loadWeights(c, *net, withDisc ? disc.get() : nullptr);
  std::vector<torch::Tensor> out = net->parameters();
  if (withDisc)
    for (const auto& p : disc->parameters()) out.push_back(p);
  return out;
}

double maxDifference(const std::vector<torch::Tensor>& a, const std::vector<torch::Tensor>& b) {
  EXPECT_EQ(a.size(), b.size());
  double worst = 0;
  for (std::size_t i = 0; i < a.size() && i < b.size(); ++i)
    worst = std::max(worst, (a[i] - b[i]).abs().max().item<double>());
  return worst;
}

TEST(DataParallel, TwoGlooRanksEqualOneProcessOnTheUnionOfTheirBatches) {
  TempDir tmp;
  dataset::GeneratorOptions o;
  o.scenes = {"preset:office?seed=1", "preset:office?seed=2"};
  o.samples = 16;
  o.splits = {0.5, 0.5, 0.0};
  o.configText = bv::testing::kFastConfig;
  dataset::generateShard(o, tmp.file("ds"), {});
  dataset::mergeDataset(tmp.file("ds"));
  // One step of the GAN with a frozen encoder (no BatchNorm in training mode: per-rank batch
  // statistics would otherwise differ from the union's, as in DistributedDataParallel).
  auto config = [&](int batch) {
    const std::string path = tmp.file("train_" + std::to_string(batch) + ".json");
    std::ofstream(path) << R"({"model": {"output_size": 32, "encoder_channels": [8, 8, 16, 16, 32, 32, 32, 64],
      "rrdb_low_res": 8, "rrdb_nf": 8, "rrdb_gc": 4, "rrdb_blocks": 1, "disc_ndf": 8, "disc_layers": 2},
      "gan": true, "freeze_encoder": true, "max_steps": 1, "lr": 0.01, "lr_d": 0.01, "val_pictures": 0,
      "batch_size": )" << batch
                        << "}";
    return path;
  };
  const std::string exe = BV_BATVISION_EXE;
  const std::string data = tmp.file("ds");
  // A port another process holds fails the rendezvous: then try another one.
  int status = -1;
  for (int attempt = 0; attempt < 3 && status != 0; ++attempt) {
    const int port = 20000 + static_cast<int>((::getpid() + 7919 * attempt) % 20000);
    std::filesystem::remove_all(tmp.file("dist"));
    const std::string two =
        "cd " + tmp.path() +
        " && (for r in 0 1; do RANK=$r WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=" + std::to_string(port) + " '" +
        exe + "' -q pretrain --data " + data + " --config " + config(2) +
        " --out dist > rank$r.log 2>&1 & done; wait %1 && wait %2)";
    status = std::system(two.c_str());
  }
  ASSERT_EQ(status, 0) << readFile(tmp.file("rank0.log")) << readFile(tmp.file("rank1.log"));
  const std::string one =
      "'" + exe + "' -q pretrain --data " + data + " --config " + config(4) + " --out " + tmp.file("single");
  ASSERT_EQ(std::system(one.c_str()), 0);
  const std::string half =
      "'" + exe + "' -q pretrain --data " + data + " --config " + config(2) + " --out " + tmp.file("half");
  ASSERT_EQ(std::system(half.c_str()), 0);

  // Rank 1 wrote nothing; rank 0 checked at the end that both ranks hold the same parameters
  // (the run fails otherwise) and wrote the run.
  EXPECT_FALSE(std::filesystem::exists(tmp.file("dist/rank1")));
  const auto dist = weights(tmp.file("dist/last.ckpt"), true);
  const auto single = weights(tmp.file("single/last.ckpt"), true);
  const auto halfOnly = weights(tmp.file("half/last.ckpt"), true);
  const double d = maxDifference(dist, single);
  EXPECT_LT(d, 2e-6) << "two ranks vs one process on the union";
  std::printf("data-parallel: max |two ranks - one process on the union| = %.3g; vs rank 0's half alone %.3g\n", d,
              maxDifference(dist, halfOnly));
  // The comparison can fail: rank 0's half alone gives other parameters.
  EXPECT_GT(maxDifference(dist, halfOnly), 100 * std::max(d, 1e-7));
}

}  // namespace
}  // namespace bv::model

// The network's speed: one GAN training iteration (D then G, trainingStep: what the trainer runs)
// of the full-size GCC-PHAT + RRDB + SN-PatchGAN model, and inference per sample, on CPU; and, with
// a dataset, the loader's batch rate against the step's consumption.
//   bv_bench_model [--threads T] [--reps N] [--batches 16,4] [--spec-out spec.json] [--data DIR]
// Prints one JSON object per line ({"what": ..., "seconds": ...}); bench/bench_model.sh runs it
// interleaved with the PyTorch reference (bench/reference_model.py bench) and prints the ratios.
#include <torch/torch.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "bv/dataset/pipeline.h"
#include "bv/dataset/reader.h"
#include "bv/model/loader.h"
#include "bv/model/torch/networks.h"
#include "bv/model/torch/step.h"

namespace {

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::vector<int> parseList(const std::string& text) {
  std::vector<int> out;
  std::size_t start = 0;
  while (start < text.size()) {
    const std::size_t comma = text.find(',', start);
    out.push_back(std::stoi(text.substr(start, comma - start)));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  int threads = 2, reps = 3;
  std::vector<int> batches{16, 4};
  std::string specOut, data;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--threads")
      threads = std::stoi(v);
    else if (a == "--reps")
      reps = std::stoi(v);
    else if (a == "--batches")
      batches = parseList(v);
    else if (a == "--spec-out")
      specOut = v;
    else if (a == "--data")
      data = v;
    else {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      return 2;
    }
  }
  torch::set_num_threads(threads);
  torch::manual_seed(0);
  bv::model::ModelSpec spec;  // the paper's full size: GCC-PHAT, RRDB, SN-PatchGAN, 128 x 128
  spec.inputShape = {2, 3200};
  spec.validate("bench");
  if (!specOut.empty()) std::ofstream(specOut) << spec.toJson();
  bv::model::SoundToVision net = bv::model::buildSoundToVision(spec);
  bv::model::PatchDiscriminator disc = bv::model::buildDiscriminator(spec);
  torch::optim::Adam optG(net->parameters(), torch::optim::AdamOptions(1e-4).betas({0.5, 0.999}));
  torch::optim::Adam optD(disc->parameters(), torch::optim::AdamOptions(1e-4).betas({0.5, 0.999}));
  const std::vector<torch::Tensor> gParams = net->parameters();
  std::printf(
      "{\"what\": \"params\", \"encoder\": %lld, \"generator\": %lld, \"discriminator\": %lld, \"threads\": %d}\n",
      static_cast<long long>(bv::model::parameterCount(*net->encoder)),
      static_cast<long long>(bv::model::parameterCount(*net->generator)),
      static_cast<long long>(bv::model::parameterCount(*disc)), threads);
  double stepSeconds16 = 0;
  for (int b : batches) {
    const torch::Tensor audio = torch::randn({b, 2, 3200});
    const torch::Tensor depth = torch::rand({b, 1, 128, 128});
    const torch::Tensor mask = (torch::rand({b, 1, 128, 128}) < 0.78).to(torch::kFloat32);
    const torch::Tensor gray = torch::rand({b, 1, 128, 128});
    net->train();
    disc->train();
    bv::model::trainingStep(*net, disc.get(), optG, &optD, gParams, audio, depth, mask, gray, {});  // warm-up
    double best = 1e30, sum = 0;
    for (int r = 0; r < reps; ++r) {
      const double t0 = now();
      bv::model::trainingStep(*net, disc.get(), optG, &optD, gParams, audio, depth, mask, gray, {});
      const double t = now() - t0;
      best = std::min(best, t);
      sum += t;
    }
    if (b == 16) stepSeconds16 = best;
    std::printf("{\"what\": \"train_step\", \"batch\": %d, \"seconds\": %.6f, \"mean_seconds\": %.6f}\n", b, best,
                sum / reps);
    std::fflush(stdout);
  }
  if (std::getenv("BV_BENCH_BREAKDOWN")) {  // where the batch-16 step's time goes
    const int b = 16;
    const torch::Tensor audio = torch::randn({b, 2, 3200});
    const torch::Tensor depth = torch::rand({b, 1, 128, 128});
    net->train();
    disc->train();
    for (int r = 0; r < 3; ++r) {
      double t0 = now();
      bv::model::Images fake = net->forward(audio);
      const double fwd = now() - t0;
      t0 = now();
      torch::Tensor l = (fake.depth - depth).abs().mean() + fake.grayscale.abs().mean();
      l.backward();
      const double bwd = now() - t0;
      t0 = now();
      optG.step();
      const double opt = now() - t0;
      t0 = now();
      torch::Tensor d = disc->forward(depth).pow(2).mean();
      d.backward();
      const double dis = now() - t0;
      std::printf(
          "{\"what\": \"breakdown\", \"forward_g\": %.3f, \"backward_g\": %.3f, \"adam_g\": %.3f, \"disc_fwd_bwd\": "
          "%.3f}\n",
          fwd, bwd, opt, dis);
    }
  }
  {
    torch::NoGradGuard noGrad;
    net->eval();
    const torch::Tensor audio = torch::randn({1, 2, 3200});
    net->forward(audio);
    double best = 1e30;
    for (int r = 0; r < 3 * reps; ++r) {
      const double t0 = now();
      net->forward(audio);
      best = std::min(best, now() - t0);
    }
    std::printf("{\"what\": \"inference_per_sample\", \"batch\": 1, \"seconds\": %.6f}\n", best);
  }
  if (!data.empty()) {
    // The loader making batches of 16 with 2 workers, as the trainer does, against the step.
    const auto reader = bv::dataset::openDataset(data, bv::dataset::Split::Train);
    bv::dataset::PipelineConfig pc;
    pc.encoding = bv::dataset::AudioEncoding::GccPhat;
    pc.augmentation.enabled = true;
    const std::vector<float> chirp = bv::dataset::datasetChirp(data, reader->sampleRate());
    const bv::dataset::SamplePipeline pipeline(*reader, pc, chirp);
    std::vector<std::size_t> all(reader->size());
    for (std::size_t i = 0; i < all.size(); ++i) all[i] = i;
    bv::model::LoaderConfig lc;
    lc.batchSize = 16;
    lc.workers = 2;
    bv::model::BatchLoader loader(pipeline, all, lc);
    const double t0 = now();
    loader.startEpoch(0);
    int made = 0;
    while (auto b = loader.next()) ++made;
    const double perBatch = (now() - t0) / std::max(made, 1);
    std::printf(
        "{\"what\": \"loader_batch\", \"batch\": 16, \"workers\": 2, \"seconds\": %.6f, \"batches\": %d, "
        "\"step_over_batch\": %.2f}\n",
        perBatch, made, stepSeconds16 > 0 ? stepSeconds16 / perBatch : 0.0);
  }
  return 0;
}

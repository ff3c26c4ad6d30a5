// Reader throughput: samples/s of reading a BatVision-V2-layout sample (20 000-frame stereo wav,
// 720x1280 depth, 1280x720 camera image) and turning it into a network item with the GCC-PHAT
// encoding (window cut, 2 x GCC-PHAT, masked depth resize, grayscale). Baselines in the same run:
// the bare file reads (bytes from the page cache) and the encoding alone.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <memory>

#include "bv/core/fs.h"
#include "bv/core/rng.h"
#include "bv/dataset/encoding.h"
#include "bv/dataset/pipeline.h"
#include "bv/dataset/reader.h"
#include "bv/dataset/writer.h"

namespace {

using namespace bv::dataset;

constexpr int kSamples = 4;

std::vector<float> benchChirp() {
  // 3 ms linear sweep 20 Hz - 20 kHz at 44.1 kHz (docs/design.md's default source).
  std::vector<float> s(133);
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double t = i / 44100.0, T = 0.003;
    s[i] = static_cast<float>(std::sin(2 * M_PI * (20 * t + (20000 - 20) * t * t / (2 * T))));
  }
  return s;
}

// A dataset written once per process under the temporary directory, removed at exit.
struct Fixture {
  std::string root;
  std::unique_ptr<DatasetReader> bv2, synthetic;
  std::vector<float> chirp = benchChirp();

  Fixture() {
    root = (std::filesystem::temp_directory_path() / ("bv_bench_dataset_" + std::to_string(::getpid()))).string();
    bv::Rng rng(1);
    for (DatasetFormat format : {DatasetFormat::BatVisionV2, DatasetFormat::Synthetic}) {
      const std::string base = root + "/" + datasetFormatName(format);
      std::vector<std::vector<std::string>> rows;
      for (int s = 0; s < kSamples; ++s) {
        SampleFiles f;
        f.audio.channels.assign(2, std::vector<float>(20000));
        for (auto& ch : f.audio.channels)
          for (std::size_t i = 0; i < ch.size(); ++i)
            ch[i] = i < 286 ? 0.0f : static_cast<float>(0.3 * std::exp(-(i - 286.0) / 600) * rng.uniform(-1, 1));
        std::vector<float> m(1280 * 720);
        for (std::size_t i = 0; i < m.size(); ++i)
          m[i] = rng.uniform() < 0.217 ? 0.0f : static_cast<float>(0.5 + 3 * rng.uniform());
        f.depth = depthFromRaw(1280, 720, m, 1.0);
        f.camera.width = 1280;
        f.camera.height = 720;
        f.camera.channels = 3;
        f.camera.pixels.resize(1280 * 720 * 3);
        for (std::size_t i = 0; i < f.camera.pixels.size(); ++i)
          f.camera.pixels[i] = static_cast<std::uint8_t>((i / 3 % 1280) / 5 + (i / 3840) / 3 + rng.below(16));
        rows.push_back(writeLocationSample(format, base + "/loc", "s" + std::to_string(s), f));
      }
      writeLocationCsv(base + "/loc", Split::Train, {}, rows);
    }
    bv2 = openDataset(root + "/bv2", Split::Train);
    ReaderConfig config;
    config.maxDepthM = 12;
    synthetic = openDataset(root + "/synthetic", Split::Train, config);
  }
  ~Fixture() {
    std::error_code ec;
    std::filesystem::remove_all(root, ec);
  }
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

void BM_BareFileReads(benchmark::State& state) {
  const DatasetReader& r = *fixture().bv2;
  std::size_t i = 0;
  for (auto _ : state) {
    const SampleInfo& info = r.info(i++ % r.size());
    benchmark::DoNotOptimize(bv::readFile(info.audioPath).size() + bv::readFile(info.depthPath).size() +
                             bv::readFile(info.cameraPath).size());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_BareFileReads)->Unit(benchmark::kMillisecond);

void BM_GccPhatEncodeOnly(benchmark::State& state) {
  const AudioEncoder encoder(AudioEncoding::GccPhat, 3200, fixture().chirp);
  AudioWindow w;
  w.left.assign(3200, 0.0f);
  w.right.assign(3200, 0.0f);
  bv::Rng rng(2);
  for (auto* ch : {&w.left, &w.right})
    for (float& v : *ch) v = static_cast<float>(rng.uniform(-1, 1));
  std::vector<float> out(encoder.size());
  for (auto _ : state) {
    encoder.encode(w, out.data());
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_GccPhatEncodeOnly)->Unit(benchmark::kMicrosecond);

void pipelineBench(benchmark::State& state, const DatasetReader& reader, bool augment) {
  PipelineConfig config;
  config.encoding = AudioEncoding::GccPhat;
  config.augmentation.enabled = augment;
  const SamplePipeline pipeline(reader, config, fixture().chirp);
  std::size_t i = 0;
  for (auto _ : state) {
    TrainingItem item = pipeline.get(i % pipeline.size(), i / pipeline.size());
    benchmark::DoNotOptimize(item.audio.data());
    ++i;
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_ReaderGccPhatBv2(benchmark::State& state) {
  pipelineBench(state, *fixture().bv2, true);
}
BENCHMARK(BM_ReaderGccPhatBv2)->Unit(benchmark::kMillisecond);

void BM_ReaderGccPhatSynthetic(benchmark::State& state) {
  pipelineBench(state, *fixture().synthetic, true);
}
BENCHMARK(BM_ReaderGccPhatSynthetic)->Unit(benchmark::kMillisecond);

}  // namespace

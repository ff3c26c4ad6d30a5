#include "session.h"

#include <torch/utils.h>

#include <algorithm>
#include <cstdlib>
#include <set>
#include <thread>

#include "bv/core/fs.h"

namespace bv::model {

dataset::ReaderConfig readerConfigFor(const ModelSpec& spec, double maxDepthM) {
  dataset::ReaderConfig c;
  c.maxDepthM = maxDepthM;
  c.depthResize.width = spec.outputSize;
  c.depthResize.height = spec.outputSize;
  return c;
}

std::string datasetDigest(const dataset::DatasetReader& reader) {
  const std::string manifest = reader.root() + "/dataset.json";
  if (fileExists(manifest)) return fileChecksum(manifest);
  // A real dataset: the CSVs of its splits (the split files name every sample).
  std::set<std::string> csvs;
  for (std::size_t i = 0; i < reader.size(); ++i) csvs.insert(reader.info(i).csvPath);
  std::string all;
  for (const auto& csv : csvs) all += csv + "\n" + readFile(csv);
  return bytesChecksum(all);
}

BatchTensors toTensors(const Batch& b, const torch::Device& device) {
  std::vector<std::int64_t> audioShape{b.size};
  for (int d : b.audioShape) audioShape.push_back(d);
  const std::vector<std::int64_t> image{b.size, 1, b.height, b.width};
  auto from = [&](const std::vector<float>& v, const std::vector<std::int64_t>& shape) {
    return torch::from_blob(const_cast<float*>(v.data()), shape, torch::kFloat32).clone().to(device);
  };
  return {from(b.audio, audioShape), from(b.depth, image), from(b.mask, image), from(b.grayscale, image)};
}

torch::Tensor maskedL1(const torch::Tensor& prediction, const torch::Tensor& target, const torch::Tensor& mask) {
  const torch::Tensor perImageSum = ((prediction - target).abs() * mask).sum({1, 2, 3});
  const torch::Tensor perImageCount = mask.sum({1, 2, 3});
  return (perImageSum / perImageCount.clamp_min(1.0)).mean();
}

void useThreads(int threads) {
  if (threads <= 0 && std::getenv("OMP_NUM_THREADS") != nullptr) return;
  torch::set_num_threads(threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency())));
}

}  // namespace bv::model

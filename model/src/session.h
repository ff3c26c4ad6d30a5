#pragma once
// What training, evaluation and prediction share inside model/: opening a dataset for a model,
// the source chirp, batches as tensors. Includes libtorch.
#include <torch/types.h>

#include <memory>
#include <string>
#include <vector>

#include "bv/dataset/pipeline.h"
#include "bv/dataset/reader.h"
#include "bv/model/loader.h"
#include "bv/model/spec.h"
#include "bv/model/torch/networks.h"

namespace bv::model {

// The reader settings for a model with output size S (targets S x S) and a depth scale
// (0: the dataset's own).
dataset::ReaderConfig readerConfigFor(const ModelSpec& spec, double maxDepthM);

// The identity of a dataset: the checksum of its dataset.json, or of its split CSVs.
std::string datasetDigest(const dataset::DatasetReader& reader);

struct BatchTensors {
  torch::Tensor audio;      // [B, ...audioShape]
  torch::Tensor depth;      // [B, 1, H, W]
  torch::Tensor mask;       // [B, 1, H, W]
  torch::Tensor grayscale;  // [B, 1, H, W]
};
BatchTensors toTensors(const Batch& batch, const torch::Device& device);

// libtorch's intra-op threads: `threads` when > 0; otherwise OMP_NUM_THREADS when set, else every
// core (libtorch's own default counts physical cores per socket: 1 on the 2-core machines).
void useThreads(int threads);

// Mean over images of the masked mean |prediction - target| (images without a valid pixel count 0,
// and the mean is over all images): the training objective's L1.
torch::Tensor maskedL1(const torch::Tensor& prediction, const torch::Tensor& target, const torch::Tensor& mask);

}  // namespace bv::model

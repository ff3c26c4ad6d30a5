#pragma once
// The checkpoint file: the only code that knows its format. Includes libtorch (model/ and tests only).
//
// Layout: the magic "BVCKPT01", the payload length (uint64, little endian), the payload (a libtorch
// serialize archive: the "meta" JSON string, the archives "G", "D", "opt_g", "opt_d" and the tensors
// "chirp", "baseline_mean", "baseline_rows"). No random generator state is
// needed to resume: torch's generator is used only to initialise the networks (before their
// weights are loaded), and every other random choice is keyed by (seed, epoch, sample)., then the payload's FNV-1a 64
// checksum as 16 hex digits (bv::bytesChecksum). A truncated, damaged or foreign file is one InputError naming it.
// Written atomically (temporary name + rename).
#include <torch/nn/module.h>
#include <torch/optim/adam.h>

#include <optional>
#include <string>

#include "bv/model/spec.h"

namespace bv::model {

struct CheckpointMeta {
  ModelSpec spec;
  std::string trainConfigJson;  // TrainConfig::toJson() of the run
  std::string datasetRoot;      // the training data
  std::string datasetFormat;    // bv1 | bv2 | synthetic
  std::string datasetDigest;    // checksum of dataset.json, or of the CSVs of a real dataset
  double maxDepthM = 0;
  int sampleRate = 0;
  std::string pipelineJson;  // window and onset settings used to cut the audio
  bool gan = false;
  int epoch = 0;  // the epoch in progress (batches done: batchInEpoch)
  std::int64_t batchInEpoch = 0;
  std::int64_t step = 0;  // optimiser steps so far
  double bestValL1 = 0;
  int bestEpoch = -1;
  int epochsWithoutImprovement = 0;
  std::string historyJson = "[]";       // the per-epoch metrics rows so far (a JSON array)
  std::string epochPartialJson = "{}";  // loss sums of the epoch in progress (a mid-epoch checkpoint)
  std::string json() const;
  static CheckpointMeta parse(const std::string& json, const std::string& source);
};

struct CheckpointTensors {
  torch::Tensor chirp;         // the source signal GCC-PHAT correlates with (may be empty)
  torch::Tensor baselineMean;  // [H, W] mean normalised depth of the training split (valid pixels)
  torch::Tensor baselineRows;  // [H] per-row mean
};

// Writes G (and D and the optimisers where given) with `meta` to `path` atomically.
void saveCheckpoint(const std::string& path, const CheckpointMeta& meta, const CheckpointTensors& tensors,
                    torch::nn::Module& generator, torch::nn::Module* discriminator, torch::optim::Optimizer* optG,
                    torch::optim::Optimizer* optD);

// Reads only the meta and the tensors (to rebuild the networks before loading their weights).
struct LoadedCheckpoint {
  CheckpointMeta meta;
  CheckpointTensors tensors;
  std::string path;
  std::string payload;  // the archive bytes, for loadWeights / loadOptimisers
};
LoadedCheckpoint readCheckpoint(const std::string& path);

// Loads the weights into networks built from meta.spec (InputError naming the file when they do
// not fit: another architecture or size). `discriminator` / optimisers: loaded when non-null and
// present in the file (a missing part is an error when `required`).
void loadWeights(const LoadedCheckpoint& checkpoint, torch::nn::Module& generator, torch::nn::Module* discriminator);
void loadOptimisers(const LoadedCheckpoint& checkpoint, torch::optim::Optimizer& optG, torch::optim::Optimizer* optD);

// The generator side's parameters and buffers as a pickled dict (torch.load in Python gives a
// {name: tensor} dict for load_state_dict(strict=True)). Written atomically.
void saveStateDictForPython(const std::string& path, const torch::nn::Module& module);

}  // namespace bv::model

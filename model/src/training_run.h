#pragma once
// One call of train() (training.h) as named stages: the run folder, the configuration a finetune
// or a resume settles, the data, the networks and optimisers, the state a checkpoint restores,
// then the loop of epochs and periods. Private to model/; includes libtorch.
#include <nlohmann/json.hpp>
#include <torch/optim/adam.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bv/core/fs.h"
#include "bv/dataset/pipeline.h"
#include "bv/dataset/reader.h"
#include "bv/model/loader.h"
#include "bv/model/metrics.h"
#include "bv/model/torch/checkpoint.h"
#include "bv/model/torch/networks.h"
#include "bv/model/torch/step.h"
#include "bv/model/training.h"

#include "distributed.h"

namespace bv::model {

// The training losses of the period in progress (an epoch, or val_every_steps steps); a
// checkpoint written inside a period keeps them (CheckpointMeta::epochPartialJson).
struct PeriodSums {
  double g = 0, l1 = 0, gray = 0, gan = 0, d = 0;
  std::size_t seen = 0, steps = 0;
  static PeriodSums fromJson(const std::string& text);
  std::string json() const;
  void add(const StepLosses& losses, std::size_t samples);
};

// One row of metrics.jsonl / metrics.csv.
struct EpochRow {
  int epoch = 0;
  std::int64_t step = 0;
  double lossG = 0, l1Depth = 0, l1Gray = 0, ganG = 0, lossD = 0;
  double valL1 = 0, valGrayL1 = 0;
  DepthMetrics valNorm, valMetres;
  double samplesPerSecond = 0, waitFraction = 0, seconds = 0;
  bool validated = true;  // false without a val split: no val columns at all
  nlohmann::json json() const;
};

class TrainingRun {
 public:
  explicit TrainingRun(const TrainRequest& request);
  TrainResult run();

 private:
  using Clock = std::chrono::steady_clock;

  // Setup (train_setup.cpp), in this order.
  void openRunFolder();
  void adoptCheckpoint();  // finetune: the checkpoint's network, encoding and depth scale
  void checkResumable();   // resume: the same computation as the first start
  void openData();
  void buildLoaders();
  void buildNetworks();
  void restoreState();  // the checkpoint's meta and tensors, or new ones with the baselines
  void planLoop();

  // The loop (trainer.cpp).
  void trainEpoch(int epoch);
  StepLosses takeStep(const Batch& batch);
  void logStep(int epoch, std::size_t b, const StepLosses& losses) const;
  bool endPeriod(int epoch, bool epochDone);  // whether to stop early
  void validate(int epoch, EpochRow& row);
  void closePeriod(int epoch, bool epochDone, bool better, double score);
  void logPeriod(const EpochRow& row, double periodSeconds, bool better) const;
  void setTrainMode();
  void setLearningRates(std::int64_t step);
  void save(const std::string& path);
  void checkRanksAgree();
  TrainResult finish();

  const TrainRequest& request_;
  TrainConfig cfg_;
  const std::string out_, lastPath_, bestPath_;
  std::unique_ptr<Distributed> dist_;
  bool writer_ = true;  // rank 0 (or the only process) writes the run folder
  std::optional<DirectoryLock> lock_;
  std::optional<LoadedCheckpoint> from_, resumed_;
  torch::Device device_ = torch::kCPU;

  // Data: the readers outlive the pipelines, the pipelines the loaders.
  std::unique_ptr<dataset::DatasetReader> trainReader_, valReader_;
  bool haveVal_ = false;
  double maxDepthM_ = 0;
  std::vector<float> chirp_;
  dataset::PipelineConfig pipe_;
  std::unique_ptr<dataset::SamplePipeline> trainPipeline_, valPipeline_;
  std::vector<std::size_t> subset_;
  std::unique_ptr<BatchLoader> loader_, valLoader_;

  // Networks, optimisers and what a checkpoint holds.
  SoundToVision net_{nullptr};
  PatchDiscriminator disc_{nullptr};
  std::vector<torch::Tensor> gParams_;
  std::unique_ptr<torch::optim::Adam> optG_, optD_;
  CheckpointMeta meta_;
  CheckpointTensors tensors_;
  nlohmann::json history_;
  TrainResult result_;

  // The loop's plan and clocks.
  std::size_t batches_ = 0;
  std::int64_t totalSteps_ = 0;
  bool byStep_ = false;
  std::size_t pictureStride_ = 1;
  StepOptions stepOptions_;
  Clock::time_point runStart_, periodStart_;
  double stepSeconds_ = 0, waitBefore_ = 0;
  std::int64_t stepsThisCall_ = 0;
  PeriodSums sums_;
  std::size_t seenHere_ = 0;  // this call's samples of the period (for the rate)
  bool stop_ = false;
};

// Mean normalised depth per pixel and per row over the valid pixels of the training samples: the
// baselines every evaluation table shows. Pixels (rows) never valid get the global mean.
CheckpointTensors baselines(const dataset::DatasetReader& reader, const std::vector<std::size_t>& subset, int size,
                            int workers);

}  // namespace bv::model

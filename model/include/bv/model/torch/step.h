#pragma once
// One optimisation step of the objective in training.h: with the GAN, one discriminator update
// then one generator update; without it, the generator's L1 update alone. Shared by the trainer
// and the benchmarks (bench/bench_model.cpp), so that what is timed is what is trained.
// Includes libtorch (model/, its tests and benchmarks only).
#include <torch/optim/optimizer.h>

#include <functional>
#include <vector>

#include "bv/model/torch/networks.h"

namespace bv::model {

struct StepOptions {
  double lambdaGan = 0.1;
  double grayWeight = 1.0;
  // Called after each backward with that network's parameters (data-parallel gradient averaging).
  std::function<void(const std::vector<torch::Tensor>&)> afterBackward;
};

struct StepLosses {
  double lossG = 0, l1 = 0, l1Gray = 0, ganG = 0, lossD = 0;
};

// audio [B, ...], depth / mask / grayscale [B, 1, S, S]. `disc` and `optD` null: L1 only.
// `gParams`: the parameters optG updates (the whole generator side, or without a frozen encoder).
StepLosses trainingStep(SoundToVisionImpl& net, PatchDiscriminatorImpl* disc, torch::optim::Optimizer& optG,
                        torch::optim::Optimizer* optD, const std::vector<torch::Tensor>& gParams,
                        const torch::Tensor& audio, const torch::Tensor& depth, const torch::Tensor& mask,
                        const torch::Tensor& grayscale, const StepOptions& options);

}  // namespace bv::model

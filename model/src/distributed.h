#pragma once
// Data-parallel training with PyTorch's c10d (ProcessGroupGloo), configured the way torchrun
// configures a worker: RANK, WORLD_SIZE, MASTER_ADDR (default 127.0.0.1), MASTER_PORT (default
// 29500). Rank 0 hosts the TCP rendezvous store. Each rank trains on its own piece of every global
// batch (loader.h); after each backward the gradients are averaged over the ranks (one flattened
// allreduce per network), and before each step the buffers (BatchNorm running statistics, the
// spectral norm's u and v) are broadcast from rank 0, as DistributedDataParallel does. With these
// the ranks hold identical parameters after every step. Gloo runs on CPU tensors: on CUDA the
// flattened gradient is copied to the host for the allreduce (Debian's libtorch has no NCCL).
#include <torch/nn/module.h>

#include <memory>
#include <vector>

namespace bv::model {

class Distributed {
 public:
  // nullptr when WORLD_SIZE is unset or 1. InputError naming the variable for a bad value.
  static std::unique_ptr<Distributed> fromEnvironment();
  ~Distributed();
  Distributed(const Distributed&) = delete;
  Distributed& operator=(const Distributed&) = delete;

  int rank() const { return rank_; }
  int worldSize() const { return worldSize_; }

  // grad <- mean over ranks of grad, for every parameter that has one (undefined grads count as 0).
  void averageGradients(const std::vector<torch::Tensor>& parameters);
  // Rank 0's values of these tensors on every rank.
  void broadcast(const std::vector<torch::Tensor>& tensors);
  void broadcastBuffers(torch::nn::Module& module);
  void broadcastParameters(torch::nn::Module& module);
  // max |p - p_rank0| over parameters and ranks (0 when the ranks agree).
  double maxParameterDifference(torch::nn::Module& module);
  void barrier();
  // Whether `mine` holds on any rank (every rank gets the same answer at the same step).
  bool anyRank(bool mine);

 private:
  struct Impl;
  Distributed(int rank, int worldSize, std::unique_ptr<Impl> impl);
  int rank_, worldSize_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace bv::model

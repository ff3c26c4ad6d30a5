#include "distributed.h"

#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include <chrono>
#include <cstdlib>
#include <string>

#include "bv/core/error.h"
#include "bv/core/log.h"

namespace bv::model {

struct Distributed::Impl {
  c10::intrusive_ptr<c10d::Store> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group;
};

namespace {

long envInteger(const char* name, long fallback, long lo, long hi) {
  const char* text = std::getenv(name);
  if (!text || !*text) return fallback;
  char* end = nullptr;
  const long v = std::strtol(text, &end, 10);
  if (*end != '\0' || v < lo || v > hi)
    throw InputError(std::string("bad value '") + text + "'",
                     {"environment", name, "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]"});
  return v;
}

torch::Tensor flatten(const std::vector<torch::Tensor>& tensors) {
  std::vector<torch::Tensor> parts;
  parts.reserve(tensors.size());
  for (const auto& t : tensors) parts.push_back(t.detach().to(torch::kCPU, torch::kFloat32).reshape({-1}));
  return parts.empty() ? torch::zeros({0}) : torch::cat(parts);
}

void unflatten(const torch::Tensor& flat, const std::vector<torch::Tensor>& tensors) {
  torch::NoGradGuard noGrad;
  std::int64_t offset = 0;
  for (const auto& t : tensors) {
    const std::int64_t n = t.numel();
    t.copy_(flat.slice(0, offset, offset + n).view(t.sizes()).to(t.device(), t.scalar_type()));
    offset += n;
  }
}

}  // namespace

std::unique_ptr<Distributed> Distributed::fromEnvironment() {
  const long world = envInteger("WORLD_SIZE", 1, 1, 65536);
  if (world == 1) return nullptr;
  const long rank = envInteger("RANK", -1, 0, world - 1);
  if (rank < 0) throw InputError("WORLD_SIZE is set but RANK is not", {"environment", "RANK", "0 .. WORLD_SIZE - 1"});
  const long port = envInteger("MASTER_PORT", 29500, 1, 65535);
  const char* addrEnv = std::getenv("MASTER_ADDR");
  const std::string addr = addrEnv && *addrEnv ? addrEnv : "127.0.0.1";
  auto impl = std::make_unique<Impl>();
  try {
    c10d::TCPStoreOptions so;
    so.port = static_cast<std::uint16_t>(port);
    so.isServer = rank == 0;
    so.numWorkers = static_cast<std::size_t>(world);
    so.timeout = std::chrono::seconds(120);
    impl->store = c10::make_intrusive<c10d::TCPStore>(addr, so);
    auto options = c10d::ProcessGroupGloo::Options::create(std::chrono::seconds(120));
    options->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname(addr));
    options->threads = 2;
    impl->group = c10::make_intrusive<c10d::ProcessGroupGloo>(impl->store, static_cast<int>(rank),
                                                              static_cast<int>(world), options);
  } catch (const c10::Error& e) {
    throw InputError(std::string("cannot join the process group: ") + e.what_without_backtrace(),
                     {"environment", "MASTER_ADDR:MASTER_PORT",
                      addr + ":" + std::to_string(port) + " reachable, every rank started"});
  }
  log::info("data-parallel: rank {} of {} (c10d Gloo, rendezvous {}:{})", rank, world, addr, port);
  return std::unique_ptr<Distributed>(
      new Distributed(static_cast<int>(rank), static_cast<int>(world), std::move(impl)));
}

Distributed::Distributed(int rank, int worldSize, std::unique_ptr<Impl> impl)
    : rank_(rank), worldSize_(worldSize), impl_(std::move(impl)) {}

Distributed::~Distributed() = default;

void Distributed::averageGradients(const std::vector<torch::Tensor>& parameters) {
  std::vector<torch::Tensor> grads;
  for (const auto& p : parameters) {
    if (!p.requires_grad()) continue;
    if (!p.grad().defined()) p.mutable_grad() = torch::zeros_like(p);
    grads.push_back(p.grad());
  }
  if (grads.empty()) return;
  std::vector<torch::Tensor> flat{flatten(grads)};
  impl_->group->allreduce(flat)->wait();
  flat[0].div_(static_cast<double>(worldSize_));
  unflatten(flat[0], grads);
}

void Distributed::broadcast(const std::vector<torch::Tensor>& tensors) {
  if (tensors.empty()) return;
  // Integer buffers (num_batches_tracked) travel apart from the float ones.
  std::vector<torch::Tensor> floats, ints;
  for (const auto& t : tensors) (t.is_floating_point() ? floats : ints).push_back(t);
  if (!floats.empty()) {
    std::vector<torch::Tensor> flat{flatten(floats)};
    impl_->group->broadcast(flat)->wait();
    unflatten(flat[0], floats);
  }
  for (const auto& t : ints) {
    std::vector<torch::Tensor> one{t.detach().to(torch::kCPU).clone()};
    impl_->group->broadcast(one)->wait();
    torch::NoGradGuard noGrad;
    t.copy_(one[0]);
  }
}

void Distributed::broadcastBuffers(torch::nn::Module& module) {
  broadcast(module.buffers());
}

void Distributed::broadcastParameters(torch::nn::Module& module) {
  broadcast(module.parameters());
}

double Distributed::maxParameterDifference(torch::nn::Module& module) {
  const torch::Tensor mine = flatten(module.parameters());
  std::vector<torch::Tensor> reference{mine.clone()};
  impl_->group->broadcast(reference)->wait();
  std::vector<torch::Tensor> diff{(mine - reference[0]).abs().max().reshape({1})};
  c10d::AllreduceOptions max;
  max.reduceOp = c10d::ReduceOp::MAX;
  impl_->group->allreduce(diff, max)->wait();
  return diff[0].item<double>();
}

void Distributed::barrier() {
  impl_->group->barrier()->wait();
}

bool Distributed::anyRank(bool mine) {
  std::vector<torch::Tensor> flag{torch::full({1}, mine ? 1.0f : 0.0f)};
  c10d::AllreduceOptions max;
  max.reduceOp = c10d::ReduceOp::MAX;
  impl_->group->allreduce(flag, max)->wait();
  return flag[0].item<float>() > 0.5f;
}

}  // namespace bv::model

// Spectral normalisation and the PatchGAN discriminator (see networks.h).
#include <torch/nn/functional/activation.h>
#include <torch/nn/functional/conv.h>
#include <torch/nn/functional/normalization.h>

#include "bv/core/check.h"
#include "bv/model/torch/networks.h"

namespace bv::model {

namespace F = torch::nn::functional;

namespace {
constexpr double kSpectralEps = 1e-12;  // torch.nn.utils.spectral_norm's default

torch::Tensor normalise(const torch::Tensor& x) {
  return F::normalize(x, F::NormalizeFuncOptions().p(2).dim(0).eps(kSpectralEps));
}
}  // namespace

SpectralNormConv2dImpl::SpectralNormConv2dImpl(const torch::nn::Conv2dOptions& o, int iterations)
    : options(o), powerIterations(iterations) {
  BV_CHECK_GE(iterations, 1);
  // The same initialisation as torch.nn.Conv2d (kaiming-uniform weight, uniform bias).
  torch::nn::Conv2d reference(o);
  weight_orig = register_parameter("weight_orig", reference->weight.detach().clone());
  if (o.bias()) bias = register_parameter("bias", reference->bias.detach().clone());
  const std::int64_t rows = weight_orig.size(0);
  const std::int64_t cols = weight_orig.numel() / rows;
  weight_u = register_buffer("weight_u", normalise(torch::randn({rows})));
  weight_v = register_buffer("weight_v", normalise(torch::randn({cols})));
}

torch::Tensor SpectralNormConv2dImpl::normalisedWeight() const {
  const torch::Tensor w = weight_orig.reshape({weight_orig.size(0), -1});
  const torch::Tensor sigma = torch::dot(weight_u, torch::mv(w, weight_v));
  return weight_orig / sigma;
}

torch::Tensor SpectralNormConv2dImpl::forward(const torch::Tensor& x) {
  if (is_training()) {
    torch::NoGradGuard noGrad;
    const torch::Tensor w = weight_orig.reshape({weight_orig.size(0), -1});
    for (int i = 0; i < powerIterations; ++i) {
      // In place, so that the buffers registered under these names hold the new vectors.
      weight_v.copy_(normalise(torch::mv(w.t(), weight_u)));
      weight_u.copy_(normalise(torch::mv(w, weight_v)));
    }
  }
  // sigma = u^T W v with u, v constants: d sigma / dW = u v^T, the gradient PyTorch's hook gives.
  const torch::Tensor u = weight_u.clone();
  const torch::Tensor v = weight_v.clone();
  const torch::Tensor w = weight_orig.reshape({weight_orig.size(0), -1});
  const torch::Tensor sigma = torch::dot(u, torch::mv(w, v));
  const torch::Tensor weight = weight_orig / sigma;
  auto conv = F::Conv2dFuncOptions().stride(options.stride()).padding(options.padding());
  if (bias.defined()) conv.bias(bias);
  return F::conv2d(x, weight, conv);
}

PatchDiscriminatorImpl::PatchDiscriminatorImpl(const DiscriminatorOptions& o) : options(o) {
  BV_CHECK_MSG(o.layers >= 1 && o.ndf > 0, "discriminator: layers and ndf must be positive");
  convs = register_module("convs", torch::nn::ModuleList());
  norms = register_module("norms", torch::nn::ModuleList());
  const bool spectral = o.norm == DiscriminatorNorm::Spectral;
  auto add = [&](int in, int out, int stride, bool normalised) {
    auto c = torch::nn::Conv2dOptions(in, out, 4).stride(stride).padding(1).bias(spectral || !normalised);
    if (spectral)
      convs->push_back(SpectralNormConv2d(c));
    else
      convs->push_back(torch::nn::Conv2d(c));
    if (!spectral && normalised) norms->push_back(torch::nn::BatchNorm2d(out));
  };
  add(o.inChannels, o.ndf, 2, false);
  int width = o.ndf;
  for (int i = 1; i < o.layers; ++i) {
    const int out = o.ndf * std::min(1 << i, 8);
    add(width, out, 2, true);
    width = out;
  }
  const int out = o.ndf * std::min(1 << o.layers, 8);
  add(width, out, 1, true);
  add(out, 1, 1, false);
}

torch::Tensor PatchDiscriminatorImpl::forward(const torch::Tensor& depth) {
  const auto slope = F::LeakyReLUFuncOptions().negative_slope(kLeakySlope);
  const bool spectral = options.norm == DiscriminatorNorm::Spectral;
  torch::Tensor x = depth;
  const std::size_t last = convs->size() - 1;
  for (std::size_t i = 0; i < convs->size(); ++i) {
    x = spectral ? convs[i]->as<SpectralNormConv2d>()->forward(x) : convs[i]->as<torch::nn::Conv2d>()->forward(x);
    if (i == last) break;
    if (!spectral && i > 0) x = norms[i - 1]->as<torch::nn::BatchNorm2d>()->forward(x);
    x = F::leaky_relu(x, slope);
  }
  return x;
}

}  // namespace bv::model

// The image generators: the seed's RRDB generator and BatVision's U-Net and direct upsampler.
#include <torch/nn/functional/activation.h>
#include <torch/nn/functional/pooling.h>
#include <torch/nn/functional/upsampling.h>
#include <torch/nn/modules/conv.h>

#include <cmath>

#include "bv/core/check.h"
#include "bv/model/torch/networks.h"

namespace bv::model {

namespace F = torch::nn::functional;

namespace {

torch::Tensor lrelu(const torch::Tensor& x) {
  return F::leaky_relu(x, F::LeakyReLUFuncOptions().negative_slope(kLeakySlope));
}

torch::nn::Conv2d makeConv3(int in, int out) {
  return torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 3).padding(1));
}

// log2(to / from) when `to` is `from` times a power of two (>= 1), else -1.
int doublings(int from, int to) {
  if (from <= 0 || to < from) return -1;
  int n = 0;
  while (from < to) {
    from *= 2;
    ++n;
  }
  return from == to ? n : -1;
}

}  // namespace

DenseBlockImpl::DenseBlockImpl(int nf, int gc, double scale) : residualScale(scale) {
  conv1 = register_module("conv1", makeConv3(nf, gc));
  conv2 = register_module("conv2", makeConv3(nf + gc, gc));
  conv3 = register_module("conv3", makeConv3(nf + 2 * gc, gc));
  conv4 = register_module("conv4", makeConv3(nf + 3 * gc, gc));
  conv5 = register_module("conv5", makeConv3(nf + 4 * gc, nf));
}

torch::Tensor DenseBlockImpl::forward(const torch::Tensor& x) {
  const torch::Tensor x1 = lrelu(conv1(x));
  const torch::Tensor x2 = lrelu(conv2(torch::cat({x, x1}, 1)));
  const torch::Tensor x3 = lrelu(conv3(torch::cat({x, x1, x2}, 1)));
  const torch::Tensor x4 = lrelu(conv4(torch::cat({x, x1, x2, x3}, 1)));
  const torch::Tensor x5 = conv5(torch::cat({x, x1, x2, x3, x4}, 1));
  return x5 * residualScale + x;
}

RrdbImpl::RrdbImpl(int nf, int gc, double scale) : residualScale(scale) {
  rdb1 = register_module("rdb1", DenseBlock(nf, gc, scale));
  rdb2 = register_module("rdb2", DenseBlock(nf, gc, scale));
  rdb3 = register_module("rdb3", DenseBlock(nf, gc, scale));
}

torch::Tensor RrdbImpl::forward(const torch::Tensor& x) {
  return rdb3(rdb2(rdb1(x))) * residualScale + x;
}

RrdbGeneratorImpl::RrdbGeneratorImpl(const RrdbGeneratorOptions& o) : options(o) {
  const int stages = doublings(o.lowRes, o.outputSize);
  BV_CHECK_MSG(stages >= 0, "RRDB generator: output size must be the low resolution times a power of two");
  BV_CHECK_MSG(o.latentDim > 0 && o.nf > 0 && o.gc > 0 && o.blocks >= 0, "RRDB generator: sizes must be positive");
  fc = register_module("fc", torch::nn::Linear(o.latentDim, o.lowRes * o.lowRes));
  conv_first = register_module("conv_first", makeConv3(1, o.nf));
  body = register_module("body", torch::nn::ModuleList());
  for (int i = 0; i < o.blocks; ++i) body->push_back(Rrdb(o.nf, o.gc, o.residualScale));
  conv_body = register_module("conv_body", makeConv3(o.nf, o.nf));
  ups = register_module("ups", torch::nn::ModuleList());
  for (int i = 0; i < stages; ++i) ups->push_back(makeConv3(o.nf, o.nf));
  depth_hr = register_module("depth_hr", makeConv3(o.nf, o.nf));
  depth_out = register_module("depth_out", makeConv3(o.nf, 1));
  gray_hr = register_module("gray_hr", makeConv3(o.nf, o.nf));
  gray_out = register_module("gray_out", makeConv3(o.nf, 1));
}

Images RrdbGeneratorImpl::forward(const torch::Tensor& latent) {
  torch::Tensor x = lrelu(fc(latent)).view({-1, 1, options.lowRes, options.lowRes});
  const torch::Tensor first = conv_first(x);
  torch::Tensor trunk = first;
  for (const auto& block : *body) trunk = block->as<Rrdb>()->forward(trunk);
  x = first + conv_body(trunk);
  for (const auto& up : *ups) {
    x = F::interpolate(x,
                       F::InterpolateFuncOptions().scale_factor(std::vector<double>{2.0, 2.0}).mode(torch::kNearest));
    x = lrelu(up->as<torch::nn::Conv2d>()->forward(x));
  }
  return {depth_out(lrelu(depth_hr(x))), gray_out(lrelu(gray_hr(x)))};
}

UNetGeneratorImpl::UNetGeneratorImpl(const UNetGeneratorOptions& o) : options(o) {
  side = static_cast<int>(std::lround(std::sqrt(static_cast<double>(o.latentDim))));
  BV_CHECK_MSG(side * side == o.latentDim, "U-Net generator: the latent size must be a square (32 x 32 = 1024)");
  BV_CHECK_MSG(o.levels >= 1 && (side >> o.levels) >= 1 && (side % (1 << o.levels)) == 0,
               "U-Net generator: the latent side must be divisible by 2^levels");
  const int stages = doublings(side, o.outputSize);
  BV_CHECK_MSG(stages >= 0, "U-Net generator: output size must be the latent side times a power of two");
  auto cba = [](int in, int out) { return ConvBnAct(torch::nn::Conv2dOptions(in, out, 3).padding(1)); };
  auto width = [&](int level) { return o.width * std::min(1 << level, 4); };
  down = register_module("down", torch::nn::ModuleList());
  down->push_back(cba(1, width(0)));
  down->push_back(cba(width(0), width(0)));
  for (int i = 1; i < o.levels; ++i) down->push_back(cba(width(i - 1), width(i)));
  const int bottleneck = 2 * width(o.levels - 1);
  down->push_back(cba(width(o.levels - 1), bottleneck));
  upconv = register_module("upconv", torch::nn::ModuleList());
  upmix = register_module("upmix", torch::nn::ModuleList());
  int in = bottleneck;
  for (int i = o.levels - 1; i >= 0; --i) {
    upconv->push_back(
        torch::nn::ConvTranspose2d(torch::nn::ConvTranspose2dOptions(in, width(i), 4).stride(2).padding(1)));
    upmix->push_back(cba(2 * width(i), width(i)));
    in = width(i);
  }
  extra = register_module("extra", torch::nn::ModuleList());
  for (int i = 0; i < stages; ++i) {
    extra->push_back(
        torch::nn::ConvTranspose2d(torch::nn::ConvTranspose2dOptions(in, o.width, 4).stride(2).padding(1)));
    extra->push_back(cba(o.width, o.width));
    in = o.width;
  }
  depth_out = register_module("depth_out", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, 1, 1)));
  gray_out = register_module("gray_out", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, 1, 1)));
}

Images UNetGeneratorImpl::forward(const torch::Tensor& latent) {
  torch::Tensor x = latent.reshape({-1, 1, side, side});
  std::vector<torch::Tensor> skips;
  x = down[0]->as<ConvBnAct>()->forward(x);
  x = down[1]->as<ConvBnAct>()->forward(x);
  skips.push_back(x);
  for (int i = 1; i <= options.levels; ++i) {
    x = F::max_pool2d(x, F::MaxPool2dFuncOptions(2).stride(2));
    x = down[i + 1]->as<ConvBnAct>()->forward(x);
    if (i < options.levels) skips.push_back(x);
  }
  for (int j = 0; j < options.levels; ++j) {
    x = upconv[j]->as<torch::nn::ConvTranspose2d>()->forward(x);
    x = upmix[j]->as<ConvBnAct>()->forward(torch::cat({x, skips[options.levels - 1 - j]}, 1));
  }
  for (std::size_t k = 0; k < extra->size(); k += 2) {
    x = extra[k]->as<torch::nn::ConvTranspose2d>()->forward(x);
    x = extra[k + 1]->as<ConvBnAct>()->forward(x);
  }
  return {depth_out(x), gray_out(x)};
}

DirectGeneratorImpl::DirectGeneratorImpl(const DirectGeneratorOptions& o) : options(o) {
  const int stages = doublings(4, o.outputSize);
  BV_CHECK_MSG(stages >= 0 && static_cast<int>(o.channels.size()) == stages + 1,
               "direct generator: channels must have log2(output size) - 1 entries");
  up = register_module("up", torch::nn::ModuleList());
  bn = register_module("bn", torch::nn::ModuleList());
  mix = register_module("mix", torch::nn::ModuleList());
  int in = o.latentDim;
  for (std::size_t i = 0; i < o.channels.size(); ++i) {
    const int out = o.channels[i];
    auto t = torch::nn::ConvTranspose2dOptions(in, out, 4);
    if (i == 0)
      t.stride(1).padding(0);
    else
      t.stride(2).padding(1);
    up->push_back(torch::nn::ConvTranspose2d(t));
    bn->push_back(torch::nn::BatchNorm2d(out));
    mix->push_back(ConvBnAct(torch::nn::Conv2dOptions(out, out, 3).padding(1)));
    in = out;
  }
  depth_out = register_module("depth_out", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, 1, 1)));
  gray_out = register_module("gray_out", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, 1, 1)));
}

Images DirectGeneratorImpl::forward(const torch::Tensor& latent) {
  torch::Tensor x = latent.reshape({latent.size(0), -1, 1, 1});
  for (std::size_t i = 0; i < up->size(); ++i) {
    x = up[i]->as<torch::nn::ConvTranspose2d>()->forward(x);
    x = lrelu(bn[i]->as<torch::nn::BatchNorm2d>()->forward(x));
    x = mix[i]->as<ConvBnAct>()->forward(x);
  }
  return {depth_out(x), gray_out(x)};
}

}  // namespace bv::model

// The audio encoders and the blocks they share (see networks.h).
#include <torch/nn/functional/activation.h>
#include <torch/nn/functional/pooling.h>

#include "bv/core/check.h"
#include "bv/model/torch/networks.h"

namespace bv::model {

namespace F = torch::nn::functional;

ConvBnActImpl::ConvBnActImpl(const torch::nn::Conv2dOptions& options) {
  conv = register_module("conv", torch::nn::Conv2d(options));
  bn = register_module("bn", torch::nn::BatchNorm2d(options.out_channels()));
}

torch::Tensor ConvBnActImpl::forward(const torch::Tensor& x) {
  return F::leaky_relu(bn(conv(x)), F::LeakyReLUFuncOptions().negative_slope(kLeakySlope));
}

TemporalEncoderImpl::TemporalEncoderImpl(const TemporalEncoderOptions& o) : options(o) {
  BV_CHECK_MSG(!o.channels.empty() && o.channels.size() == o.kernels.size() && o.channels.size() == o.strides.size(),
               "temporal encoder: channels, kernels and strides must have one entry per block");
  blocks = register_module("blocks", torch::nn::ModuleList());
  int in = o.inChannels;
  for (std::size_t i = 0; i < o.channels.size(); ++i) {
    BV_CHECK_MSG(o.channels[i] > 0 && o.kernels[i] > 0 && o.strides[i] > 0, "temporal encoder: sizes must be positive");
    blocks->push_back(ConvBnAct(torch::nn::Conv2dOptions(in, o.channels[i], {1, o.kernels[i]})
                                    .stride({1, o.strides[i]})
                                    .padding({0, o.kernels[i] / 2})));
    in = o.channels[i];
  }
}

torch::Tensor TemporalEncoderImpl::forward(const torch::Tensor& audio) {
  BV_CHECK_MSG(audio.dim() == 3 && audio.size(1) == options.inChannels,
               "temporal encoder: expected [B, " + std::to_string(options.inChannels) + ", N]");
  torch::Tensor x = audio.unsqueeze(2);  // [B, 2, 1, N]
  for (const auto& block : *blocks) x = block->as<ConvBnAct>()->forward(x);
  return x.mean({2, 3});  // [B, C]: the time axis is already 1 for the default window
}

namespace {
std::int64_t convOut(std::int64_t size, int kernel, int stride, int padding) {
  return (size + 2 * padding - kernel) / stride + 1;
}
}  // namespace

SpectrogramEncoderImpl::SpectrogramEncoderImpl(const SpectrogramEncoderOptions& o) : options(o) {
  BV_CHECK_MSG(!o.channels.empty() && o.bins > 0 && o.frames > 0 && o.latentDim > 0,
               "spectrogram encoder: channels, bins, frames and latent size must be positive");
  blocks = register_module("blocks", torch::nn::ModuleList());
  int in = o.inChannels;
  std::int64_t h = o.bins, w = o.frames;
  for (std::size_t i = 0; i < o.channels.size(); ++i) {
    const int strideW = static_cast<int>(i) < o.frequencyOnlyStrides ? 1 : 2;
    blocks->push_back(ConvBnAct(torch::nn::Conv2dOptions(in, o.channels[i], 3).stride({2, strideW}).padding(1)));
    h = convOut(h, 3, 2, 1);
    w = convOut(w, 3, strideW, 1);
    in = o.channels[i];
  }
  flatSize = h * w * in;
  fc1 = register_module("fc1", torch::nn::Linear(flatSize, o.latentDim));
  fc2 = register_module("fc2", torch::nn::Linear(o.latentDim, o.latentDim));
}

torch::Tensor SpectrogramEncoderImpl::forward(const torch::Tensor& audio) {
  BV_CHECK_MSG(audio.dim() == 4 && audio.size(1) == options.inChannels && audio.size(2) == options.bins &&
                   audio.size(3) == options.frames,
               "spectrogram encoder: expected [B, " + std::to_string(options.inChannels) + ", " +
                   std::to_string(options.bins) + ", " + std::to_string(options.frames) + "]");
  torch::Tensor x = audio;
  for (const auto& block : *blocks) x = block->as<ConvBnAct>()->forward(x);
  const auto slope = F::LeakyReLUFuncOptions().negative_slope(kLeakySlope);
  x = F::leaky_relu(fc1(x.flatten(1)), slope);
  return F::leaky_relu(fc2(x), slope);
}

SoundToVisionImpl::SoundToVisionImpl(std::shared_ptr<EncoderBase> e, std::shared_ptr<GeneratorBase> g, int priorSize) {
  encoder = register_module("encoder", std::move(e));
  generator = register_module("generator", std::move(g));
  if (priorSize > 0) depthPrior = register_buffer("depth_prior", torch::zeros({1, 1, priorSize, priorSize}));
}

Images SoundToVisionImpl::forward(const torch::Tensor& audio) {
  Images out = generator->forward(encoder->forward(audio));
  if (depthPrior.defined()) out.depth = out.depth + depthPrior;
  return out;
}

std::int64_t parameterCount(const torch::nn::Module& module) {
  std::int64_t n = 0;
  for (const auto& p : module.parameters()) n += p.numel();
  return n;
}

SoundToVision buildSoundToVision(const ModelSpec& spec) {
  std::shared_ptr<EncoderBase> encoder;
  if (spec.input == dataset::AudioEncoding::Spectrogram) {
    BV_CHECK_EQ(spec.inputShape.size(), 3u);
    SpectrogramEncoderOptions o;
    o.inChannels = spec.inputShape[0];
    o.bins = spec.inputShape[1];
    o.frames = spec.inputShape[2];
    o.channels = spec.spectrogramChannels;
    o.latentDim = spec.latentDim;
    encoder = std::make_shared<SpectrogramEncoderImpl>(o);
  } else {
    BV_CHECK_EQ(spec.inputShape.size(), 2u);
    TemporalEncoderOptions o;
    o.inChannels = spec.inputShape[0];
    o.channels = spec.encoderChannels;
    o.kernels = spec.encoderKernels;
    o.strides = spec.encoderStrides;
    encoder = std::make_shared<TemporalEncoderImpl>(o);
  }
  std::shared_ptr<GeneratorBase> generator;
  const int latent = spec.generatorLatent();
  switch (spec.arch) {
    case Arch::Rrdb: {
      RrdbGeneratorOptions o;
      o.latentDim = latent;
      o.lowRes = spec.rrdbLowRes;
      o.outputSize = spec.outputSize;
      o.nf = spec.rrdbNf;
      o.gc = spec.rrdbGc;
      o.blocks = spec.rrdbBlocks;
      generator = std::make_shared<RrdbGeneratorImpl>(o);
      break;
    }
    case Arch::UNet: {
      UNetGeneratorOptions o;
      o.latentDim = latent;
      o.outputSize = spec.outputSize;
      o.width = spec.unetWidth;
      o.levels = spec.unetLevels;
      generator = std::make_shared<UNetGeneratorImpl>(o);
      break;
    }
    case Arch::Direct: {
      DirectGeneratorOptions o;
      o.latentDim = latent;
      o.outputSize = spec.outputSize;
      o.channels = spec.directChannels;
      generator = std::make_shared<DirectGeneratorImpl>(o);
      break;
    }
  }
  return SoundToVision(encoder, generator, spec.depthPrior ? spec.outputSize : 0);
}

PatchDiscriminator buildDiscriminator(const ModelSpec& spec) {
  DiscriminatorOptions o;
  o.ndf = spec.discNdf;
  o.layers = spec.discLayers;
  o.norm = spec.discSpectral ? DiscriminatorNorm::Spectral : DiscriminatorNorm::Batch;
  return PatchDiscriminator(o);
}

}  // namespace bv::model

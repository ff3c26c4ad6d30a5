#pragma once
// The networks of the seed paper ("BatVision with GCC-PHAT Features for Better Sound to Vision
// Predictions") and of the original BatVision, in libtorch. This header includes libtorch: it is
// for model/'s own sources and its tests, never for a header another module includes.
//
// Shapes (B = batch):
//   audio encoders   waveform / GCC-PHAT: [B, 2, N] (left, right)  -> latent [B, L]
//                    spectrogram:         [B, 2, F, T]              -> latent [B, L]
//   generators       latent [B, L] -> depth [B, 1, S, S] and grayscale [B, 1, S, S], S = outputSize
//   discriminator    depth [B, 1, S, S] -> patch scores [B, 1, P, P]
// Depth is normalised (depth / max_depth, nominally [0, 1]); the heads are linear (no squashing):
// evaluation clamps. Every width, depth and the output size is an option so that tests run tiny
// models; the defaults are the papers'.
//
// Parameter names (the keys of named_parameters() / named_buffers()) are the register_module
// names below; bench/reference_model.py builds the same names in PyTorch, so a state dict saved
// here loads there with load_state_dict(strict=True). LeakyReLU slopes are 0.2 throughout.
#include <torch/nn/module.h>
#include <torch/nn/modules/batchnorm.h>
#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "bv/model/spec.h"

namespace bv::model {

constexpr double kLeakySlope = 0.2;

// Conv2d + BatchNorm2d + LeakyReLU(0.2): BatVision's encode block.
struct ConvBnActImpl : torch::nn::Module {
  ConvBnActImpl(const torch::nn::Conv2dOptions& conv);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Conv2d conv{nullptr};
  torch::nn::BatchNorm2d bn{nullptr};
};
TORCH_MODULE(ConvBnAct);

// ---- audio encoders --------------------------------------------------------------------------

struct EncoderBase : torch::nn::Module {
  virtual torch::Tensor forward(const torch::Tensor& audio) = 0;
  virtual int latentDim() const = 0;
};

// BatVision's temporal-convolution encoder for waveforms and GCC-PHAT features. Block i is a 1 x k_i
// convolution (padding k_i / 2) with stride s_i along time, then BatchNorm and LeakyReLU. With the
// defaults and the 3200-sample window the time axis ends at length 1 (1601, 534, 179, 60, 21, 8, 3, 1);
// any other window ends at length T >= 1 and the encoder averages over it, so the latent is always
// [B, channels.back()].
struct TemporalEncoderOptions {
  int inChannels = 2;
  std::vector<int> channels{64, 64, 128, 256, 512, 512, 512, 1024};
  std::vector<int> kernels{228, 128, 64, 32, 16, 8, 4, 3};
  std::vector<int> strides{2, 3, 3, 3, 3, 3, 3, 3};
};

struct TemporalEncoderImpl : EncoderBase {
  explicit TemporalEncoderImpl(const TemporalEncoderOptions& options = {});
  torch::Tensor forward(const torch::Tensor& audio) override;  // [B, 2, N] -> [B, L]
  int latentDim() const override { return options.channels.back(); }
  TemporalEncoderOptions options;
  torch::nn::ModuleList blocks;  // "blocks.<i>.conv", "blocks.<i>.bn"
};
TORCH_MODULE(TemporalEncoder);

// BatVision's spectrogram encoder: 3x3 ConvBnAct blocks (stride (2, 1) on frequency for the first
// `frequencyOnlyStrides` blocks, then 2 on both axes), flattened, then two Linear + LeakyReLU layers
// to the latent. The flattened size follows from the input's bins x frames, given up front.
struct SpectrogramEncoderOptions {
  int inChannels = 2;
  int bins = 257;    // n_fft / 2 + 1
  int frames = 201;  // 1 + window / hop
  std::vector<int> channels{32, 64, 128, 256, 512, 512, 1024, 1024};
  int frequencyOnlyStrides = 3;
  int latentDim = 1024;
};

struct SpectrogramEncoderImpl : EncoderBase {
  explicit SpectrogramEncoderImpl(const SpectrogramEncoderOptions& options = {});
  torch::Tensor forward(const torch::Tensor& audio) override;  // [B, 2, F, T] -> [B, L]
  int latentDim() const override { return options.latentDim; }
  SpectrogramEncoderOptions options;
  torch::nn::ModuleList blocks;  // "blocks.<i>.conv", "blocks.<i>.bn"
  torch::nn::Linear fc1{nullptr}, fc2{nullptr};
  std::int64_t flatSize = 0;
};
TORCH_MODULE(SpectrogramEncoder);

// ---- generators ------------------------------------------------------------------------------

struct Images {
  torch::Tensor depth;      // [B, 1, S, S], normalised depth
  torch::Tensor grayscale;  // [B, 1, S, S], [0, 1] nominal
};

struct GeneratorBase : torch::nn::Module {
  virtual Images forward(const torch::Tensor& latent) = 0;
};

// ESRGAN's residual dense block: 5 3x3 convolutions, conv_i sees the input and all earlier outputs
// (nf + (i - 1) gc channels), conv1..4 give gc channels and a LeakyReLU, conv5 gives nf;
// out = x + residualScale * conv5(...). Parameters: sum_i 9 (nf + (i-1) gc) out_i + out_i.
struct DenseBlockImpl : torch::nn::Module {
  DenseBlockImpl(int nf, int gc, double residualScale);
  torch::Tensor forward(const torch::Tensor& x);
  double residualScale;
  torch::nn::Conv2d conv1{nullptr}, conv2{nullptr}, conv3{nullptr}, conv4{nullptr}, conv5{nullptr};
};
TORCH_MODULE(DenseBlock);

// Residual-in-residual dense block: x + residualScale * rdb3(rdb2(rdb1(x))).
struct RrdbImpl : torch::nn::Module {
  RrdbImpl(int nf, int gc, double residualScale);
  torch::Tensor forward(const torch::Tensor& x);
  double residualScale;
  DenseBlock rdb1{nullptr}, rdb2{nullptr}, rdb3{nullptr};
};
TORCH_MODULE(Rrdb);

// The seed's generator: fc (latent -> lowRes^2, LeakyReLU) reshaped to [B, 1, lowRes, lowRes],
// conv_first (1 -> nf), `blocks` RRDBs, conv_body, plus the skip from conv_first; then
// log2(outputSize / lowRes) stages of 2x nearest-neighbour upsampling + 3x3 conv + LeakyReLU; then per
// head a 3x3 conv + LeakyReLU and a 3x3 conv to one channel (depth_hr/depth_out, gray_hr/gray_out).
struct RrdbGeneratorOptions {
  int latentDim = 1024;
  int lowRes = 32;
  int outputSize = 128;
  int nf = 64;
  int gc = 32;
  int blocks = 8;
  double residualScale = 0.2;
};

struct RrdbGeneratorImpl : GeneratorBase {
  explicit RrdbGeneratorImpl(const RrdbGeneratorOptions& options = {});
  Images forward(const torch::Tensor& latent) override;
  RrdbGeneratorOptions options;
  torch::nn::Linear fc{nullptr};
  torch::nn::Conv2d conv_first{nullptr}, conv_body{nullptr};
  torch::nn::ModuleList body, ups;
  torch::nn::Conv2d depth_hr{nullptr}, depth_out{nullptr}, gray_hr{nullptr}, gray_out{nullptr};
};
TORCH_MODULE(RrdbGenerator);

// BatVision's U-Net on the latent reshaped to [B, 1, r, r] (r^2 = latentDim): a stem of two
// ConvBnAct at r, `levels` - 1 max-pool + ConvBnAct levels and a bottleneck, widths
// width * min(2^i, 4) and twice the last for the bottleneck; back up with ConvTranspose2d(4, 2, 1)
// + concatenation with the skip + ConvBnAct per level; then log2(outputSize / r) stages of
// ConvTranspose2d + ConvBnAct at `width` channels; 1x1 convs to depth and grayscale.
struct UNetGeneratorOptions {
  int latentDim = 1024;
  int outputSize = 128;
  int width = 64;
  int levels = 4;
};

struct UNetGeneratorImpl : GeneratorBase {
  explicit UNetGeneratorImpl(const UNetGeneratorOptions& options = {});
  Images forward(const torch::Tensor& latent) override;
  UNetGeneratorOptions options;
  int side = 0;                  // r
  torch::nn::ModuleList down;    // stem0, stem1, then one ConvBnAct per level, then the bottleneck
  torch::nn::ModuleList upconv;  // ConvTranspose2d per level, deepest first
  torch::nn::ModuleList upmix;   // ConvBnAct after each concatenation
  torch::nn::ModuleList extra;   // (ConvTranspose2d, ConvBnAct) pairs to reach outputSize
  torch::nn::Conv2d depth_out{nullptr}, gray_out{nullptr};
};
TORCH_MODULE(UNetGenerator);

// BatVision's direct upsampler: the latent as [B, L, 1, 1], ConvTranspose2d(4, 1, 0) to 4x4, then
// ConvTranspose2d(4, 2, 1) doublings up to outputSize, each followed by BatchNorm + LeakyReLU and a
// 3x3 ConvBnAct; 1x1 convs to depth and grayscale. channels.size() must be log2(outputSize) - 1.
struct DirectGeneratorOptions {
  int latentDim = 1024;
  int outputSize = 128;
  std::vector<int> channels{512, 512, 256, 128, 128, 64};
};

struct DirectGeneratorImpl : GeneratorBase {
  explicit DirectGeneratorImpl(const DirectGeneratorOptions& options = {});
  Images forward(const torch::Tensor& latent) override;
  DirectGeneratorOptions options;
  torch::nn::ModuleList up;   // ConvTranspose2d per stage
  torch::nn::ModuleList bn;   // BatchNorm2d per stage
  torch::nn::ModuleList mix;  // ConvBnAct per stage
  torch::nn::Conv2d depth_out{nullptr}, gray_out{nullptr};
};
TORCH_MODULE(DirectGenerator);

// ---- discriminator ---------------------------------------------------------------------------

// A convolution whose weight is divided by its largest singular value (Miyato et al. 2018), as
// PyTorch's torch.nn.utils.spectral_norm does: the parameter weight_orig [out, in, kh, kw] viewed as
// W [out, in kh kw]; buffers weight_u [out] and weight_v [in kh kw]. In training mode each forward
// first runs `powerIterations` steps (no gradient) v = normalise(W^T u), u = normalise(W v), then
// sigma = u . (W v) with the gradient flowing through sigma; in eval mode u and v are used as
// stored. u and v start as normalised N(0, 1) draws from torch's generator. eps = 1e-12.
struct SpectralNormConv2dImpl : torch::nn::Module {
  SpectralNormConv2dImpl(const torch::nn::Conv2dOptions& options, int powerIterations = 1);
  torch::Tensor forward(const torch::Tensor& x);
  // W / sigma with the current u, v (no power iteration).
  torch::Tensor normalisedWeight() const;
  torch::nn::Conv2dOptions options;
  int powerIterations;
  torch::Tensor weight_orig, bias, weight_u, weight_v;
};
TORCH_MODULE(SpectralNormConv2d);

enum class DiscriminatorNorm { Spectral, Batch };

// pix2pix's PatchGAN ("NLayerDiscriminator") on the depth map: conv(4, 2, 1) in -> ndf + LeakyReLU;
// layers - 1 convs (4, 2, 1) to ndf * min(2^i, 8); one conv (4, 1, 1) to ndf * min(2^layers, 8); each
// of these with its normalisation and LeakyReLU; a final conv (4, 1, 1) to one channel. Spectral:
// every conv is a SpectralNormConv2d with bias, no other normalisation (the seed's). Batch: plain
// convs, BatchNorm2d after the middle ones, which then have no bias (BatVision's / pix2pix's).
// For a 128x128 input with 3 layers the output is [B, 1, 14, 14].
struct DiscriminatorOptions {
  int inChannels = 1;
  int ndf = 64;
  int layers = 3;
  DiscriminatorNorm norm = DiscriminatorNorm::Spectral;
};

struct PatchDiscriminatorImpl : torch::nn::Module {
  explicit PatchDiscriminatorImpl(const DiscriminatorOptions& options = {});
  torch::Tensor forward(const torch::Tensor& depth);
  DiscriminatorOptions options;
  torch::nn::ModuleList convs;  // "convs.<i>": SpectralNormConv2d or Conv2d
  torch::nn::ModuleList norms;  // BatchNorm2d for the middle convs (Batch only)
};
TORCH_MODULE(PatchDiscriminator);

// ---- the whole generator side ----------------------------------------------------------------

// Audio encoder + image generator: what is trained with L1 (and the GAN), what predict runs.
struct SoundToVisionImpl : torch::nn::Module {
  // `priorSize` > 0: a buffer "depth_prior" [1, 1, size, size] (zeros until set) is added to the
  // generator's depth (ModelSpec::depthPrior).
  SoundToVisionImpl(std::shared_ptr<EncoderBase> encoder, std::shared_ptr<GeneratorBase> generator, int priorSize = 0);
  Images forward(const torch::Tensor& audio);
  std::shared_ptr<EncoderBase> encoder;      // "encoder"
  std::shared_ptr<GeneratorBase> generator;  // "generator"
  torch::Tensor depthPrior;                  // "depth_prior" (undefined without the prior)
};
TORCH_MODULE(SoundToVision);

std::int64_t parameterCount(const torch::nn::Module& module);

// The networks a spec describes (spec.inputShape must be set; the spec must be valid).
SoundToVision buildSoundToVision(const ModelSpec& spec);
PatchDiscriminator buildDiscriminator(const ModelSpec& spec);

}  // namespace bv::model

// Shapes and parameter counts of every network, and the spectral normalisation's contract.
#include "bv/model/torch/networks.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "bv/core/error.h"

#include "tiny_spec.h"

namespace bv::model {
namespace {

// Closed form: 3x3 conv with bias from `in` to `out` channels.
std::int64_t conv3Params(std::int64_t in, std::int64_t out) {
  return 9 * in * out + out;
}

std::int64_t denseBlockParams(int nf, int gc) {
  std::int64_t n = 0;
  for (int i = 0; i < 4; ++i) n += conv3Params(nf + i * gc, gc);
  return n + conv3Params(nf + 4 * gc, nf);
}

TEST(Networks, DenseBlockAndRrdbParameterCountsAreTheClosedForm) {
  EXPECT_EQ(denseBlockParams(64, 32), 239808);
  EXPECT_EQ(parameterCount(*DenseBlock(64, 32, 0.2)), 239808);
  EXPECT_EQ(parameterCount(*Rrdb(64, 32, 0.2)), 719424);
  EXPECT_EQ(parameterCount(*Rrdb(8, 4, 0.2)), 3 * denseBlockParams(8, 4));
}

TEST(Networks, FullSizeParameterCounts) {
  // The full-size networks, counted in closed form (weights + biases + BatchNorm affine).
  TemporalEncoder encoder;
  std::int64_t expected = 0;
  const std::vector<int> ch{64, 64, 128, 256, 512, 512, 512, 1024}, k{228, 128, 64, 32, 16, 8, 4, 3};
  int in = 2;
  for (std::size_t i = 0; i < ch.size(); ++i) {
    expected += std::int64_t(in) * ch[i] * k[i] + ch[i] + 2 * ch[i];
    in = ch[i];
  }
  EXPECT_EQ(parameterCount(*encoder), expected);
  EXPECT_NEAR(static_cast<double>(expected), 8.95e6, 0.01e6);  // the reference's 8.95 M

  RrdbGenerator generator;
  const std::int64_t gen = (1024 * 1024 + 1024) + conv3Params(1, 64) + 8 * 719424 + conv3Params(64, 64) +
                           2 * conv3Params(64, 64) + 2 * (conv3Params(64, 64) + conv3Params(64, 1));
  EXPECT_EQ(parameterCount(*generator), gen);

  PatchDiscriminator disc;
  const std::int64_t d =
      (16 * 1 * 64 + 64) + (16 * 64 * 128 + 128) + (16 * 128 * 256 + 256) + (16 * 256 * 512 + 512) + (16 * 512 * 1 + 1);
  EXPECT_EQ(parameterCount(*disc), d);
  EXPECT_NEAR(static_cast<double>(d), 2.76e6, 0.01e6);  // the reference's 2.76 M
}

using testing::tinySpec;

TEST(Networks, ShapesThroughEveryEncodingAndGenerator) {
  torch::manual_seed(0);
  for (auto input :
       {dataset::AudioEncoding::Waveform, dataset::AudioEncoding::GccPhat, dataset::AudioEncoding::Spectrogram}) {
    for (auto arch : {Arch::Rrdb, Arch::UNet, Arch::Direct}) {
      SCOPED_TRACE(std::string(inputName(input)) + " " + archName(arch));
      ModelSpec spec = tinySpec(input, arch);
      ASSERT_NO_THROW(spec.validate("test"));
      SoundToVision net = buildSoundToVision(spec);
      std::vector<std::int64_t> shape{3};
      for (int d : spec.inputShape) shape.push_back(d);
      const Images out = net->forward(torch::randn(shape));
      EXPECT_EQ(out.depth.sizes(), (std::vector<std::int64_t>{3, 1, 32, 32}));
      EXPECT_EQ(out.grayscale.sizes(), (std::vector<std::int64_t>{3, 1, 32, 32}));
      EXPECT_EQ(net->encoder->forward(torch::randn(shape)).sizes(),
                (std::vector<std::int64_t>{3, spec.generatorLatent()}));
    }
  }
}

TEST(Networks, FullSizeShapes) {
  torch::manual_seed(0);
  torch::NoGradGuard noGrad;
  TemporalEncoder encoder;
  encoder->eval();
  const torch::Tensor latent = encoder->forward(torch::randn({1, 2, 3200}));
  EXPECT_EQ(latent.sizes(), (std::vector<std::int64_t>{1, 1024}));
  // The default window reaches a time length of exactly 1 (no averaging needed).
  torch::Tensor x = torch::randn({1, 2, 3200}).unsqueeze(2);
  for (const auto& b : *encoder->blocks) x = b->as<ConvBnAct>()->forward(x);
  EXPECT_EQ(x.size(3), 1);
  for (auto arch : {Arch::Rrdb, Arch::UNet, Arch::Direct}) {
    ModelSpec spec;
    spec.arch = arch;
    spec.inputShape = {2, 3200};
    spec.validate("test");
    SoundToVision net = buildSoundToVision(spec);
    net->eval();
    EXPECT_EQ(net->generator->forward(latent).depth.sizes(), (std::vector<std::int64_t>{1, 1, 128, 128}));
  }
  SpectrogramEncoder spec;
  spec->eval();
  EXPECT_EQ(spec->forward(torch::randn({1, 2, 257, 201})).sizes(), (std::vector<std::int64_t>{1, 1024}));
  PatchDiscriminator disc;
  EXPECT_EQ(disc->forward(torch::randn({2, 1, 128, 128})).sizes(), (std::vector<std::int64_t>{2, 1, 14, 14}));
  PatchDiscriminator bn(DiscriminatorOptions{1, 64, 3, DiscriminatorNorm::Batch});
  EXPECT_EQ(bn->forward(torch::randn({2, 1, 128, 128})).sizes(), (std::vector<std::int64_t>{2, 1, 14, 14}));
}

TEST(Networks, SpecRejectsSizesThatDoNotFit) {
  ModelSpec s = tinySpec(dataset::AudioEncoding::GccPhat, Arch::Rrdb);
  s.rrdbLowRes = 12;
  EXPECT_THROW(s.validate("t"), InputError);
  s = tinySpec(dataset::AudioEncoding::GccPhat, Arch::UNet);
  s.encoderChannels.back() = 60;  // not a square
  EXPECT_THROW(s.validate("t"), InputError);
  s = tinySpec(dataset::AudioEncoding::GccPhat, Arch::Direct);
  s.directChannels.pop_back();
  EXPECT_THROW(s.validate("t"), InputError);
  s = tinySpec(dataset::AudioEncoding::GccPhat, Arch::Rrdb);
  const ModelSpec back = ModelSpec::fromJson(s.toJson(), "t");
  EXPECT_EQ(back.toJson(), s.toJson());
}

TEST(SpectralNorm, LargestSingularValueOfTheNormalisedWeightIsOne) {
  torch::manual_seed(3);
  SpectralNormConv2d conv(torch::nn::Conv2dOptions(16, 32, 4).stride(2).padding(1));
  conv->train();
  const torch::Tensor x = torch::randn({2, 16, 16, 16});
  for (int i = 0; i < 50; ++i) conv->forward(x);
  const torch::Tensor w = conv->normalisedWeight().reshape({32, -1});
  const double sigmaMax = std::get<1>(torch::svd(w)).max().item<double>();
  EXPECT_NEAR(sigmaMax, 1.0, 1e-3);
  // The original weight's own spectral norm is not 1 (the normalisation is doing the work).
  const double sigmaOrig = std::get<1>(torch::svd(conv->weight_orig.reshape({32, -1}))).max().item<double>();
  EXPECT_GT(std::abs(sigmaOrig - 1.0), 0.05);
  // Eval mode leaves u and v alone.
  conv->eval();
  const torch::Tensor u = conv->weight_u.clone();
  conv->forward(x);
  EXPECT_TRUE(torch::equal(u, conv->weight_u));
}

TEST(SpectralNorm, GradientThroughSigmaMatchesFiniteDifferences) {
  torch::manual_seed(5);
  SpectralNormConv2d conv(torch::nn::Conv2dOptions(3, 4, 3).padding(1));
  conv->to(torch::kFloat64);
  conv->train();
  const torch::Tensor x = torch::randn({2, 3, 6, 6}, torch::kFloat64);
  for (int i = 0; i < 30; ++i) conv->forward(x);  // converge u, v
  conv->eval();                                   // u, v fixed: the function of W is then smooth
  const torch::Tensor r = torch::randn({2, 4, 6, 6}, torch::kFloat64);
  auto loss = [&] { return (conv->forward(x) * r).sum(); };
  conv->zero_grad();
  loss().backward();
  const torch::Tensor grad = conv->weight_orig.grad().clone().flatten();
  torch::Tensor flat = conv->weight_orig.detach().view({-1});
  const double h = 1e-6;
  double worst = 0;
  for (std::int64_t i = 0; i < flat.numel(); i += 7) {
    torch::NoGradGuard noGrad;
    const double orig = flat[i].item<double>();
    flat[i] = orig + h;
    const double up = loss().item<double>();
    flat[i] = orig - h;
    const double down = loss().item<double>();
    flat[i] = orig;
    const double fd = (up - down) / (2 * h);
    worst = std::max(worst, std::abs(fd - grad[i].item<double>()) / (std::abs(fd) + 1e-6));
  }
  EXPECT_LT(worst, 1e-5);
  // The same loss with sigma held constant has another gradient: the sigma term matters, so the
  // comparison above could fail.
  torch::Tensor w = conv->weight_orig.detach().clone().requires_grad_(true);
  const torch::Tensor sigma = torch::dot(conv->weight_u, torch::mv(w.detach().reshape({4, -1}), conv->weight_v));
  const torch::Tensor y = torch::nn::functional::conv2d(
      x, w / sigma, torch::nn::functional::Conv2dFuncOptions().padding(1).bias(conv->bias.detach()));
  (y * r).sum().backward();
  EXPECT_GT((w.grad().flatten() - grad).abs().max().item<double>(), 1e-3 * grad.abs().max().item<double>());
}

}  // namespace
}  // namespace bv::model

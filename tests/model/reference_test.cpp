// The C++ networks equal the PyTorch reference (bench/reference_model.py): the same weights, exported
// from here and loaded there with load_state_dict(strict=True), give the same outputs, and the same
// BatchNorm running statistics and spectral-norm u, v after a training-mode forward, within 1e-4
// relative, for every encoder, generator and discriminator, in eval and in train mode. Then the
// opposite direction: weights initialised in Python load here and give Python's outputs.
//
// One Python process checks every case (the exported folders under one temporary directory).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <torch/csrc/jit/serialization/pickle.h>
#include <torch/torch.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "bv/model/spec.h"
#include "bv/model/torch/networks.h"

#include "tiny_spec.h"

namespace bv::model {
namespace {

namespace fs = std::filesystem;
using Tensors = std::map<std::string, torch::Tensor>;

constexpr double kTolerance = 1e-4;              // the same as reference_model.py's TOLERANCE
const char* const kPython = "/usr/bin/python3";  // Debian's, the one python3-torch installs into

// ---- the cases ---------------------------------------------------------------------------------

// A module and its forward, outputs named as reference_model.py names them.
struct Net {
  std::shared_ptr<torch::nn::Module> module;
  std::function<Tensors(const torch::Tensor&)> forward;
};

template <class Holder>
Net makeNet(Holder holder) {
  Net net;
  net.module = holder.ptr();
  net.forward = [holder](const torch::Tensor& x) mutable {
    auto out = holder->forward(x);
    if constexpr (std::is_same_v<decltype(out), Images>)
      return Tensors{{"depth", out.depth}, {"grayscale", out.grayscale}};
    else
      return Tensors{{"out", out}};
  };
  return net;
}

struct Case {
  std::string name;
  std::string description;  // module.json without "mode"
  std::function<Net()> build;
  std::vector<std::int64_t> inputShape;
  bool unitInput = false;  // rand in [0, 1) (depth maps) instead of randn
};

std::string ints(const std::vector<int>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + std::to_string(v[i]);
  return s + "]";
}

ModelSpec smallSpec(dataset::AudioEncoding input, Arch arch) {
  return testing::tinySpec(input, arch, 2);
}

std::vector<Case> cases() {
  constexpr int kBatch = 3;  // > 1: training-mode BatchNorm needs several values per channel
  std::vector<Case> all;
  {
    TemporalEncoderOptions o;
    o.channels = {8, 8, 16, 16, 32, 32, 32, 64};  // the default kernels and strides: T ends at 1
    all.push_back({"temporal_encoder",
                   R"({"module": "TemporalEncoder", "options": {"in_channels": 2, "channels": )" + ints(o.channels) +
                       R"(, "kernels": )" + ints(o.kernels) + R"(, "strides": )" + ints(o.strides) + "}}",
                   [o] { return makeNet(TemporalEncoder(o)); },
                   {kBatch, 2, 3200}});
    TemporalEncoderOptions shortWindow = o;  // a 5000-sample window ends at T = 2: the mean matters
    all.push_back({"temporal_encoder_mean_over_time",
                   R"({"module": "TemporalEncoder", "options": {"in_channels": 2, "channels": )" + ints(o.channels) +
                       R"(, "kernels": )" + ints(o.kernels) + R"(, "strides": )" + ints(o.strides) + "}}",
                   [shortWindow] { return makeNet(TemporalEncoder(shortWindow)); },
                   {kBatch, 2, 5000}});
  }
  {
    SpectrogramEncoderOptions o;
    o.channels = {4, 8, 8, 16, 16, 32, 32, 32};
    o.latentDim = 64;
    all.push_back({"spectrogram_encoder",
                   R"({"module": "SpectrogramEncoder", "options": {"in_channels": 2, "bins": 257, "frames": 201, )"
                   R"("channels": )" +
                       ints(o.channels) + R"(, "frequency_only_strides": 3, "latent_dim": 64}})",
                   [o] { return makeNet(SpectrogramEncoder(o)); },
                   {kBatch, 2, 257, 201}});
  }
  {
    RrdbGeneratorOptions o;
    o.latentDim = 64;
    o.lowRes = 8;
    o.outputSize = 32;
    o.nf = 8;
    o.gc = 4;
    o.blocks = 2;
    all.push_back({"rrdb_generator",
                   R"({"module": "RrdbGenerator", "options": {"latent_dim": 64, "low_res": 8, "output_size": 32, )"
                   R"("nf": 8, "gc": 4, "blocks": 2, "residual_scale": 0.2}})",
                   [o] { return makeNet(RrdbGenerator(o)); },
                   {kBatch, 64}});
  }
  {
    UNetGeneratorOptions o;
    o.latentDim = 64;
    o.outputSize = 32;
    o.width = 4;
    o.levels = 2;
    all.push_back(
        {"unet_generator",
         R"({"module": "UNetGenerator", "options": {"latent_dim": 64, "output_size": 32, "width": 4, "levels": 2}})",
         [o] { return makeNet(UNetGenerator(o)); },
         {kBatch, 64}});
  }
  {
    DirectGeneratorOptions o;
    o.latentDim = 64;
    o.outputSize = 32;
    o.channels = {16, 16, 8, 8};
    all.push_back({"direct_generator",
                   R"({"module": "DirectGenerator", "options": {"latent_dim": 64, "output_size": 32, "channels": )" +
                       ints(o.channels) + "}}",
                   [o] { return makeNet(DirectGenerator(o)); },
                   {kBatch, 64}});
  }
  // The whole generator side through ModelSpec::toJson() and build_from_spec: the seed's (GCC-PHAT +
  // RRDB) and the two other encodings with BatVision's generators.
  const std::array<std::pair<dataset::AudioEncoding, Arch>, 3> wholes{
      {{dataset::AudioEncoding::GccPhat, Arch::Rrdb},
       {dataset::AudioEncoding::Spectrogram, Arch::UNet},
       {dataset::AudioEncoding::Waveform, Arch::Direct}}};
  for (const auto& [input, arch] : wholes) {
    const ModelSpec spec = smallSpec(input, arch);
    std::vector<std::int64_t> shape{kBatch};
    for (int d : spec.inputShape) shape.push_back(d);
    all.push_back({std::string("sound_to_vision_") + inputName(input) + "_" + archName(arch),
                   R"({"module": "SoundToVision", "spec": )" + spec.toJson() + "}",
                   [spec] { return makeNet(buildSoundToVision(spec)); }, shape});
  }
  {
    // The depth prior: a buffer added to the depth output, here a random image (as the training
    // split's mean image would be), carried to Python with the state dict.
    ModelSpec spec = smallSpec(dataset::AudioEncoding::GccPhat, Arch::Rrdb);
    spec.depthPrior = true;
    std::vector<std::int64_t> shape{kBatch};
    for (int d : spec.inputShape) shape.push_back(d);
    all.push_back({"sound_to_vision_depth_prior", R"({"module": "SoundToVision", "spec": )" + spec.toJson() + "}",
                   [spec] {
                     SoundToVision net = buildSoundToVision(spec);
                     torch::NoGradGuard noGrad;
                     net->depthPrior.copy_(torch::rand_like(net->depthPrior));
                     return makeNet(net);
                   },
                   shape});
  }
  {
    const ModelSpec spec = smallSpec(dataset::AudioEncoding::GccPhat, Arch::Rrdb);  // disc_norm spectral
    all.push_back({"patchgan_spectral",
                   R"({"module": "PatchDiscriminator", "spec": )" + spec.toJson() + "}",
                   [spec] { return makeNet(buildDiscriminator(spec)); },
                   {kBatch, 1, 32, 32},
                   true});
    const DiscriminatorOptions o{1, 8, 3, DiscriminatorNorm::Batch};
    all.push_back(
        {"patchgan_batchnorm",
         R"({"module": "PatchDiscriminator", "options": {"in_channels": 1, "ndf": 8, "layers": 3, "norm": "batch"}})",
         [o] { return makeNet(PatchDiscriminator(o)); },
         {kBatch, 1, 32, 32},
         true});
  }
  return all;
}

// ---- helpers -----------------------------------------------------------------------------------

// Realistic normalisation state before the export: random BatchNorm affine parameters (the
// defaults 1 and 0 would let a swapped weight and bias pass), running statistics equal to one
// training batch's (BatchNorm momentum 1 for one training-mode forward on another input: with the
// initial 0 and 1, eval mode would not normalise, the signal would fade with depth and a wrong
// early layer would hardly move the outputs), and spectral-norm u, v after one power iteration
// (sigma = u . W v is then positive; the initial random u, v can give any sign).
void calibrateNorms(Net& net, const torch::Tensor& calibrationInput) {
  torch::NoGradGuard noGrad;
  std::vector<torch::nn::BatchNorm2dImpl*> norms;
  for (const auto& m : net.module->modules()) {
    if (auto* bn = m->as<torch::nn::BatchNorm2d>()) {
      bn->weight.copy_(torch::rand_like(bn->weight) + 0.5);
      bn->bias.copy_(torch::randn_like(bn->bias) * 0.1);
      norms.push_back(bn);
    }
  }
  for (auto* bn : norms) bn->options.momentum(1.0);
  net.module->train(true);
  net.forward(calibrationInput);
  for (auto* bn : norms) bn->options.momentum(0.1);  // the default, PyTorch's too
}

Tensors stateOf(const torch::nn::Module& module) {
  Tensors state;
  for (const auto& p : module.named_parameters()) state[p.key()] = p.value().detach().clone();
  for (const auto& b : module.named_buffers()) state[b.key()] = b.value().detach().clone();
  return state;
}

void save(const Tensors& tensors, const fs::path& path) {
  c10::Dict<std::string, at::Tensor> dict;
  for (const auto& [k, v] : tensors) dict.insert(k, v.detach().contiguous());
  const std::vector<char> bytes = torch::jit::pickle_save(c10::IValue(dict));
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << path;
}

Tensors load(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  Tensors tensors;
  if (bytes.empty()) return tensors;
  for (const auto& e : torch::jit::pickle_load(bytes).toGenericDict())
    tensors[e.key().toStringRef()] = e.value().toTensor();
  return tensors;
}

void writeText(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

// max |a - ref| / max |ref| (see reference_model.py's compare_tensors for why not elementwise);
// integer tensors must be equal. Infinity on a shape mismatch.
double relativeError(const torch::Tensor& a, const torch::Tensor& ref) {
  const double inf = std::numeric_limits<double>::infinity();
  if (a.sizes() != ref.sizes()) return inf;
  if (!ref.is_floating_point()) return torch::equal(a, ref) ? 0.0 : inf;
  if (ref.numel() == 0) return 0.0;
  const double scale = ref.abs().max().item<double>();
  const double diff = (a.to(torch::kFloat64) - ref.to(torch::kFloat64)).abs().max().item<double>();
  if (scale == 0.0) return diff == 0.0 ? 0.0 : inf;
  return diff / scale;
}

// The worst error over the tensors of `ref`; a key missing from `a` is infinite.
double worstError(const Tensors& a, const Tensors& ref, std::string* worstKey) {
  double worst = a.size() == ref.size() ? 0.0 : std::numeric_limits<double>::infinity();
  for (const auto& [k, v] : ref) {
    const auto it = a.find(k);
    const double e = it == a.end() ? std::numeric_limits<double>::infinity() : relativeError(it->second, v);
    if (e > worst || (worstKey->empty() && e == worst)) *worstKey = k;
    worst = std::max(worst, e);
  }
  return worst;
}

// Runs a shell command; its exit status and its output (stdout and stderr).
int runCommand(const std::string& command, std::string* output) {
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return -1;
  std::array<char, 4096> buffer{};
  std::size_t n = 0;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) output->append(buffer.data(), n);
  const int status = pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string quoted(const std::string& s) {
  return "'" + s + "'";
}

torch::Tensor randomInput(const Case& c) {
  return c.unitInput ? torch::rand(c.inputShape) : torch::randn(c.inputShape);
}

// A fresh module from its seed, its norms calibrated (see calibrateNorms).
Net buildCase(const Case& c, std::uint64_t seed) {
  torch::manual_seed(seed);
  Net net = c.build();
  calibrateNorms(net, randomInput(c));
  return net;
}

torch::Tensor inputOf(const Case& c, std::uint64_t seed) {
  torch::manual_seed(seed + 1000);
  return randomInput(c);
}

// ---- the test ----------------------------------------------------------------------------------

TEST(Reference, CppNetworksEqualThePythonReference) {
  std::string probe;
  ASSERT_EQ(runCommand(std::string(kPython) + " -c 'import torch'", &probe), 0)
      << kPython << " cannot import torch: apt-get install python3-torch (scripts/install-deps.sh installs it). "
      << probe;

  const fs::path dir =
      fs::temp_directory_path() / ("bv_reference_" + std::to_string(::getpid()) + "_" +
                                   std::to_string(std::chrono::steady_clock::now().time_since_epoch().count()));
  fs::create_directories(dir);

  // C++ exports: weights, input, outputs, and the state after the forward.
  const std::vector<Case> all = cases();
  std::uint64_t seed = 1;
  for (const Case& c : all) {
    for (const bool train : {false, true}) {
      ++seed;
      const std::string name = c.name + (train ? "_train" : "_eval");
      SCOPED_TRACE(name);
      const fs::path caseDir = dir / name;
      fs::create_directories(caseDir);
      Net net = buildCase(c, seed);
      net.module->train(train);
      const torch::Tensor x = inputOf(c, seed);
      save(stateOf(*net.module), caseDir / "state.pt");
      Tensors out;
      if (train) {
        out = net.forward(x);
      } else {
        torch::NoGradGuard noGrad;
        out = net.forward(x);
      }
      save(out, caseDir / "output.pt");
      save(stateOf(*net.module), caseDir / "state_after.pt");
      save({{"x", x}}, caseDir / "input.pt");
      std::string description = c.description;
      description.insert(1, std::string(R"("mode": ")") + (train ? "train" : "eval") + "\", ");
      writeText(caseDir / "module.json", description);
    }
  }

  // Python checks every case in one process and prints the errors per tensor.
  std::string report;
  const int rc =
      runCommand(std::string(kPython) + " " + quoted(std::string(BV_SOURCE_DIR) + "/bench/reference_model.py") +
                     " check " + quoted(dir.string()),
                 &report);
  std::cout << report;
  ASSERT_EQ(rc, 0) << "the C++ networks differ from bench/reference_model.py (cases kept in " << dir << "):\n"
                   << report;

  // The opposite direction: Python's own initialisation (py_state.pt) loads here and gives Python's
  // outputs and after-forward state.
  seed = 1;
  for (const Case& c : all) {
    for (const bool train : {false, true}) {
      ++seed;
      const std::string name = c.name + (train ? "_train" : "_eval");
      SCOPED_TRACE(name + " (Python's weights)");
      const fs::path caseDir = dir / name;
      const Tensors pyState = load(caseDir / "py_state.pt");
      const Tensors pyOut = load(caseDir / "py_output.pt");
      const Tensors pyAfter = load(caseDir / "py_state_after.pt");
      const Tensors x = load(caseDir / "input.pt");
      ASSERT_FALSE(pyState.empty());
      ASSERT_EQ(x.count("x"), 1u);

      Net net = buildCase(c, seed);
      net.module->train(train);
      auto forward = [&] {
        if (train) return net.forward(x.at("x"));
        torch::NoGradGuard noGrad;
        return net.forward(x.at("x"));
      };
      {
        // Before loading, this module's own weights give other outputs: the comparison below can fail.
        std::string key;
        EXPECT_GT(worstError(forward(), pyOut, &key), 100 * kTolerance);
      }
      net = buildCase(c, seed);
      net.module->train(train);
      {
        torch::NoGradGuard noGrad;
        std::size_t loaded = 0;
        for (auto& p : net.module->named_parameters()) {
          ASSERT_EQ(pyState.count(p.key()), 1u) << p.key();
          p.value().copy_(pyState.at(p.key()));
          ++loaded;
        }
        for (auto& b : net.module->named_buffers()) {
          ASSERT_EQ(pyState.count(b.key()), 1u) << b.key();
          b.value().copy_(pyState.at(b.key()));
          ++loaded;
        }
        ASSERT_EQ(loaded, pyState.size()) << "Python's state dict has names the C++ module lacks";
      }
      std::string outKey, afterKey;
      const double outErr = worstError(forward(), pyOut, &outKey);
      const double afterErr = worstError(stateOf(*net.module), pyAfter, &afterKey);
      EXPECT_LE(outErr, kTolerance) << "output " << outKey;
      EXPECT_LE(afterErr, kTolerance) << "after-forward " << afterKey;
      std::cout << "python -> c++ " << name << ": outputs " << outErr << ", state after forward " << afterErr << "\n";
    }
  }

  if (!HasFailure()) fs::remove_all(dir);
}

}  // namespace
}  // namespace bv::model

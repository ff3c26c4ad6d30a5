#include "bv/model/spec.h"

#include <nlohmann/json.hpp>

#include "bv/core/error.h"

namespace bv::model {

using Json = nlohmann::json;

const char* archName(Arch arch) {
  switch (arch) {
    case Arch::Rrdb:
      return "rrdb";
    case Arch::UNet:
      return "unet";
    case Arch::Direct:
      return "direct";
  }
  return "?";
}

Arch parseArch(const std::string& name, const std::string& source) {
  if (name == "rrdb") return Arch::Rrdb;
  if (name == "unet") return Arch::UNet;
  if (name == "direct") return Arch::Direct;
  throw InputError("unknown architecture '" + name + "'", {source, "arch", "one of rrdb|unet|direct"});
}

dataset::AudioEncoding parseInputName(const std::string& name, const std::string& source) {
  if (name == "gcc" || name == "gcc_phat") return dataset::AudioEncoding::GccPhat;
  if (name == "waveform") return dataset::AudioEncoding::Waveform;
  if (name == "spectrogram") return dataset::AudioEncoding::Spectrogram;
  if (name == "envelope") return dataset::AudioEncoding::Envelope;
  throw InputError("unknown input encoding '" + name + "'",
                   {source, "input", "one of gcc|waveform|spectrogram|envelope"});
}

const char* inputName(dataset::AudioEncoding encoding) {
  switch (encoding) {
    case dataset::AudioEncoding::GccPhat:
      return "gcc";
    case dataset::AudioEncoding::Waveform:
      return "waveform";
    case dataset::AudioEncoding::Spectrogram:
      return "spectrogram";
    case dataset::AudioEncoding::Envelope:
      return "envelope";
  }
  return "?";
}

int ModelSpec::generatorLatent() const {
  return input == dataset::AudioEncoding::Spectrogram ? latentDim : encoderChannels.back();
}

namespace {

bool isPowerOfTwoMultiple(int from, int to) {
  if (from <= 0 || to < from || to % from != 0) return false;
  const int r = to / from;
  return (r & (r - 1)) == 0;
}

void need(bool ok, const std::string& source, const std::string& key, const std::string& message,
          const std::string& expected) {
  if (!ok) throw ConfigError(message, {source, key, expected});
}

bool allPositive(const std::vector<int>& v) {
  if (v.empty()) return false;
  for (int x : v)
    if (x <= 0) return false;
  return true;
}

}  // namespace

void ModelSpec::validate(const std::string& source) const {
  need(outputSize >= 4 && outputSize <= 1024, source, "model.output_size", "out of range", "4 .. 1024");
  need(latentDim > 0, source, "model.latent_dim", "must be positive", "an integer > 0");
  need(allPositive(encoderChannels) && encoderChannels.size() == encoderKernels.size() &&
           encoderChannels.size() == encoderStrides.size() && allPositive(encoderKernels) &&
           allPositive(encoderStrides),
       source, "model.encoder_channels", "encoder_channels, encoder_kernels and encoder_strides must be positive",
       "one entry per block in each");
  need(allPositive(spectrogramChannels), source, "model.spectrogram_channels", "must be positive integers",
       "a non-empty array");
  need(isPowerOfTwoMultiple(rrdbLowRes, outputSize), source, "model.rrdb_low_res",
       "output_size " + std::to_string(outputSize) + " is not rrdb_low_res times a power of two", "e.g. 32 for 128");
  need(rrdbNf > 0 && rrdbGc > 0 && rrdbBlocks >= 0, source, "model.rrdb_nf", "RRDB sizes must be positive",
       "rrdb_nf, rrdb_gc > 0, rrdb_blocks >= 0");
  const int gl = generatorLatent();
  if (arch == Arch::UNet) {
    int side = 1;
    while (side * side < gl) ++side;
    need(side * side == gl, source, "model.latent_dim",
         "the U-Net reshapes the latent to a square, " + std::to_string(gl) + " is not one", "1024 (32 x 32)");
    need(unetLevels >= 1 && unetWidth > 0 && side % (1 << unetLevels) == 0, source, "model.unet_levels",
         "the latent side " + std::to_string(side) + " is not divisible by 2^unet_levels", "e.g. 4 for a side of 32");
    need(isPowerOfTwoMultiple(side, outputSize), source, "model.output_size",
         "output_size is not the U-Net latent side " + std::to_string(side) + " times a power of two", "e.g. 128");
  }
  if (arch == Arch::Direct) {
    need(isPowerOfTwoMultiple(4, outputSize), source, "model.output_size", "must be a power of two >= 4", "e.g. 128");
    int stages = 0;
    for (int s = 4; s < outputSize; s *= 2) ++stages;
    need(allPositive(directChannels) && static_cast<int>(directChannels.size()) == stages + 1, source,
         "model.direct_channels", "needs log2(output_size) - 1 = " + std::to_string(stages + 1) + " entries",
         "positive integers");
  }
  need(discNdf > 0 && discLayers >= 1, source, "model.disc_ndf", "discriminator sizes must be positive",
       "disc_ndf > 0, disc_layers >= 1");
  // The PatchGAN halves the map `discLayers` times and then loses 2 pixels per stride-1 conv twice.
  need((outputSize >> discLayers) >= 3, source, "model.disc_layers", "too many layers for the output size",
       "output_size / 2^disc_layers >= 3");
}

ModelSpec ModelSpec::fromConfig(const ConfigNode& node, const ModelSpec& base) {
  ModelSpec s = base;
  s.outputSize = node.get("output_size", s.outputSize);
  s.latentDim = node.get("latent_dim", s.latentDim);
  s.encoderChannels = node.get("encoder_channels", s.encoderChannels);
  s.encoderKernels = node.get("encoder_kernels", s.encoderKernels);
  s.encoderStrides = node.get("encoder_strides", s.encoderStrides);
  s.spectrogramChannels = node.get("spectrogram_channels", s.spectrogramChannels);
  s.rrdbLowRes = node.get("rrdb_low_res", s.rrdbLowRes);
  s.rrdbNf = node.get("rrdb_nf", s.rrdbNf);
  s.rrdbGc = node.get("rrdb_gc", s.rrdbGc);
  s.rrdbBlocks = node.get("rrdb_blocks", s.rrdbBlocks);
  s.unetWidth = node.get("unet_width", s.unetWidth);
  s.unetLevels = node.get("unet_levels", s.unetLevels);
  s.directChannels = node.get("direct_channels", s.directChannels);
  s.discNdf = node.get("disc_ndf", s.discNdf);
  s.discLayers = node.get("disc_layers", s.discLayers);
  const std::string norm = node.get("disc_norm", "spectral");
  if (norm != "spectral" && norm != "batch")
    node.fail("disc_norm", "unknown normalisation '" + norm + "'", "spectral|batch");
  s.discSpectral = norm == "spectral";
  s.depthPrior = node.get("depth_prior", s.depthPrior);
  return s;
}

std::string ModelSpec::toJson() const {
  Json j;
  j["input"] = inputName(input);
  j["arch"] = archName(arch);
  j["output_size"] = outputSize;
  j["latent_dim"] = latentDim;
  j["encoder_channels"] = encoderChannels;
  j["encoder_kernels"] = encoderKernels;
  j["encoder_strides"] = encoderStrides;
  j["spectrogram_channels"] = spectrogramChannels;
  j["rrdb_low_res"] = rrdbLowRes;
  j["rrdb_nf"] = rrdbNf;
  j["rrdb_gc"] = rrdbGc;
  j["rrdb_blocks"] = rrdbBlocks;
  j["unet_width"] = unetWidth;
  j["unet_levels"] = unetLevels;
  j["direct_channels"] = directChannels;
  j["disc_ndf"] = discNdf;
  j["disc_layers"] = discLayers;
  j["disc_norm"] = discSpectral ? "spectral" : "batch";
  j["depth_prior"] = depthPrior;
  j["input_shape"] = inputShape;
  return j.dump();
}

ModelSpec ModelSpec::fromJson(const std::string& text, const std::string& source) {
  try {
    const Json j = Json::parse(text);
    ModelSpec s;
    s.input = parseInputName(j.at("input").get<std::string>(), source);
    s.arch = parseArch(j.at("arch").get<std::string>(), source);
    s.outputSize = j.at("output_size").get<int>();
    s.latentDim = j.at("latent_dim").get<int>();
    s.encoderChannels = j.at("encoder_channels").get<std::vector<int>>();
    s.encoderKernels = j.at("encoder_kernels").get<std::vector<int>>();
    s.encoderStrides = j.at("encoder_strides").get<std::vector<int>>();
    s.spectrogramChannels = j.at("spectrogram_channels").get<std::vector<int>>();
    s.rrdbLowRes = j.at("rrdb_low_res").get<int>();
    s.rrdbNf = j.at("rrdb_nf").get<int>();
    s.rrdbGc = j.at("rrdb_gc").get<int>();
    s.rrdbBlocks = j.at("rrdb_blocks").get<int>();
    s.unetWidth = j.at("unet_width").get<int>();
    s.unetLevels = j.at("unet_levels").get<int>();
    s.directChannels = j.at("direct_channels").get<std::vector<int>>();
    s.discNdf = j.at("disc_ndf").get<int>();
    s.discLayers = j.at("disc_layers").get<int>();
    s.discSpectral = j.at("disc_norm").get<std::string>() == "spectral";
    s.depthPrior = j.value("depth_prior", false);  // absent in checkpoints from before the key
    s.inputShape = j.at("input_shape").get<std::vector<int>>();
    s.validate(source);
    return s;
  } catch (const Json::exception& e) {
    throw InputError(std::string("the model description is damaged: ") + e.what(), {source, "model"});
  }
}

}  // namespace bv::model

#pragma once
// What a network is, without libtorch: the input encoding, the generator architecture, every width
// and depth, and the output size. A training config holds one (section "model"); a checkpoint
// stores it, so that a checkpoint rebuilds its own network and refuses data of another encoding.
//
// Config keys (section "model", all optional; defaults are the seed paper's and BatVision's):
//   output_size            int     target images are output_size x output_size; default 128
//   latent_dim             int     the encoder's latent size (spectrogram encoder; the temporal
//                                  encoder's is its last channel count); default 1024
//   encoder_channels       [int]   temporal encoder widths; default 64 64 128 256 512 512 512 1024
//   encoder_kernels        [int]   temporal kernel lengths; default 228 128 64 32 16 8 4 3
//   encoder_strides        [int]   temporal strides; default 2 3 3 3 3 3 3 3
//   spectrogram_channels   [int]   spectrogram encoder widths; default 32 64 128 256 512 512 1024 1024
//   rrdb_low_res           int     the RRDB generator's low-resolution side; default 32
//   rrdb_nf, rrdb_gc       int     RRDB feature and growth channels; default 64, 32
//   rrdb_blocks            int     number of RRDBs; default 8
//   unet_width, unet_levels int    U-Net base width and pooling levels; default 64, 4
//   direct_channels        [int]   direct upsampler widths, log2(output_size) - 1 of them;
//                                  default 512 512 256 128 128 64
//   disc_ndf, disc_layers  int     PatchGAN base width and strided layers; default 64, 3
//   disc_norm              string  "spectral" (the seed's) or "batch" (BatVision's); default spectral
//   depth_prior            bool    the depth output is the training split's mean depth image plus the
//                                  generator's (a residual over the mean-image baseline, as the ridge
//                                  probe fits; the image is a buffer fixed at the first training's
//                                  start); default false (the seed's)
#include <string>
#include <vector>

#include "bv/core/config.h"
#include "bv/dataset/encoding.h"

namespace bv::model {

enum class Arch { Rrdb, UNet, Direct };
const char* archName(Arch arch);                                     // "rrdb", "unet", "direct"
Arch parseArch(const std::string& name, const std::string& source);  // InputError otherwise

// The command line's names: "gcc" (or "gcc_phat"), "waveform", "spectrogram".
dataset::AudioEncoding parseInputName(const std::string& name, const std::string& source);
const char* inputName(dataset::AudioEncoding encoding);  // "gcc", "waveform", "spectrogram"

struct ModelSpec {
  dataset::AudioEncoding input = dataset::AudioEncoding::GccPhat;
  Arch arch = Arch::Rrdb;
  int outputSize = 128;
  int latentDim = 1024;
  std::vector<int> encoderChannels{64, 64, 128, 256, 512, 512, 512, 1024};
  std::vector<int> encoderKernels{228, 128, 64, 32, 16, 8, 4, 3};
  std::vector<int> encoderStrides{2, 3, 3, 3, 3, 3, 3, 3};
  std::vector<int> spectrogramChannels{32, 64, 128, 256, 512, 512, 1024, 1024};
  int rrdbLowRes = 32, rrdbNf = 64, rrdbGc = 32, rrdbBlocks = 8;
  int unetWidth = 64, unetLevels = 4;
  std::vector<int> directChannels{512, 512, 256, 128, 128, 64};
  int discNdf = 64, discLayers = 3;
  bool discSpectral = true;
  bool depthPrior = false;

  // Set from the data pipeline, not the config: the encoded input's shape without the batch axis
  // ({2, N} or {2, bins, frames}).
  std::vector<int> inputShape;

  // The latent size the generator sees (temporal: encoderChannels.back(); spectrogram: latentDim).
  int generatorLatent() const;

  // Reads the keys above (ConfigErrors at the key's path for an impossible combination: an output
  // size the generator cannot reach, a U-Net latent that is not a square, ...).
  static ModelSpec fromConfig(const ConfigNode& node, const ModelSpec& base);
  static ModelSpec fromConfig(const ConfigNode& node) { return fromConfig(node, ModelSpec{}); }
  // Throws ConfigError-style InputError naming `source` when the sizes do not fit together.
  void validate(const std::string& source) const;
  std::string toJson() const;                                                     // every field
  static ModelSpec fromJson(const std::string& json, const std::string& source);  // InputError
};

}  // namespace bv::model

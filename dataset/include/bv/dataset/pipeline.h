#pragma once
// From a dataset reader to what the network consumes: the encoded audio window and the 128x128
// targets of one sample, with the training augmentations keyed by (seed, epoch, sample index).
#include <cstdint>
#include <string>
#include <vector>

#include "bv/core/config.h"
#include "bv/dataset/encoding.h"
#include "bv/dataset/reader.h"

namespace bv::dataset {

// The signal the dataset's speaker played, for GCC-PHAT: a synthetic dataset's from its
// dataset.json (the recording.source of the configuration it was made with), otherwise (real data)
// the sweep of the shipped calibration against the real BV2 sample (calibrate.h) at `sampleRate`.
// InputError naming dataset.json when it cannot be used.
std::vector<float> datasetChirp(const std::string& root, int sampleRate);

// The emitted signal as the recordings themselves hear it, for GCC-PHAT: the mean, over up to
// `maxRecordings` recordings of `reader` (evenly spaced through it) and both ears, of `length`
// samples from `lead` samples before each ear's onset (onsetSample at `window.onsetThreshold`),
// each piece scaled to unit energy first. It holds what the assumed chirp lacks: the speaker's and
// microphones' responses, the latency's fraction of a sample, the rig's constant near reflections
// (the floor under a 0.3 m rig arrives about 80 samples after the direct sound). Correlated with it,
// a window puts its direct sound at lag preroll - lead and every echo at its delay after the
// direct sound, in synthetic and real recordings alike. InputError naming the reader's root when
// it has no recording with sound.
std::vector<float> directSoundTemplate(const DatasetReader& reader, const WindowConfig& window, int length, int lead,
                                       std::size_t maxRecordings = 64);
// The same from recordings at hand (every one used); `source` names them in the error.
std::vector<float> directSoundTemplate(const std::vector<const sim::AudioBuffer*>& recordings,
                                       const WindowConfig& window, int length, int lead, const std::string& source);

// What GCC-PHAT correlates the recordings with.
//  - Source: the emitted signal the dataset was made with (datasetChirp: the synthetic dataset's
//    source, the shipped calibration's sweep for real data).
//  - DirectSound: directSoundTemplate() of the training recordings (kDirectSoundSamples from
//    kDirectSoundLead before the onset).
enum class GccReference { Source, DirectSound };
constexpr int kDirectSoundSamples = 512;
constexpr int kDirectSoundLead = 8;

struct PipelineConfig {
  AudioEncoding encoding = AudioEncoding::GccPhat;
  WindowConfig window;
  AugmentationConfig augmentation;  // enable for training only
  EncodingOptions encodingOptions;  // spectrogram framing, linear GCC, compression
  GccReference gccReference = GccReference::Source;

  // Reads, all optional, over `base`'s values:
  //   encoding               waveform | spectrogram | gcc_phat
  //   window_samples         int >= 0 (0: from the dataset's max depth)
  //   speed_of_sound_m_s     > 0 (only for window_samples 0)
  //   preroll_samples        int >= 0
  //   onset_threshold        (0, 1]
  //   augment, seed          the augmentation's switch and key
  //   start_jitter_fraction  [0, 1] of the window
  //   keep_direct_sound      bool
  //   noise                  full_scale_variance | snr
  //   max_noise_variance     >= 0 (full_scale_variance)
  //   snr_db                 [min, max] dB, -20 <= min <= max <= 120 (snr)
  //   gcc_linear             bool
  //   gcc_reference          source | direct_sound
  //   compression            none | mu_law
  //   mu                     (0, 1e6] (mu_law)
  //   envelope_bin           samples per bin of the envelope encoding, [1, 4096]
  static PipelineConfig fromConfig(const ConfigNode& node, const PipelineConfig& base);
  static PipelineConfig fromConfig(const ConfigNode& node) { return fromConfig(node, PipelineConfig{}); }
};

struct TrainingItem {
  std::vector<int> audioShape;     // AudioEncoder::shape(): {2, N} or {2, bins, frames}
  std::vector<float> audio;        // encoded window, audioShape order, left ear first
  std::vector<float> depth;        // target height x width, depth / max_depth in [0, 1], 0 invalid
  std::vector<float> mask;         // target height x width, 1 valid / 0 invalid
  std::vector<float> depthMetres;  // target height x width, metres (not clipped), 0 invalid
  std::vector<float> grayscale;    // target height x width, [0, 1]
  int targetWidth = 0;
  int targetHeight = 0;
  int windowStart = 0;  // first recording sample of the window
  double noiseVariance = 0;
  SampleInfo info;
};

class SamplePipeline {
 public:
  // `chirp`: the emitted signal at the dataset's sample rate (GCC-PHAT only). The reader must
  // outlive the pipeline.
  SamplePipeline(const DatasetReader& reader, const PipelineConfig& config, const std::vector<float>& chirp);

  std::size_t size() const { return reader_.size(); }
  int windowSamples() const { return encoder_.windowSamples(); }
  const AudioEncoder& encoder() const { return encoder_; }
  // Thread-safe; the same (index, epoch) always gives the same item.
  TrainingItem get(std::size_t index, std::uint64_t epoch) const;

 private:
  const DatasetReader& reader_;
  PipelineConfig config_;
  AudioEncoder encoder_;
};

}  // namespace bv::dataset

#pragma once
// Readers of the BatVision V1, BatVision V2 and synthetic datasets behind one interface.
//
// Layouts (docs/design.md, "Datasets"):
//  - BatVision V1: `train.csv`, `val.csv`, `test.csv` at the root with the columns
//    `audio path left`, `audio path right`, `depth path`, `camera path left` (paths relative to
//    the root); per-ear float .npy audio (1-D); depth .npy float millimetres, NaN / +-inf (and 0)
//    invalid; max_depth 12 m.
//  - BatVision V2: one folder per location, each with `train.csv`, `val.csv`, `test.csv` and the
//    columns `audio path`, `audio file name`, `depth path`, `depth file name`, `camera path`,
//    `camera file name` (the file is <location>/<path>/<file name>); stereo 32-bit PCM wav,
//    depth .npy uint16 millimetres with 0 invalid, 1280x720 JPEG; max_depth 30 m.
//  - synthetic (this project): the V2 layout with float32 wav, depth .exr in metres (0 invalid),
//    grayscale .png; max_depth from the configuration or dataset.json's top-level "max_depth_m".
// The root may also be a single location folder (its own CSVs carry the V2 columns). The format
// is chosen by the files: root CSVs with `audio path left` are V1; otherwise the depth files'
// extension decides (.npy: V2, .exr: synthetic). Columns are found by name, in any order; other
// columns (pose, seed, an unnamed index) are kept as metadata. Datasets are only ever read.
//
// Errors: a missing CSV or column, a missing file, a file that cannot be decoded, a wrong channel
// count or sample rate throw one bv::InputError whose context is the CSV, its line and the column
// and whose message names the file and what is wrong. All files named by the split's rows are
// checked to exist when the reader is opened (ReaderConfig::checkFilesExist).
//
// read() and readRaw() are const and may run concurrently from any number of threads.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "bv/core/config.h"
#include "bv/dataset/depth.h"
#include "bv/io/image_io.h"
#include "bv/sim/audio.h"

namespace bv::dataset {

enum class DatasetFormat { BatVisionV1, BatVisionV2, Synthetic };
enum class Split { Train, Val, Test };

const char* datasetFormatName(DatasetFormat format);  // "bv1", "bv2", "synthetic"
const char* splitName(Split split);                   // "train", "val", "test"
// Parses the names above (InputError naming `source` otherwise).
DatasetFormat parseDatasetFormat(const std::string& name, const std::string& source);
Split parseSplit(const std::string& name, const std::string& source);

// The max depth a format uses when neither the configuration nor dataset.json sets one
// (12 m for V1, 30 m for V2; none for synthetic data: 0).
double defaultMaxDepthM(DatasetFormat format);

struct ReaderConfig {
  std::optional<DatasetFormat> format;  // unset: detected from the files
  double maxDepthM = 0;                 // metres; 0: dataset.json's max_depth_m, else the format's default
  int sampleRate = 44100;               // Hz; every recording must have it
  DepthResize depthResize;              // target size (128x128) and the valid-coverage rule
  bool checkFilesExist = true;          // stat every file of the split when opening
  bool allowPathsOutsideRoot = false;   // read files a CSV names outside the dataset folder (refused by default)

  // Reads the keys "format" ("bv1" | "bv2" | "synthetic"), "max_depth_m", "sample_rate",
  // "target_size", "min_valid_fraction", "check_files_exist", "allow_paths_outside_root" of `node`
  // (all optional).
  static ReaderConfig fromConfig(const ConfigNode& node);
};

// One CSV row resolved to its files.
struct SampleInfo {
  DatasetFormat format = DatasetFormat::BatVisionV2;
  Split split = Split::Train;
  std::string location;        // location folder name (V1: empty)
  std::string csvPath;         // the CSV the row came from
  long csvLine = -1;           // 1-based line where the row starts
  std::string audioPath;       // V2 / synthetic: the stereo wav; V1: the left ear's .npy
  std::string audioRightPath;  // V1 only: the right ear's .npy
  std::string depthPath;
  std::string cameraPath;
  std::vector<std::pair<std::string, std::string>> extra;  // (column, value) of the other columns
};

// The files of one sample as stored (converted to common units).
struct RawSample {
  sim::AudioBuffer audio;  // 2 channels (left, right) at ReaderConfig::sampleRate, [-1, 1) full scale
  DepthMap depth;          // file resolution, metres, with the format's invalid rule applied
  io::Image8 camera;       // as decoded
};

// A sample in the network's terms.
struct Sample {
  sim::AudioBuffer audio;              // the whole 2-channel recording (windowing: see encoding.h)
  DepthMap depth;                      // target size (128x128), metres, NOT clipped, with mask
  std::vector<float> depthNormalised;  // target size: depth / max_depth clipped to [0, 1], 0 invalid
  io::ImageF grayscale;                // target size, luma / 255 in [0, 1]
  double maxDepthM = 0;
  SampleInfo info;
};

class DatasetReader {
 public:
  virtual ~DatasetReader() = default;
  DatasetReader(const DatasetReader&) = delete;
  DatasetReader& operator=(const DatasetReader&) = delete;

  DatasetFormat format() const { return format_; }
  Split split() const { return split_; }
  const std::string& root() const { return root_; }
  double maxDepthM() const { return maxDepthM_; }
  int sampleRate() const { return config_.sampleRate; }
  const ReaderConfig& config() const { return config_; }

  std::size_t size() const { return infos_.size(); }
  const SampleInfo& info(std::size_t index) const { return infos_.at(index); }

  RawSample readRaw(std::size_t index) const;
  Sample read(std::size_t index) const;

 protected:
  DatasetReader(std::string root, DatasetFormat format, Split split, ReaderConfig config, double maxDepthM,
                std::vector<SampleInfo> infos);

  // Each throws InputError naming the file; readRaw() adds the CSV context.
  virtual sim::AudioBuffer loadAudio(const SampleInfo& info) const = 0;
  virtual DepthMap loadDepth(const SampleInfo& info) const = 0;

 private:
  std::string root_;
  DatasetFormat format_;
  Split split_;
  ReaderConfig config_;
  double maxDepthM_;
  std::vector<SampleInfo> infos_;
};

// The format of the dataset at `root` (InputError when it is none of the three).
DatasetFormat detectDatasetFormat(const std::string& root);

// Opens one split of the dataset at `root`.
std::unique_ptr<DatasetReader> openDataset(const std::string& root, Split split, const ReaderConfig& config = {});

}  // namespace bv::dataset

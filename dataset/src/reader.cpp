#include "bv/dataset/reader.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <filesystem>

#include "bv/core/check.h"
#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/io/csv.h"
#include "bv/io/npy.h"

namespace bv::dataset {
namespace {

namespace stdfs = std::filesystem;

constexpr Split kSplits[] = {Split::Train, Split::Val, Split::Test};

// Column names of the two layouts.
constexpr const char* kV1AudioLeft = "audio path left";
constexpr const char* kV1AudioRight = "audio path right";
constexpr const char* kV1Depth = "depth path";
constexpr const char* kV1Camera = "camera path left";
constexpr const char* kAudioPath = "audio path";
constexpr const char* kAudioFile = "audio file name";
constexpr const char* kDepthPath = "depth path";
constexpr const char* kDepthFile = "depth file name";
constexpr const char* kCameraPath = "camera path";
constexpr const char* kCameraFile = "camera file name";

std::string lowerExtension(const std::string& path) {
  std::string ext = stdfs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

std::string joinPath(const std::string& base, const std::string& a, const std::string& b = "") {
  stdfs::path p(base);
  if (!a.empty()) p /= a;
  if (!b.empty()) p /= b;
  return p.lexically_normal().string();
}

std::string csvOf(const std::string& folder, Split split) {
  return joinPath(folder, std::string(splitName(split)) + ".csv");
}

// The column set of a CSV file (empty when it does not exist).
std::optional<io::CsvTable> tryReadCsv(const std::string& path) {
  if (!fileExists(path)) return std::nullopt;
  return io::CsvTable::read(path);
}

struct Location {
  std::string name;
  std::string folder;
};

// The location folders holding `<split>.csv`: the root itself when its own CSVs carry the V2
// columns, else its sub-folders, in name order.
std::vector<Location> locationsFor(const std::string& root, Split split) {
  std::vector<Location> out;
  for (Split s : kSplits) {
    if (auto table = tryReadCsv(csvOf(root, s)); table && table->findColumn(kAudioFile)) {
      if (fileExists(csvOf(root, split))) {
        const stdfs::path folder = stdfs::absolute(root).lexically_normal();
        std::string name = folder.filename().string();
        if (name.empty()) name = folder.parent_path().filename().string();  // "root/" normalises to a trailing slash
        out.push_back({name, root});
      }
      return out;
    }
  }
  std::vector<std::string> folders;
  std::error_code ec;
  for (const auto& entry : stdfs::directory_iterator(root, ec))
    if (entry.is_directory() && fileExists(csvOf(entry.path().string(), split)))
      folders.push_back(entry.path().string());
  std::sort(folders.begin(), folders.end());
  for (const auto& f : folders) out.push_back({stdfs::path(f).filename().string(), f});
  return out;
}

bool isV1Root(const std::string& root) {
  for (Split s : kSplits)
    if (auto table = tryReadCsv(csvOf(root, s)); table && table->findColumn(kV1AudioLeft)) return true;
  return false;
}

template <typename F>
auto withRowContext(const SampleInfo& info, const char* column, F&& load) {
  try {
    return load();
  } catch (const InputError& e) {
    throw InputError(e.what(), {info.csvPath, column, "", info.csvLine});
  }
}

// Rows (width, height) of a 2-D depth array; (H, W, 1) is accepted too.
std::pair<int, int> depthShape(const io::NpyArray& a, const std::string& path) {
  const auto& s = a.shape;
  if (s.size() == 2 || (s.size() == 3 && s[2] == 1)) {
    if (s[0] > 0 && s[1] > 0 && s[0] < (1u << 20) && s[1] < (1u << 20))
      return {static_cast<int>(s[1]), static_cast<int>(s[0])};
  }
  std::string shape;
  for (std::size_t d : s) shape += (shape.empty() ? "" : ", ") + std::to_string(d);
  throw InputError("depth array has shape (" + shape + ")", {path, "shape", "a 2-D array (height, width)"});
}

DepthMap depthFromMillimetreNpy(const std::string& path) {
  const io::NpyArray a = io::readNpy(path);
  if (a.dtype == io::NpyDtype::Bool) throw InputError("depth array holds booleans", {path, "dtype", "a numeric dtype"});
  const auto [w, h] = depthShape(a, path);
  return depthFromRaw(w, h, a.toDouble(), 1e-3);
}

std::vector<float> earFromNpy(const std::string& path) {
  const io::NpyArray a = io::readNpy(path);
  const auto& s = a.shape;
  const bool oneD = s.size() == 1 || (s.size() == 2 && (s[0] == 1 || s[1] == 1));
  if (!oneD || a.elementCount() == 0 || a.dtype == io::NpyDtype::Bool) {
    std::string shape;
    for (std::size_t d : s) shape += (shape.empty() ? "" : ", ") + std::to_string(d);
    throw InputError("audio array has shape (" + shape + ") of " + io::npyDtypeName(a.dtype),
                     {path, "shape", "a non-empty 1-D array of samples (one ear)"});
  }
  return a.toFloat();
}

class BatVisionV1Reader final : public DatasetReader {
 public:
  BatVisionV1Reader(std::string root, Split split, ReaderConfig config, double maxDepthM, std::vector<SampleInfo> infos)
      : DatasetReader(std::move(root), DatasetFormat::BatVisionV1, split, std::move(config), maxDepthM,
                      std::move(infos)) {}

 protected:
  sim::AudioBuffer loadAudio(const SampleInfo& info) const override {
    sim::AudioBuffer audio;
    audio.sampleRate = sampleRate();
    audio.channels.push_back(earFromNpy(info.audioPath));
    audio.channels.push_back(earFromNpy(info.audioRightPath));
    if (audio.channels[0].size() != audio.channels[1].size())
      throw InputError("the right ear has " + std::to_string(audio.channels[1].size()) + " samples, the left " +
                           std::to_string(audio.channels[0].size()),
                       {info.audioRightPath, "", "as many samples as " + info.audioPath});
    return audio;
  }
  DepthMap loadDepth(const SampleInfo& info) const override { return depthFromMillimetreNpy(info.depthPath); }
};

class BatVisionV2Reader final : public DatasetReader {
 public:
  BatVisionV2Reader(std::string root, Split split, ReaderConfig config, double maxDepthM, std::vector<SampleInfo> infos)
      : DatasetReader(std::move(root), DatasetFormat::BatVisionV2, split, std::move(config), maxDepthM,
                      std::move(infos)) {}

 protected:
  sim::AudioBuffer loadAudio(const SampleInfo& info) const override {
    return sim::readWav(info.audioPath, sampleRate(), 2);
  }
  DepthMap loadDepth(const SampleInfo& info) const override { return depthFromMillimetreNpy(info.depthPath); }
};

class SyntheticReader final : public DatasetReader {
 public:
  SyntheticReader(std::string root, Split split, ReaderConfig config, double maxDepthM, std::vector<SampleInfo> infos)
      : DatasetReader(std::move(root), DatasetFormat::Synthetic, split, std::move(config), maxDepthM,
                      std::move(infos)) {}

 protected:
  sim::AudioBuffer loadAudio(const SampleInfo& info) const override {
    return sim::readWav(info.audioPath, sampleRate(), 2);
  }
  DepthMap loadDepth(const SampleInfo& info) const override {
    const io::ImageF z = io::readExrDepth(info.depthPath);
    return depthFromRaw(z.width, z.height, z.pixels, 1.0);
  }
};

std::string requireField(const io::CsvTable& table, std::size_t row, std::size_t column, bool mayBeEmpty = false) {
  const std::string& v = table.row(row)[column];
  if (v.empty() && !mayBeEmpty)
    throw InputError("empty field", {table.source(), table.columns()[column], "a file path", table.line(row)});
  return v;
}

// Every file a split's CSVs name lies inside the dataset folder (lexically, after normalising
// "." and ".."; an absolute path or one climbing out with ".." is refused, naming the CSV line).
void checkConfined(const std::vector<SampleInfo>& infos, const std::string& root) {
  const stdfs::path base = stdfs::absolute(root).lexically_normal();
  for (const SampleInfo& info : infos)
    for (const std::string* path : {&info.audioPath, &info.audioRightPath, &info.depthPath, &info.cameraPath}) {
      if (path->empty()) continue;
      const stdfs::path p = stdfs::absolute(*path).lexically_normal();
      const stdfs::path rel = p.lexically_relative(base);
      if (rel.empty() || *rel.begin() == "..")
        throw InputError("names " + *path + ", outside the dataset folder " + base.string() +
                             " (a dataset's CSVs name files inside it; the reader option allow_paths_outside_root "
                             "reads such a dataset anyway)",
                         {info.csvPath, "", "a path inside the dataset", info.csvLine});
    }
}

std::vector<SampleInfo> indexV1(const std::string& root, Split split) {
  const std::string csv = csvOf(root, split);
  const io::CsvTable table = io::CsvTable::read(csv);
  const std::size_t left = table.requireColumn(kV1AudioLeft);
  const std::size_t right = table.requireColumn(kV1AudioRight);
  const std::size_t depth = table.requireColumn(kV1Depth);
  const std::size_t camera = table.requireColumn(kV1Camera);
  std::vector<SampleInfo> infos;
  for (std::size_t r = 0; r < table.rowCount(); ++r) {
    SampleInfo info;
    info.format = DatasetFormat::BatVisionV1;
    info.split = split;
    info.csvPath = csv;
    info.csvLine = table.line(r);
    info.audioPath = joinPath(root, requireField(table, r, left));
    info.audioRightPath = joinPath(root, requireField(table, r, right));
    info.depthPath = joinPath(root, requireField(table, r, depth));
    info.cameraPath = joinPath(root, requireField(table, r, camera));
    for (std::size_t c = 0; c < table.columns().size(); ++c)
      if (c != left && c != right && c != depth && c != camera)
        info.extra.emplace_back(table.columns()[c], table.row(r)[c]);
    infos.push_back(std::move(info));
  }
  return infos;
}

std::vector<SampleInfo> indexLocations(const std::string& root, Split split, DatasetFormat format) {
  const std::vector<Location> locations = locationsFor(root, split);
  if (locations.empty())
    throw InputError(std::string("no location folder holds ") + splitName(split) + ".csv",
                     {root, "", "location folders with train.csv, val.csv, test.csv"});
  const std::string wantedDepth = format == DatasetFormat::Synthetic ? ".exr" : ".npy";
  std::vector<SampleInfo> infos;
  for (const Location& location : locations) {
    const std::string csv = csvOf(location.folder, split);
    const io::CsvTable table = io::CsvTable::read(csv);
    const std::size_t cols[6] = {table.requireColumn(kAudioPath),  table.requireColumn(kAudioFile),
                                 table.requireColumn(kDepthPath),  table.requireColumn(kDepthFile),
                                 table.requireColumn(kCameraPath), table.requireColumn(kCameraFile)};
    for (std::size_t r = 0; r < table.rowCount(); ++r) {
      SampleInfo info;
      info.format = format;
      info.split = split;
      info.location = location.name;
      info.csvPath = csv;
      info.csvLine = table.line(r);
      info.audioPath =
          joinPath(location.folder, requireField(table, r, cols[0], true), requireField(table, r, cols[1]));
      info.depthPath =
          joinPath(location.folder, requireField(table, r, cols[2], true), requireField(table, r, cols[3]));
      info.cameraPath =
          joinPath(location.folder, requireField(table, r, cols[4], true), requireField(table, r, cols[5]));
      if (lowerExtension(info.depthPath) != wantedDepth)
        throw InputError("depth file " + info.depthPath + " is not a " + wantedDepth + " file as the rest of this " +
                             datasetFormatName(format) + " dataset",
                         {csv, kDepthFile, "a " + wantedDepth + " file", info.csvLine});
      for (std::size_t c = 0; c < table.columns().size(); ++c)
        if (std::find(std::begin(cols), std::end(cols), c) == std::end(cols))
          info.extra.emplace_back(table.columns()[c], table.row(r)[c]);
      infos.push_back(std::move(info));
    }
  }
  return infos;
}

// dataset.json's top-level "max_depth_m", if the file exists and sets it.
std::optional<double> manifestMaxDepth(const std::string& root) {
  const std::string path = joinPath(root, "dataset.json");
  if (!fileExists(path)) return std::nullopt;
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(readFile(path));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(std::string("invalid JSON: ") + e.what(), {path});
  }
  if (!json.is_object() || !json.contains("max_depth_m")) return std::nullopt;
  const auto& v = json["max_depth_m"];
  if (!v.is_number() || !(v.get<double>() > 0))
    throw InputError("max_depth_m must be a positive number", {path, "max_depth_m", "metres > 0"});
  return v.get<double>();
}

void checkFiles(const std::vector<SampleInfo>& infos, DatasetFormat format) {
  auto check = [](const SampleInfo& info, const std::string& path, const char* column) {
    if (!fileExists(path))
      throw InputError("missing file " + path, {info.csvPath, column, "an existing file", info.csvLine});
  };
  const bool v1 = format == DatasetFormat::BatVisionV1;
  for (const auto& info : infos) {
    check(info, info.audioPath, v1 ? kV1AudioLeft : kAudioFile);
    if (v1) check(info, info.audioRightPath, kV1AudioRight);
    check(info, info.depthPath, v1 ? kV1Depth : kDepthFile);
    check(info, info.cameraPath, v1 ? kV1Camera : kCameraFile);
  }
}

}  // namespace

const char* datasetFormatName(DatasetFormat format) {
  switch (format) {
    case DatasetFormat::BatVisionV1:
      return "bv1";
    case DatasetFormat::BatVisionV2:
      return "bv2";
    case DatasetFormat::Synthetic:
      return "synthetic";
  }
  return "?";
}

const char* splitName(Split split) {
  switch (split) {
    case Split::Train:
      return "train";
    case Split::Val:
      return "val";
    case Split::Test:
      return "test";
  }
  return "?";
}

DatasetFormat parseDatasetFormat(const std::string& name, const std::string& source) {
  for (DatasetFormat f : {DatasetFormat::BatVisionV1, DatasetFormat::BatVisionV2, DatasetFormat::Synthetic})
    if (name == datasetFormatName(f)) return f;
  throw InputError("unknown dataset format '" + name + "'", {source, "format", "bv1, bv2 or synthetic"});
}

Split parseSplit(const std::string& name, const std::string& source) {
  for (Split s : kSplits)
    if (name == splitName(s)) return s;
  throw InputError("unknown split '" + name + "'", {source, "split", "train, val or test"});
}

double defaultMaxDepthM(DatasetFormat format) {
  switch (format) {
    case DatasetFormat::BatVisionV1:
      return 12.0;
    case DatasetFormat::BatVisionV2:
      return 30.0;
    case DatasetFormat::Synthetic:
      return 0.0;
  }
  return 0.0;
}

ReaderConfig ReaderConfig::fromConfig(const ConfigNode& node) {
  ReaderConfig c;
  if (node.has("format")) {
    try {
      c.format = parseDatasetFormat(node.require<std::string>("format"), node.file());
    } catch (const InputError& e) {
      node.fail("format", e.message(), e.context().expected);  // at this node's path in the file
    }
  }
  c.maxDepthM = node.get("max_depth_m", c.maxDepthM);
  c.sampleRate = node.get("sample_rate", c.sampleRate);
  const int size = node.get("target_size", kTargetSize);
  c.depthResize.width = c.depthResize.height = size;
  c.depthResize.minValidFraction = node.get("min_valid_fraction", c.depthResize.minValidFraction);
  c.checkFilesExist = node.get("check_files_exist", c.checkFilesExist);
  c.allowPathsOutsideRoot = node.get("allow_paths_outside_root", c.allowPathsOutsideRoot);
  if (c.maxDepthM < 0) node.fail("max_depth_m", "must not be negative", "metres > 0, or 0 for the dataset's own");
  if (c.sampleRate <= 0) node.fail("sample_rate", "must be positive", "Hz > 0");
  if (size <= 0) node.fail("target_size", "must be positive", "pixels > 0");
  if (!(c.depthResize.minValidFraction > 0 && c.depthResize.minValidFraction <= 1))
    node.fail("min_valid_fraction", "out of range", "a fraction in (0, 1]");
  return c;
}

DatasetReader::DatasetReader(std::string root, DatasetFormat format, Split split, ReaderConfig config, double maxDepthM,
                             std::vector<SampleInfo> infos)
    : root_(std::move(root)),
      format_(format),
      split_(split),
      config_(std::move(config)),
      maxDepthM_(maxDepthM),
      infos_(std::move(infos)) {}

RawSample DatasetReader::readRaw(std::size_t index) const {
  const SampleInfo& meta = info(index);
  const bool v1 = format_ == DatasetFormat::BatVisionV1;
  RawSample raw;
  raw.audio = withRowContext(meta, v1 ? kV1AudioLeft : kAudioFile, [&] { return loadAudio(meta); });
  raw.depth = withRowContext(meta, v1 ? kV1Depth : kDepthFile, [&] { return loadDepth(meta); });
  raw.camera = withRowContext(meta, v1 ? kV1Camera : kCameraFile, [&] { return io::readImage(meta.cameraPath); });
  return raw;
}

Sample DatasetReader::read(std::size_t index) const {
  RawSample raw = readRaw(index);
  Sample s;
  s.audio = std::move(raw.audio);
  s.depth = resizeDepth(raw.depth, config_.depthResize);
  s.depthNormalised = normalisedDepth(s.depth, maxDepthM_);
  s.grayscale = grayscaleTarget(raw.camera, config_.depthResize.width, config_.depthResize.height);
  s.maxDepthM = maxDepthM_;
  s.info = info(index);
  return s;
}

DatasetFormat detectDatasetFormat(const std::string& root) {
  std::error_code ec;
  if (!stdfs::is_directory(root, ec)) throw InputError("dataset root is not a directory", {root});
  if (isV1Root(root)) return DatasetFormat::BatVisionV1;
  bool anyCsv = false;
  for (Split split : kSplits) {
    for (const Location& location : locationsFor(root, split)) {
      anyCsv = true;
      const io::CsvTable table = io::CsvTable::read(csvOf(location.folder, split));
      const auto depthFile = table.findColumn(kDepthFile);
      if (!depthFile) table.requireColumn(kDepthFile);
      for (std::size_t r = 0; r < table.rowCount(); ++r) {
        const std::string ext = lowerExtension(table.row(r)[*depthFile]);
        if (ext == ".npy") return DatasetFormat::BatVisionV2;
        if (ext == ".exr") return DatasetFormat::Synthetic;
        throw InputError(
            "depth file '" + table.row(r)[*depthFile] + "' is neither .npy (BatVision V2) nor .exr (synthetic)",
            {table.source(), kDepthFile, ".npy or .exr", table.line(r)});
      }
    }
  }
  if (!anyCsv)
    throw InputError(
        "not a dataset: no train/val/test CSVs at the root (BatVision V1) nor in location folders "
        "(BatVision V2, synthetic)",
        {root});
  throw InputError("the dataset's CSVs hold no rows from which to tell its format (set the format explicitly)", {root});
}

std::unique_ptr<DatasetReader> openDataset(const std::string& root, Split split, const ReaderConfig& config) {
  BV_CHECK_GT(config.sampleRate, 0);
  std::error_code ec;
  if (!stdfs::is_directory(root, ec)) throw InputError("dataset root is not a directory", {root});
  const DatasetFormat format = config.format ? *config.format : detectDatasetFormat(root);
  double maxDepth = config.maxDepthM;
  if (!(maxDepth > 0)) {
    if (auto m = manifestMaxDepth(root))
      maxDepth = *m;
    else
      maxDepth = defaultMaxDepthM(format);
  }
  if (!(maxDepth > 0))
    throw InputError(
        "the synthetic dataset's max depth is unknown: dataset.json sets no max_depth_m and the "
        "configuration no max_depth_m",
        {root, "max_depth_m", "metres > 0"});
  std::vector<SampleInfo> infos =
      format == DatasetFormat::BatVisionV1 ? indexV1(root, split) : indexLocations(root, split, format);
  if (!config.allowPathsOutsideRoot) checkConfined(infos, root);
  if (config.checkFilesExist) checkFiles(infos, format);
  switch (format) {
    case DatasetFormat::BatVisionV1:
      return std::make_unique<BatVisionV1Reader>(root, split, config, maxDepth, std::move(infos));
    case DatasetFormat::BatVisionV2:
      return std::make_unique<BatVisionV2Reader>(root, split, config, maxDepth, std::move(infos));
    case DatasetFormat::Synthetic:
      return std::make_unique<SyntheticReader>(root, split, config, maxDepth, std::move(infos));
  }
  BV_CHECK_MSG(false, "unreachable");
  return nullptr;
}

}  // namespace bv::dataset

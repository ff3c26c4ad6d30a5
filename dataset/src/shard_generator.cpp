#include <nlohmann/json.hpp>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <thread>

#include "bv/core/check.h"
#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/core/log.h"
#include "bv/core/progress.h"
#include "bv/core/rng.h"
#include "bv/core/stop.h"
#include "bv/core/version.h"
#include "bv/dataset/generator.h"
#include "bv/dataset/writer.h"
#include "bv/hrtf/version.h"
#include "bv/scenes/load.h"
#include "bv/scenes/poses.h"
#include "bv/scenes/query.h"
#include "bv/scenes/version.h"
#include "bv/sim/simulator.h"
#include "bv/sim/version.h"

namespace bv::dataset {

using Json = nlohmann::ordered_json;
namespace fs = std::filesystem;

namespace {

constexpr const char* kGenerationFile = "generation.json";
constexpr int kFormatVersion = 1;

Json versionsJson() {
  Json v = Json::object();
  v["batvision"] = versionString();
  for (const auto& list : {sim::dependencyVersions(), scenes::dependencyVersions(), hrtf::dependencyVersions()})
    for (const auto& d : list) v[d.name] = d.version;
  return v;
}

// Everything that determines the dataset's bytes (threads do not).
Json optionsJson(const GeneratorOptions& o) {
  Json j;
  j["format_version"] = kFormatVersion;
  j["scenes"] = o.scenes;
  j["samples"] = o.samples;
  j["seed"] = o.seed;
  j["format"] = datasetFormatName(o.format);
  j["splits"] = {{"train", o.splits.train}, {"val", o.splits.val}, {"test", o.splits.test}};
  j["max_depth_m"] = o.maxDepthM;
  j["config"] = Json::parse(o.configText);
  return j;
}

std::string stemOf(std::uint64_t sample) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06llu", static_cast<unsigned long long>(sample));
  return buf;
}

// A folder name from a scene name: [A-Za-z0-9._-] kept, anything else '_'.
std::string folderName(const std::string& name) {
  std::string out;
  for (char ch : name)
    out += (std::isalnum(static_cast<unsigned char>(ch)) || ch == '-' || ch == '.' || ch == '_') ? ch : '_';
  // Never ".", ".." or a hidden folder: a scene named ".." must not write outside the dataset.
  if (!out.empty() && out[0] == '.') out[0] = '_';
  return out.empty() ? "scene" : out;
}

// Whole scenes to splits, in scene order: the last scenes are test, the ones before them val, the
// rest train (at least one, unless the training ratio is 0). With 3 or more scenes every split with
// a positive ratio gets at least one scene; with
// 2 scenes val is dropped; 1 scene is all train.
std::vector<Split> assignSplits(std::size_t count, const SplitRatios& r) {
  const double total = r.train + r.val + r.test;
  if (r.train == 0 && r.val == 0) return std::vector<Split>(count, Split::Test);  // a test-only dataset
  std::size_t nTest = 0, nVal = 0;
  if (count >= 3) {
    nTest = r.test > 0 ? std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(count * r.test / total))) : 0;
    nVal = r.val > 0 ? std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(count * r.val / total))) : 0;
    // One scene stays in training unless the training ratio is zero (a test-only dataset).
    const std::size_t keep = r.train > 0 ? 1 : 0;
    while (nTest + nVal + keep > count) (nVal > 0 ? nVal : nTest)--;
  } else if (count == 2 && r.test > 0) {
    nTest = 1;
  }
  std::vector<Split> splits(count, Split::Train);
  for (std::size_t i = 0; i < nTest; ++i) splits[count - 1 - i] = Split::Test;
  for (std::size_t i = 0; i < nVal; ++i) splits[count - 1 - nTest - i] = Split::Val;
  return splits;
}

// The preset a scene spec names ("preset:office?seed=3" -> "office"); "" for a mesh file.
std::string presetOf(const std::string& spec) {
  const std::string prefix = "preset:";
  if (spec.compare(0, prefix.size(), prefix) != 0) return "";
  return spec.substr(prefix.size(),
                     spec.find('?') == std::string::npos ? std::string::npos : spec.find('?') - prefix.size());
}

}  // namespace

std::vector<Split> assignSceneSplits(const std::vector<std::string>& specs, const SplitRatios& r) {
  std::vector<std::string> groups;
  std::vector<std::vector<std::size_t>> members;
  for (std::size_t i = 0; i < specs.size(); ++i) {
    const std::string g = presetOf(specs[i]);
    const auto it = std::find(groups.begin(), groups.end(), g);
    if (it == groups.end()) {
      groups.push_back(g);
      members.push_back({i});
    } else {
      members[static_cast<std::size_t>(it - groups.begin())].push_back(i);
    }
  }
  // A group too small to hold out a scene of its own (fewer than 3) would give its scenes to
  // train and test only: then the whole list is split in order, as one group.
  for (const auto& m : members)
    if (members.size() > 1 && m.size() < 3) return assignSplits(specs.size(), r);
  std::vector<Split> splits(specs.size(), Split::Train);
  for (const auto& m : members) {
    const std::vector<Split> part = assignSplits(m.size(), r);
    for (std::size_t k = 0; k < m.size(); ++k) splits[m[k]] = part[k];
  }
  return splits;
}

namespace {

struct SceneContext {
  std::string spec;
  std::string folder;
  Split split = Split::Train;
  scenes::Scene scene;
  std::vector<RigPose> poses;  // pose p is sample p * #scenes + sceneIndex
  std::unique_ptr<sim::Simulator> simulator;
};

// The per-sample record: its CSV row and the checksums of its files.
struct SampleRecord {
  std::vector<std::string> row;
  std::vector<std::pair<std::string, std::string>> files;  // (path relative to the dataset root, checksum)
};

const std::vector<std::string>& extraColumns() {
  static const std::vector<std::string> columns = {"sample", "scene", "seed", "x_m", "y_m", "z_m", "yaw_deg"};
  return columns;
}

std::string metaPath(const std::string& outDir, const std::string& folder, std::uint64_t sample) {
  return outDir + "/" + folder + "/meta/" + stemOf(sample) + ".json";
}

// Reads a sample's record and checks its files; false (with `why`) when anything is missing or
// differs. A record that cannot be parsed counts as missing: it is redone.
bool readVerifiedRecord(const std::string& outDir, const std::string& folder, std::uint64_t sample,
                        SampleRecord& record, std::string& why) {
  const std::string path = metaPath(outDir, folder, sample);
  if (!fileExists(path)) {
    why = "no record " + path;
    return false;
  }
  Json j;
  try {
    j = Json::parse(readFile(path));
    record.row = j.at("row").get<std::vector<std::string>>();
    record.files.clear();
    for (const auto& f : j.at("files"))
      record.files.emplace_back(f.at(0).get<std::string>(), f.at(1).get<std::string>());
  } catch (const Json::exception& e) {
    why = "unreadable record " + path + ": " + e.what();
    return false;
  }
  // The record names exactly this sample's three files in its own folder (a record edited to name
  // other paths, "../" included, is not trusted: the sample is made again).
  const char* const subfolders[3] = {"audio", "depth", "camera"};
  const std::string stem = stemOf(sample);
  bool consistent = record.row.size() >= 8 && record.files.size() == 3 && record.row[6] == std::to_string(sample) &&
                    record.row[7] == folder;
  for (int f = 0; consistent && f < 3; ++f) {
    const std::string& name = record.row[2 * f + 1];
    consistent = record.row[2 * f] == subfolders[f] && name.find('/') == std::string::npos &&
                 name.rfind(stem + ".", 0) == 0 && record.files[f].first == folder + "/" + subfolders[f] + "/" + name;
  }
  if (!consistent) {
    why = "record " + path + " does not name this sample's files";
    return false;
  }
  for (const auto& [rel, checksum] : record.files) {
    const std::string file = outDir + "/" + rel;
    if (!fileExists(file)) {
      why = "missing file " + file;
      return false;
    }
    if (fileChecksum(file) != checksum) {
      why = "checksum mismatch in " + file;
      return false;
    }
  }
  return true;
}

// A killed run leaves the temporaries of the files it was writing ("<stem>.<ext>.tmp-<pid>",
// see AtomicFile). Only this shard writes its samples' files, so removing the temporaries of its
// own samples is safe even while other shards run in the same folder.
void removeStaleTemporaries(const std::string& locationDir, Shard shard) {
  std::error_code ec;
  for (const char* sub : {"audio", "depth", "camera", "meta"}) {
    for (auto it = fs::directory_iterator(locationDir + "/" + sub, ec); !ec && it != fs::directory_iterator(); ++it) {
      const std::string name = it->path().filename().string();
      if (name.find(".tmp-") == std::string::npos) continue;
      char* end = nullptr;
      const unsigned long long sample = std::strtoull(name.c_str(), &end, 10);
      if (end == name.c_str() || *end != '.' || sample % shard.count != shard.index) continue;
      fs::remove(it->path(), ec);
      ec.clear();
    }
    ec.clear();
  }
}

double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Integer nanoseconds, so that concurrent accumulation needs no atomics on floats.
struct StageClock {
  std::atomic<std::int64_t> scene{0}, propagation{0}, synthesis{0}, recording{0}, camera{0}, io{0};
  static void add(std::atomic<std::int64_t>& a, double seconds) {
    a.fetch_add(static_cast<std::int64_t>(seconds * 1e9), std::memory_order_relaxed);
  }
  // The stage totals, in seconds, into t.
  void into(GeneratorTimings& t) const {
    t.sceneSeconds = scene * 1e-9;
    t.propagationSeconds = propagation * 1e-9;
    t.synthesisSeconds = synthesis * 1e-9;
    t.recordingSeconds = recording * 1e-9;
    t.cameraSeconds = camera * 1e-9;
    t.ioSeconds = io * 1e-9;
  }
};

void checkOptions(const GeneratorOptions& o) {
  if (o.scenes.empty()) throw InputError("no scenes given", {"", "--scenes", "one or more scene files or presets"});
  if (o.samples == 0) throw InputError("no samples requested", {"", "--samples", "a positive count"});
  if (o.format != DatasetFormat::Synthetic && o.format != DatasetFormat::BatVisionV2)
    throw InputError("cannot generate this format", {"", "--format", "synthetic or bv2"});
  const SplitRatios& r = o.splits;
  for (double v : {r.train, r.val, r.test})
    if (!(std::isfinite(v) && v >= 0 && v <= 1e6))
      throw InputError("split ratios must be finite, non-negative and at most 1e6", {"", "splits", "e.g. 0.8,0.1,0.1"});
  if (!(r.train + r.val + r.test > 0))
    throw InputError("split ratios must not all be zero", {"", "splits", "e.g. 0.8,0.1,0.1"});
  if (!(std::isfinite(o.maxDepthM) && o.maxDepthM > 0))
    throw InputError("must be a finite positive depth", {"", "max_depth_m", "metres > 0"});
}

// Loads the scenes, assigns folders and splits, and samples every scene's poses.
// With `resources` null (merging), no poses are sampled and no simulators built.
std::vector<SceneContext> prepareScenes(const GeneratorOptions& o, const sim::SimulationConfig& config,
                                        const sim::SimulationResources* resources) {
  std::vector<SceneContext> contexts(o.scenes.size());
  const std::vector<Split> splits = assignSceneSplits(o.scenes, o.splits);
  std::vector<std::string> used;
  const std::uint64_t k = o.scenes.size();
  for (std::size_t s = 0; s < contexts.size(); ++s) {
    SceneContext& c = contexts[s];
    c.spec = o.scenes[s];
    c.split = splits[s];
    c.scene = scenes::loadScene(c.spec);
    std::string folder = folderName(c.scene.name.empty() ? "scene" : c.scene.name);
    std::string candidate = folder;
    for (int n = 2; std::find(used.begin(), used.end(), candidate) != used.end(); ++n)
      candidate = folder + "-" + std::to_string(n);
    c.folder = candidate;
    used.push_back(candidate);
    if (!resources) continue;
    const std::uint64_t count = o.samples / k + (s < o.samples % k ? 1 : 0);
    if (count == 0) continue;
    scenes::PoseSamplerConfig poseConfig = config.poses;
    poseConfig.count = static_cast<int>(count);
    const scenes::SceneQuery query(c.scene);
    c.poses = scenes::PoseSampler(query, poseConfig).sample(streamKey(o.seed, {0x706f736573ull /* "poses" */, s}));
    BV_CHECK_EQ(c.poses.size(), count);
    c.simulator = std::make_unique<sim::Simulator>(c.scene, config, *resources);
  }
  return contexts;
}

// `effective`, when given, receives every configuration value used, defaults included.
sim::SimulationConfig parseSimulationConfig(const GeneratorOptions& o, Json* effective = nullptr) {
  const ConfigNode root = ConfigNode::parseString(o.configText, o.configSource);
  sim::SimulationConfig config = sim::SimulationConfig::fromConfig(root);
  root.finish();
  if (effective) *effective = Json::parse(root.dumpEffective());
  // Real BatVision V2 depth has holes (21.7 % of the sample's pixels): a bv2 dataset turns the
  // depth-sensor model on unless the configuration says otherwise.
  const Json given = Json::parse(o.configText);
  const bool said = given.is_object() && given.contains("camera") && given["camera"].is_object() &&
                    given["camera"].contains("sensor") && given["camera"]["sensor"].is_object() &&
                    given["camera"]["sensor"].contains("enabled");
  if (o.format == DatasetFormat::BatVisionV2 && !said) {
    config.camera.sensor.enabled = true;
    if (effective) (*effective)["camera"]["sensor"]["enabled"] = true;
  }
  return config;
}

// Throws when `outDir` already holds a dataset made with other options.

void writeGenerationFileIfAbsent(const GeneratorOptions& o, const std::string& outDir) {
  const std::string path = outDir + "/" + kGenerationFile;
  if (fileExists(path)) return;
  makeDirectories(outDir);
  writeFileAtomic(path, optionsJson(o).dump(2) + "\n");
}

}  // namespace

Shard parseShard(const std::string& text) {
  const auto slash = text.find('/');
  try {
    if (slash != std::string::npos) {
      std::size_t used = 0;
      const unsigned long k = std::stoul(text.substr(0, slash), &used);
      if (used != slash) throw std::invalid_argument("k");
      const std::string rest = text.substr(slash + 1);
      const unsigned long n = std::stoul(rest, &used);
      if (used != rest.size()) throw std::invalid_argument("n");
      if (n >= 1 && k < n && n <= 1000000) return {static_cast<std::uint32_t>(k), static_cast<std::uint32_t>(n)};
    }
  } catch (const std::logic_error&) {
  }
  throw InputError("bad shard '" + text + "'", {"", "--shard", "K/N with 0 <= K < N, e.g. 0/4"});
}

void checkGenerationRecord(const GeneratorOptions& o, const std::string& outDir) {
  const std::string path = outDir + "/" + kGenerationFile;
  if (!fileExists(path)) return;
  Json theirs;
  try {
    theirs = Json::parse(readFile(path));
  } catch (const Json::exception& e) {
    throw InputError(std::string("unreadable generation record: ") + e.what(), {path});
  }
  if (theirs != optionsJson(o))
    throw InputError(
        "this folder holds a dataset generated with other options (scenes, samples, seed, format, "
        "splits or configuration); use another --out or the same options",
        {path});
}

GeneratorOptions readGenerationOptions(const std::string& outDir) {
  const std::string path = outDir + "/" + kGenerationFile;
  if (!fileExists(path)) throw InputError("no generation record: not a dataset made by make-dataset", {path});
  Json j;
  try {
    j = Json::parse(readFile(path));
    GeneratorOptions o;
    if (j.at("format_version").get<int>() != kFormatVersion) throw InputError("unsupported format_version", {path});
    o.scenes = j.at("scenes").get<std::vector<std::string>>();
    o.samples = j.at("samples").get<std::uint64_t>();
    o.seed = j.at("seed").get<std::uint64_t>();
    o.format = parseDatasetFormat(j.at("format").get<std::string>(), path);
    o.splits = {j.at("splits").at("train").get<double>(), j.at("splits").at("val").get<double>(),
                j.at("splits").at("test").get<double>()};
    o.maxDepthM = j.at("max_depth_m").get<double>();
    o.configText = j.at("config").dump();
    o.configSource = path;
    return o;
  } catch (const Json::exception& e) {
    throw InputError(std::string("malformed generation record: ") + e.what(), {path});
  }
}

namespace {

// The disk: refuse up front what cannot fit, before anything is written. The estimate: the
// recording's bytes exactly, and 1 byte per camera pixel for the compressed depth and camera
// images together (measured: about 0.55).
void refuseWhatCannotFit(const GeneratorOptions& options, const sim::SimulationConfig& config,
                         const std::string& outDir, Shard shard) {
  // This shard's samples (index, index + count, ...), counted without a loop over them.
  const std::uint64_t toMake =
      options.samples > shard.index ? (options.samples - shard.index - 1) / shard.count + 1 : 0;
  const double pixels = static_cast<double>(config.camera.width) * config.camera.height;
  const double perSample = 2.0 * 4.0 * config.recording.sensor.frames + pixels + 2048.0;
  std::error_code ec;
  fs::path existing = fs::absolute(outDir);
  while (!fs::exists(existing) && existing.has_parent_path() && existing != existing.parent_path())
    existing = existing.parent_path();
  const fs::space_info space = fs::space(existing, ec);
  const double needed = perSample * static_cast<double>(toMake);
  if (!ec && needed > static_cast<double>(space.available)) {
    char text[160];
    std::snprintf(text, sizeof text,
                  "%llu samples would take about %.1f GB (%.0f kB each) and the disk has %.1f GB free",
                  static_cast<unsigned long long>(toMake), needed / 1e9, perSample / 1e3, space.available / 1e9);
    throw InputError(std::string(text) + "; a resumed run keeps what is done, so free space and run it again",
                     {outDir, "--samples", "a dataset that fits on its disk"});
  }
}

// Sample `sample` of scene context c on disk: its audio, depth and camera files in the dataset's
// format, and its meta record (the CSV row and the files' checksums), written last.
void writeSample(const GeneratorOptions& options, const std::string& outDir, const SceneContext& c,
                 std::uint64_t sample, const RigPose& pose, const sim::SimulatedSample& simulated,
                 SampleRecord& record) {
  SampleFiles files;
  files.audio = simulated.recording.audio;
  files.depth = depthFromRaw(simulated.camera.width, simulated.camera.height, simulated.camera.depthM, 1.0);
  files.camera.width = simulated.camera.width;
  files.camera.height = simulated.camera.height;
  files.camera.channels = 1;
  files.camera.pixels = simulated.camera.gray;
  const std::string locationDir = outDir + "/" + c.folder;
  record.row = writeLocationSample(options.format, locationDir, stemOf(sample), files);
  char buf[64];
  auto fmt = [&](double v) {
    std::snprintf(buf, sizeof buf, "%.6f", v);
    return std::string(buf);
  };
  record.row.insert(record.row.end(),
                    {std::to_string(sample), c.folder, std::to_string(options.seed), fmt(pose.headWorld.x()),
                     fmt(pose.headWorld.y()), fmt(pose.headWorld.z()), fmt(radToDeg(pose.yawRadians))});
  // Columns 0/1, 2/3, 4/5 are (path, file name) of audio, depth and camera.
  record.files.clear();
  for (int f = 0; f < 3; ++f) {
    const std::string rel = c.folder + "/" + record.row[2 * f] + "/" + record.row[2 * f + 1];
    record.files.emplace_back(rel, fileChecksum(outDir + "/" + rel));
  }
  Json meta;
  meta["sample"] = sample;
  meta["row"] = record.row;
  meta["files"] = Json::array();
  for (const auto& [rel, checksum] : record.files) meta["files"].push_back({rel, checksum});
  writeFileAtomic(metaPath(outDir, c.folder, sample), meta.dump() + "\n");
}

}  // namespace

GeneratorTimings generateShard(const GeneratorOptions& options, const std::string& outDir, Shard shard) {
  checkOptions(options);
  BV_CHECK_LT(shard.index, shard.count);
  const auto wall0 = std::chrono::steady_clock::now();
  const sim::SimulationConfig config = parseSimulationConfig(options);
  checkGenerationRecord(options, outDir);

  refuseWhatCannotFit(options, config, outDir, shard);
  const int threads = options.threads > 0 ? options.threads : static_cast<int>(std::thread::hardware_concurrency());
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism,
                            static_cast<std::size_t>(std::max(1, threads)));

  // SIGTERM or SIGINT, from here on (a signal during the set-up too): the samples in flight finish,
  // no new one starts, and the job ends with what is done on disk (a rerun continues from there).
  installStopHandlers();
  StageClock clock;
  auto t0 = std::chrono::steady_clock::now();
  const sim::SimulationResources resources = sim::SimulationResources::load(config);
  std::vector<SceneContext> contexts = prepareScenes(options, config, &resources);
  StageClock::add(clock.scene, secondsSince(t0));
  // Recorded only once the scenes are known to load, so a typo in a scene spec leaves nothing behind.
  writeGenerationFileIfAbsent(options, outDir);
  for (const SceneContext& c : contexts) {
    makeDirectories(outDir + "/" + c.folder + "/meta");
    removeStaleTemporaries(outDir + "/" + c.folder, shard);
  }

  std::vector<std::uint64_t> mine;
  for (std::uint64_t i = shard.index; i < options.samples; i += shard.count) mine.push_back(i);

  GeneratorTimings timings;
  std::atomic<std::uint64_t> generated{0}, kept{0}, redone{0};
  Progress progress(
      "make-dataset" + (shard.count > 1 ? " shard " + std::to_string(shard.index) + "/" + std::to_string(shard.count)
                                        : std::string()),
      mine.size());
  const std::uint64_t k = contexts.size();
  std::atomic<std::uint64_t> skipped{0};
  tbb::parallel_for(std::size_t{0}, mine.size(), [&](std::size_t j) {
    if (stopRequested()) {
      skipped.fetch_add(1);
      return;
    }
    const std::uint64_t sample = mine[j];
    const std::size_t s = sample % k;
    const SceneContext& c = contexts[s];
    SampleRecord record;
    std::string why;
    if (readVerifiedRecord(outDir, c.folder, sample, record, why)) {
      kept.fetch_add(1);
      progress.advance();
      return;
    }
    if (fileExists(metaPath(outDir, c.folder, sample))) {
      log::warn("redoing sample {}: {}", sample, why);
      redone.fetch_add(1);
    }
    const RigPose& pose = c.poses[sample / k];
    const sim::SimulatedSample simulated = c.simulator->simulate(pose, options.seed, sample);
    StageClock::add(clock.propagation, simulated.timings.propagationSeconds);
    StageClock::add(clock.synthesis, simulated.timings.synthesisSeconds);
    StageClock::add(clock.recording, simulated.timings.recordingSeconds);
    StageClock::add(clock.camera, simulated.timings.cameraSeconds);

    const auto io0 = std::chrono::steady_clock::now();
    writeSample(options, outDir, c, sample, pose, simulated, record);
    StageClock::add(clock.io, secondsSince(io0));
    generated.fetch_add(1);
    progress.advance();
  });
  if (skipped > 0)
    throw Interrupted("make-dataset stopped with " + std::to_string(kept + generated) + " of " +
                      std::to_string(mine.size()) + " samples on disk; run the same command again to make the other " +
                      std::to_string(skipped.load()) + " (" + outDir + ")");
  progress.finish();

  clock.into(timings);
  timings.generated = generated;
  timings.kept = kept;
  timings.redone = redone;
  timings.wallSeconds = secondsSince(wall0);
  return timings;
}

void mergeDataset(const std::string& outDir) {
  const GeneratorOptions options = readGenerationOptions(outDir);
  Json effectiveConfig;
  const sim::SimulationConfig config = parseSimulationConfig(options, &effectiveConfig);
  const std::vector<SceneContext> contexts = prepareScenes(options, config, nullptr);
  const std::uint64_t k = contexts.size();
  std::vector<std::vector<std::vector<std::string>>> rows(k);
  Json files = Json::array();
  for (std::uint64_t sample = 0; sample < options.samples; ++sample) {
    const SceneContext& c = contexts[sample % k];
    SampleRecord record;
    std::string why;
    if (!readVerifiedRecord(outDir, c.folder, sample, record, why))
      throw InputError(
          "sample " + std::to_string(sample) + " is not done (" + why + "): run make-dataset for every shard first",
          {outDir});
    rows[sample % k].push_back(record.row);
    for (const auto& [rel, checksum] : record.files) files.push_back({rel, checksum});
  }
  // generation.json is written only by the shards that start before it exists; with every sample
  // done they are long past it, so a temporary of it is one whose writer was killed (a requeued
  // cluster task), stale on whichever host it ran.
  std::error_code ec;
  for (auto it = fs::directory_iterator(outDir, ec); !ec && it != fs::directory_iterator(); it.increment(ec))
    if (it->path().filename().string().rfind(std::string(kGenerationFile) + ".tmp-", 0) == 0)
      fs::remove(it->path(), ec);
  // Every CSV and dataset.json are written as one (dataset.json last): a full disk changes none.
  std::vector<std::pair<std::string, std::string>> outputs;
  Json sceneList = Json::array();
  for (std::uint64_t s = 0; s < k; ++s) {
    const SceneContext& c = contexts[s];
    const std::string locationDir = outDir + "/" + c.folder;
    makeDirectories(locationDir);
    for (Split split : {Split::Train, Split::Val, Split::Test})
      outputs.emplace_back(
          locationCsvPath(locationDir, split),
          locationCsvText(extraColumns(), split == c.split ? rows[s] : std::vector<std::vector<std::string>>{}));
    sceneList.push_back(
        {{"folder", c.folder}, {"spec", c.spec}, {"split", splitName(c.split)}, {"samples", rows[s].size()}});
  }
  Json manifest = optionsJson(options);
  manifest["effective_config"] = effectiveConfig;
  manifest["versions"] = versionsJson();
  manifest["scene_folders"] = sceneList;
  manifest["files"] = files;
  outputs.emplace_back(outDir + "/dataset.json", manifest.dump(2) + "\n");
  writeFilesAtomic(outputs);
}

}  // namespace bv::dataset

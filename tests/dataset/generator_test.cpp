#include "bv/dataset/generator.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/sim/sensor.h"

#include "../temp_dir.h"
#include "fast_config.h"

namespace bv::dataset {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

// Small but complete: every stage runs, at a quality that keeps the test fast.
using testing::kFastConfig;

GeneratorOptions fastOptions(std::uint64_t samples = 6) {
  GeneratorOptions o;
  o.scenes = {"shoebox", "l-office", "preset:office?seed=3&rooms=2"};
  o.samples = samples;
  o.seed = 11;
  o.configText = kFastConfig;
  o.configSource = "fast.json";
  o.threads = 1;
  return o;
}

// Relative path -> bytes of every file under `root`.
std::map<std::string, std::string> snapshot(const std::string& root) {
  std::map<std::string, std::string> files;
  for (const auto& entry : fs::recursive_directory_iterator(root))
    if (entry.is_regular_file()) files[fs::relative(entry.path(), root).string()] = readFile(entry.path().string());
  return files;
}

void expectSameTree(const std::map<std::string, std::string>& a, const std::map<std::string, std::string>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [path, bytes] : a) {
    auto it = b.find(path);
    ASSERT_NE(it, b.end()) << path;
    EXPECT_TRUE(it->second == bytes) << path << " differs"
                                     << (bytes.size() < 4096 ? ":\n" + bytes + "\nvs\n" + it->second : std::string());
  }
}

std::map<std::string, std::string> generateAll(GeneratorOptions o, const std::string& dir) {
  generateShard(o, dir, {});
  mergeDataset(dir);
  return snapshot(dir);
}

TEST(Generator, SameSeedSameBytesForAnyThreadCountAndSharding) {
  TempDir tmp;
  GeneratorOptions o = fastOptions();
  const auto one = generateAll(o, tmp.file("one"));
  o.threads = 2;
  const auto two = generateAll(o, tmp.file("two"));
  expectSameTree(one, two);
  // Three shards, run in an order other than their index, then merged.
  for (std::uint32_t k : {2u, 0u, 1u}) generateShard(o, tmp.file("sharded"), {k, 3});
  EXPECT_THROW(mergeDataset(tmp.file("missing")), InputError);
  mergeDataset(tmp.file("sharded"));
  expectSameTree(one, snapshot(tmp.file("sharded")));
  // A different seed gives different recordings.
  o.seed = 12;
  const auto other = generateAll(o, tmp.file("other"));
  EXPECT_NE(other.at("shoebox/audio/000000.wav"), one.at("shoebox/audio/000000.wav"));
}

TEST(Generator, MergeRefusesIncompleteShards) {
  TempDir tmp;
  const GeneratorOptions o = fastOptions();
  generateShard(o, tmp.path(), {0, 2});
  try {
    mergeDataset(tmp.path());
    FAIL() << "merged an incomplete dataset";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("sample 1 is not done"), std::string::npos) << e.what();
  }
}

TEST(Generator, MergeOnAFullDiskWritesNothingAndMergesLater) {
  // merge-dataset on a full disk left CSVs without dataset.json: now every CSV and dataset.json are
  // written as one, so the folder holds no CSV until a merge succeeds.
  TempDir tmp;
  const GeneratorOptions o = fastOptions();
  generateShard(o, tmp.path(), {});
  const auto before = snapshot(tmp.path());
  auto child = [&] {
    std::signal(SIGXFSZ, SIG_IGN);
    const rlimit limit{2048, 2048};  // the CSVs fit, dataset.json does not
    setrlimit(RLIMIT_FSIZE, &limit);
    try {
      mergeDataset(tmp.path());
    } catch (const IoError& e) {
      const bool named = std::string(e.what()).find("dataset.json") != std::string::npos;
      std::exit(named && snapshot(tmp.path()) == before ? 0 : 2);
    }
    std::exit(3);
  };
  EXPECT_EXIT(child(), ::testing::ExitedWithCode(0), "");
  mergeDataset(tmp.path());
  EXPECT_TRUE(fileExists(tmp.file("dataset.json")));
  EXPECT_TRUE(fileExists(tmp.file("shoebox/train.csv")));
}

TEST(Generator, CorruptedSampleIsDetectedAndRegenerated) {
  TempDir tmp;
  const GeneratorOptions o = fastOptions();
  const auto reference = generateAll(o, tmp.path());
  const std::string wav = tmp.file("l-office/audio/000001.wav");
  std::string bytes = readFile(wav);
  bytes[bytes.size() / 2] ^= 0x5a;
  writeFileAtomic(wav, bytes);
  fs::remove(tmp.file("shoebox/depth/000003.exr"));
  const GeneratorTimings t = generateShard(o, tmp.path(), {});
  EXPECT_EQ(t.redone, 2u);
  EXPECT_EQ(t.generated, 2u);
  EXPECT_EQ(t.kept, 4u);
  mergeDataset(tmp.path());
  expectSameTree(reference, snapshot(tmp.path()));
}

TEST(Generator, OtherOptionsInTheSameFolderAreRefused) {
  TempDir tmp;
  GeneratorOptions o = fastOptions(3);
  generateShard(o, tmp.path(), {});
  o.seed = 99;
  try {
    generateShard(o, tmp.path(), {});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("generation.json"), std::string::npos) << e.what();
  }
  o.seed = 11;
  o.threads = 2;  // threads do not change the dataset: accepted
  EXPECT_NO_THROW(generateShard(o, tmp.path(), {}));
  o.configText = R"({"rays": 1500, "no_such_key": 1})";
  EXPECT_THROW(generateShard(o, tmp.file("bad"), {}), ConfigError);
  EXPECT_FALSE(fileExists(tmp.file("bad/generation.json")));  // nothing written for a bad config
  o.configText = kFastConfig;
  o.scenes = {"shoebox", "no-such-scene.obj"};
  EXPECT_THROW(generateShard(o, tmp.file("badscene"), {}), InputError);
  EXPECT_FALSE(fileExists(tmp.file("badscene/generation.json")));  // nor for a scene that does not load
}

TEST(Generator, SplitsAreByWholeScenesAndTheReaderReadsThem) {
  TempDir tmp;
  for (DatasetFormat format : {DatasetFormat::Synthetic, DatasetFormat::BatVisionV2}) {
    GeneratorOptions o = fastOptions();
    o.format = format;
    const std::string dir = tmp.file(datasetFormatName(format));
    generateAll(o, dir);
    ReaderConfig rc;
    rc.format = format;
    std::map<std::string, Split> sceneSplit;
    std::size_t total = 0;
    for (Split split : {Split::Train, Split::Val, Split::Test}) {
      const auto reader = openDataset(dir, split, rc);
      total += reader->size();
      for (std::size_t i = 0; i < reader->size(); ++i) {
        const auto [it, inserted] = sceneSplit.emplace(reader->info(i).location, split);
        EXPECT_EQ(it->second, split) << "scene " << reader->info(i).location << " in two splits";
      }
      if (reader->size() == 0) continue;
      const Sample s = reader->read(0);
      EXPECT_EQ(s.audio.channelCount(), 2);
      EXPECT_EQ(s.audio.frameCount(), 6000u);
      EXPECT_EQ(s.depth.width, 128);
      EXPECT_DOUBLE_EQ(reader->maxDepthM(), 12.0);
      EXPECT_GT(s.depth.validCount(), 128u * 128u / 2);
    }
    EXPECT_EQ(total, 6u);
    EXPECT_EQ(sceneSplit.size(), 3u);
    EXPECT_EQ(sceneSplit.at("shoebox"), Split::Train);
    EXPECT_EQ(sceneSplit.at("l-office"), Split::Val);
  }
}

TEST(Generator, SplitsAreStratifiedByPreset) {
  // 8 offices, then 4 hallways, then 4 conference rooms: every preset has held-out scenes (the
  // last of its own), not only the last preset of the list.
  std::vector<std::string> specs;
  for (int i = 0; i < 8; ++i) specs.push_back("preset:office?seed=" + std::to_string(i));
  for (int i = 0; i < 4; ++i) specs.push_back("preset:hallway?seed=" + std::to_string(i));
  for (int i = 0; i < 4; ++i) specs.push_back("preset:conference");
  const std::vector<Split> s = assignSceneSplits(specs, {0.8, 0.1, 0.1});
  ASSERT_EQ(s.size(), specs.size());
  auto count = [&](std::size_t from, std::size_t to, Split which) {
    return std::count(s.begin() + from, s.begin() + to, which);
  };
  for (const auto& [from, to] : {std::pair<std::size_t, std::size_t>{0, 8}, {8, 12}, {12, 16}}) {
    EXPECT_EQ(count(from, to, Split::Test), 1) << from;
    EXPECT_EQ(count(from, to, Split::Val), 1) << from;
    EXPECT_EQ(s[to - 1], Split::Test) << "the last scene of each preset is test";
    EXPECT_EQ(s[to - 2], Split::Val);
  }
  // Mesh files are one group, split as before; a test-only list is all test.
  const std::vector<Split> files = assignSceneSplits({"a.obj", "b.obj", "c.obj"}, {0.8, 0.1, 0.1});
  EXPECT_EQ(files, (std::vector<Split>{Split::Train, Split::Val, Split::Test}));
  EXPECT_EQ(assignSceneSplits({"preset:open-plan?seed=1", "preset:open-plan?seed=2"}, {0, 0, 1}),
            (std::vector<Split>{Split::Test, Split::Test}));
  // A group too small to hold out its own scenes: the list is split in order, as one group.
  EXPECT_EQ(assignSceneSplits({"shoebox", "l-office", "preset:office?seed=3"}, {0.8, 0.1, 0.1}),
            (std::vector<Split>{Split::Train, Split::Val, Split::Test}));
}

#ifdef BV_BATVISION_EXE
// Kills a real make-dataset process mid-way (SIGKILL, no chance to clean up) and resumes it.
TEST(Generator, KilledRunResumesToTheSameBytes) {
  TempDir tmp;
  GeneratorOptions o = fastOptions(12);
  const auto reference = generateAll(o, tmp.file("reference"));
  const std::string config = tmp.file("fast.json");
  writeFileAtomic(config, kFastConfig);
  const std::string out = tmp.file("killed");
  auto command = [&](const char* threads) {
    return std::vector<std::string>{BV_BATVISION_EXE,
                                    "-q",
                                    "make-dataset",
                                    "--scenes",
                                    "shoebox",
                                    "l-office",
                                    "preset:office?seed=3&rooms=2",
                                    "--samples",
                                    "12",
                                    "--seed",
                                    "11",
                                    "--config",
                                    config,
                                    "--out",
                                    out,
                                    "--threads",
                                    threads};
  };
  auto spawn = [](const std::vector<std::string>& args) {
    const pid_t pid = fork();
    if (pid == 0) {
      std::vector<char*> argv;
      for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      execv(argv[0], argv.data());
      _exit(127);
    }
    return pid;
  };
  const pid_t pid = spawn(command("1"));
  ASSERT_GT(pid, 0);
  // Wait until some but not all samples are done, then kill.
  auto doneCount = [&] {
    std::size_t n = 0;
    std::error_code ec;
    for (const char* scene : {"shoebox", "l-office", "office-seed3"})
      for (auto it = fs::directory_iterator(out + "/" + scene + "/meta", ec); !ec && it != fs::directory_iterator();
           ++it)
        n += it->path().extension() == ".json";
    return n;
  };
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (doneCount() < 3 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the run finished before it could be killed";
  EXPECT_LT(doneCount(), 12u);
  EXPECT_FALSE(fileExists(out + "/dataset.json"));
  const pid_t resumed = spawn(command("2"));
  waitpid(resumed, &status, 0);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  // The resumed run removes the killed run's temporaries: the folder equals the reference.
  expectSameTree(reference, snapshot(out));
}
#endif

TEST(Generator, ResumeRemovesOnlyItsOwnShardsTemporaries) {
  TempDir tmp;
  const GeneratorOptions o = fastOptions();
  generateShard(o, tmp.path(), {0, 2});
  // Temporaries as a killed writer leaves them: sample 2 is shard 0's, sample 3 shard 1's.
  std::ofstream(tmp.file("office-seed3/audio/000002.wav.tmp-4242")) << "partial";
  std::ofstream(tmp.file("shoebox/audio/000003.wav.tmp-4243")) << "partial";
  generateShard(o, tmp.path(), {0, 2});
  EXPECT_FALSE(fileExists(tmp.file("office-seed3/audio/000002.wav.tmp-4242")));
  EXPECT_TRUE(fileExists(tmp.file("shoebox/audio/000003.wav.tmp-4243")));  // another shard's, maybe live
}

TEST(Generator, ManifestListsEveryFileWithItsChecksumAndTheEffectiveConfig) {
  TempDir tmp;
  const GeneratorOptions o = fastOptions();
  generateAll(o, tmp.path());
  const auto manifest = nlohmann::json::parse(readFile(tmp.file("dataset.json")));
  EXPECT_EQ(manifest.at("seed").get<std::uint64_t>(), 11u);
  EXPECT_DOUBLE_EQ(manifest.at("max_depth_m").get<double>(), 12.0);
  EXPECT_TRUE(manifest.at("versions").contains("Embree"));
  // The effective configuration holds the given values and the defaults that were used.
  const auto& config = manifest.at("effective_config");
  EXPECT_EQ(config.at("rays").get<int>(), 1500);
  EXPECT_EQ(config.at("camera").at("width").get<int>(), 48);
  EXPECT_EQ(config.at("recording").at("sensor").at("latency_samples").get<int>(), sim::SensorConfig{}.latencySamples);
  EXPECT_DOUBLE_EQ(config.at("rig").at("head_height_m").get<double>(), 0.30);
  std::size_t listed = 0;
  for (const auto& entry : manifest.at("files")) {
    const std::string rel = entry.at(0).get<std::string>();
    EXPECT_EQ(fileChecksum(tmp.file(rel)), entry.at(1).get<std::string>()) << rel;
    ++listed;
  }
  EXPECT_EQ(listed, 3 * o.samples);
}

// A --format bv2 dataset holds the same sample as the synthetic one, in the real V2 file types.
TEST(Generator, Bv2FilesHoldTheSameSampleAsSyntheticFiles) {
  TempDir tmp;
  GeneratorOptions o = fastOptions(3);
  // The same camera for both (bv2 turns the depth-sensor model on unless the config says).
  nlohmann::json config = nlohmann::json::parse(o.configText);
  config["camera"]["sensor"]["enabled"] = false;
  o.configText = config.dump();
  generateAll(o, tmp.file("synthetic"));
  o.format = DatasetFormat::BatVisionV2;
  generateAll(o, tmp.file("bv2"));
  ReaderConfig rc;
  rc.checkFilesExist = true;
  const auto synthetic = openDataset(tmp.file("synthetic"), Split::Train, rc);
  const auto bv2 = openDataset(tmp.file("bv2"), Split::Train, rc);
  ASSERT_EQ(bv2->format(), DatasetFormat::BatVisionV2);
  ASSERT_EQ(synthetic->size(), bv2->size());
  ASSERT_GT(synthetic->size(), 0u);
  const RawSample a = synthetic->readRaw(0), b = bv2->readRaw(0);
  ASSERT_EQ(a.audio.channels.size(), b.audio.channels.size());
  for (std::size_t c = 0; c < a.audio.channels.size(); ++c)
    for (std::size_t n = 0; n < a.audio.frameCount(); ++n)
      ASSERT_NEAR(a.audio.channels[c][n], b.audio.channels[c][n], 1e-7);  // 32-bit PCM quantisation
  ASSERT_EQ(a.depth.size(), b.depth.size());
  for (std::size_t i = 0; i < a.depth.size(); ++i) {
    ASSERT_EQ(a.depth.valid[i], b.depth.valid[i]);
    ASSERT_NEAR(a.depth.metres[i], b.depth.metres[i], 0.0005 + 1e-6);  // millimetre rounding
  }
  const io::ImageF grayA = lumaFromImage(a.camera), grayB = lumaFromImage(b.camera);
  ASSERT_EQ(grayA.pixels.size(), grayB.pixels.size());
  double err = 0;
  for (std::size_t i = 0; i < grayA.pixels.size(); ++i) err += std::abs(grayA.pixels[i] - grayB.pixels[i]);
  EXPECT_LT(err / grayA.pixels.size(), 2.0);  // JPEG (quality 95) of smooth shading, in grey levels
}

TEST(Generator, Bv2TurnsTheDepthSensorModelOnByDefault) {
  TempDir tmp;
  GeneratorOptions o = fastOptions(3);
  o.format = DatasetFormat::BatVisionV2;
  generateAll(o, tmp.file("bv2"));
  const auto manifest = nlohmann::json::parse(readFile(tmp.file("bv2/dataset.json")));
  EXPECT_TRUE(manifest.at("effective_config").at("camera").at("sensor").at("enabled").get<bool>());
  const auto reader = openDataset(tmp.file("bv2"), Split::Train);
  std::size_t valid = 0, pixels = 0;
  for (std::size_t i = 0; i < reader->size(); ++i) {
    const RawSample r = reader->readRaw(i);
    valid += r.depth.validCount();
    pixels += r.depth.size();
  }
  EXPECT_LT(valid, pixels);  // holes, as real depth has
  // A synthetic-format dataset keeps the ideal camera.
  o.format = DatasetFormat::Synthetic;
  generateAll(o, tmp.file("synthetic"));
  EXPECT_FALSE(nlohmann::json::parse(readFile(tmp.file("synthetic/dataset.json")))
                   .at("effective_config")
                   .at("camera")
                   .at("sensor")
                   .at("enabled")
                   .get<bool>());
}

TEST(Generator, ShardParsing) {
  EXPECT_EQ(parseShard("2/5").index, 2u);
  EXPECT_EQ(parseShard("2/5").count, 5u);
  for (const char* bad : {"5/5", "1", "a/b", "1/0", "-1/3", "1/3x"}) EXPECT_THROW(parseShard(bad), InputError) << bad;
}

// Non-finite or overflowing split ratios and depths are refused before anything is written (huge
// ratios once overflowed a buffer when their sum became infinite).
TEST(Generator, NonFiniteOrHugeOptionsAreRefused) {
  TempDir tmp;
  for (SplitRatios r :
       {SplitRatios{1e308, 1e308, 1e308}, SplitRatios{INFINITY, 0, 0}, SplitRatios{NAN, 1, 1}, SplitRatios{0, 0, 0}}) {
    GeneratorOptions o;
    o.scenes = {"shoebox"};
    o.samples = 1;
    o.splits = r;
    EXPECT_THROW(generateShard(o, tmp.file("a"), {}), InputError) << r.train;
  }
  GeneratorOptions o;
  o.scenes = {"shoebox"};
  o.samples = 1;
  o.maxDepthM = INFINITY;
  EXPECT_THROW(generateShard(o, tmp.file("b"), {}), InputError);
  EXPECT_FALSE(std::filesystem::exists(tmp.file("a/dataset.json")));
}

}  // namespace
}  // namespace bv::dataset

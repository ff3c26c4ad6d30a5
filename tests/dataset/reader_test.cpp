#include "bv/dataset/reader.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>

#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/core/rng.h"
#include "bv/dataset/encoding.h"
#include "bv/dataset/pipeline.h"
#include "bv/dataset/writer.h"
#include "bv/io/csv.h"
#include "bv/io/npy.h"

#include "../temp_dir.h"

namespace bv::dataset {
namespace {

namespace stdfs = std::filesystem;

const std::string kRealSample = std::string(BV_REAL_SAMPLE_DIR);

template <typename F>
std::string errorOf(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// The real sample copied into <tmp>/loc47/{audio,depth,camera}/ with a train.csv the test writes
// (pandas-style unnamed index column first, columns in another order than the reader's).
std::string wrapRealSample(const testing::TempDir& dir) {
  const std::string loc = dir.file("loc47");
  for (const char* sub : {"audio", "depth", "camera"}) stdfs::create_directories(stdfs::path(loc) / sub);
  stdfs::copy_file(kRealSample + "/audio_47.wav", loc + "/audio/audio_47.wav");
  stdfs::copy_file(kRealSample + "/depth_47.npy", loc + "/depth/depth_47.npy");
  stdfs::copy_file(kRealSample + "/camera_47.jpeg", loc + "/camera/camera_47.jpeg");
  io::writeCsv(
      loc + "/train.csv",
      {"", "depth path", "depth file name", "camera path", "camera file name", "audio path", "audio file name"},
      {{"0", "depth", "depth_47.npy", "camera", "camera_47.jpeg", "audio", "audio_47.wav"}});
  return loc;
}

TEST(BatVisionV2Reader, ReadsTheRealSampleWithTheReadmesValues) {
  if (!fileExists(kRealSample + "/audio_47.wav"))
    FAIL() << "the real BatVision V2 sample the repo ships is missing: " << kRealSample;
  testing::TempDir dir;
  wrapRealSample(dir);
  // The dataset root holds location folders; the format is told by the files.
  EXPECT_EQ(detectDatasetFormat(dir.path()), DatasetFormat::BatVisionV2);
  const auto reader = openDataset(dir.path(), Split::Train);
  EXPECT_EQ(reader->format(), DatasetFormat::BatVisionV2);
  EXPECT_EQ(reader->maxDepthM(), 30.0);
  ASSERT_EQ(reader->size(), 1u);
  EXPECT_EQ(reader->info(0).location, "loc47");
  ASSERT_EQ(reader->info(0).extra.size(), 1u);
  EXPECT_EQ(reader->info(0).extra[0], (std::pair<std::string, std::string>{"", "0"}));

  const io::NpyArray npy = io::readNpy(reader->info(0).depthPath);
  EXPECT_EQ(npy.dtype, io::NpyDtype::UInt16);
  EXPECT_EQ(npy.shape, (std::vector<std::size_t>{720, 1280}));

  const RawSample raw = reader->readRaw(0);
  EXPECT_EQ(raw.audio.sampleRate, 44100);
  ASSERT_EQ(raw.audio.channelCount(), 2);
  EXPECT_EQ(raw.audio.frameCount(), 20000u);
  EXPECT_EQ(raw.depth.width, 1280);
  EXPECT_EQ(raw.depth.height, 720);
  const double invalid = 1.0 - static_cast<double>(raw.depth.validCount()) / raw.depth.size();
  EXPECT_NEAR(invalid, 0.217, 0.0005);  // README: 21.7 %
  EXPECT_FLOAT_EQ(*std::max_element(raw.depth.metres.begin(), raw.depth.metres.end()), 15.711f);
  std::vector<float> valid;
  for (std::size_t i = 0; i < raw.depth.size(); ++i)
    if (raw.depth.valid[i]) valid.push_back(raw.depth.metres[i]);
  std::nth_element(valid.begin(), valid.begin() + valid.size() / 2, valid.end());
  EXPECT_NEAR(valid[valid.size() / 2], 1.029, 0.0015);  // README: median of valid pixels 1 029 mm
  EXPECT_EQ(raw.camera.width, 1280);
  EXPECT_EQ(raw.camera.height, 720);
  EXPECT_EQ(raw.camera.channels, 3);
  // README: onset (5 % of peak) at sample 286.
  EXPECT_NEAR(onsetSample(raw.audio, 0.05), 286, 2);

  const Sample s = reader->read(0);
  ASSERT_EQ(s.depth.width, 128);
  ASSERT_EQ(s.depth.height, 128);
  ASSERT_EQ(s.depthNormalised.size(), 128u * 128u);
  ASSERT_EQ(s.grayscale.pixels.size(), 128u * 128u);
  const float lo = *std::min_element(valid.begin(), valid.end());
  for (std::size_t i = 0; i < s.depth.size(); ++i) {
    if (!s.depth.valid[i]) {
      ASSERT_EQ(s.depthNormalised[i], 0.0f);
      continue;
    }
    ASSERT_GE(s.depth.metres[i], lo - 1e-4f);  // no hole was blended in
    ASSERT_LE(s.depth.metres[i], 15.711f + 1e-4f);
    ASSERT_FLOAT_EQ(s.depthNormalised[i], s.depth.metres[i] / 30.0f);
  }
  for (float g : s.grayscale.pixels) ASSERT_TRUE(g >= 0.0f && g <= 1.0f);
}

TEST(BatVisionV2Reader, ALocationFolderIsADatasetToo) {
  if (!fileExists(kRealSample + "/audio_47.wav"))
    FAIL() << "the real BatVision V2 sample the repo ships is missing: " << kRealSample;
  testing::TempDir dir;
  const std::string loc = wrapRealSample(dir);
  const auto reader = openDataset(loc, Split::Train);
  ASSERT_EQ(reader->size(), 1u);
  EXPECT_EQ(reader->info(0).location, "loc47");
}

// Per-ear float .npy audio and float millimetre depth with NaN / +-inf holes, written by the test.
struct V1Fixture {
  std::vector<std::vector<float>> left, right, depthMm;
  std::vector<io::Image8> cameras;
  int w = 40, h = 30;
};

V1Fixture writeV1(const std::string& root) {
  V1Fixture f;
  Rng rng(5);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<std::vector<std::string>> rows;
  for (int s = 0; s < 3; ++s) {
    std::vector<float> l(4410), r(4410), d(static_cast<std::size_t>(f.w) * f.h);
    for (auto& v : l) v = static_cast<float>(rng.uniform(-0.5, 0.5));
    for (auto& v : r) v = static_cast<float>(rng.uniform(-0.5, 0.5));
    for (std::size_t i = 0; i < d.size(); ++i) {
      const double u = rng.uniform();
      d[i] = u < 0.1    ? nan
             : u < 0.15 ? inf
             : u < 0.2  ? -inf
             : u < 0.25 ? 0.0f
                        : static_cast<float>(300 + 11000 * rng.uniform());
    }
    io::Image8 cam;
    cam.width = 24;
    cam.height = 16;
    cam.channels = 3;
    for (int i = 0; i < 24 * 16 * 3; ++i) cam.pixels.push_back(static_cast<std::uint8_t>(rng.below(256)));
    const std::string stem = "s" + std::to_string(s);
    makeDirectories(root + "/audio/left");
    makeDirectories(root + "/audio/right");
    makeDirectories(root + "/depth");
    makeDirectories(root + "/camera");
    io::writeNpy(root + "/audio/left/" + stem + ".npy", {l.size()}, l);
    io::writeNpy(root + "/audio/right/" + stem + ".npy", {r.size()}, r);
    io::writeNpy(root + "/depth/" + stem + ".npy", {static_cast<std::size_t>(f.h), static_cast<std::size_t>(f.w)}, d);
    io::writePng(root + "/camera/" + stem + ".png", cam);
    rows.push_back({"audio/right/" + stem + ".npy", "depth/" + stem + ".npy", "camera/" + stem + ".png",
                    "audio/left/" + stem + ".npy", "note " + std::to_string(s)});
    f.left.push_back(l);
    f.right.push_back(r);
    f.depthMm.push_back(d);
    f.cameras.push_back(cam);
  }
  const std::vector<std::string> columns = {"audio path right", "depth path", "camera path left", "audio path left",
                                            "note"};
  io::writeCsv(root + "/train.csv", columns, rows);
  io::writeCsv(root + "/val.csv", columns, {rows[2]});
  io::writeCsv(root + "/test.csv", columns, {});
  return f;
}

TEST(BatVisionV1Reader, FixtureWithNanAndInfDepthsReadsBackEqual) {
  testing::TempDir dir;
  const V1Fixture f = writeV1(dir.path());
  EXPECT_EQ(detectDatasetFormat(dir.path()), DatasetFormat::BatVisionV1);
  const auto reader = openDataset(dir.path(), Split::Train);
  EXPECT_EQ(reader->format(), DatasetFormat::BatVisionV1);
  EXPECT_EQ(reader->maxDepthM(), 12.0);
  ASSERT_EQ(reader->size(), 3u);
  for (std::size_t s = 0; s < 3; ++s) {
    const RawSample raw = reader->readRaw(s);
    EXPECT_EQ(raw.audio.channels[0], f.left[s]);
    EXPECT_EQ(raw.audio.channels[1], f.right[s]);
    EXPECT_EQ(raw.audio.sampleRate, 44100);
    ASSERT_EQ(raw.depth.width, f.w);
    ASSERT_EQ(raw.depth.height, f.h);
    for (std::size_t i = 0; i < raw.depth.size(); ++i) {
      const float mm = f.depthMm[s][i];
      const bool valid = std::isfinite(mm) && mm > 0;
      ASSERT_EQ(raw.depth.valid[i] != 0, valid) << "pixel " << i << " = " << mm << " mm";
      ASSERT_EQ(raw.depth.metres[i], valid ? static_cast<float>(static_cast<double>(mm) * 1e-3) : 0.0f);
    }
    EXPECT_EQ(raw.camera.pixels, f.cameras[s].pixels);
    EXPECT_EQ(reader->info(s).extra,
              (std::vector<std::pair<std::string, std::string>>{{"note", "note " + std::to_string(s)}}));
    const Sample sample = reader->read(s);
    for (std::size_t i = 0; i < sample.depth.size(); ++i) {
      ASSERT_TRUE(std::isfinite(sample.depth.metres[i]));
      ASSERT_TRUE(sample.depthNormalised[i] >= 0 && sample.depthNormalised[i] <= 1);
    }
  }
  EXPECT_EQ(openDataset(dir.path(), Split::Val)->size(), 1u);
  EXPECT_EQ(openDataset(dir.path(), Split::Test)->size(), 0u);
}

SampleFiles syntheticSample(int seed, int w, int h) {
  Rng rng(static_cast<std::uint64_t>(seed));
  SampleFiles s;
  s.audio.sampleRate = 44100;
  s.audio.channels.assign(2, std::vector<float>(20000));
  for (auto& ch : s.audio.channels)
    for (auto& v : ch) v = static_cast<float>(rng.uniform(-0.9, 0.9));
  std::vector<float> m(static_cast<std::size_t>(w) * h);
  for (auto& v : m) v = rng.uniform() < 0.2 ? 0.0f : static_cast<float>(0.3 + 25 * rng.uniform());
  s.depth = depthFromRaw(w, h, m, 1.0);
  s.camera.width = w;
  s.camera.height = h;
  s.camera.channels = 3;
  for (int i = 0; i < w * h * 3; ++i) s.camera.pixels.push_back(static_cast<std::uint8_t>((i * 7 + seed) % 256));
  return s;
}

TEST(SyntheticReader, FixtureReadsBackEqualWithManifestMaxDepth) {
  testing::TempDir dir;
  std::vector<SampleFiles> written;
  for (const char* location : {"office_b", "office_a"}) {
    std::vector<std::vector<std::string>> rows;
    for (int i = 0; i < 2; ++i) {
      written.push_back(syntheticSample(static_cast<int>(written.size()) + 1, 64, 48));
      std::vector<std::string> row = writeLocationSample(DatasetFormat::Synthetic, dir.file(location),
                                                         "sample_" + std::to_string(i), written.back());
      row.push_back("1.0 2.0 0.3");
      row.push_back(std::to_string(100 + i));
      rows.push_back(row);
    }
    writeLocationCsv(dir.file(location), Split::Train, {"pose", "seed"}, rows);
    writeLocationCsv(dir.file(location), Split::Test, {"pose", "seed"}, {});
  }
  writeFileAtomic(dir.file("dataset.json"), R"({"max_depth_m": 8.5, "seed": 1})");
  EXPECT_EQ(detectDatasetFormat(dir.path()), DatasetFormat::Synthetic);
  const auto reader = openDataset(dir.path(), Split::Train);
  EXPECT_EQ(reader->format(), DatasetFormat::Synthetic);
  EXPECT_EQ(reader->maxDepthM(), 8.5);
  ASSERT_EQ(reader->size(), 4u);
  // Locations in name order: office_a (samples 2, 3 written) before office_b (0, 1).
  const std::size_t order[4] = {2, 3, 0, 1};
  for (std::size_t i = 0; i < 4; ++i) {
    const SampleFiles& w = written[order[i]];
    const RawSample raw = reader->readRaw(i);
    EXPECT_EQ(raw.audio.channels, w.audio.channels);
    EXPECT_EQ(raw.depth.metres, w.depth.metres);
    EXPECT_EQ(raw.depth.valid, w.depth.valid);
    EXPECT_EQ(raw.camera.pixels, w.camera.pixels);
    EXPECT_EQ(reader->info(i).location, i < 2 ? "office_a" : "office_b");
    EXPECT_EQ(reader->info(i).extra[1].second, std::to_string(100 + i % 2));
    const Sample s = reader->read(i);
    for (std::size_t p = 0; p < s.depth.size(); ++p) {
      if (!s.depth.valid[p]) continue;
      ASSERT_FLOAT_EQ(s.depthNormalised[p], std::min(1.0f, s.depth.metres[p] / 8.5f));
    }
  }
  // Without max_depth_m anywhere, a synthetic dataset cannot be normalised: an error, not a guess.
  stdfs::remove(dir.file("dataset.json"));
  EXPECT_NE(errorOf([&] { openDataset(dir.path(), Split::Train); }).find("max depth is unknown"), std::string::npos);
  ReaderConfig config;
  config.maxDepthM = 10;
  EXPECT_EQ(openDataset(dir.path(), Split::Train, config)->maxDepthM(), 10.0);
}

TEST(BatVisionV2Reader, GeneratedV2FilesReadBackWithinTheirQuantisation) {
  testing::TempDir dir;
  const SampleFiles w = syntheticSample(9, 80, 60);
  const std::vector<std::string> row = writeLocationSample(DatasetFormat::BatVisionV2, dir.file("scene0"), "s0", w);
  writeLocationCsv(dir.file("scene0"), Split::Train, {}, {row});
  const auto reader = openDataset(dir.path(), Split::Train);
  EXPECT_EQ(reader->format(), DatasetFormat::BatVisionV2);
  const RawSample raw = reader->readRaw(0);
  for (int c = 0; c < 2; ++c)
    for (std::size_t i = 0; i < 20000; ++i)
      ASSERT_NEAR(raw.audio.channels[c][i], w.audio.channels[c][i], 1e-7);  // 32-bit PCM, float rounding
  EXPECT_EQ(raw.depth.valid, w.depth.valid);
  for (std::size_t i = 0; i < raw.depth.size(); ++i) ASSERT_NEAR(raw.depth.metres[i], w.depth.metres[i], 0.0005 + 1e-6);
  // The camera is a JPEG (lossy) of a high-frequency test pattern: the image read back is the one
  // written to within a fifth of what the flat mean-grey image misses it by.
  const std::size_t n = w.camera.pixels.size();
  double err = 0, mean = 0, flat = 0;
  for (std::size_t i = 0; i < n; ++i) err += std::abs(int(raw.camera.pixels[i]) - int(w.camera.pixels[i]));
  for (std::size_t i = 0; i < n; ++i) mean += double(w.camera.pixels[i]) / double(n);
  for (std::size_t i = 0; i < n; ++i) flat += std::abs(double(w.camera.pixels[i]) - mean);
  EXPECT_LT(err, 0.2 * flat) << "mean error " << err / double(n) << " grey levels, the flat image's "
                             << flat / double(n);
}

TEST(Readers, BadRowsGiveOneErrorNamingTheCsvRowAndFile) {
  testing::TempDir dir;
  const SampleFiles w = syntheticSample(2, 16, 12);
  const std::string loc = dir.file("loc");
  std::vector<std::vector<std::string>> rows;
  rows.push_back(writeLocationSample(DatasetFormat::Synthetic, loc, "a", w));
  rows.push_back(writeLocationSample(DatasetFormat::Synthetic, loc, "b", w));
  writeLocationCsv(loc, Split::Train, {}, rows);
  ReaderConfig config;
  config.maxDepthM = 10;
  const std::string csv = loc + "/train.csv";
  ASSERT_EQ(openDataset(dir.path(), Split::Train, config)->size(), 2u);

  // A missing file: caught when the dataset is opened.
  stdfs::rename(loc + "/depth/b.exr", loc + "/depth/b.moved");
  std::string e = errorOf([&] { openDataset(dir.path(), Split::Train, config); });
  EXPECT_NE(e.find(csv + ":3: depth file name: missing file " + loc + "/depth/b.exr"), std::string::npos) << e;
  stdfs::rename(loc + "/depth/b.moved", loc + "/depth/b.exr");

  // A mono recording, a 48 kHz recording, a truncated depth file: caught when the sample is read.
  const auto reader = openDataset(dir.path(), Split::Train, config);
  sim::AudioBuffer mono = w.audio;
  mono.channels.pop_back();
  sim::writeWav(loc + "/audio/b.wav", mono);
  e = errorOf([&] { reader->read(1); });
  EXPECT_NE(e.find(csv + ":3: audio file name: " + loc + "/audio/b.wav"), std::string::npos) << e;
  EXPECT_NE(e.find("channel"), std::string::npos) << e;
  sim::AudioBuffer fast = w.audio;
  fast.sampleRate = 48000;
  sim::writeWav(loc + "/audio/b.wav", fast);
  e = errorOf([&] { reader->read(1); });
  EXPECT_NE(e.find(csv + ":3: audio file name: " + loc + "/audio/b.wav"), std::string::npos) << e;
  EXPECT_NE(e.find("48000"), std::string::npos) << e;
  EXPECT_NO_THROW(reader->read(0));
  const std::string exr = readFile(loc + "/depth/a.exr");
  writeFileAtomic(loc + "/depth/a.exr", exr.substr(0, exr.size() / 2));
  e = errorOf([&] { reader->read(0); });
  EXPECT_NE(e.find(csv + ":2: depth file name: " + loc + "/depth/a.exr"), std::string::npos) << e;

  // A missing column names the CSV and the column.
  io::writeCsv(csv, {"audio path", "audio file name", "depth path", "depth file name", "camera path"},
               {{"audio", "a.wav", "depth", "a.exr", "camera"}});
  e = errorOf([&] { openDataset(dir.path(), Split::Train, config); });
  EXPECT_NE(e.find(csv), std::string::npos) << e;
  EXPECT_NE(e.find("missing column 'camera file name'"), std::string::npos) << e;

  // Not a dataset at all.
  e = errorOf([&] { openDataset(dir.file("nowhere"), Split::Train); });
  EXPECT_NE(e.find("not a directory"), std::string::npos) << e;
  makeDirectories(dir.file("empty"));
  e = errorOf([&] { openDataset(dir.file("empty"), Split::Train); });
  EXPECT_NE(e.find("not a dataset"), std::string::npos) << e;
}

TEST(SamplePipeline, GccItemsAreDeterministicPerEpochAndIndex) {
  testing::TempDir dir;
  // A recording with a clear onset at sample 300 so that the window's centre start is defined.
  SampleFiles w = syntheticSample(4, 32, 24);
  for (auto& ch : w.audio.channels)
    for (std::size_t i = 0; i < ch.size(); ++i)
      ch[i] = i < 300 ? 0.0f : 0.5f * std::sin(0.3f * i) * std::exp(-(i - 300.0f) / 800);
  std::vector<std::vector<std::string>> rows = {writeLocationSample(DatasetFormat::Synthetic, dir.file("l"), "x", w)};
  writeLocationCsv(dir.file("l"), Split::Train, {}, rows);
  ReaderConfig rc;
  rc.maxDepthM = 12;
  const auto reader = openDataset(dir.path(), Split::Train, rc);
  std::vector<float> chirp(132);
  for (std::size_t i = 0; i < chirp.size(); ++i) chirp[i] = std::sin(0.01f * i * i);
  PipelineConfig pc;
  pc.augmentation.enabled = true;
  pc.augmentation.seed = 3;
  const SamplePipeline pipeline(*reader, pc, chirp);
  const TrainingItem a = pipeline.get(0, 1), b = pipeline.get(0, 1), c = pipeline.get(0, 2);
  EXPECT_EQ(a.audioShape, (std::vector<int>{2, 3200}));
  EXPECT_EQ(a.audio, b.audio);
  EXPECT_NE(a.audio, c.audio);
  EXPECT_LE(std::abs(a.windowStart - (300 - 32)), 960);
  EXPECT_EQ(a.depth.size(), 128u * 128u);
  EXPECT_EQ(a.mask.size(), 128u * 128u);
  pc.augmentation.enabled = false;
  const TrainingItem plain = SamplePipeline(*reader, pc, chirp).get(0, 7);
  EXPECT_EQ(plain.windowStart, 300 - 32);
  EXPECT_EQ(plain.noiseVariance, 0.0);
}

TEST(Configs, BadValuesNameTheFileAndTheFullKey) {
  auto messageOf = [](const std::string& json, bool reader) {
    const ConfigNode root = ConfigNode::parseString(json, "t.json");
    try {
      if (reader)
        (void)ReaderConfig::fromConfig(root.child("data"));
      else
        (void)PipelineConfig::fromConfig(root.child("data"));
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  const std::string format = messageOf(R"({"data": {"format": "bv9"}})", true);
  EXPECT_EQ(format.rfind("t.json: data.format: unknown dataset format 'bv9'", 0), 0u) << format;
  const std::string encoding = messageOf(R"({"data": {"encoding": "mfcc"}})", false);
  EXPECT_EQ(encoding.rfind("t.json: data.encoding: unknown audio encoding 'mfcc'", 0), 0u) << encoding;
  const std::string window = messageOf(R"({"data": {"window_samples": -1}})", false);
  EXPECT_EQ(window.rfind("t.json: data.window_samples: ", 0), 0u) << window;
}

}  // namespace
}  // namespace bv::dataset

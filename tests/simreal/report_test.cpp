// The sim-vs-real report on a small generated dataset against the real BatVision V2 sample.
#include "bv/simreal/report.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>

#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/dataset/generator.h"
#include "bv/io/attachment.h"

#include "../dataset/fast_config.h"
#include "../temp_dir.h"

namespace bv::simreal {
namespace {

using namespace bv::dataset;

using testing::TempDir;

TEST(Report, SmallSyntheticSetAgainstTheRealSample) {
  TempDir tmp;
  GeneratorOptions o;
  o.scenes = {"preset:office?seed=1", "preset:hallway?seed=2"};
  o.samples = 12;
  o.configText = testing::kFastConfig;
  generateShard(o, tmp.file("sim"), {});
  mergeDataset(tmp.file("sim"));
  ReportRequest r;
  r.simDir = tmp.file("sim");
  r.realDir = std::string(BV_REAL_SAMPLE_DIR);
  r.outDir = tmp.file("report");
  const ReportDistances d = writeReport(r);
  for (double v : {d.earlyBandMaxDb, d.directToEchoDb, d.envelopeRmsDb, d.noiseFloorDb, d.noiseShapeMaxDb,
                   d.interauralCorrelation, d.validPixelsPoints})
    EXPECT_TRUE(std::isfinite(v));
  const auto j = nlohmann::json::parse(readFile(tmp.file("report/report.json")));
  for (const char* side : {"synthetic", "real"}) {
    for (const char* key : {"onset_ms", "direct_to_echo_db", "noise_floor_db", "interaural_correlation", "ild_db",
                            "itd_ms", "valid_pixel_fraction", "mean_depth_m"})
      EXPECT_TRUE(j[side]["scalars"][key]["median"].is_number()) << side << " " << key;
    for (const char* key :
         {"envelope_db", "early_band_db", "tail_band_db", "noise_band_db", "depth_histogram", "gcc_abs_mean"}) {
      ASSERT_TRUE(j[side]["vectors"][key].is_array()) << key;
      for (const auto& x : j[side]["vectors"][key]) EXPECT_TRUE(x["median"].is_number()) << side << " " << key;
    }
  }
  EXPECT_EQ(j["real"]["samples"].get<int>(), 1);
  EXPECT_TRUE(j["real"]["few_samples"].get<bool>());
  // The real sample's own numbers, as its README states them: onset at sample 286 (6.49 ms) and
  // 21.7 % invalid depth pixels.
  EXPECT_NEAR(j["real"]["scalars"]["onset_ms"]["median"].get<double>(), 286 / 44.1, 0.05);
  EXPECT_NEAR(j["real"]["scalars"]["valid_pixel_fraction"]["median"].get<double>(), 0.783, 0.005);
  const std::string page = readFile(tmp.file("report/report.html"));
  for (const char* heading : {"Summary distances", "Energy envelope 0-60 ms", "Octave-band spectra", "Noise floor",
                              "GCC-PHAT features", "Depth", "What the recordings say about the scene", "Sample pairs"})
    EXPECT_NE(page.find(heading), std::string::npos) << heading;
  EXPECT_NE(page.find("<svg"), std::string::npos);
  // Sample pairs: three synthetic and the one real sample, each one figure with its panels.
  const std::string pairs = page.substr(page.find("<h2>Sample pairs</h2>"));
  std::size_t figures = 0;
  for (std::size_t p = pairs.find("<svg"); p != std::string::npos; p = pairs.find("<svg", p + 1)) ++figures;
  EXPECT_EQ(figures, 4u);
  for (const char* panel : {"GCC-PHAT", "spectrogram, left ear", "camera", "depth (m)", "range (m)"})
    EXPECT_NE(pairs.find(panel), std::string::npos) << panel;
  EXPECT_TRUE(fileExists(tmp.file("report/report.md")));
  // Attachments: two folders' curves with the same axes in one plot, their markdown (picture lines
  // dropped) and pictures embedded; the report reads nothing else of them.
  for (const char* name : {"run_a", "run_b"}) {
    const std::string dir = tmp.file(name);
    makeDirectories(dir);
    writeFileAtomic(dir + "/eval.md", std::string("| table of ") + name + " |\n![a picture](p.png)\n");
    writeFileAtomic(dir + "/p.svg", "<svg id='picture-of-" + std::string(name) + "'></svg>");
    writeFileAtomic(dir + "/metrics.jsonl", "not read");
    io::writeAttachment(dir, {std::string("Run ") + name,
                              {"eval.md", "absent.md"},
                              {"p.svg"},
                              {{name, "epoch", "val L1", {{1, 0.5}, {2, NAN}, {3, 0.25}}}}});
    r.attachments.push_back(dir);
  }
  r.outDir = tmp.file("report3");
  writeReport(r);
  const std::string attached = readFile(tmp.file("report3/report.html"));
  EXPECT_NE(attached.find("<h2>val L1 by epoch</h2>"), std::string::npos);
  for (const char* name : {"run_a", "run_b"}) {
    EXPECT_NE(attached.find(std::string("<h2>Run ") + name), std::string::npos) << name;
    EXPECT_NE(attached.find(std::string("| table of ") + name + " |"), std::string::npos) << name;
    EXPECT_NE(attached.find(std::string("picture-of-") + name), std::string::npos) << name;
  }
  EXPECT_EQ(attached.find("![a picture]"), std::string::npos);
  const auto withRuns = nlohmann::json::parse(readFile(tmp.file("report3/report.json")));
  ASSERT_EQ(withRuns["attachments"].size(), 2u);
  EXPECT_EQ(withRuns["attachments"][1]["curves"][0]["points"].size(), 3u);
  EXPECT_TRUE(withRuns["attachments"][1]["curves"][0]["points"][1][1].is_null());
  // A folder without an attachment.json is one clear error.
  r.attachments = {tmp.file("sim")};
  r.outDir = tmp.file("report2");
  EXPECT_THROW(writeReport(r), InputError);
}

}  // namespace
}  // namespace bv::simreal

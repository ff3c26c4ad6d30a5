// The dataset readers on a generated dataset that a user (or a full disk) has damaged: each
// damage is one bv::InputError that names the split CSV, the row's line and the file.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>

#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/dataset/generator.h"
#include "bv/dataset/reader.h"

#include "../temp_dir.h"
#include "fast_config.h"

namespace bv::dataset {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

using testing::kFastConfig;

// Two samples in one location (shoebox), all in the training split.
void generate(DatasetFormat format, const std::string& dir) {
  GeneratorOptions o;
  o.scenes = {"shoebox"};
  o.samples = 2;
  o.seed = 5;
  o.format = format;
  o.splits = {1.0, 0.0, 0.0};
  o.configText = kFastConfig;
  o.configSource = "fast.json";
  o.threads = 1;
  generateShard(o, dir, {});
  mergeDataset(dir);
}

// A pristine copy of each format, made once; every test damages its own copy.
class DamagedDataset : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    pristine_ = new TempDir();
    generate(DatasetFormat::Synthetic, pristine_->file("synthetic"));
    generate(DatasetFormat::BatVisionV2, pristine_->file("bv2"));
  }
  static void TearDownTestSuite() {
    delete pristine_;
    pristine_ = nullptr;
  }
  // A copy of the pristine dataset of `format` in this test's own folder.
  std::string copy(DatasetFormat format) {
    const std::string name = format == DatasetFormat::Synthetic ? "synthetic" : "bv2";
    const std::string dir = tmp_.file(name);
    fs::copy(pristine_->file(name), dir, fs::copy_options::recursive);
    return dir;
  }
  static void truncateFile(const std::string& path, std::uintmax_t keep) {
    ASSERT_TRUE(fs::exists(path)) << path;
    ASSERT_GT(fs::file_size(path), keep) << path;
    fs::resize_file(path, keep);
  }

  TempDir tmp_;
  static TempDir* pristine_;
};
TempDir* DamagedDataset::pristine_ = nullptr;

std::string inputErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("<not an InputError: ") + e.what() + ">";
  }
  return "<no InputError thrown>";
}

// `message` names the CSV at the row of sample 0 (its line: 2) and `file`.
void expectNamesRowAndFile(const std::string& message, const std::string& csv, const std::string& file) {
  EXPECT_NE(message.find(csv + ":2:"), std::string::npos) << message;
  EXPECT_NE(message.find(file), std::string::npos) << message;
}

TEST_F(DamagedDataset, PristineCopiesRead) {
  for (DatasetFormat f : {DatasetFormat::Synthetic, DatasetFormat::BatVisionV2}) {
    const auto reader = openDataset(copy(f), Split::Train);
    ASSERT_EQ(reader->size(), 2u);
    EXPECT_EQ(reader->format(), f);
    EXPECT_NO_THROW(reader->read(0));
    EXPECT_NO_THROW(reader->read(1));
  }
}

TEST_F(DamagedDataset, TruncatedFilesNameTheRowAndTheFile) {
  struct Case {
    DatasetFormat format;
    std::string file;  // relative to the location folder
  };
  const std::vector<Case> cases = {
      {DatasetFormat::Synthetic, "audio/000000.wav"},   {DatasetFormat::Synthetic, "depth/000000.exr"},
      {DatasetFormat::Synthetic, "camera/000000.png"},  {DatasetFormat::BatVisionV2, "audio/000000.wav"},
      {DatasetFormat::BatVisionV2, "depth/000000.npy"}, {DatasetFormat::BatVisionV2, "camera/000000.jpeg"}};
  for (const Case& c : cases) {
    SCOPED_TRACE(std::string(datasetFormatName(c.format)) + " " + c.file);
    const std::string root = copy(c.format);
    const std::string path = root + "/shoebox/" + c.file;
    const std::uintmax_t size = fs::file_size(path);
    for (std::uintmax_t keep : {std::uintmax_t{0}, std::uintmax_t{20}, size / 2}) {
      SCOPED_TRACE("kept " + std::to_string(keep) + " of " + std::to_string(size) + " bytes");
      fs::remove_all(root);
      copy(c.format);
      truncateFile(path, keep);
      const auto reader = openDataset(root, Split::Train);
      expectNamesRowAndFile(inputErrorOf([&] { reader->read(0); }), root + "/shoebox/train.csv", path);
      EXPECT_NO_THROW(reader->read(1));  // the other sample is untouched
    }
    fs::remove_all(root);
  }
}

TEST_F(DamagedDataset, MissingFileNamesTheRowAndTheFile) {
  for (DatasetFormat f : {DatasetFormat::Synthetic, DatasetFormat::BatVisionV2}) {
    const std::string root = copy(f);
    const std::string path = root + "/shoebox/depth/000000." + (f == DatasetFormat::Synthetic ? "exr" : "npy");
    fs::remove(path);
    expectNamesRowAndFile(inputErrorOf([&] { openDataset(root, Split::Train); }), root + "/shoebox/train.csv", path);
    // Without the up-front check, reading the row says the same.
    ReaderConfig lazy;
    lazy.checkFilesExist = false;
    const auto reader = openDataset(root, Split::Train, lazy);
    expectNamesRowAndFile(inputErrorOf([&] { reader->read(0); }), root + "/shoebox/train.csv", path);
    fs::remove_all(root);
  }
}

TEST_F(DamagedDataset, RenamedColumnNamesTheCsvAndTheColumn) {
  const std::string root = copy(DatasetFormat::BatVisionV2);
  const std::string csv = root + "/shoebox/train.csv";
  std::string text = readFile(csv);
  const std::string column = "depth file name";
  const auto at = text.find(column);
  ASSERT_NE(at, std::string::npos);
  text.replace(at, column.size(), "depth filename");
  writeFileAtomic(csv, text);
  const std::string message = inputErrorOf([&] { openDataset(root, Split::Train); });
  EXPECT_NE(message.find(csv), std::string::npos) << message;
  EXPECT_NE(message.find("depth file name"), std::string::npos) << message;
}

TEST_F(DamagedDataset, WrongSampleRateNamesTheRowAndTheFile) {
  const std::string root = copy(DatasetFormat::BatVisionV2);
  ReaderConfig at48k;
  at48k.sampleRate = 48000;
  const auto reader = openDataset(root, Split::Train, at48k);
  const std::string message = inputErrorOf([&] { reader->read(0); });
  expectNamesRowAndFile(message, root + "/shoebox/train.csv", root + "/shoebox/audio/000000.wav");
  EXPECT_NE(message.find("44100"), std::string::npos) << message;
  EXPECT_NE(message.find("48000"), std::string::npos) << message;
}

TEST_F(DamagedDataset, CsvNamingAMissingFileAtAnotherRow) {
  // A row added by hand that names files nobody wrote: its own line is named.
  const std::string root = copy(DatasetFormat::Synthetic);
  const std::string csv = root + "/shoebox/train.csv";
  std::string text = readFile(csv);
  std::string row = text.substr(text.find('\n') + 1);
  row = row.substr(0, row.find('\n') + 1);
  for (std::string::size_type p; (p = row.find("000000")) != std::string::npos;) row.replace(p, 6, "000042");
  writeFileAtomic(csv, text + row);
  const std::string message = inputErrorOf([&] { openDataset(root, Split::Train); });
  EXPECT_NE(message.find(csv + ":4:"), std::string::npos) << message;
  EXPECT_NE(message.find("000042"), std::string::npos) << message;
}

TEST_F(DamagedDataset, CsvPathsOutsideTheDatasetAreRefused) {
  // A CSV that climbs out of the dataset ("../") or names an absolute path is refused at its line,
  // before any file is opened; the reader option allow_paths_outside_root lifts it.
  const std::string root = copy(DatasetFormat::Synthetic);
  const std::string csv = root + "/shoebox/train.csv";
  const std::string original = readFile(csv);
  for (const std::string& hostile : {std::string("../../../../etc"), std::string("/etc")}) {
    std::string text = original;
    const auto rowStart = text.find('\n') + 1;
    const auto comma = text.find(',', rowStart);
    text.replace(rowStart, comma - rowStart, hostile);  // the row's "audio path" column
    writeFileAtomic(csv, text);
    const std::string message = inputErrorOf([&] { openDataset(root, Split::Train); });
    EXPECT_NE(message.find(csv + ":2:"), std::string::npos) << message;
    EXPECT_NE(message.find("outside the dataset folder"), std::string::npos) << message;
    ReaderConfig allow;
    allow.allowPathsOutsideRoot = true;
    allow.checkFilesExist = false;
    EXPECT_NO_THROW(openDataset(root, Split::Train, allow)) << hostile;
  }
}

TEST_F(DamagedDataset, MergeDoesNotTrustEditedRecords) {
  // A sample record edited to name a file outside its folder is not done: merge refuses, naming it.
  const std::string root = copy(DatasetFormat::Synthetic);
  const std::string meta = root + "/shoebox/meta/000001.json";
  std::string text = readFile(meta);
  const auto p = text.find("shoebox/audio/000001");
  ASSERT_NE(p, std::string::npos) << text;
  text.replace(p, std::string("shoebox/audio/000001").size(), "shoebox/../../000001");
  writeFileAtomic(meta, text);
  const std::string message = inputErrorOf([&] { mergeDataset(root); });
  EXPECT_NE(message.find("000001.json does not name this sample's files"), std::string::npos) << message;
}

TEST_F(DamagedDataset, MergeRemovesTheGenerationRecordOfAKilledShard) {
  // A shard killed while writing generation.json (a requeued cluster task) leaves its temporary,
  // under a pid of another host; the merge, with every sample done, removes it.
  const std::string root = copy(DatasetFormat::Synthetic);
  const std::string stale = root + "/generation.json.tmp-4194303";
  writeFileAtomic(stale, "{");
  mergeDataset(root);
  EXPECT_FALSE(fs::exists(stale));
  EXPECT_TRUE(fs::exists(root + "/generation.json"));
}

TEST(HostileSceneNames, ADotDotSceneStaysInsideTheDataset) {
  // A plan named ".." becomes the folder "_." inside --out, never the folder above it.
  TempDir tmp;
  std::string plan = readFile(std::string(BV_SCENES_DATA_DIR) + "/scenes/shoebox.plan.json");
  const auto p = plan.find("\"name\": \"shoebox\"");
  ASSERT_NE(p, std::string::npos);
  plan.replace(p, std::string("\"name\": \"shoebox\"").size(), "\"name\": \"..\"");
  writeFileAtomic(tmp.file("dots.plan.json"), plan);
  GeneratorOptions o;
  o.scenes = {tmp.file("dots.plan.json")};
  o.samples = 1;
  o.configText = kFastConfig;
  o.threads = 1;
  const std::string out = tmp.file("inner/out");
  generateShard(o, out, {});
  mergeDataset(out);
  EXPECT_TRUE(fs::exists(out + "/_./train.csv"));
  EXPECT_FALSE(fs::exists(tmp.file("inner/audio")));
  EXPECT_FALSE(fs::exists(tmp.file("inner/train.csv")));
}

}  // namespace
}  // namespace bv::dataset

// evaluate and predict (training.h).
#include <nlohmann/json.hpp>
#include <torch/utils.h>

#include <cmath>
#include <filesystem>
#include <set>
#include <sstream>

#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/core/log.h"
#include "bv/dataset/depth.h"
#include "bv/io/image_io.h"
#include "bv/io/npy.h"
#include "bv/model/metrics.h"
#include "bv/model/torch/checkpoint.h"
#include "bv/model/training.h"
#include "bv/sim/audio.h"

#include "prediction_grid.h"
#include "session.h"

namespace bv::model {

using Json = nlohmann::json;
namespace fs = std::filesystem;

namespace {

struct Built {
  LoadedCheckpoint checkpoint;
  SoundToVision net{nullptr};
  std::vector<float> chirp;
  dataset::PipelineConfig pipeline;
};

Built load(const std::string& path) {
  Built b;
  b.checkpoint = readCheckpoint(path);
  const CheckpointMeta& m = b.checkpoint.meta;
  b.net = buildSoundToVision(m.spec);
  loadWeights(b.checkpoint, *b.net, nullptr);
  b.net->eval();
  const torch::Tensor& c = b.checkpoint.tensors.chirp;
  b.chirp.assign(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
  const Json p = Json::parse(m.pipelineJson);
  b.pipeline.encoding = m.spec.input;
  b.pipeline.window.samples = p.at("window_samples").get<int>();
  b.pipeline.window.prerollSamples = p.at("preroll_samples").get<int>();
  b.pipeline.window.onsetThreshold = p.at("onset_threshold").get<double>();
  dataset::EncodingOptions& e = b.pipeline.encodingOptions;
  e.spectrogram.nFft = p.at("n_fft").get<int>();
  e.spectrogram.windowLength = p.at("stft_window").get<int>();
  e.spectrogram.hop = p.at("hop").get<int>();
  // Checkpoints from before these keys used the seed's circular GCC and linear amplitudes.
  e.gccLinear = p.value("gcc_linear", false);
  e.compression = dataset::parseCompression(p.value("compression", std::string("none")), path);
  e.mu = p.value("mu", 255.0);
  e.envelopeBin = p.value("envelope_bin", 16);
  return b;
}

struct Row {
  std::string name;
  std::string kind;  // "model" | "baseline"
  DepthMetrics norm, metres;
  std::size_t images = 0;
  std::vector<double> byDistance;
  std::vector<std::size_t> byDistanceCount;
  double maxDepthM = 0;
};

std::string fmtNum(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4f", v);
  return buf;
}

Row makeRow(const std::string& name, const std::string& kind, const MetricsAccumulator& a, double maxDepthM) {
  Row r{name, kind, a.normalised(), a.metres(), a.images(), {}, {}, maxDepthM};
  for (std::size_t k = 0; k < a.byDistance().count.size(); ++k) {
    r.byDistance.push_back(a.byDistance().meanAbsError(k));
    r.byDistanceCount.push_back(a.byDistance().count[k]);
  }
  return r;
}

// A checkpoint's and its training split's two baselines' metrics over the evaluated split.
struct SplitMetrics {
  explicit SplitMetrics(double maxDepthM) : model(maxDepthM), mean(maxDepthM), perRow(maxDepthM) {}
  MetricsAccumulator model, mean, perRow;
};

SplitMetrics measureSplit(const EvaluateRequest& request, const std::string& path, Built& b,
                          const std::string& splitName) {
  const CheckpointMeta& m = b.checkpoint.meta;
  auto reader = dataset::openDataset(request.dataDir, request.split, readerConfigFor(m.spec, m.maxDepthM));
  if (reader->size() == 0)
    throw InputError("the " + splitName + " split is empty", {request.dataDir, splitName + ".csv"});
  if (reader->sampleRate() != m.sampleRate)
    throw InputError("the checkpoint was trained at " + std::to_string(m.sampleRate) + " Hz", {request.dataDir});
  const dataset::SamplePipeline pipeline(*reader, b.pipeline, b.chirp);
  if (pipeline.encoder().shape() != m.spec.inputShape)
    throw InputError("this data encodes to another input shape than the checkpoint was trained on",
                     {path, "input_shape"});
  std::vector<std::size_t> all(reader->size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = i;
  LoaderConfig lc;
  lc.batchSize = request.batchSize;
  lc.workers = request.workers;
  lc.shuffle = false;
  lc.dropLast = false;
  BatchLoader loader(pipeline, all, lc);
  loader.startEpoch(0);
  SplitMetrics s(m.maxDepthM);
  const int size = m.spec.outputSize;
  const std::size_t pixels = static_cast<std::size_t>(size) * size;
  const torch::Tensor meanImage = b.checkpoint.tensors.baselineMean.contiguous();
  std::vector<float> rowImage(pixels);
  const auto rowMeans = b.checkpoint.tensors.baselineRows.accessor<float, 1>();
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) rowImage[static_cast<std::size_t>(y) * size + x] = rowMeans[y];
  torch::NoGradGuard noGrad;
  while (auto batch = loader.next()) {
    const BatchTensors t = toTensors(*batch, torch::kCPU);
    const torch::Tensor pred = b.net->forward(t.audio).depth.contiguous();
    for (int i = 0; i < batch->size; ++i) {
      const float* gt = batch->depth.data() + i * pixels;
      const float* mask = batch->mask.data() + i * pixels;
      s.model.add(pred.data_ptr<float>() + i * pixels, gt, mask, pixels);
      s.mean.add(meanImage.data_ptr<float>(), gt, mask, pixels);
      s.perRow.add(rowImage.data(), gt, mask, pixels);
    }
  }
  return s;
}

// eval.md: the normalised and metric tables and the error by true distance.
std::string markdownTables(const std::vector<Row>& rows, const std::string& dataDir, const std::string& splitName,
                           const std::set<double>& scales) {
  std::ostringstream md;
  md << "# Depth evaluation on " << dataDir << " (" << splitName << " split)\n\n";
  std::string scaleText;
  for (double s : scales) scaleText += (scaleText.empty() ? "" : ", ") + fmtNum(s).substr(0, fmtNum(s).find('.') + 2);
  md << "Metrics over valid pixels (gt > 0), per image then averaged; predictions clamped to (0, max_depth]"
        " (lower bound 1e-3 max_depth). max_depth = "
     << scaleText << " m"
     << (scales.size() > 1
             ? " (rows with different max depths compare in metres only: normalised depth is depth / max_depth)"
             : "")
     << ". Baselines come from the training split each checkpoint records: a network that does not beat"
        " them has learned nothing from the echoes.\n\n";
  const char* header =
      "| model | max depth (m) | Abs Rel | Sq Rel | RMSE | RMSE log | d<1.25 | d<1.25^2 | d<1.25^3 | L1 |\n"
      "|---|---|---|---|---|---|---|---|---|---|\n";
  for (bool metres : {false, true}) {
    md << "## " << (metres ? "In metres" : "On normalised depth (depth / max_depth; the seed's Table 1 scale)")
       << "\n\n"
       << header;
    for (const Row& r : rows) {
      const DepthMetrics& d = metres ? r.metres : r.norm;
      md << "| " << r.name << " | " << r.maxDepthM;
      for (const auto& name : metricNames()) md << " | " << fmtNum(metricValue(d, name));
      md << " |\n";
    }
    md << "\n";
  }
  md << "## Mean absolute error by true distance (metres, 1 m bins; a bin of fewer than 1000 pixels is marked *)\n\n| "
        "model |";
  std::size_t bins = 0;
  for (const Row& r : rows) bins = std::max(bins, r.byDistance.size());
  for (std::size_t k = 0; k < bins; ++k) md << " " << k << "-" << k + 1 << " m |";
  md << "\n|---|";
  for (std::size_t k = 0; k < bins; ++k) md << "---|";
  md << "\n";
  for (const Row& r : rows) {
    md << "| " << r.name << " |";
    for (std::size_t k = 0; k < bins; ++k)
      md << " "
         << (k < r.byDistance.size() && r.byDistanceCount[k]
                 ? fmtNum(r.byDistance[k]) + (r.byDistanceCount[k] < 1000 ? "*" : "")
                 : std::string("-"))
         << " |";
    md << "\n";
  }
  return md.str();
}

std::string csvTable(const std::vector<Row>& rows) {
  std::ostringstream csv;
  csv << "model,kind,scale,images";
  for (const auto& name : metricNames()) csv << "," << name;
  csv << "\n";
  for (const Row& r : rows)
    for (bool metres : {false, true}) {
      csv << '"' << r.name << "\"," << r.kind << "," << (metres ? "metres" : "normalised") << "," << r.images;
      for (const auto& name : metricNames()) csv << "," << fmtNum(metricValue(metres ? r.metres : r.norm, name));
      csv << "\n";
    }
  return csv.str();
}

Json jsonRows(const std::vector<Row>& rows, const std::string& splitName) {
  Json j = Json::array();
  for (const Row& r : rows) {
    Json jr{{"model", r.name},
            {"kind", r.kind},
            {"images", r.images},
            {"split", splitName},
            {"max_depth_m", r.maxDepthM},
            {"error_by_distance_m", r.byDistance},
            {"pixels_by_distance", r.byDistanceCount}};
    for (const auto& name : metricNames()) {
      jr["normalised"][name] = metricValue(r.norm, name);
      jr["metres"][name] = metricValue(r.metres, name);
    }
    j.push_back(jr);
  }
  return j;
}

}  // namespace

std::string evaluate(const EvaluateRequest& request) {
  if (request.checkpoints.empty()) throw InputError("no checkpoint given", {"--ckpt"});
  if (request.outDir.empty()) throw InputError("no output folder given", {"--out"});
  makeDirectories(request.outDir);
  useThreads(request.threads);
  DirectoryLock lock(request.outDir);
  std::vector<Row> rows;
  std::string splitName = dataset::splitName(request.split);
  // Every checkpoint is read (and checked) before any is evaluated.
  std::vector<Built> built;
  for (const std::string& path : request.checkpoints) {
    if (fs::is_directory(path))
      throw InputError("is a folder, not a checkpoint (a run folder holds best.ckpt and last.ckpt)", {path});
    built.push_back(load(path));
  }
  std::vector<std::pair<double, torch::Tensor>> baselinesShown;  // (max depth, mean image) already in the table
  std::set<double> scales;
  for (std::size_t c = 0; c < built.size(); ++c) {
    const std::string& path = request.checkpoints[c];
    Built& b = built[c];
    const CheckpointMeta& m = b.checkpoint.meta;
    scales.insert(m.maxDepthM);
    const SplitMetrics s = measureSplit(request, path, b, splitName);
    const torch::Tensor meanImage = b.checkpoint.tensors.baselineMean.contiguous();
    const std::string label =
        fs::path(path).parent_path().filename().string() + "/" + fs::path(path).filename().string();
    rows.push_back(
        makeRow(label + " (" + archName(m.spec.arch) + " + " + inputName(m.spec.input) + (m.gan ? ", GAN" : "") + ")",
                "model", s.model, m.maxDepthM));
    // The baselines once per training split (checkpoints of one run share them).
    bool shown = false;
    for (const auto& [scale, image] : baselinesShown)
      shown |= scale == m.maxDepthM && image.sizes() == meanImage.sizes() && torch::equal(image, meanImage);
    if (!shown) {
      baselinesShown.emplace_back(m.maxDepthM, meanImage);
      rows.push_back(
          makeRow("baseline: mean depth image of " + label + "'s training split", "baseline", s.mean, m.maxDepthM));
      rows.push_back(
          makeRow("baseline: per-row mean depth of " + label + "'s training split", "baseline", s.perRow, m.maxDepthM));
    }
    log::info("{}: {} {} images, L1 {:.4f} ({:.3f} m), RMSE {:.3f} m; mean-image baseline L1 {:.4f}", path,
              s.model.images(), splitName, s.model.normalised().l1, s.model.metres().l1, s.model.metres().rmse,
              s.mean.normalised().l1);
  }
  const std::string md = markdownTables(rows, request.dataDir, splitName, scales);
  writeFileAtomic(request.outDir + "/eval.md", md);
  writeFileAtomic(request.outDir + "/eval.csv", csvTable(rows));
  writeFileAtomic(request.outDir + "/eval.json",
                  Json{{"data", request.dataDir},
                       {"split", splitName},
                       {"max_depth_m", std::vector<double>(scales.begin(), scales.end())},
                       {"rows", jsonRows(rows, splitName)}}
                          .dump(2) +
                      "\n");
  return md;
}

namespace {

// The recording, at the checkpoint's rate and with two channels (both checked), every sample finite.
sim::AudioBuffer readRecording(const std::string& path, int sampleRate) {
  if (!fileExists(path)) throw InputError("no such recording", {path});
  sim::AudioBuffer audio = sim::readWav(path, sampleRate, 2);
  for (const auto& ch : audio.channels)
    for (float v : ch)
      if (!std::isfinite(v)) throw InputError("the recording holds a non-finite sample", {path});
  return audio;
}

struct Prediction {
  std::vector<float> normalised;  // the network's depth / max_depth
  std::vector<float> metres;      // clamped to (0, max_depth]
  std::vector<float> gray;        // clamped to [0, 1]
  int windowStart = 0;
};

Prediction runNetwork(Built& b, const sim::AudioBuffer& audio) {
  const CheckpointMeta& m = b.checkpoint.meta;
  const dataset::AudioEncoder encoder(b.pipeline.encoding, b.pipeline.window.samples, b.chirp,
                                      b.pipeline.encodingOptions);
  const dataset::AudioWindow window =
      dataset::cutWindow(audio, b.pipeline.window.samples, b.pipeline.window, dataset::AugmentationConfig{}, 0, 0);
  std::vector<float> encoded = encoder.encode(window);
  std::vector<std::int64_t> shape{1};
  for (int d : encoder.shape()) shape.push_back(d);
  torch::NoGradGuard noGrad;
  const Images out = b.net->forward(torch::from_blob(encoded.data(), shape, torch::kFloat32));
  const int size = m.spec.outputSize;
  const std::size_t pixels = static_cast<std::size_t>(size) * size;
  const torch::Tensor d = out.depth.contiguous(), g = out.grayscale.contiguous();
  Prediction p;
  p.windowStart = window.start;
  p.normalised.assign(d.data_ptr<float>(), d.data_ptr<float>() + pixels);
  p.metres.resize(pixels);
  p.gray.resize(pixels);
  for (std::size_t i = 0; i < pixels; ++i) {
    p.metres[i] = std::clamp(p.normalised[i], 1e-3f, 1.0f) * static_cast<float>(m.maxDepthM);
    p.gray[i] = std::clamp(g.data_ptr<float>()[i], 0.0f, 1.0f);
  }
  return p;
}

// A BatVision V2 .npy (millimetres) or an .exr (metres), resized to size x size.
dataset::DepthMap readTruth(const std::string& path, int size) {
  if (!fileExists(path)) throw InputError("no such depth file", {path, "--depth"});
  dataset::DepthMap full;
  if (fs::path(path).extension() == ".npy") {
    const io::NpyArray a = io::readNpy(path);
    if (a.shape.size() != 2) throw InputError("the depth array is not 2-D", {path, "--depth"});
    full = dataset::depthFromRaw(static_cast<int>(a.shape[1]), static_cast<int>(a.shape[0]), a.toDouble(), 0.001);
  } else if (fs::path(path).extension() == ".exr") {
    const io::ImageF e = io::readExrDepth(path);
    full = dataset::depthFromRaw(e.width, e.height, e.pixels, 1.0);
  } else {
    throw InputError("the depth must be a BatVision V2 .npy (millimetres) or an .exr (metres)", {path, "--depth"});
  }
  dataset::DepthResize resize;
  resize.width = resize.height = size;
  return dataset::resizeDepth(full, resize);
}

// The prediction's and the mean image's errors against the truth; returns the truth's 95th
// percentile (the colour range: a few far pixels through a door would otherwise flatten the
// picture), 0 when no pixel is valid.
float compareWithTruth(const Built& b, const Prediction& p, const dataset::DepthMap& truth, PredictResult& result) {
  const CheckpointMeta& m = b.checkpoint.meta;
  const std::size_t pixels = p.normalised.size();
  const std::vector<float> target = dataset::normalisedDepth(truth, m.maxDepthM);
  std::vector<float> mask(pixels);
  for (std::size_t i = 0; i < pixels; ++i) mask[i] = truth.valid[i] ? 1.0f : 0.0f;
  MetricsAccumulator acc(m.maxDepthM), baseline(m.maxDepthM);
  acc.add(p.normalised.data(), target.data(), mask.data(), pixels);
  const torch::Tensor meanImage = b.checkpoint.tensors.baselineMean.contiguous();
  baseline.add(meanImage.data_ptr<float>(), target.data(), mask.data(), pixels);
  result.haveTruth = true;
  result.metres = acc.metres();
  result.meanImageMetres = baseline.metres();
  std::vector<float> valid;
  for (std::size_t i = 0; i < pixels; ++i)
    if (truth.valid[i]) valid.push_back(truth.metres[i]);
  if (valid.empty()) return 0.0f;
  const std::size_t k = std::min(valid.size() - 1, static_cast<std::size_t>(0.95 * static_cast<double>(valid.size())));
  std::nth_element(valid.begin(), valid.begin() + static_cast<long>(k), valid.end());
  return valid[k];
}

}  // namespace

PredictResult predict(const PredictRequest& request) {
  Built b = load(request.checkpoint);
  const CheckpointMeta& m = b.checkpoint.meta;
  const sim::AudioBuffer audio = readRecording(request.audioPath, m.sampleRate);
  const Prediction pred = runNetwork(b, audio);
  const int size = m.spec.outputSize;
  const std::size_t pixels = static_cast<std::size_t>(size) * size;
  std::string png = request.outPath.empty() ? "depth.png" : request.outPath;
  const fs::path p(png);
  if (p.extension() != ".png") throw InputError("the output must be a .png file", {png, "--out"});
  if (p.has_parent_path()) makeDirectories(p.parent_path().string());
  const std::string stem = (p.parent_path() / p.stem()).string();
  io::ImageF exr;
  exr.width = size;
  exr.height = size;
  exr.pixels = pred.metres;
  io::writeExrDepth(stem + ".exr", exr);
  PredictResult result;
  float deepest = *std::max_element(pred.metres.begin(), pred.metres.end());
  dataset::DepthMap truth;
  if (!request.depthPath.empty()) {
    truth = readTruth(request.depthPath, size);
    deepest = std::max(deepest, compareWithTruth(b, pred, truth, result));
  }
  const double shownM = std::min(m.maxDepthM, std::max(1.0, std::ceil(static_cast<double>(deepest))));
  writeDepthPicture(png, pred.metres, size, size, shownM,
                    "predicted depth: " + fs::path(request.audioPath).filename().string());
  writeGrayPicture(stem + "_gray.png", pred.gray, size, size);
  if (result.haveTruth) {
    std::vector<float> shown(pixels, 0.0f);  // 0: invalid, drawn as such
    for (std::size_t i = 0; i < pixels; ++i) shown[i] = truth.valid[i] ? truth.metres[i] : 0.0f;
    writeDepthPicture(stem + "_truth.png", shown, size, size, shownM,
                      "true depth: " + fs::path(request.depthPath).filename().string());
    log::info(
        "{}: depth L1 {:.3f} m, RMSE {:.3f} m against {} ({} of {} pixels valid; the mean image: L1 {:.3f} m, "
        "RMSE {:.3f} m); wrote {}_truth.png",
        request.audioPath, result.metres.l1, result.metres.rmse, request.depthPath, truth.validCount(), pixels,
        result.meanImageMetres.l1, result.meanImageMetres.rmse, stem);
  }
  double sum = 0;
  for (float v : pred.metres) sum += v;
  log::info("{}: window at sample {}; predicted depth mean {:.2f} m (max depth {} m); wrote {}, {}.exr, {}_gray.png",
            request.audioPath, pred.windowStart, sum / pixels, m.maxDepthM, png, stem, stem);
  return result;
}

}  // namespace bv::model

// The statistics shared by the sim-vs-real report and the calibration (sim_real.h).
#include "bv/simreal/sim_real.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <regex>

#include "bv/core/error.h"
#include "bv/dataset/pipeline.h"
#include "bv/dataset/reader.h"
#include "bv/io/image_io.h"
#include "bv/io/npy.h"

namespace bv::simreal {

using namespace dataset;  // the readers, depth and encodings this module works on

namespace fs = std::filesystem;

namespace {

constexpr int kPeaks = 5;

std::vector<double> histogram(const DepthMap& d) {
  std::vector<double> h(static_cast<std::size_t>(kHistogramMaxM / kHistogramBinM), 0.0);
  double n = 0;
  for (std::size_t i = 0; i < d.size(); ++i)
    if (d.valid[i]) {
      const auto b = std::min(h.size() - 1, static_cast<std::size_t>(d.metres[i] / kHistogramBinM));
      h[b] += 1;
      n += 1;
    }
  for (double& v : h) v = n > 0 ? v / n : 0;
  return h;
}

}  // namespace

SampleStats analyseSample(const sim::AudioBuffer& audio, const DepthMap& depth, const GccPhat& gcc) {
  SampleStats s;
  analyseAudio(audio, gcc, s);
  analyseDepth(depth, s);
  return s;
}

void analyseDepth(const DepthMap& depth, SampleStats& s) {
  const std::size_t valid = depth.validCount();
  s.validFraction = depth.size() ? static_cast<double>(valid) / depth.size() : 0;
  double sum = 0, near = 0;
  for (std::size_t i = 0; i < depth.size(); ++i)
    if (depth.valid[i]) sum += depth.metres[i], near += depth.metres[i] < 1.0;
  s.meanDepthM = valid ? sum / valid : 0;
  s.nearFraction = valid ? near / valid : 0;
  s.depthHistogram = histogram(depth);
  s.columnInvalid.assign(kColumnBins, 0.0);
  if (depth.width > 0 && depth.height > 0) {
    std::vector<double> count(kColumnBins, 0.0);
    for (int row = 0; row < depth.height; ++row)
      for (int c = 0; c < depth.width; ++c) {
        const int b = c * kColumnBins / depth.width;
        count[b] += 1;
        s.columnInvalid[b] += depth.valid[static_cast<std::size_t>(row) * depth.width + c] ? 0.0 : 1.0;
      }
    for (int b = 0; b < kColumnBins; ++b) s.columnInvalid[b] = count[b] > 0 ? s.columnInvalid[b] / count[b] : 0;
  }
}

void analyseAudio(const sim::AudioBuffer& audio, const GccPhat& gcc, SampleStats& s) {
  s.rec = analyseRecording(audio);
  const WindowConfig window;
  const AudioWindow w = cutWindow(audio, gcc.windowSamples(), window, AugmentationConfig{}, 0, 0);
  const std::vector<float> gl = gcc.compute(w.left), gr = gcc.compute(w.right);
  s.gccAbs.resize(kGccLags);
  std::vector<float> mean(gl.size());
  for (std::size_t k = 0; k < gl.size(); ++k) mean[k] = 0.5f * (std::abs(gl[k]) + std::abs(gr[k]));
  for (int k = 0; k < kGccLags && k < static_cast<int>(mean.size()); ++k) s.gccAbs[k] = mean[k];
  // Ranges of the strongest peaks after the strongest one (the direct sound): the round trip's
  // delay after it, times c / 2.
  const std::vector<int> peaks = strongestPeaks(mean, kPeaks + 1, 10);
  if (!peaks.empty())
    for (std::size_t i = 1; i < peaks.size(); ++i)
      if (peaks[i] > peaks[0])
        s.peakRangesM.push_back((peaks[i] - peaks[0]) / static_cast<double>(audio.sampleRate) * kSpeedOfSound / 2);
}

namespace {

bool looseFolder(const std::string& dir) {
  if (!fs::is_directory(dir)) return false;
  for (const auto& e : fs::directory_iterator(dir))
    if (std::regex_match(e.path().filename().string(), std::regex("audio_[0-9]+\\.wav"))) return true;
  return false;
}

}  // namespace

LoadedSamples loadSamples(const std::string& dir, const std::string& name, int maxSamples, double maxDepthM,
                          int keepExamples) {
  LoadedSamples out;
  out.name = name;
  if (!fs::exists(dir)) throw InputError("no such folder", {dir, "", "a dataset folder"});
  if (looseFolder(dir) && !fs::exists(dir + "/train.csv")) {
    // BatVision V2 files without CSVs (a sample folder): audio_<k>.wav beside depth_<k>.npy.
    std::vector<std::string> wavs;
    for (const auto& e : fs::directory_iterator(dir))
      if (std::regex_match(e.path().filename().string(), std::regex("audio_[0-9]+\\.wav")))
        wavs.push_back(e.path().string());
    std::sort(wavs.begin(), wavs.end());
    out.chirp = datasetChirp(dir, 44100);
    const GccPhat gcc(3200, out.chirp);
    for (const std::string& wav : wavs) {
      if (static_cast<int>(out.samples.size()) >= maxSamples) break;
      const std::string k = fs::path(wav).stem().string().substr(6);
      const std::string npy = dir + "/depth_" + k + ".npy";
      if (!fs::exists(npy)) throw InputError("no depth file beside the recording (expected " + npy + ")", {wav});
      const sim::AudioBuffer audio = sim::readWav(wav, 44100, 2);
      const io::NpyArray a = io::readNpy(npy);
      if (a.shape.size() != 2) throw InputError("the depth array is not 2-D", {npy});
      const DepthMap d = depthFromRaw(static_cast<int>(a.shape[1]), static_cast<int>(a.shape[0]), a.toDouble(), 0.001);
      out.samples.push_back(analyseSample(audio, d, gcc));
      if (static_cast<int>(out.examples.size()) < keepExamples) {
        RawSample raw;
        raw.audio = audio;
        raw.depth = d;
        const std::string jpeg = dir + "/camera_" + k + ".jpeg";
        if (fs::exists(jpeg)) raw.camera = io::readImage(jpeg);
        out.examples.push_back(std::move(raw));
      }
    }
    out.note = "BatVision V2 files of " + dir;
    return out;
  }
  ReaderConfig rc;
  rc.maxDepthM = maxDepthM;
  for (Split split : {Split::Train, Split::Val, Split::Test}) {
    const auto reader = openDataset(dir, split, rc);
    if (reader->size() == 0) continue;
    out.chirp = datasetChirp(dir, reader->sampleRate());
    const GccPhat gcc(3200, out.chirp);
    for (std::size_t i = 0; i < reader->size() && static_cast<int>(out.samples.size()) < maxSamples; ++i) {
      RawSample raw = reader->readRaw(i);
      out.samples.push_back(analyseSample(raw.audio, raw.depth, gcc));
      if (static_cast<int>(out.examples.size()) < keepExamples) out.examples.push_back(std::move(raw));
    }
    out.note = std::string(datasetFormatName(reader->format())) + " dataset " + dir;
  }
  if (out.samples.empty()) throw InputError("the dataset has no samples", {dir});
  return out;
}

Summary summarise(std::vector<double> v) {
  Summary s;
  s.median = s.q25 = s.q75 = NAN;
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  s.n = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto q = [&](double p) {
    const double pos = p * (v.size() - 1);
    const auto lo = static_cast<std::size_t>(std::floor(pos));
    const std::size_t hi = std::min(lo + 1, v.size() - 1);
    return v[lo] + (v[hi] - v[lo]) * (pos - lo);
  };
  s.median = q(0.5), s.q25 = q(0.25), s.q75 = q(0.75);
  return s;
}

namespace {

template <typename F>
Summary over(const std::vector<SampleStats>& l, F f) {
  std::vector<double> v;
  for (const auto& s : l) v.push_back(f(s));
  return summarise(v);
}
template <typename F>
std::vector<Summary> overVector(const std::vector<SampleStats>& l, std::size_t size, F f) {
  std::vector<Summary> out;
  for (std::size_t k = 0; k < size; ++k) {
    std::vector<double> v;
    for (const auto& s : l) {
      const std::vector<double> x = f(s);
      if (k < x.size()) v.push_back(x[k]);
    }
    out.push_back(summarise(v));
  }
  return out;
}

std::vector<double> bands(const OctaveArray& a) {
  return std::vector<double>(a.begin(), a.end());
}

}  // namespace

Section summariseAll(const std::vector<SampleStats>& l) {
  Section s;
  s.scalars["onset_ms"] = over(l, [](const SampleStats& x) { return x.rec.onsetMs; });
  s.scalars["peak_dbfs"] = over(l, [](const SampleStats& x) { return x.rec.peakDbfs; });
  s.scalars["direct_db"] = over(l, [](const SampleStats& x) { return x.rec.directDb; });
  s.scalars["echo_db"] = over(l, [](const SampleStats& x) { return x.rec.echoDb; });
  s.scalars["direct_to_echo_db"] = over(l, [](const SampleStats& x) { return x.rec.directToEchoDb; });
  s.scalars["noise_floor_db"] = over(l, [](const SampleStats& x) { return x.rec.noiseFloorDb; });
  s.scalars["ild_db"] = over(l, [](const SampleStats& x) { return x.rec.ildDb; });
  s.scalars["itd_ms"] = over(l, [](const SampleStats& x) { return x.rec.itdMs; });
  s.scalars["interaural_correlation"] = over(l, [](const SampleStats& x) { return x.rec.interauralCorrelation; });
  s.scalars["valid_pixel_fraction"] = over(l, [](const SampleStats& x) { return x.validFraction; });
  s.scalars["mean_depth_m"] = over(l, [](const SampleStats& x) { return x.meanDepthM; });
  s.scalars["near_fraction_1m"] = over(l, [](const SampleStats& x) { return x.nearFraction; });
  std::vector<double> ranges;
  for (const auto& x : l) ranges.insert(ranges.end(), x.peakRangesM.begin(), x.peakRangesM.end());
  s.scalars["gcc_peak_range_m"] = summarise(ranges);
  const std::size_t envBins = l.front().rec.envelopeDb.size();
  s.vectors["envelope_db"] = overVector(l, envBins, [](const SampleStats& x) { return x.rec.envelopeDb; });
  s.vectors["early_band_db"] =
      overVector(l, scenes::kNumBands, [](const SampleStats& x) { return bands(x.rec.earlyBandDb); });
  s.vectors["tail_band_db"] =
      overVector(l, scenes::kNumBands, [](const SampleStats& x) { return bands(x.rec.tailBandDb); });
  s.vectors["noise_band_db"] =
      overVector(l, scenes::kNumBands, [](const SampleStats& x) { return bands(x.rec.noiseBandDb); });
  s.vectors["depth_histogram"] = overVector(l, static_cast<std::size_t>(kHistogramMaxM / kHistogramBinM),
                                            [](const SampleStats& x) { return x.depthHistogram; });
  s.vectors["column_invalid"] = overVector(l, kColumnBins, [](const SampleStats& x) { return x.columnInvalid; });
  s.vectors["gcc_abs_mean"] = overVector(l, kGccLags, [](const SampleStats& x) { return x.gccAbs; });
  return s;
}

ReportDistances distancesBetween(const Section& s, const Section& q) {
  ReportDistances d;
  auto diff = [&](const std::string& key) { return std::abs(s.scalars.at(key).median - q.scalars.at(key).median); };
  auto bandMax = [&](const std::string& key) {
    double m = 0;
    for (int b = 1; b < scenes::kNumBands; ++b)
      m = std::max(m, std::abs(s.vectors.at(key)[b].median - q.vectors.at(key)[b].median));
    return m;
  };
  d.earlyBandMaxDb = bandMax("early_band_db");
  d.directToEchoDb = diff("direct_to_echo_db");
  double sq = 0;
  std::size_t n = 0;
  for (std::size_t k = 0; k < s.vectors.at("envelope_db").size(); ++k) {
    const double e = s.vectors.at("envelope_db")[k].median - q.vectors.at("envelope_db")[k].median;
    if (std::isfinite(e)) sq += e * e, ++n;
  }
  d.envelopeRmsDb = n ? std::sqrt(sq / n) : NAN;
  d.noiseFloorDb = diff("noise_floor_db");
  d.noiseShapeMaxDb = bandMax("noise_band_db");
  d.interauralCorrelation = diff("interaural_correlation");
  d.validPixelsPoints = 100 * diff("valid_pixel_fraction");
  return d;
}

}  // namespace bv::simreal

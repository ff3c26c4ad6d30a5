// The sim-vs-real report (report.h).
#include "bv/dataset/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>

#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/core/log.h"
#include "bv/dataset/depth.h"
#include "bv/dataset/encoding.h"
#include "bv/dataset/npy.h"
#include "bv/dataset/pipeline.h"
#include "bv/dataset/reader.h"
#include "bv/dataset/recording_stats.h"

namespace bv::dataset {

using Json = nlohmann::json;
namespace fs = std::filesystem;

namespace {

constexpr int kFewSamples = 10;
constexpr double kSpeedOfSound = 343.0;
constexpr double kHistogramBinM = 0.5, kHistogramMaxM = 15.0;
constexpr int kGccLags = 600;  // shown lags of the mean GCC-PHAT (13.6 ms, 2.3 m of range)
constexpr int kPeaks = 5;

struct SampleStats {
  RecordingStats rec;
  double validFraction = 0, meanDepthM = 0, nearFraction = 0;
  std::vector<double> depthHistogram;
  std::vector<double> gccAbs;       // |GCC-PHAT| of both ears averaged, first kGccLags lags
  std::vector<double> peakRangesM;  // ranges of the strongest GCC peaks after the direct one
};

struct Loaded {
  std::string name;
  std::vector<SampleStats> samples;
  std::string note;
};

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

SampleStats analyse(const sim::AudioBuffer& audio, const DepthMap& depth, const GccPhat& gcc) {
  SampleStats s;
  s.rec = analyseRecording(audio);
  const std::size_t valid = depth.validCount();
  s.validFraction = depth.size() ? static_cast<double>(valid) / depth.size() : 0;
  double sum = 0, near = 0;
  for (std::size_t i = 0; i < depth.size(); ++i)
    if (depth.valid[i]) sum += depth.metres[i], near += depth.metres[i] < 1.0;
  s.meanDepthM = valid ? sum / valid : 0;
  s.nearFraction = valid ? near / valid : 0;
  s.depthHistogram = histogram(depth);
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
      if (peaks[i] > peaks[0]) s.peakRangesM.push_back((peaks[i] - peaks[0]) / static_cast<double>(audio.sampleRate) * kSpeedOfSound / 2);
  return s;
}

bool looseFolder(const std::string& dir) {
  if (!fs::is_directory(dir)) return false;
  for (const auto& e : fs::directory_iterator(dir))
    if (std::regex_match(e.path().filename().string(), std::regex("audio_[0-9]+\\.wav"))) return true;
  return false;
}

Loaded load(const std::string& dir, const std::string& name, int maxSamples, double maxDepthM) {
  Loaded out;
  out.name = name;
  if (!fs::exists(dir)) throw InputError("no such folder", {dir, "", "a dataset folder"});
  if (looseFolder(dir) && !fs::exists(dir + "/train.csv")) {
    // BatVision V2 files without CSVs (a sample folder): audio_<k>.wav beside depth_<k>.npy.
    std::vector<std::string> wavs;
    for (const auto& e : fs::directory_iterator(dir))
      if (std::regex_match(e.path().filename().string(), std::regex("audio_[0-9]+\\.wav"))) wavs.push_back(e.path().string());
    std::sort(wavs.begin(), wavs.end());
    const GccPhat gcc(3200, datasetChirp(dir, 44100));
    for (const std::string& wav : wavs) {
      if (static_cast<int>(out.samples.size()) >= maxSamples) break;
      const std::string k = fs::path(wav).stem().string().substr(6);
      const std::string npy = dir + "/depth_" + k + ".npy";
      if (!fs::exists(npy)) throw InputError("no depth file beside the recording (expected " + npy + ")", {wav});
      const sim::AudioBuffer audio = sim::readWav(wav, 44100, 2);
      const NpyArray a = readNpy(npy);
      if (a.shape.size() != 2) throw InputError("the depth array is not 2-D", {npy});
      const DepthMap d = depthFromRaw(static_cast<int>(a.shape[1]), static_cast<int>(a.shape[0]), a.toDouble(), 0.001);
      out.samples.push_back(analyse(audio, d, gcc));
    }
    out.note = "BatVision V2 files of " + dir;
    return out;
  }
  ReaderConfig rc;
  rc.maxDepthM = maxDepthM;
  for (Split split : {Split::Train, Split::Val, Split::Test}) {
    const auto reader = openDataset(dir, split, rc);
    if (reader->size() == 0) continue;
    const GccPhat gcc(3200, datasetChirp(dir, reader->sampleRate()));
    for (std::size_t i = 0; i < reader->size() && static_cast<int>(out.samples.size()) < maxSamples; ++i) {
      const RawSample raw = reader->readRaw(i);
      out.samples.push_back(analyse(raw.audio, raw.depth, gcc));
    }
    out.note = std::string(datasetFormatName(reader->format())) + " dataset " + dir;
  }
  if (out.samples.empty()) throw InputError("the dataset has no samples", {dir});
  return out;
}

struct Summary {
  double median = NAN, q25 = NAN, q75 = NAN;
  std::size_t n = 0;
};

Summary summarise(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  Summary s;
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

template <typename F>
Summary over(const Loaded& l, F f) {
  std::vector<double> v;
  for (const auto& s : l.samples) v.push_back(f(s));
  return summarise(v);
}
template <typename F>
std::vector<Summary> overVector(const Loaded& l, std::size_t size, F f) {
  std::vector<Summary> out;
  for (std::size_t k = 0; k < size; ++k) {
    std::vector<double> v;
    for (const auto& s : l.samples) {
      const std::vector<double> x = f(s);
      if (k < x.size()) v.push_back(x[k]);
    }
    out.push_back(summarise(v));
  }
  return out;
}

Json toJson(const Summary& s) {
  auto num = [](double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); };
  return Json{{"median", num(s.median)}, {"q25", num(s.q25)}, {"q75", num(s.q75)}, {"n", s.n}, {"few_samples", s.n < kFewSamples}};
}

std::vector<double> bands(const OctaveArray& a) { return std::vector<double>(a.begin(), a.end()); }

struct Section {
  std::map<std::string, Summary> scalars;
  std::map<std::string, std::vector<Summary>> vectors;
};

Section summariseAll(const Loaded& l) {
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
  for (const auto& x : l.samples) ranges.insert(ranges.end(), x.peakRangesM.begin(), x.peakRangesM.end());
  s.scalars["gcc_peak_range_m"] = summarise(ranges);
  const std::size_t envBins = l.samples.front().rec.envelopeDb.size();
  s.vectors["envelope_db"] = overVector(l, envBins, [](const SampleStats& x) { return x.rec.envelopeDb; });
  s.vectors["early_band_db"] = overVector(l, scenes::kNumBands, [](const SampleStats& x) { return bands(x.rec.earlyBandDb); });
  s.vectors["tail_band_db"] = overVector(l, scenes::kNumBands, [](const SampleStats& x) { return bands(x.rec.tailBandDb); });
  s.vectors["noise_band_db"] = overVector(l, scenes::kNumBands, [](const SampleStats& x) { return bands(x.rec.noiseBandDb); });
  s.vectors["depth_histogram"] = overVector(l, static_cast<std::size_t>(kHistogramMaxM / kHistogramBinM),
                                            [](const SampleStats& x) { return x.depthHistogram; });
  s.vectors["gcc_abs_mean"] = overVector(l, kGccLags, [](const SampleStats& x) { return x.gccAbs; });
  return s;
}

// How much the recordings say about the scene: the spread of the envelope over samples, and per
// envelope bin the correlation over samples of its level with the mean depth and the near-field
// fraction.
Json informativeness(const Loaded& l) {
  const std::size_t bins = l.samples.front().rec.envelopeDb.size();
  Json j;
  std::vector<double> spread, corrMean, corrNear;
  auto pearson = [](const std::vector<double>& a, const std::vector<double>& b) -> double {
    const std::size_t n = a.size();
    if (n < 3) return NAN;
    double ma = 0, mb = 0;
    for (std::size_t i = 0; i < n; ++i) ma += a[i] / n, mb += b[i] / n;
    double sab = 0, saa = 0, sbb = 0;
    for (std::size_t i = 0; i < n; ++i) sab += (a[i] - ma) * (b[i] - mb), saa += (a[i] - ma) * (a[i] - ma), sbb += (b[i] - mb) * (b[i] - mb);
    return saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : NAN;
  };
  for (std::size_t k = 0; k < bins; ++k) {
    std::vector<double> e, m, nf;
    for (const auto& s : l.samples)
      if (std::isfinite(s.rec.envelopeDb[k])) e.push_back(s.rec.envelopeDb[k]), m.push_back(s.meanDepthM), nf.push_back(s.nearFraction);
    double mean = 0, var = 0;
    for (double v : e) mean += v / std::max<std::size_t>(e.size(), 1);
    for (double v : e) var += (v - mean) * (v - mean) / std::max<std::size_t>(e.size() - 1, 1);
    spread.push_back(e.size() > 1 ? std::sqrt(var) : NAN);
    corrMean.push_back(pearson(e, m));
    corrNear.push_back(pearson(e, nf));
  }
  auto arr = [](const std::vector<double>& v) {
    Json a = Json::array();
    for (double x : v) a.push_back(std::isfinite(x) ? Json(x) : Json(nullptr));
    return a;
  };
  j["envelope_spread_db"] = arr(spread);
  j["corr_envelope_mean_depth"] = arr(corrMean);
  j["corr_envelope_near_fraction"] = arr(corrNear);
  j["samples"] = l.samples.size();
  return j;
}

// ---- plots (gnuplot, SVG) ---------------------------------------------------------------------

std::string runGnuplot(const std::string& dir, const std::string& name, const std::string& script) {
  const std::string gp = dir + "/" + name + ".gp", svg = dir + "/" + name + ".svg";
  std::ofstream(gp) << "set terminal svg size 720,360 dynamic font 'DejaVu Sans,11' background '#ffffff'\nset output '"
                    << svg << "'\n"
                    << script;
  const std::string cmd = "gnuplot '" + gp + "' 2> '" + dir + "/" + name + ".err'";
  if (std::system(cmd.c_str()) != 0 || !fileExists(svg))
    throw IoError("gnuplot failed: " + readFile(dir + "/" + name + ".err") + " (apt-get install gnuplot-nox)", {gp});
  std::string text = readFile(svg);
  const auto start = text.find("<svg");
  return start == std::string::npos ? text : text.substr(start);
}

std::string num(double v) {
  if (!std::isfinite(v)) return "NaN";
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

// A datablock "x median q25 q75" of a summary vector.
std::string block(const std::string& name, const std::vector<Summary>& v, const std::vector<double>& x) {
  std::string s = "$" + name + " << EOD\n";
  for (std::size_t i = 0; i < v.size(); ++i) s += num(x[i]) + " " + num(v[i].median) + " " + num(v[i].q25) + " " + num(v[i].q75) + "\n";
  return s + "EOD\n";
}

std::string bandPlot(const std::string& dir, const std::string& name, const std::string& title, const Section& sim,
                     const Section& real, const std::string& key) {
  std::vector<double> x;
  for (int b = 0; b < scenes::kNumBands; ++b) x.push_back(b);
  std::string s = block("sim", sim.vectors.at(key), x) + block("real", real.vectors.at(key), x);
  s += "set title '" + title + "'\nset ylabel 'share of the energy (dB)'\nset xlabel 'octave band'\nset grid\n"
       "set xtics ('125 Hz' 0, '250' 1, '500' 2, '1 k' 3, '2 k' 4, '4 k' 5, '8 k' 6, '16 kHz' 7)\nset key bottom left\n"
       "plot $sim using 1:3:4 with filledcurves fc rgb '#a0c0e8' fs transparent solid 0.5 title 'synthetic IQR', "
       "$sim using 1:2 with linespoints lw 2 lc rgb '#1f5fa8' title 'synthetic median', "
       "$real using 1:2 with linespoints lw 2 lc rgb '#c03020' title 'real median'\n";
  return runGnuplot(dir, name, s);
}

std::string curvePlot(const std::string& dir, const std::string& name, const std::string& title, const std::string& xlabel,
                      const std::string& ylabel, const std::vector<Summary>& sim, const std::vector<Summary>& real,
                      const std::vector<double>& x, const std::string& extra = "") {
  std::string s = block("sim", sim, x) + block("real", real, x);
  s += "set title '" + title + "'\nset xlabel '" + xlabel + "'\nset ylabel '" + ylabel + "'\nset grid\nset key top right\n" + extra +
       "plot $sim using 1:3:4 with filledcurves fc rgb '#a0c0e8' fs transparent solid 0.5 title 'synthetic IQR', "
       "$sim using 1:2 with lines lw 2 lc rgb '#1f5fa8' title 'synthetic median', "
       "$real using 1:2 with lines lw 2 lc rgb '#c03020' title 'real median'\n";
  return runGnuplot(dir, name, s);
}

std::string html(const std::string& s) {
  std::string o;
  for (char c : s) o += c == '<' ? "&lt;" : c == '>' ? "&gt;" : c == '&' ? "&amp;" : std::string(1, c);
  return o;
}

}  // namespace

ReportDistances writeReport(const ReportRequest& r) {
  if (r.outDir.empty()) throw InputError("no output folder given", {"--out"});
  makeDirectories(r.outDir);
  DirectoryLock lock(r.outDir);
  const Loaded sim = load(r.simDir, "synthetic", r.maxSamples, r.maxDepthM);
  const Loaded real = load(r.realDir, "real", r.maxSamples, r.maxDepthM);
  log::info("report: {} synthetic and {} real samples", sim.samples.size(), real.samples.size());
  const Section s = summariseAll(sim), q = summariseAll(real);

  ReportDistances d;
  auto diff = [&](const std::string& key) { return std::abs(s.scalars.at(key).median - q.scalars.at(key).median); };
  auto bandMax = [&](const std::string& key) {
    double m = 0;
    for (int b = 1; b < scenes::kNumBands; ++b) m = std::max(m, std::abs(s.vectors.at(key)[b].median - q.vectors.at(key)[b].median));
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
  const std::vector<std::pair<std::string, std::pair<double, std::string>>> distances = {
      {"early_band_max_db", {d.earlyBandMaxDb, "max over the 250 Hz - 16 kHz octaves of the absolute share difference of the first 20 ms (dB)"}},
      {"direct_to_echo_db", {d.directToEchoDb, "absolute difference of the direct (0-3 ms) to echo (3-20 ms) energy ratio (dB)"}},
      {"envelope_rms_db", {d.envelopeRmsDb, "rms over the 5 ms bins of 0-60 ms of the envelope difference (dB)"}},
      {"noise_floor_db", {d.noiseFloorDb, "absolute difference of the noise floor re peak (dB)"}},
      {"noise_shape_max_db", {d.noiseShapeMaxDb, "max over the 250 Hz - 16 kHz octaves of the absolute noise share difference (dB)"}},
      {"interaural_corr", {d.interauralCorrelation, "absolute difference of the interaural correlation (max over +-1 ms)"}},
      {"valid_pixels_points", {d.validPixelsPoints, "absolute difference of the valid depth-pixel percentage (points)"}}};

  // report.json
  Json j;
  for (const auto& [name, loaded, section] : {std::tuple<std::string, const Loaded*, const Section*>{"synthetic", &sim, &s},
                                              std::tuple<std::string, const Loaded*, const Section*>{"real", &real, &q}}) {
    Json js;
    js["source"] = loaded->note;
    js["samples"] = loaded->samples.size();
    js["few_samples"] = loaded->samples.size() < kFewSamples;
    for (const auto& [k, v] : section->scalars) js["scalars"][k] = toJson(v);
    for (const auto& [k, v] : section->vectors) {
      Json a = Json::array();
      for (const auto& x : v) a.push_back(toJson(x));
      js["vectors"][k] = a;
    }
    js["informativeness"] = informativeness(*loaded);
    j[name] = js;
  }
  for (const auto& [k, v] : distances) j["distances"][k] = {{"value", std::isfinite(v.first) ? Json(v.first) : Json(nullptr)}, {"definition", v.second}};
  j["bands_hz"] = std::vector<double>(scenes::kBandCentresHz.begin(), scenes::kBandCentresHz.end());

  // report.md
  std::ostringstream md;
  md << "# Sim vs real\n\nSynthetic: " << sim.note << " (" << sim.samples.size() << " samples). Real: " << real.note << " ("
     << real.samples.size() << " samples)." << (real.samples.size() < kFewSamples || sim.samples.size() < kFewSamples
                                                    ? " **Few samples: medians and ranges rest on fewer than 10 recordings.**"
                                                    : "")
     << "\n\n## Distances\n\n| distance | value | definition |\n|---|---|---|\n";
  for (const auto& [k, v] : distances) md << "| " << k << " | " << num(v.first) << " | " << v.second << " |\n";
  md << "\n## Statistics (median [q25, q75])\n\n| statistic | synthetic | real |\n|---|---|---|\n";
  auto cell = [](const Summary& x) { return num(x.median) + " [" + num(x.q25) + ", " + num(x.q75) + "]" + (x.n < kFewSamples ? " (n=" + std::to_string(x.n) + ")" : ""); };
  for (const auto& [k, v] : s.scalars) md << "| " << k << " | " << cell(v) << " | " << cell(q.scalars.at(k)) << " |\n";
  md << "\n## Octave-band shares (dB re the segment's total, median)\n\n| part | data |";
  for (double f : scenes::kBandCentresHz) md << " " << num(f) << " Hz |";
  md << "\n|---|---|";
  for (int b = 0; b < scenes::kNumBands; ++b) md << "---|";
  md << "\n";
  for (const char* key : {"early_band_db", "tail_band_db", "noise_band_db"})
    for (const auto& [name, sec] : {std::pair<std::string, const Section*>{"synthetic", &s}, {"real", &q}}) {
      md << "| " << key << " | " << name << " |";
      for (const auto& x : sec->vectors.at(key)) md << " " << num(x.median) << " |";
      md << "\n";
    }

  // Runs: learning curves and evaluation tables.
  std::vector<std::pair<std::string, std::vector<std::pair<double, double>>>> curves;
  std::string runsMd;
  for (const std::string& run : r.runs) {
    const std::string log = run + "/metrics.jsonl";
    if (!fileExists(log)) throw InputError("not a training run folder (no metrics.jsonl)", {run});
    std::vector<std::pair<double, double>> c;
    std::istringstream in(readFile(log));
    for (std::string line; std::getline(in, line);) {
      if (line.empty()) continue;
      const Json row = Json::parse(line);
      c.push_back({row.at("epoch").get<double>(), row.contains("val_l1") && row["val_l1"].is_number() ? row["val_l1"].get<double>() : NAN});
    }
    curves.push_back({fs::path(run).filename().string(), c});
    if (fileExists(run + "/eval.md")) runsMd += "\n### " + run + "\n\n" + readFile(run + "/eval.md") + "\n";
    j["runs"].push_back({{"run", run}, {"val_l1_by_epoch", c}});
  }
  if (!r.runs.empty()) md << "\n## Runs\n" << runsMd;

  // report.html with the plots.
  const std::string plots = r.outDir + "/.plots";
  makeDirectories(plots);
  std::vector<double> envX, lagX, histX;
  for (std::size_t k = 0; k < s.vectors.at("envelope_db").size(); ++k) envX.push_back(2.5 + 5.0 * k);
  for (int k = 0; k < kGccLags; ++k) lagX.push_back(k / 44.1);
  for (std::size_t k = 0; k < s.vectors.at("depth_histogram").size(); ++k) histX.push_back((k + 0.5) * kHistogramBinM);
  std::ostringstream page;
  page << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>batvision: sim vs real</title>\n"
          "<style>body{font-family:'DejaVu Sans',sans-serif;max-width:1100px;margin:2em auto;color:#222}"
          "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}"
          "th{background:#eee}td:first-child,td.text{text-align:left}.few{color:#a03000}</style></head><body>\n"
       << "<h1>Sim vs real</h1>\n<p>Synthetic: " << html(sim.note) << " (" << sim.samples.size() << " samples). Real: "
       << html(real.note) << " (" << real.samples.size() << " samples).</p>\n";
  if (real.samples.size() < kFewSamples || sim.samples.size() < kFewSamples)
    page << "<p class=\"few\">Few samples: medians and ranges rest on fewer than " << kFewSamples << " recordings.</p>\n";
  page << "<h2>Summary distances</h2>\n<table><tr><th>distance</th><th>value</th><th>definition</th></tr>\n";
  for (const auto& [k, v] : distances) page << "<tr><td>" << k << "</td><td>" << num(v.first) << "</td><td class=\"text\">" << html(v.second) << "</td></tr>\n";
  page << "</table>\n<h2>Onset, levels and interaural statistics</h2>\n<table><tr><th>statistic</th><th>synthetic</th><th>real</th></tr>\n";
  for (const auto& [k, v] : s.scalars) page << "<tr><td>" << k << "</td><td>" << cell(v) << "</td><td>" << cell(q.scalars.at(k)) << "</td></tr>\n";
  page << "</table>\n<h2>Energy envelope 0-60 ms</h2>\n"
       << curvePlot(plots, "envelope", "energy envelope after the onset (5 ms bins)", "time after onset (ms)", "energy (dB re loudest bin)",
                    s.vectors.at("envelope_db"), q.vectors.at("envelope_db"), envX)
       << "\n<h2>Octave-band spectra</h2>\n"
       << bandPlot(plots, "early", "first 20 ms after the onset", s, q, "early_band_db")
       << bandPlot(plots, "tail", "tail (20 ms to the noise window)", s, q, "tail_band_db")
       << "\n<h2>Noise floor</h2>\n" << bandPlot(plots, "noise", "noise (last quarter of the recording)", s, q, "noise_band_db")
       << "\n<h2>GCC-PHAT features</h2>\n"
       << curvePlot(plots, "gcc", "mean |GCC-PHAT| of both ears over the window", "lag (ms)", "|GCC-PHAT|",
                    s.vectors.at("gcc_abs_mean"), q.vectors.at("gcc_abs_mean"), lagX, "set logscale y\n")
       << "\n<h2>Depth</h2>\n"
       << curvePlot(plots, "depth", "depth histogram of the valid pixels", "depth (m)", "fraction of valid pixels",
                    s.vectors.at("depth_histogram"), q.vectors.at("depth_histogram"), histX)
       << "\n<h2>What the recordings say about the scene</h2>\n<p>Per 5 ms envelope bin: the spread of its level over the "
          "synthetic samples and the correlation of that level with the depth image's mean and its near-field (&lt; 1 m) "
          "fraction. Small spreads and correlations mean the recordings vary little with the scene.</p>\n<table><tr><th>bin (ms)</th>"
          "<th>spread (dB)</th><th>corr. with mean depth</th><th>corr. with near fraction</th></tr>\n";
  const Json inf = j.at("synthetic").at("informativeness");
  for (std::size_t k = 0; k < envX.size(); ++k) {
    auto v = [&](const char* key) {
      const Json& x = inf.at(key).at(k);
      return x.is_number() ? num(x.get<double>()) : std::string("-");
    };
    page << "<tr><td>" << num(envX[k] - 2.5) << "-" << num(envX[k] + 2.5) << "</td><td>" << v("envelope_spread_db") << "</td><td>"
         << v("corr_envelope_mean_depth") << "</td><td>" << v("corr_envelope_near_fraction") << "</td></tr>\n";
  }
  page << "</table>\n";
  if (!curves.empty()) {
    std::string script = "set title 'validation L1 by epoch'\nset xlabel 'epoch'\nset ylabel 'val L1 (normalised depth)'\nset grid\nplot ";
    std::string data;
    for (std::size_t i = 0; i < curves.size(); ++i) {
      data += "$run" + std::to_string(i) + " << EOD\n";
      for (const auto& [e, l] : curves[i].second) data += num(e) + " " + num(l) + "\n";
      data += "EOD\n";
      script += (i ? ", " : "") + std::string("$run") + std::to_string(i) + " using 1:2 with linespoints lw 2 title '" + curves[i].first + "'";
    }
    page << "<h2>Runs</h2>\n" << runGnuplot(plots, "runs", data + script + "\n") << "<pre>" << html(runsMd) << "</pre>\n";
  }
  page << "</body></html>\n";
  fs::remove_all(plots);

  writeFileAtomic(r.outDir + "/report.json", j.dump(2) + "\n");
  writeFileAtomic(r.outDir + "/report.md", md.str());
  writeFileAtomic(r.outDir + "/report.html", page.str());
  return d;
}

}  // namespace bv::dataset

// The sim-vs-real report (report.h).
#include "bv/simreal/report.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>

#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/core/log.h"
#include "bv/core/plot.h"
#include "bv/dataset/depth.h"
#include "bv/dataset/encoding.h"
#include "bv/dataset/pictures.h"
#include "bv/dataset/pipeline.h"
#include "bv/dataset/reader.h"
#include "bv/io/attachment.h"
#include "bv/io/npy.h"
#include "bv/simreal/recording_stats.h"
#include "bv/simreal/sim_real.h"

namespace bv::simreal {

using namespace dataset;  // the readers, depth and encodings this module works on

using Json = nlohmann::json;
namespace fs = std::filesystem;

namespace {

Json toJson(const Summary& s) {
  auto num = [](double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); };
  return Json{{"median", num(s.median)},
              {"q25", num(s.q25)},
              {"q75", num(s.q75)},
              {"n", s.n},
              {"few_samples", s.n < kFewSamples}};
}

// How much the recordings say about the scene: the spread of the envelope over samples, and per
// envelope bin the correlation over samples of its level with the mean depth and the near-field
// fraction.
Json informativeness(const LoadedSamples& l) {
  const std::size_t bins = l.samples.front().rec.envelopeDb.size();
  Json j;
  std::vector<double> spread, corrMean, corrNear;
  auto pearson = [](const std::vector<double>& a, const std::vector<double>& b) -> double {
    const std::size_t n = a.size();
    if (n < 3) return NAN;
    double ma = 0, mb = 0;
    for (std::size_t i = 0; i < n; ++i) ma += a[i] / n, mb += b[i] / n;
    double sab = 0, saa = 0, sbb = 0;
    for (std::size_t i = 0; i < n; ++i)
      sab += (a[i] - ma) * (b[i] - mb), saa += (a[i] - ma) * (a[i] - ma), sbb += (b[i] - mb) * (b[i] - mb);
    return saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : NAN;
  };
  for (std::size_t k = 0; k < bins; ++k) {
    std::vector<double> e, m, nf;
    for (const auto& s : l.samples)
      if (std::isfinite(s.rec.envelopeDb[k]))
        e.push_back(s.rec.envelopeDb[k]), m.push_back(s.meanDepthM), nf.push_back(s.nearFraction);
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

std::string svgFigure(const std::string& dir, const std::string& script) {
  plot::Figure f(720, 360);
  f << script;
  return f.svg(dir);
}

// A datablock "x median q25 q75" of a summary vector.
std::string block(const std::string& name, const std::vector<Summary>& v, const std::vector<double>& x) {
  std::string s = "$" + name + " << EOD\n";
  for (std::size_t i = 0; i < v.size(); ++i)
    s += plot::number(x[i]) + " " + plot::number(v[i].median) + " " + plot::number(v[i].q25) + " " +
         plot::number(v[i].q75) + "\n";
  return s + "EOD\n";
}

std::string bandPlot(const std::string& dir, const std::string& title, const Section& sim, const Section& real,
                     const std::string& key) {
  std::vector<double> x;
  for (int b = 0; b < scenes::kNumBands; ++b) x.push_back(b);
  std::string s = block("sim", sim.vectors.at(key), x) + block("real", real.vectors.at(key), x);
  s += "set title '" + title +
       "'\nset ylabel 'share of the energy (dB)'\nset xlabel 'octave band'\nset grid\n"
       "set xtics ('125 Hz' 0, '250' 1, '500' 2, '1 k' 3, '2 k' 4, '4 k' 5, '8 k' 6, '16 kHz' 7)\nset key bottom left\n"
       "plot $sim using 1:3:4 with filledcurves fc rgb '#a0c0e8' fs transparent solid 0.5 title 'synthetic IQR', "
       "$sim using 1:2 with linespoints lw 2 lc rgb '#1f5fa8' title 'synthetic median', "
       "$real using 1:2 with linespoints lw 2 lc rgb '#c03020' title 'real median'\n";
  return svgFigure(dir, s);
}

std::string curvePlot(const std::string& dir, const std::string& title, const std::string& xlabel,
                      const std::string& ylabel, const std::vector<Summary>& sim, const std::vector<Summary>& real,
                      const std::vector<double>& x, const std::string& extra = "") {
  std::string s = block("sim", sim, x) + block("real", real, x);
  s += "set title '" + title + "'\nset xlabel '" + xlabel + "'\nset ylabel '" + ylabel +
       "'\nset grid\nset key top right\n" + extra +
       "plot $sim using 1:3:4 with filledcurves fc rgb '#a0c0e8' fs transparent solid 0.5 title 'synthetic IQR', "
       "$sim using 1:2 with lines lw 2 lc rgb '#1f5fa8' title 'synthetic median', "
       "$real using 1:2 with lines lw 2 lc rgb '#c03020' title 'real median'\n";
  return svgFigure(dir, s);
}

// One sample as the network and a person see it: both ears' waveforms over the network's window,
// their GCC-PHAT against range, the spectrograms, the camera and the depth.
std::string samplePair(const std::string& dir, const RawSample& s, const std::vector<float>& chirp,
                       const std::string& title) {
  constexpr int kWindow = 3200;
  const AudioWindow w = cutWindow(s.audio, kWindow, WindowConfig{}, AugmentationConfig{}, 0, 0);
  const GccPhat gcc(kWindow, chirp);
  const std::vector<float> gl = gcc.compute(w.left), gr = gcc.compute(w.right);
  const double rate = s.audio.sampleRate;
  plot::Figure f(1150, 700);
  std::vector<std::vector<double>> wave, corr;
  for (int i = 0; i < kWindow; ++i) wave.push_back({1000.0 * (w.start + i) / rate, w.left[i], w.right[i]});
  for (int k = 0; k < kGccLags && k < static_cast<int>(gl.size()); ++k)
    corr.push_back({k / rate * kSpeedOfSound / 2, std::abs(gl[k]), std::abs(gr[k])});
  const Spectrogram spectrogram(kWindow);
  const SpectrogramConfig sc;
  std::vector<std::string> images;
  for (const std::vector<float>* ear : {&w.left, &w.right}) {
    std::vector<float> mag(static_cast<std::size_t>(spectrogram.bins()) * spectrogram.frames());
    spectrogram.compute(ear->data(), mag.data());
    float top = 1e-20f;
    for (float m : mag) top = std::max(top, m);
    for (float& m : mag) m = std::max(-60.0f, 20.0f * std::log10(std::max(m, 1e-20f) / top));
    images.push_back(f.floatArray(mag, spectrogram.frames(), spectrogram.bins()));
  }
  const double hopMs = 1000.0 * sc.hop / rate, binKhz = rate / sc.nFft / 1000.0, startMs = 1000.0 * w.start / rate;
  const std::string reset = "set size noratio\nset autoscale\nset yrange [*:*] noreverse\nset grid\nset colorbox\n";
  f << plot::dataBlock("wave", wave) << plot::dataBlock("corr", corr)
    << "set multiplot layout 2,3 title " + plot::quoted(title) + " margins 0.06,0.94,0.08,0.9 spacing 0.13,0.14\n"
    << reset
    << "set title 'waveforms (network window)'\nset xlabel 'time (ms)'\nset ylabel 'amplitude'\nset key top right\n"
    << "plot $wave using 1:2 with lines lc rgb '#1f50c8' title 'left', $wave using 1:3 with lines lc rgb '#c83228' "
       "title 'right'\n"
    << "set title 'GCC-PHAT'\nset xlabel 'range (m): lag x c / 2'\nset ylabel '|GCC-PHAT|'\nset logscale y\n"
    << "plot $corr using 1:2 with lines lc rgb '#1f50c8' title 'left', $corr using 1:3 with lines lc rgb '#c83228' "
       "title 'right'\n"
    << "unset logscale y\nunset grid\n"
    << plot::kMagmaPalette << "set cbrange [-60:0]\nset cblabel 'dB'\n";
  const char* ears[2] = {"left", "right"};
  auto spectrogramPanel = [&](int e) {
    f << "set title 'spectrogram, " + std::string(ears[e]) +
             " ear'\nset xlabel 'time (ms)'\nset ylabel 'frequency (kHz)'\n"
      << "set yrange [0:" + plot::number(rate / 2000) + "]\n"
      << "plot " + images[e] + " dx=" + plot::number(hopMs) + " dy=" + plot::number(binKhz) + " origin=(" +
             plot::number(startMs) + ",0) with image notitle\n";
  };
  spectrogramPanel(0);
  if (s.camera.width > 0 && s.camera.channels > 0) {
    std::vector<std::uint8_t> gray(static_cast<std::size_t>(s.camera.width) * s.camera.height);
    for (int y = 0; y < s.camera.height; ++y)
      for (int x = 0; x < s.camera.width; ++x)
        gray[static_cast<std::size_t>(y) * s.camera.width + x] =
            s.camera.channels >= 3
                ? static_cast<std::uint8_t>(std::lround(0.299 * s.camera.at(x, y, 0) + 0.587 * s.camera.at(x, y, 1) +
                                                        0.114 * s.camera.at(x, y, 2)))
                : s.camera.at(x, y, 0);
    addGrayPanel(f, s.camera.width, s.camera.height, gray, "camera", 160);
  } else {
    f << "set title 'camera: none'\nunset xtics\nunset ytics\nplot NaN notitle\nset xtics\nset ytics\n";
  }
  addDepthPanel(f, s.depth.width, s.depth.height, s.depth.metres, "depth", 0, 160);
  f << reset << "unset grid\n" << plot::kMagmaPalette << "set cbrange [-60:0]\nset cblabel 'dB'\n";
  spectrogramPanel(1);
  f << "unset multiplot\n";
  return f.svg(dir);
}

std::string html(const std::string& s) {
  std::string o;
  for (char c : s) o += c == '<' ? "&lt;" : c == '>' ? "&gt;" : c == '&' ? "&amp;" : std::string(1, c);
  return o;
}

// A summary as a table cell: median [q25, q75], with n when it rests on few samples.
std::string summaryCell(const Summary& x) {
  return plot::number(x.median) + " [" + plot::number(x.q25) + ", " + plot::number(x.q75) + "]" +
         (x.n < kFewSamples ? " (n=" + std::to_string(x.n) + ")" : "");
}

// The two sets, their statistics and the distances between them.
struct Comparison {
  LoadedSamples sim, real;
  Section s, q;
  ReportDistances d;
  std::vector<std::pair<std::string, std::pair<double, std::string>>> distances;  // name -> (value, definition)
};

constexpr int kPairs = 3;  // sample pairs shown of each set

Comparison compare(const ReportRequest& r) {
  Comparison c{loadSamples(r.simDir, "synthetic", r.maxSamples, r.maxDepthM, kPairs),
               loadSamples(r.realDir, "real", r.maxSamples, r.maxDepthM, kPairs),
               {},
               {},
               {},
               {}};
  log::info("report: {} synthetic and {} real samples", c.sim.samples.size(), c.real.samples.size());
  c.s = summariseAll(c.sim.samples);
  c.q = summariseAll(c.real.samples);
  const ReportDistances& d = c.d = distancesBetween(c.s, c.q);
  c.distances = {
      {"early_band_max_db",
       {d.earlyBandMaxDb,
        "max over the 250 Hz - 16 kHz octaves of the absolute share difference of the first 20 ms (dB)"}},
      {"direct_to_echo_db",
       {d.directToEchoDb, "absolute difference of the direct (0-3 ms) to echo (3-20 ms) energy ratio (dB)"}},
      {"envelope_rms_db", {d.envelopeRmsDb, "rms over the 5 ms bins of 0-60 ms of the envelope difference (dB)"}},
      {"noise_floor_db",
       {d.noiseFloorDb, "absolute difference of the noise floor before the chirp, re the direct sound (dB)"}},
      {"noise_shape_max_db",
       {d.noiseShapeMaxDb, "max over the 250 Hz - 16 kHz octaves of the absolute noise share difference (dB)"}},
      {"interaural_corr",
       {d.interauralCorrelation, "absolute difference of the interaural correlation (max over +-1 ms)"}},
      {"valid_pixels_points",
       {d.validPixelsPoints, "absolute difference of the valid depth-pixel percentage (points)"}}};
  return c;
}

// report.json's sets and distances.
Json comparisonJson(const Comparison& c) {
  Json j;
  for (const auto& [name, loaded, section] :
       {std::tuple<std::string, const LoadedSamples*, const Section*>{"synthetic", &c.sim, &c.s},
        std::tuple<std::string, const LoadedSamples*, const Section*>{"real", &c.real, &c.q}}) {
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
  for (const auto& [k, v] : c.distances)
    j["distances"][k] = {{"value", std::isfinite(v.first) ? Json(v.first) : Json(nullptr)}, {"definition", v.second}};
  j["bands_hz"] = std::vector<double>(scenes::kBandCentresHz.begin(), scenes::kBandCentresHz.end());
  return j;
}

// report.md's sets, distances, statistics and octave-band shares.
void comparisonMarkdown(const Comparison& c, std::ostringstream& md) {
  md << "# Sim vs real\n\nSynthetic: " << c.sim.note << " (" << c.sim.samples.size()
     << " samples). Real: " << c.real.note << " (" << c.real.samples.size() << " samples)."
     << (c.real.samples.size() < kFewSamples || c.sim.samples.size() < kFewSamples
             ? " **Few samples: medians and ranges rest on fewer than 10 recordings.**"
             : "")
     << "\n\n## Distances\n\n| distance | value | definition |\n|---|---|---|\n";
  for (const auto& [k, v] : c.distances)
    md << "| " << k << " | " << plot::number(v.first) << " | " << v.second << " |\n";
  md << "\n## Statistics (median [q25, q75])\n\n| statistic | synthetic | real |\n|---|---|---|\n";
  for (const auto& [k, v] : c.s.scalars)
    md << "| " << k << " | " << summaryCell(v) << " | " << summaryCell(c.q.scalars.at(k)) << " |\n";
  md << "\n## Octave-band shares (dB re the segment's total, median)\n\n| part | data |";
  for (double f : scenes::kBandCentresHz) md << " " << plot::number(f) << " Hz |";
  md << "\n|---|---|";
  for (int b = 0; b < scenes::kNumBands; ++b) md << "---|";
  md << "\n";
  for (const char* key : {"early_band_db", "tail_band_db", "noise_band_db"})
    for (const auto& [name, sec] : {std::pair<std::string, const Section*>{"synthetic", &c.s}, {"real", &c.q}}) {
      md << "| " << key << " | " << name << " |";
      for (const auto& x : sec->vectors.at(key)) md << " " << plot::number(x.median) << " |";
      md << "\n";
    }
}

// What the report embeds beside the comparison: each attachment folder's text and pictures, and
// the curves of all of them.
struct Attachments {
  struct Folder {
    std::string dir, title, markdown;
    std::vector<std::string> svgs;
  };
  std::vector<Folder> folders;
  // One plot per (x, y) pair of axis labels: every curve with those axes, labelled.
  std::vector<std::pair<std::pair<std::string, std::string>, std::vector<io::AttachmentCurve>>> plots;
};

Attachments readAttachments(const ReportRequest& r, Json& j, std::ostringstream& md) {
  Attachments a;
  for (const std::string& dir : r.attachments) {
    const io::Attachment at = io::readAttachment(dir);
    Attachments::Folder f{dir, at.title, {}, {}};
    for (const std::string& name : at.markdown) {
      if (!fileExists(dir + "/" + name)) continue;
      // The markdown's picture lines point beside it; the page embeds the SVGs instead.
      std::istringstream lines(readFile(dir + "/" + name));
      for (std::string line; std::getline(lines, line);)
        if (line.rfind("![", 0) != 0) f.markdown += line + "\n";
    }
    for (const std::string& name : at.pictures)
      if (fileExists(dir + "/" + name)) f.svgs.push_back(readFile(dir + "/" + name));
    Json curves = Json::array();
    for (const io::AttachmentCurve& c : at.curves) {
      const std::pair<std::string, std::string> axes{c.x, c.y};
      auto it = std::find_if(a.plots.begin(), a.plots.end(), [&](const auto& p) { return p.first == axes; });
      if (it == a.plots.end()) it = a.plots.insert(a.plots.end(), {axes, {}});
      it->second.push_back(c);
      Json points = Json::array();
      for (const auto& [x, y] : c.points) points.push_back({x, y});
      curves.push_back({{"label", c.label}, {"x", c.x}, {"y", c.y}, {"points", points}});
    }
    md << "\n## " << at.title << " (" << dir << ")\n\n" << f.markdown;
    if (!f.svgs.empty()) md << "\n(pictures: " << dir << "/*.svg)\n";
    j["attachments"].push_back({{"dir", dir}, {"title", at.title}, {"curves", curves}});
    a.folders.push_back(std::move(f));
  }
  return a;
}

// The GCC-PHAT reference: where each set's direct sound lands against the signal it is correlated
// with today (its datasetChirp) and against the synthetic recordings' own direct sound
// (directSoundTemplate; lag preroll - lead by construction for synthetic data).
struct GccReference {
  static constexpr int kDirectSearch = 300;  // the direct sound's peak is looked for in the first lags
  std::string table;                         // HTML rows
  Json json = Json::array();
  std::vector<std::vector<double>> curves;  // lag, |GCC| synthetic, |GCC| real (first samples, left ear)
  int expectedLag = 0;
};

GccReference gccReference(const Comparison& c, const ReportRequest& r) {
  GccReference g;
  std::vector<const sim::AudioBuffer*> simAudio;
  for (const RawSample& e : c.sim.examples) simAudio.push_back(&e.audio);
  const WindowConfig window;
  g.expectedLag = window.prerollSamples - kDirectSoundLead;
  const std::vector<float> simDirect =
      directSoundTemplate(simAudio, window, kDirectSoundSamples, kDirectSoundLead, r.simDir);
  const GccPhat againstDirect(3200, simDirect, GccPhat::kDefaultRelativeEpsilon, true);
  auto directLag = [&](const GccPhat& gcc, const std::vector<float>& x) {
    const std::vector<float> v = gcc.compute(x);
    return static_cast<int>(std::max_element(v.begin(), v.begin() + GccReference::kDirectSearch) - v.begin());
  };
  std::ostringstream table;
  g.curves.assign(GccReference::kDirectSearch + 100, std::vector<double>(3, 0.0));
  for (const LoadedSamples* l : {&c.sim, &c.real}) {
    const GccPhat own(3200, l->chirp);
    for (std::size_t i = 0; i < l->examples.size(); ++i) {
      const AudioWindow w = cutWindow(l->examples[i].audio, 3200, window, AugmentationConfig{}, 0, 0);
      const int a = directLag(own, w.left), b = directLag(own, w.right);
      const int cl = directLag(againstDirect, w.left), e = directLag(againstDirect, w.right);
      table << "<tr><td class=\"text\">" << l->name << " " << i + 1 << "</td><td>" << a << " / " << b << "</td><td>"
            << cl << " / " << e << "</td></tr>\n";
      g.json.push_back({{"set", l->name},
                        {"sample", i + 1},
                        {"against_own_signal", {a, b}},
                        {"against_synthetic_direct_sound", {cl, e}}});
      if (i == 0) {
        const std::vector<float> v = againstDirect.compute(w.left);
        for (std::size_t k = 0; k < g.curves.size(); ++k) {
          g.curves[k][0] = static_cast<double>(k);
          g.curves[k][l == &c.sim ? 1 : 2] = std::abs(v[k]);
        }
      }
    }
  }
  g.table = table.str();
  return g;
}

// report.html's head, distances, statistics and the plots of the two sets.
void comparisonHtml(const Comparison& c, const std::string& plots, const Json& j, std::ostringstream& page) {
  const Section &s = c.s, &q = c.q;
  std::vector<double> envX, lagX, histX;
  for (std::size_t k = 0; k < s.vectors.at("envelope_db").size(); ++k) envX.push_back(2.5 + 5.0 * k);
  for (int k = 0; k < kGccLags; ++k) lagX.push_back(k / 44.1);
  for (std::size_t k = 0; k < s.vectors.at("depth_histogram").size(); ++k) histX.push_back((k + 0.5) * kHistogramBinM);
  page << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>batvision: sim vs real</title>\n"
          "<style>body{font-family:'DejaVu Sans',sans-serif;max-width:1100px;margin:2em auto;color:#222}"
          "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}"
          "th{background:#eee}td:first-child,td.text{text-align:left}.few{color:#a03000}</style></head><body>\n"
       << "<h1>Sim vs real</h1>\n<p>Synthetic: " << html(c.sim.note) << " (" << c.sim.samples.size()
       << " samples). Real: " << html(c.real.note) << " (" << c.real.samples.size() << " samples).</p>\n";
  if (c.real.samples.size() < kFewSamples || c.sim.samples.size() < kFewSamples)
    page << "<p class=\"few\">Few samples: medians and ranges rest on fewer than " << kFewSamples
         << " recordings.</p>\n";
  page << "<h2>Summary distances</h2>\n<table><tr><th>distance</th><th>value</th><th>definition</th></tr>\n";
  for (const auto& [k, v] : c.distances)
    page << "<tr><td>" << k << "</td><td>" << plot::number(v.first) << "</td><td class=\"text\">" << html(v.second)
         << "</td></tr>\n";
  page << "</table>\n<h2>Onset, levels and interaural "
          "statistics</h2>\n<table><tr><th>statistic</th><th>synthetic</th><th>real</th></tr>\n";
  for (const auto& [k, v] : s.scalars)
    page << "<tr><td>" << k << "</td><td>" << summaryCell(v) << "</td><td>" << summaryCell(q.scalars.at(k))
         << "</td></tr>\n";
  page << "</table>\n<h2>Energy envelope 0-60 ms</h2>\n"
       << curvePlot(plots, "energy envelope after the onset (5 ms bins)", "time after onset (ms)",
                    "energy (dB re loudest bin)", s.vectors.at("envelope_db"), q.vectors.at("envelope_db"), envX)
       << "\n<h2>Octave-band spectra</h2>\n"
       << bandPlot(plots, "first 20 ms after the onset", s, q, "early_band_db")
       << bandPlot(plots, "tail (20 ms to the noise window)", s, q, "tail_band_db") << "\n<h2>Noise floor</h2>\n"
       << bandPlot(plots, "noise (last quarter of the recording)", s, q, "noise_band_db")
       << "\n<h2>GCC-PHAT features</h2>\n"
       << curvePlot(plots, "mean |GCC-PHAT| of both ears over the window", "lag (ms)", "|GCC-PHAT|",
                    s.vectors.at("gcc_abs_mean"), q.vectors.at("gcc_abs_mean"), lagX, "set logscale y\n")
       << "\n<h2>Depth</h2>\n"
       << curvePlot(plots, "depth histogram of the valid pixels", "depth (m)", "fraction of valid pixels",
                    s.vectors.at("depth_histogram"), q.vectors.at("depth_histogram"), histX)
       << "\n<h2>What the recordings say about the scene</h2>\n<p>Per 5 ms envelope bin: the spread of its level over "
          "the "
          "synthetic samples and the correlation of that level with the depth image's mean and its near-field (&lt; 1 "
          "m) "
          "fraction. Small spreads and correlations mean the recordings vary little with the "
          "scene.</p>\n<table><tr><th>bin (ms)</th>"
          "<th>spread (dB)</th><th>corr. with mean depth</th><th>corr. with near fraction</th></tr>\n";
  const Json& inf = j.at("synthetic").at("informativeness");
  for (std::size_t k = 0; k < envX.size(); ++k) {
    auto v = [&](const char* key) {
      const Json& x = inf.at(key).at(k);
      return x.is_number() ? plot::number(x.get<double>()) : std::string("-");
    };
    page << "<tr><td>" << plot::number(envX[k] - 2.5) << "-" << plot::number(envX[k] + 2.5) << "</td><td>"
         << v("envelope_spread_db") << "</td><td>" << v("corr_envelope_mean_depth") << "</td><td>"
         << v("corr_envelope_near_fraction") << "</td></tr>\n";
  }
  page << "</table>\n";
}

// report.html's GCC-PHAT reference, sample pairs and attachments, and its end.
void detailsHtml(const Comparison& c, const GccReference& g, const Attachments& a, const std::string& plots,
                 std::ostringstream& page) {
  page << "<h2>GCC-PHAT reference</h2>\n<p>Where the direct sound lands in each set's GCC-PHAT (the lag of the "
          "largest value among the first "
       << GccReference::kDirectSearch
       << " lags, left / right ear), against the signal the set is "
          "correlated with today (the synthetic source; for real data the shipped calibration's sweep) and against the "
          "synthetic recordings' own direct sound (the mean of their first "
       << kDirectSoundSamples << " samples from " << kDirectSoundLead
       << " before the onset; a linear GCC), which puts it at lag " << g.expectedLag
       << " (the window's pre-roll less the lead).</p>\n"
          "<table><tr><th>sample</th><th>against its own signal</th><th>against the synthetic direct sound</th></tr>\n"
       << g.table << "</table>\n"
       << svgFigure(
              plots,
              plot::dataBlock("g", g.curves) +
                  "set title 'GCC-PHAT against the synthetic direct sound (left ear, first sample)'\n"
                  "set xlabel 'lag (samples)'\nset ylabel '|GCC-PHAT|'\nset logscale y\nset grid\nset key top right\n"
                  "plot $g using 1:2 with lines lw 2 lc rgb '#1f5fa8' title 'synthetic', "
                  "$g using 1:3 with lines lw 2 lc rgb '#c03020' title 'real'\nunset logscale y\n")
       << "\n";
  page << "<h2>Sample pairs</h2>\n<p>The first samples of each set as the network sees them (its " << 3200
       << "-sample window from the onset), with the camera and the depth.</p>\n";
  for (const LoadedSamples* l : {&c.sim, &c.real})
    for (std::size_t i = 0; i < l->examples.size(); ++i)
      page << samplePair(plots, l->examples[i], l->chirp, l->name + " sample " + std::to_string(i + 1)) << "\n";
  for (const auto& [axes, curves] : a.plots) {
    std::string script = "set title '" + axes.second + " by " + axes.first + "'\nset xlabel '" + axes.first +
                         "'\nset ylabel '" + axes.second + "'\nset grid\nplot ";
    std::string data;
    for (std::size_t i = 0; i < curves.size(); ++i) {
      data += "$curve" + std::to_string(i) + " << EOD\n";
      for (const auto& [x, y] : curves[i].points) data += plot::number(x) + " " + plot::number(y) + "\n";
      data += "EOD\n";
      script += (i ? ", " : "") + std::string("$curve") + std::to_string(i) +
                " using 1:2 with linespoints lw 2 title '" + curves[i].label + "'";
    }
    page << "<h2>" << html(axes.second) << " by " << html(axes.first) << "</h2>\n"
         << svgFigure(plots, data + script + "\n");
  }
  for (const Attachments::Folder& f : a.folders) {
    page << "<h2>" << html(f.title) << " (" << html(f.dir) << ")</h2>\n";
    for (const std::string& svg : f.svgs) page << svg << "\n";
    if (!f.markdown.empty()) page << "<pre>" << html(f.markdown) << "</pre>\n";
  }
  page << "</body></html>\n";
}

}  // namespace

ReportDistances writeReport(const ReportRequest& r) {
  if (r.outDir.empty()) throw InputError("no output folder given", {"--out"});
  makeDirectories(r.outDir);
  DirectoryLock lock(r.outDir);
  const Comparison c = compare(r);
  Json j = comparisonJson(c);
  std::ostringstream md;
  comparisonMarkdown(c, md);
  const Attachments attachments = readAttachments(r, j, md);
  const GccReference g = gccReference(c, r);
  j["gcc_reference"] = {{"expected_lag", g.expectedLag}, {"samples", g.json}};
  md << "\n## GCC-PHAT reference\n\nThe direct sound's lag (left / right, the largest of the first "
     << GccReference::kDirectSearch
     << " lags): against each set's own signal, and against the synthetic recordings' direct sound (expected "
     << g.expectedLag << ").\n\n"
     << g.json.dump() << "\n";

  // report.html with the plots (rendered in a private folder, inlined, the folder removed).
  const std::string plots = r.outDir + "/.plots";
  makeDirectories(plots);
  std::ostringstream page;
  comparisonHtml(c, plots, j, page);
  detailsHtml(c, g, attachments, plots, page);
  fs::remove_all(plots);

  writeFileAtomic(r.outDir + "/report.json", j.dump(2) + "\n");
  writeFileAtomic(r.outDir + "/report.md", md.str());
  writeFileAtomic(r.outDir + "/report.html", page.str());
  return c.d;
}

}  // namespace bv::simreal

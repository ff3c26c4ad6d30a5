// Output helpers: tables (markdown, CSV, JSON), cells and their spreads, pictures.
#include "experiment_detail.h"

namespace bv::experiments::detail {

// ---------------------------------------------------------------------------------------------
// Output helpers.

std::string csvHeader() {
  std::string h = "group,row,x,seed,status";
  for (const auto& name : metricNames()) h += "," + name;
  for (const auto& name : metricNames()) h += "," + name + "_m";
  return h + "\n";
}

bool anyFinite(const std::vector<std::vector<double>>& rows) {
  for (const auto& r : rows)
    for (std::size_t c = 1; c < r.size(); ++c)
      if (std::isfinite(r[c])) return true;
  return false;
}

// Writes a picture as PNG and SVG (the SVG is what the report embeds); with no data yet, a
// "pending" placeholder.
void writePicture(const std::string& dir, const std::string& stem, std::string script, int w, int h, bool hasData) {
  if (!hasData) script = std::string("unset logscale\n") + kPendingPanel;
  plot::Figure f(w, h);
  f << script;
  f.writePng(dir + "/" + stem + ".png");
  plot::Figure g(w, h);
  g << script;
  writeFileAtomic(dir + "/" + stem + ".svg", g.svg(dir));
}

std::string cellText(const Metrics& m, const std::string& name, bool metres, int digits) {
  return m.done ? fmt((metres ? m.metres : m.norm).at(name), digits) : "pending";
}

Spread spreadOf(const std::vector<double>& v) {
  Spread s;
  s.n = static_cast<int>(v.size());
  if (v.empty()) return s;
  s.mean = std::accumulate(v.begin(), v.end(), 0.0) / v.size();
  s.lo = *std::min_element(v.begin(), v.end());
  s.hi = *std::max_element(v.begin(), v.end());
  double ss = 0;
  for (double x : v) ss += (x - s.mean) * (x - s.mean);
  s.sd = v.size() > 1 ? std::sqrt(ss / (v.size() - 1)) : 0.0;
  return s;
}

// An L1 against a baseline's, in per cent ("-12.3 %": lower, better).
std::string relativeL1(double v, const Metrics& base) {
  if (!base.done) return "pending";
  const double b = base.metres.at("l1");
  return (v <= b ? "-" : "+") + fmt(100 * std::abs(v - b) / b, 1) + " %";
}

std::string spreadText(const Spread& s, int digits) {
  if (s.n == 0) return "pending";
  std::string t = fmt(s.mean, digits);
  if (s.n > 1) t += " ± " + fmt(s.sd, digits) + " (" + fmt(s.lo, digits) + "-" + fmt(s.hi, digits) + ")";
  return t;
}

void writeOutputs(const std::string& dir, const ExperimentRequest& request, Output& out, const std::string& planMd) {
  makeDirectories(dir);
  out.json["experiment"] = experimentName(request.kind);
  out.json["scale"] = scaleName(request.scale);
  out.json["cells"] = out.cells;
  out.json["pending"] = out.pending;
  out.json["pictures"] = out.pictures;
  writeFileAtomic(dir + "/table.md", out.md.str());
  writeFileAtomic(dir + "/table.csv", csvHeader() + out.csv.str());
  writeFileAtomic(dir + "/table.json", out.json.dump(2) + "\n");
  writeFileAtomic(dir + "/plan.md", planMd);
  std::vector<std::string> svgs;
  for (const std::string& stem : out.pictures) svgs.push_back(stem + ".svg");
  io::writeAttachment(dir, {std::string("Experiment: ") + experimentName(request.kind), {"table.md"}, svgs, {}});
}

// A table's first line: whether the best network (mean L1 over its seeds) beats the ridge probe
// and the mean image, by how much, and whether the gap to the probe exceeds 2 sd of the seeds.
std::string headline(Output& out, const std::string& id, const std::string& label, const Spread& b,
                     const Metrics& probe, const Metrics& meanImage, const std::string& testSet) {
  std::ostringstream head;
  if (b.n == 0 || !probe.done || !meanImage.done) {
    out.json["headline"] = nullptr;
    return "**Best network: pending.**";
  }
  const double p = probe.metres.at("l1"), m = meanImage.metres.at("l1");
  const double gainP = (p - b.mean) / p, gainM = (m - b.mean) / m;
  head << "**Best network: " << label << ", " << spreadText(b) << " m " << testSet << " L1 over " << b.n << " seed(s): "
       << (gainP > 0 ? "beats the ridge probe (" + fmt(p) + " m) by " + fmt(100 * gainP, 1) + " %"
                     : "does not beat the ridge probe (" + fmt(p) + " m; " + fmt(-100 * gainP, 1) + " % worse)")
       << " and "
       << (gainM > 0 ? "the mean image (" + fmt(m) + " m) by " + fmt(100 * gainM, 1) + " %"
                     : "not the mean image (" + fmt(m) + " m)");
  if (b.n > 1)
    head << "; the gap to the probe is " << fmt(std::abs(p - b.mean) / std::max(b.sd, 1e-12), 1) << " sd of the seeds ("
         << (std::abs(p - b.mean) > 2 * b.sd ? "more" : "less") << " than 2 sd)";
  else
    head << "; one seed so far: no spread";
  head << ".**";
  out.json["headline"] = {
      {"best_row", id},  {"l1_m", b.mean},       {"sd_m", b.sd},           {"seeds", b.n},
      {"probe_l1_m", p}, {"mean_image_l1_m", m}, {"gain_vs_probe", gainP}, {"gain_vs_mean_image", gainM}};
  return head.str();
}

std::string baselineLines(const Metrics& probe, const Metrics& meanIn) {
  std::string lines;
  if (probe.done)
    lines += ", " + plot::number(probe.metres.at("l1")) +
             " with lines dt 2 lw 2 lc rgb '#2a9d3a' title 'ridge probe (in-domain)'";
  if (meanIn.done)
    lines += ", " + plot::number(meanIn.metres.at("l1")) +
             " with lines dt 3 lw 2 lc rgb '#555555' title 'mean image (in-domain)'";
  return lines;
}

}  // namespace bv::experiments::detail

// The learning curve: test L1 against the training samples.
#include "experiment_detail.h"

namespace bv::experiments::detail {

// Each input at every size, 3 x the step budget, validated at the scale's interval.
void planLearningCurve(Plan& plan, const Scale& sc) {
  for (const std::string& input : curveInputs())
    for (std::size_t n : sc.sizes) {
      RunSpec r = lcRun(sc, plan.curve, input, n, 0, "rrdb", false, kCurveFactor);
      if (sc.curveValEvery > 0) r.config["val_every_steps"] = sc.curveValEvery;
      plan.add(std::move(r), {&plan.curve, &plan.ood});
    }
}

namespace {

double l1Of(const Metrics& m) {
  return m.done ? m.metres.at("l1") : std::nan("");
}

// What the table says it holds, and its header.
void curveIntro(const Scale& sc, const DataSpec& curve, const DataSpec& ood, const std::vector<std::string>& inputs,
                std::ostringstream& tbl) {
  tbl << "Depth L1 and RMSE in metres on the held-out test scenes of " << curve.description
      << " (whole scenes never seen in training, stratified by preset). Networks: RRDB generator, no GAN, "
      << (sc.steps > 0 ? std::to_string(kCurveFactor * sc.steps) + " steps" : std::string("the epoch schedule"))
      << " per run at every size, best checkpoint on the val split"
      << (sc.curveValEvery > 0 ? " (validated every " + std::to_string(sc.curveValEvery) + " steps)" : std::string())
      << "; the `echoes` recipe, training keys `" << sc.train.dump()
      << "`. Baselines, fitted on the same training subset: the mean depth image, the per-row mean, and a ridge probe "
         "on"
         " the log echo envelope (its strength chosen on the val split). Out-of-domain: "
      << ood.description << ".\n\n";
  tbl << "| samples |";
  for (const std::string& input : inputs) tbl << " " << inputLabel(input) << " L1 (m) |";
  tbl << " mean image L1 | per-row L1 | ridge probe L1 |";
  for (const std::string& input : inputs) tbl << " " << inputLabel(input) << " RMSE | " << inputLabel(input) << " d1 |";
  for (const std::string& input : inputs) tbl << " " << inputLabel(input) << " OOD L1 |";
  tbl << " mean image OOD L1 | probe OOD L1 |\n|---|";
  for (std::size_t k = 0; k < 4 * inputs.size() + 5; ++k) tbl << "---|";
  tbl << "\n";
}

// What the rows add up to: the best network at the largest size, the picture's rows, and per
// input the first size that beats every baseline (and whether some size is still pending).
struct CurveState {
  struct Best {
    std::string input;
    double l1 = 0;
    Metrics probe, mean;
  };
  std::optional<Best> best;
  std::vector<std::vector<double>> rows;
  std::map<std::string, std::string> firstBeat;
  std::map<std::string, bool> pendingFor;
};

// The row of training size n: the networks, the baselines and the out-of-domain columns.
void curveRow(Engine& engine, Output& out, const Scale& sc, const DataSpec& curve, const DataSpec& ood,
              const EvalOf& evalOf, bool computeMissing, std::size_t n, const std::vector<std::string>& inputs,
              std::ostringstream& tbl, CurveState& st) {
  const Metrics none;
  const ProbeSpec ps = lcProbe(curve, n, 0);
  const bool ready = computeMissing && engine.dataReady(curve) && engine.dataReady(ood);
  Metrics probeOod;
  const Metrics probe = engine.probe(ps, curve, ready, &ood, &probeOod);
  std::vector<const Metrics*> in, outOf;
  const Metrics *mean = &none, *perRow = &none, *meanOod = &none;
  for (const std::string& input : inputs) {
    const auto& e = evalOf(lcRunId(curve, input, n, 0, kCurveFactor), curve.key);
    const auto& o = evalOf(lcRunId(curve, input, n, 0, kCurveFactor), ood.key);
    in.push_back(e ? &e->model : &none);
    outOf.push_back(o ? &o->model : &none);
    if (e && !mean->done) mean = &e->meanImage, perRow = &e->perRow;
    if (o && !meanOod->done) meanOod = &o->meanImage;
  }
  const std::size_t size = engine.trainSize(curve);
  const std::size_t actual = size ? std::min(n, size) : n;
  tbl << "| " << actual << " |";
  for (const Metrics* m : in) tbl << " " << cellText(*m, "l1", true) << " |";
  tbl << " " << cellText(*mean, "l1", true) << " | " << cellText(*perRow, "l1", true) << " | "
      << cellText(probe, "l1", true) << " |";
  for (const Metrics* m : in) tbl << " " << cellText(*m, "rmse", true) << " | " << cellText(*m, "d1", false) << " |";
  for (const Metrics* m : outOf) tbl << " " << cellText(*m, "l1", true) << " |";
  tbl << " " << cellText(*meanOod, "l1", true) << " | " << cellText(probeOod, "l1", true) << " |\n";
  const double x = static_cast<double>(actual);
  std::vector<double> row{x};
  for (std::size_t k = 0; k < inputs.size(); ++k) {
    out.cell({{"group", curve.key}, {"row", inputs[k]}, {"x", x}, {"seed", 0}}, *in[k]);
    out.cell({{"group", curve.key + "_ood"}, {"row", inputs[k]}, {"x", x}, {"seed", 0}}, *outOf[k]);
    row.push_back(l1Of(*in[k]));
    if (n == sc.sizes.back() && in[k]->done && (!st.best || l1Of(*in[k]) < st.best->l1))
      st.best = CurveState::Best{inputs[k], l1Of(*in[k]), probe, *mean};
    const bool complete = in[k]->done && mean->done && perRow->done && probe.done;
    if (!complete) st.pendingFor[inputs[k]] = true;
    if (complete && st.firstBeat[inputs[k]].empty() &&
        l1Of(*in[k]) < std::min({l1Of(*mean), l1Of(*perRow), l1Of(probe)}))
      st.firstBeat[inputs[k]] = std::to_string(actual);
  }
  out.cell({{"group", curve.key}, {"row", "mean_image"}, {"x", x}, {"seed", 0}}, *mean);
  out.cell({{"group", curve.key}, {"row", "per_row"}, {"x", x}, {"seed", 0}}, *perRow);
  out.cell({{"group", curve.key}, {"row", "ridge_probe"}, {"x", x}, {"seed", 0}}, probe);
  out.cell({{"group", curve.key + "_ood"}, {"row", "mean_image"}, {"x", x}, {"seed", 0}}, *meanOod);
  out.cell({{"group", curve.key + "_ood"}, {"row", "ridge_probe"}, {"x", x}, {"seed", 0}}, probeOod);
  for (double v : {l1Of(*mean), l1Of(*perRow), l1Of(probe)}) row.push_back(v);
  st.rows.push_back(row);
}

// The picture's plot command: each input's curve and the three baselines (a pending panel
// before any number).
std::string curvePlotCommand(const std::vector<std::vector<double>>& rows, const std::vector<std::string>& inputs) {
  if (!anyFinite(rows)) return kPendingPanel;
  static const char* const colours[] = {"#c03020", "#1f5fa8", "#8a4fb0", "#d08a10"};
  static const int points[] = {5, 7, 11, 13};
  std::string plotCmd = "plot ";
  for (std::size_t k = 0; k < inputs.size(); ++k)
    plotCmd += "$lc using 1:" + std::to_string(k + 2) + " with linespoints lw 2 pt " + std::to_string(points[k % 4]) +
               " lc rgb '" + colours[k % 4] + "' title " + plot::quoted(inputLabel(inputs[k])) + ", ";
  const std::size_t b = inputs.size() + 2;
  plotCmd += "$lc using 1:" + std::to_string(b) +
             " with lines dt 2 lw 2 lc rgb '#555555' title 'mean image', $lc using 1:" + std::to_string(b + 1) +
             " with lines dt 3 lw 2 lc rgb '#888888' title 'per-row mean', $lc using 1:" + std::to_string(b + 2) +
             " with linespoints dt 4 lw 2 pt 9 lc rgb '#2a9d3a' title 'ridge probe'\n";
  return plotCmd;
}

}  // namespace

void learningCurveTable(
    Engine& engine, Output& out, const Scale& sc, const DataSpec& curve, const DataSpec& ood,
    const std::function<const std::optional<Evaluation>&(const std::string&, const std::string&)>& evalOf,
    bool computeMissing, const std::string& figDir) {
  const std::size_t largest = sc.sizes.back();
  const std::vector<std::string>& inputs = curveInputs();
  std::ostringstream tbl;
  curveIntro(sc, curve, ood, inputs, tbl);
  out.json["first_beats_baselines"] = Json::object();
  CurveState st;
  for (std::size_t n : sc.sizes) curveRow(engine, out, sc, curve, ood, evalOf, computeMissing, n, inputs, tbl, st);
  tbl << "\n";
  for (const std::string& input : inputs) {
    const std::string text = !st.firstBeat[input].empty() ? st.firstBeat[input] + " samples"
                             : st.pendingFor[input]       ? "not at the sizes done so far (others pending)"
                                                          : "no tested size (up to " + sizeLabel(largest) + ")";
    tbl << "- " << inputLabel(input) << " first beats every baseline (L1 in metres) at: **" << text << "**\n";
    out.json["first_beats_baselines"][input] =
        st.firstBeat[input].empty() ? Json(nullptr) : Json(std::stoul(st.firstBeat[input]));
  }
  tbl << "\n";
  const std::string plotCmd = curvePlotCommand(st.rows, inputs);
  Spread spread;
  if (st.best) spread.n = 1, spread.mean = spread.lo = spread.hi = st.best->l1;
  out.md << headline(
                out, st.best ? st.best->input : "",
                st.best ? "RRDB + " + std::string(inputLabel(st.best->input)) + " on " + sizeLabel(largest) + " samples"
                        : "",
                spread, st.best ? st.best->probe : Metrics{}, st.best ? st.best->mean : Metrics{})
         << "\n\n"
         << tbl.str();
  std::string ticks;
  for (std::size_t n : sc.sizes)
    ticks += (ticks.empty() ? "" : ", ") + plot::quoted(sizeLabel(n)) + " " + std::to_string(n);
  writePicture(figDir, "learning_curve",
               plot::dataBlock("lc", st.rows) +
                   "set logscale x 2\nset grid\nset xlabel 'training samples'\n"
                   "set xtics (" +
                   ticks +
                   ")\nset offsets graph 0.05, graph 0.05, 0, 0\n"
                   "set ylabel 'test depth L1 (m)'\nset key below\nset title " +
                   plot::quoted(curve.key) + " noenhanced\n" + plotCmd,
               800, 560);
  out.pictures.push_back("learning_curve");
  out.md << "![learning curve](learning_curve.png)\n";
}

}  // namespace bv::experiments::detail

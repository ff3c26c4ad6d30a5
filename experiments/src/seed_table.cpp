// The seed table: the inputs ranked over seeds, and the seed paper's Table 1 rows.
#include "experiment_detail.h"

namespace bv::experiments::detail {

// The three inputs on the RRDB generator with every seed, seed by seed (a plan cut short has a
// full ranking first); then the same with 3 x the steps, every seed of the best input first; then
// the rest of the seed paper's Table 1 (the BatVision network, the GAN) at the first seed.
void planSeedTable(Plan& plan, const Scale& sc) {
  const DataSpec& calibrated = plan.calibrated;
  const std::size_t largest = sc.sourceSamples;
  for (std::uint64_t seed : sc.seeds)
    for (const std::string& input : seedTableInputs())
      plan.add(lcRun(sc, calibrated, input, largest, seed), {&calibrated, &plan.ood});
  for (const std::string& input : seedTableLongInputs())
    for (std::uint64_t seed : sc.seeds)
      plan.add(lcRun(sc, calibrated, input, largest, seed, "rrdb", false, kSeedTableLongFactor),
               {&calibrated, &plan.ood});
  for (const auto& [arch, input] : tableOneRows())
    for (bool gan : {false, true}) {
      if (arch == "rrdb" && !gan) continue;  // above
      plan.add(lcRun(sc, calibrated, input, largest, sc.seeds.front(), arch, gan), {&calibrated});
    }
}

// The seed table: the three inputs ranked with every seed (in- and out-of-domain, against the
// probe and the mean image), then the seed paper's Table 1 rows at the first seed.
namespace {

// One row of the table: an input at one step budget, over the seeds done.
struct InputStats {
  std::string input;
  int factor = 1;  // the step budget's multiple
  std::map<std::uint64_t, double> l1BySeed;
  std::vector<double> l1, d1, rmse, oodL1, oodD1;
  std::string row() const { return factor > 1 ? input + "_x" + std::to_string(factor) : input; }
  std::string label() const {
    return inputLabel(input) + (factor > 1 ? ", " + std::to_string(factor) + " x the steps" : std::string());
  }
};

// The baselines: the ridge probe on the echo envelope and on GCC-PHAT's lag energy (what a linear
// map still reads after the phase transform), in- and out-of-domain; the mean images come with
// the evaluations.
struct Baselines {
  Metrics probe, probeOod, gccProbe, gccProbeOod, meanIn, meanOod;
};

Baselines probes(Engine& engine, Output& out, const Scale& sc, const DataSpec& calibrated, const DataSpec& ood,
                 bool computeMissing) {
  Baselines b;
  const bool ready = computeMissing && engine.dataReady(calibrated) && engine.dataReady(ood);
  const ProbeSpec ps = lcProbe(calibrated, sc.sourceSamples, 0);
  const bool haveProbeFile = fileExists(engine.root() + "/probes/" + ps.id + "/probe.json");
  b.probe = (ready || haveProbeFile) ? engine.probe(ps, calibrated, ready, &ood, &b.probeOod) : Metrics{};
  ProbeSpec gps = ps;
  gps.id += "_gcc";
  gps.input = dataset::AudioEncoding::GccPhat;
  b.gccProbe = (ready || fileExists(engine.root() + "/probes/" + gps.id + "/probe.json"))
                   ? engine.probe(gps, calibrated, ready, &ood, &b.gccProbeOod)
                   : Metrics{};
  out.cell({{"group", "in_domain"}, {"row", "ridge_probe_gcc"}, {"x", 0}, {"seed", 0}}, b.gccProbe);
  out.cell({{"group", "out_of_domain"}, {"row", "ridge_probe_gcc"}, {"x", 0}, {"seed", 0}}, b.gccProbeOod);
  return b;
}

// Every input at both step budgets over the seeds, their cells; the mean images of the first
// evaluations into b.
std::vector<InputStats> inputStats(Output& out, const Scale& sc, const DataSpec& calibrated, const DataSpec& ood,
                                   const EvalOf& evalOf, Baselines& b) {
  const Metrics none;
  std::vector<InputStats> stats;
  std::optional<Evaluation> anyIn, anyOod;
  std::vector<std::pair<std::string, int>> rows;
  for (const std::string& input : seedTableInputs()) rows.emplace_back(input, 1);
  for (const std::string& input : seedTableLongInputs()) rows.emplace_back(input, kSeedTableLongFactor);
  for (const auto& [input, factor] : rows) {
    InputStats st;
    st.input = input;
    st.factor = factor;
    for (std::uint64_t seed : sc.seeds) {
      const std::string id = lcRunId(calibrated, input, sc.sourceSamples, seed, factor);
      const auto& ei = evalOf(id, calibrated.key);
      const auto& eo = evalOf(id, ood.key);
      out.cell({{"group", "in_domain"}, {"row", st.row()}, {"x", 0}, {"seed", seed}}, ei ? ei->model : none);
      out.cell({{"group", "out_of_domain"}, {"row", st.row()}, {"x", 0}, {"seed", seed}}, eo ? eo->model : none);
      if (ei && !anyIn) anyIn = ei;
      if (eo && !anyOod) anyOod = eo;
      if (!ei || !eo) continue;
      st.l1BySeed[seed] = ei->model.metres.at("l1");
      st.l1.push_back(ei->model.metres.at("l1"));
      st.d1.push_back(ei->model.norm.at("d1"));
      st.rmse.push_back(ei->model.metres.at("rmse"));
      st.oodL1.push_back(eo->model.metres.at("l1"));
      st.oodD1.push_back(eo->model.norm.at("d1"));
    }
    stats.push_back(std::move(st));
  }
  b.meanIn = anyIn ? anyIn->meanImage : none;
  b.meanOod = anyOod ? anyOod->meanImage : none;
  out.cell({{"group", "out_of_domain"}, {"row", "mean_image"}, {"x", 0}, {"seed", 0}}, b.meanOod);
  out.cell({{"group", "out_of_domain"}, {"row", "ridge_probe"}, {"x", 0}, {"seed", 0}}, b.probeOod);
  return stats;
}

// Ranked by the mean over the seeds done (an input with fewer seeds is ranked, and says so),
// among the rows of one step budget.
std::vector<const InputStats*> rankedAt(const std::vector<InputStats>& stats, int factor) {
  std::vector<const InputStats*> r;
  for (const InputStats& st : stats)
    if (!st.l1.empty() && st.factor == factor) r.push_back(&st);
  std::sort(r.begin(), r.end(),
            [](const InputStats* a, const InputStats* b) { return spreadOf(a->l1).mean < spreadOf(b->l1).mean; });
  return r;
}

// The inputs' table, its baseline rows, and the picture's bars (index, in-domain mean, sd,
// out-of-domain mean, sd) and labels.
void inputsTable(Output& out, const Scale& sc, const DataSpec& calibrated, const DataSpec& ood,
                 const std::vector<InputStats>& stats, const Baselines& b, std::vector<std::vector<double>>& bars,
                 std::vector<std::string>& labels) {
  out.md << "## The three inputs, " << sc.seeds.size()
         << " seeds\n\nRRDB generator without the GAN, the `echoes` recipe, " << sizeLabel(sc.sourceSamples)
         << " training samples of " << calibrated.description << ", "
         << (sc.steps > 0
                 ? std::to_string(sc.steps) + " steps a run (and " + std::to_string(kSeedTableLongFactor * sc.steps) +
                       " in the rows with " + std::to_string(kSeedTableLongFactor) +
                       " x the steps; the learning rate's"
                       " cosine spans each run's budget)"
                 : "the epoch schedule a run")
         << ", the best checkpoint by"
         << " val L1 (never chosen on test); training keys `" << sc.train.dump()
         << "`. In-domain: the dataset's held-out"
         << " test scenes (stratified: every preset trained on). Out-of-domain: " << ood.description
         << ". L1 and RMSE in metres; d1 = share of pixels within 1.25x; mean ± sd (min-max) over seeds.\n\n"
         << "| input | seeds | in-domain L1 (m) | vs probe | vs mean image | d1 | RMSE (m) | out-of-domain L1 (m) | "
            "OOD d1 |\n"
            "|---|---|---|---|---|---|---|---|---|\n";
  for (const InputStats& st : stats) {
    const Spread l1 = spreadOf(st.l1), o = spreadOf(st.oodL1);
    out.md << "| " << st.label() << " | " << st.l1.size() << " | " << spreadText(l1) << " | "
           << (l1.n ? relativeL1(l1.mean, b.probe) : "pending") << " | "
           << (l1.n ? relativeL1(l1.mean, b.meanIn) : "pending") << " | " << spreadText(spreadOf(st.d1)) << " | "
           << spreadText(spreadOf(st.rmse)) << " | " << spreadText(o) << " | " << spreadText(spreadOf(st.oodD1))
           << " |\n";
    labels.push_back(st.factor > 1 ? std::string(inputLabel(st.input)) + ", " + std::to_string(st.factor) + "x"
                                   : inputLabel(st.input));
    bars.push_back(
        {static_cast<double>(bars.size()), l1.n ? l1.mean : std::nan(""), l1.sd, o.n ? o.mean : std::nan(""), o.sd});
  }
  for (const auto& [label, in, oo] : std::vector<std::tuple<std::string, const Metrics*, const Metrics*>>{
           {"baseline: mean depth image of the training split", &b.meanIn, &b.meanOod},
           {"baseline: ridge probe on the log echo envelope", &b.probe, &b.probeOod},
           {"baseline: ridge probe on GCC-PHAT's lag energy", &b.gccProbe, &b.gccProbeOod}})
    out.md << "| " << label << " | - | " << cellText(*in, "l1", true) << " | | | " << cellText(*in, "d1", false)
           << " | " << cellText(*in, "rmse", true) << " | " << cellText(*oo, "l1", true) << " | "
           << cellText(*oo, "d1", false) << " |\n";
  if (b.probe.done && b.gccProbe.done && b.meanIn.done)
    out.md << "\nWhat a linear map reads from each representation (in-domain L1): the echo envelope "
           << fmt(b.probe.metres.at("l1")) << " m, GCC-PHAT's lag energy " << fmt(b.gccProbe.metres.at("l1"))
           << " m, the mean image " << fmt(b.meanIn.metres.at("l1")) << " m (the same " << sizeLabel(sc.sourceSamples)
           << " samples, bins and ridge grid; features probe.h).\n";
}

// The ranking at one step budget, each neighbour pair compared seed by seed.
void rankingText(Output& out, const std::vector<const InputStats*>& r, const std::string& budget) {
  out.md << "\nRanking by mean in-domain L1, " << budget << ": ";
  if (r.empty()) out.md << "pending";
  for (std::size_t i = 0; i < r.size(); ++i)
    out.md << (i ? " < " : "") << inputLabel(r[i]->input) << " (" << fmt(spreadOf(r[i]->l1).mean) << " m)";
  out.md << ".\n";
  for (std::size_t i = 0; i + 1 < r.size(); ++i) {
    std::vector<double> diff;
    for (const auto& [seed, l] : r[i]->l1BySeed)
      if (r[i + 1]->l1BySeed.count(seed)) diff.push_back(r[i + 1]->l1BySeed.at(seed) - l);
    const Spread d = spreadOf(diff);
    out.md << "- " << inputLabel(r[i]->input) << " against " << inputLabel(r[i + 1]->input) << ": ";
    if (d.n == 0) {
      out.md << "no seed done by both\n";
      continue;
    }
    out.md << fmt(d.mean) << " m better in L1 paired by seed";
    if (d.n > 1)
      out.md << " (per seed " << fmt(d.lo) << " to " << fmt(d.hi) << " m; "
             << (d.lo > 0 ? "better for every seed" : "the order changes between seeds") << ")";
    else
      out.md << " (one seed)";
    out.md << "\n";
  }
}

void inputsPicture(Output& out, const Baselines& b, const std::vector<std::vector<double>>& bars,
                   const std::vector<std::string>& labels, const std::string& figDir) {
  std::string xt;
  for (std::size_t i = 0; i < labels.size(); ++i)
    xt += (i ? ", " : "") + plot::quoted(labels[i]) + " " + std::to_string(i);
  const std::string lines = baselineLines(b.probe, b.meanIn);
  writePicture(figDir, "seed_inputs",
               plot::dataBlock("b", bars) +
                   "set style fill solid 0.8 border -1\nset boxwidth 0.35\nset grid ytics\n"
                   "set ylabel 'test depth L1 (m), mean and sd over seeds'\nset xtics (" +
                   xt + ")\nset xrange [-0.6:" + std::to_string(labels.size() - 0.4) +
                   "]\nset yrange [0:*]\nset key outside top center horizontal\n"
                   "plot $b using ($1-0.18):2 with boxes lc rgb '#1f5fa8' title 'in-domain (held-out scenes)', "
                   "$b using ($1-0.18):2:3 with yerrorbars lc rgb '#000000' pt 0 notitle, "
                   "$b using ($1+0.18):4 with boxes lc rgb '#c03020' title 'out-of-domain (open-plan)', "
                   "$b using ($1+0.18):4:5 with yerrorbars lc rgb '#000000' pt 0 notitle" +
                   lines + "\n",
               900, 560, anyFinite(bars));
  out.pictures.push_back("seed_inputs");
  out.md << "![the three inputs](seed_inputs.png)\n\n";
}

}  // namespace

void seedTable(Engine& engine, Output& out, const Scale& sc, const DataSpec& calibrated, const DataSpec& ood,
               const std::function<const std::optional<Evaluation>&(const std::string&, const std::string&)>& evalOf,
               bool computeMissing, const std::string& figDir) {
  Baselines b = probes(engine, out, sc, calibrated, ood, computeMissing);
  const std::vector<InputStats> stats = inputStats(out, sc, calibrated, ood, evalOf, b);
  const std::vector<const InputStats*> ranked = rankedAt(stats, 1), rankedLong = rankedAt(stats, kSeedTableLongFactor);
  // The headline's best network is the best row of any budget.
  const InputStats* best = nullptr;
  for (const InputStats* st :
       {ranked.empty() ? nullptr : ranked.front(), rankedLong.empty() ? nullptr : rankedLong.front()})
    if (st && (!best || spreadOf(st->l1).mean < spreadOf(best->l1).mean)) best = st;
  out.md << headline(out, best ? best->row() : "", best ? "RRDB + " + best->label() : "",
                     best ? spreadOf(best->l1) : Spread{}, b.probe, b.meanIn)
         << "\n\n";
  std::vector<std::vector<double>> bars;
  std::vector<std::string> labels;
  inputsTable(out, sc, calibrated, ood, stats, b, bars, labels);
  rankingText(out, ranked, std::to_string(sc.steps) + " steps");
  rankingText(out, rankedLong, std::to_string(kSeedTableLongFactor * sc.steps) + " steps");
  for (const auto& [key, r] : {std::pair{"ranking", &ranked}, std::pair{"ranking_long", &rankedLong}}) {
    Json ranking = Json::array();
    for (const InputStats* st : *r) ranking.push_back(st->input);
    out.json[key] = ranking;
  }
  out.md << "\n";
  inputsPicture(out, b, bars, labels, figDir);
  tableOneSection(out, sc, calibrated, b.probe, evalOf, figDir);
}

// The seed paper's Table 1 rows at the first seed (the RRDB generator's rows are the inputs' runs).
void tableOneSection(
    Output& out, const Scale& sc, const DataSpec& calibrated, const Metrics& probe,
    const std::function<const std::optional<Evaluation>&(const std::string&, const std::string&)>& evalOf,
    const std::string& figDir) {
  const std::size_t largest = sc.sourceSamples;
  const Metrics none;
  out.md << "## The seed paper's Table 1 rows\n\nSeed " << sc.seeds.front() << ", on the held-out test scenes of "
         << calibrated.description << ", " << sizeLabel(largest) << " training samples, "
         << (sc.steps > 0 ? std::to_string(sc.steps) + " steps" : "the epoch schedule")
         << " per run. Metrics on normalised depth (depth / max depth, Table 1's scale) for the GAN rows as in"
            " Table 1; L1 of both variants as Table 2; L1 and RMSE in metres for orientation.\n\n"
         << "| model | Abs Rel | Sq Rel | RMSE | RMSE log | d<1.25 | d<1.25^2 | d<1.25^3 | L1 gen-only | L1 GAN | L1 "
            "gen-only (m) | L1 GAN (m) | RMSE GAN (m) |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  std::vector<std::vector<double>> bars;
  std::vector<std::string> labels;
  std::optional<Evaluation> baseline;
  for (const auto& [arch, input] : tableOneRows()) {
    const RunSpec gen = lcRun(sc, calibrated, input, largest, sc.seeds.front(), arch, false);
    const RunSpec gan = lcRun(sc, calibrated, input, largest, sc.seeds.front(), arch, true);
    const auto& eg = evalOf(gen.id, calibrated.key);
    const auto& ea = evalOf(gan.id, calibrated.key);
    if (!baseline && eg) baseline = eg;
    const Metrics& mg = eg ? eg->model : none;
    const Metrics& ma = ea ? ea->model : none;
    const std::string label = std::string(arch == "direct" ? "BatVision" : "Ours (RRDB)") + " + " + inputLabel(input);
    out.md << "| " << label;
    for (const auto& metric : {"abs_rel", "sq_rel", "rmse", "rmse_log", "d1", "d2", "d3"})
      out.md << " | " << cellText(ma, metric, false);
    out.md << " | " << cellText(mg, "l1", false, 4) << " | " << cellText(ma, "l1", false, 4) << " | "
           << cellText(mg, "l1", true) << " | " << cellText(ma, "l1", true) << " | " << cellText(ma, "rmse", true)
           << " |\n";
    out.cell({{"group", "seed_table"}, {"row", arch + "_" + input + "_gen"}, {"x", 0}, {"seed", 0}}, mg);
    out.cell({{"group", "seed_table"}, {"row", arch + "_" + input + "_gan"}, {"x", 0}, {"seed", 0}}, ma);
    labels.push_back(label);
    bars.push_back({static_cast<double>(bars.size()), mg.done ? mg.metres.at("l1") : std::nan(""),
                    ma.done ? ma.metres.at("l1") : std::nan("")});
  }
  for (const auto& [label, row, m] : std::vector<std::tuple<std::string, std::string, Metrics>>{
           {"baseline: mean depth image", "mean_image", baseline ? baseline->meanImage : none},
           {"baseline: per-row mean", "per_row", baseline ? baseline->perRow : none},
           {"baseline: ridge probe on the log echo envelope", "ridge_probe", probe}}) {
    out.md << "| " << label;
    for (const auto& metric : {"abs_rel", "sq_rel", "rmse", "rmse_log", "d1", "d2", "d3"})
      out.md << " | " << cellText(m, metric, false);
    out.md << " | " << cellText(m, "l1", false, 4) << " | " << cellText(m, "l1", false, 4) << " | "
           << cellText(m, "l1", true) << " | " << cellText(m, "l1", true) << " | " << cellText(m, "rmse", true)
           << " |\n";
    out.cell({{"group", "seed_table"}, {"row", row}, {"x", 0}, {"seed", 0}}, m);
  }
  // Which row is best, and does any beat every baseline?
  std::string best;
  double bestL1 = 1e300;
  for (std::size_t i = 0; i < labels.size(); ++i)
    for (int v : {1, 2})
      if (std::isfinite(bars[i][v]) && bars[i][v] < bestL1)
        bestL1 = bars[i][v], best = labels[i] + (v == 1 ? " (gen-only)" : " (GAN)");
  const double baseL1 =
      baseline && probe.done
          ? std::min({baseline->meanImage.metres.at("l1"), baseline->perRow.metres.at("l1"), probe.metres.at("l1")})
          : std::nan("");
  out.md << "\n- Best row by L1 (m): **" << (best.empty() ? "pending" : best + ", " + fmt(bestL1) + " m")
         << "**; best baseline: " << (std::isfinite(baseL1) ? fmt(baseL1) + " m" : "pending") << "\n";
  if (!best.empty() && std::isfinite(baseL1))
    out.md << "- "
           << (bestL1 < baseL1 ? "It beats every baseline by " + fmt(baseL1 - bestL1) + " m (" +
                                     fmt(100 * (baseL1 - bestL1) / baseL1, 1) + " %)."
                               : "No row beats every baseline (the best is " + fmt(bestL1 - baseL1) + " m worse).")
           << "\n";
  out.json["best_row"] = best;
  out.md << "\nThe seed paper's Table 1 (GAN models, its real data; normalised depth) and Table 2's L1, for "
            "orientation only:\n\n"
            "| model | Abs Rel | Sq Rel | RMSE | RMSE log | d<1.25 | d<1.25^2 | d<1.25^3 | L1 gen-only | L1 GAN "
            "|\n|---|---|---|---|---|---|---|---|---|---|\n"
            "| BatVision + waveforms | 1.670 | 0.488 | 0.259 | 3.118 | 0.249 | 0.359 | 0.484 | 0.0880 | 0.0930 |\n"
            "| BatVision + spectrograms | 1.544 | 0.398 | 0.241 | 3.177 | 0.256 | 0.369 | 0.521 | 0.0742 | 0.0878 |\n"
            "| BatVision + GCC | 1.782 | 0.464 | 0.252 | 3.231 | 0.236 | 0.330 | 0.454 | 0.0678 | 0.0758 |\n"
            "| Ours + waveforms | 1.839 | 0.472 | 0.245 | 3.253 | 0.252 | 0.357 | 0.471 | 0.0698 | 0.0773 |\n"
            "| Ours + GCC | 1.542 | 0.454 | 0.235 | 3.168 | 0.290 | 0.424 | 0.556 | 0.0645 | 0.0732 |\n\n";
  std::string xt;
  for (std::size_t i = 0; i < labels.size(); ++i)
    xt += (i ? ", " : "") + plot::quoted(labels[i]) + " " + std::to_string(i);
  const double baseLine = std::isfinite(baseL1) ? baseL1 : 0;
  writePicture(
      figDir, "seed_table",
      plot::dataBlock("b", bars) +
          "set style data histograms\nset style histogram clustered gap 1\n"
          "set style fill solid 0.8 border -1\nset boxwidth 0.35\nset grid ytics\nset ylabel 'test depth L1 (m)'\n"
          "set xtics (" +
          xt + ") rotate by -20\nset xrange [-0.6:" + std::to_string(labels.size() - 0.4) +
          "]\nset yrange [0:*]\n"
          "plot $b using ($1-0.18):2 with boxes lc rgb '#1f5fa8' title 'generator only', "
          "$b using ($1+0.18):3 with boxes lc rgb '#c03020' title 'with the GAN', " +
          plot::number(baseLine) + " with lines dt 2 lw 2 lc rgb '#555555' title 'best baseline'\n",
      1100, 520, anyFinite(bars));
  out.pictures.push_back("seed_table");
  out.md << "![seed table](seed_table.png)\n";
}

// The transfer study: per target fraction, target-only against pretrain + finetune (paired by seed),
// the source network zero-shot, the target's mean image and a ridge probe on the same subset.
}  // namespace bv::experiments::detail

// The transfer study: pretrain then finetune against target-only training.
#include "experiment_detail.h"

namespace bv::experiments::detail {

// The source networks first (the seed table's best runs, in a shared root), then each fraction
// with every seed, the smallest first: a plan cut short has its hardest case complete.
void planTransfer(Plan& plan, Engine& engine, const Scale& sc) {
  const DataSpec &calibrated = plan.calibrated, &target = plan.target;
  const std::size_t largest = sc.sourceSamples;
  const std::size_t targetTrain = engine.trainSize(target);
  const double sourceDepth = engine.dataReady(calibrated) ? engine.maxDepth(calibrated) : 0;
  for (std::uint64_t seed : sc.seeds)
    plan.add(lcRun(sc, calibrated, kTransferInput, largest, seed, "rrdb", false, kTransferSourceFactor),
             {&target, &plan.ood});
  for (double f : sc.fractions)
    for (std::uint64_t seed : sc.seeds) {
      const std::string pretrain = lcRunId(calibrated, kTransferInput, largest, seed, kTransferSourceFactor);
      RunSpec ft;
      ft.id = "tr_" + target.key + "_finetune_f" + percent(f) + "_s" + std::to_string(seed);
      ft.data = target.key;
      ft.from = pretrain;
      ft.config = sc.train;
      ft.config["fraction"] = f;
      ft.config["seed"] = seed;
      ft.config["max_steps"] = sc.transferSteps;
      ft.description = "finetune " + pretrain + " on " + percent(f) + " % of the target (" +
                       std::to_string(static_cast<std::size_t>(std::llround(f * targetTrain))) + " samples)";
      plan.add(std::move(ft), {&target, &plan.ood});
      RunSpec scratch;
      scratch.id = "tr_" + target.key + "_scratch_f" + percent(f) + "_s" + std::to_string(seed);
      scratch.data = target.key;
      scratch.config = modelConfig(sc, kTransferInput, "rrdb", false);
      scratch.config["fraction"] = f;
      scratch.config["seed"] = seed;
      scratch.config["max_steps"] = sc.transferSteps;
      scratch.config["max_depth_m"] = sourceDepth;  // the source's depth scale, as the finetune has
      scratch.description = "target-only from scratch on " + percent(f) + " % of the target";
      plan.add(std::move(scratch), {&target, &plan.ood});
    }
}

namespace {

// The best network at the smallest fraction, for the headline.
struct AtFraction {
  std::string method, label;
  Spread l1;
  Metrics probe, mean;
};

// One fraction's numbers over the seeds: method -> metric -> per seed, and the paired L1s.
struct FractionValues {
  std::map<std::string, std::map<std::string, std::vector<double>>> values;
  std::map<std::uint64_t, double> ftL1, scratchL1;
};

void transferIntro(Engine& engine, const Scale& sc, const DataSpec& calibrated, const DataSpec& target,
                   const DataSpec& ood, std::ostringstream& tbl) {
  tbl << "Target: " << target.description << " (" << engine.dataDir(target) << "). Source: " << calibrated.description
      << ". Metrics on the target's test split; mean ± sd (min-max) over seeds " << sc.seeds.size()
      << ". Pretrain: RRDB + " << inputLabel(kTransferInput) << " on " << sizeLabel(sc.sourceSamples)
      << " source samples, "
      << (sc.steps > 0 ? std::to_string(kTransferSourceFactor * sc.steps) + " steps"
                       : std::string("the epoch schedule"))
      << " (the seed table's best row); finetune and target-only (the same input): "
      << (sc.transferSteps > 0 ? std::to_string(sc.transferSteps) + " steps" : "the epoch schedule")
      << " each, best checkpoint on the target's val split; every run the `echoes` recipe, training keys `"
      << sc.train.dump() << "`. The ridge probe is fitted on the same target subset. Out-of-domain: each network on "
      << ood.description << " (the source's sensor).\n\n"
      << "| target fraction | target samples | method | L1 (m) | RMSE (m) | Abs Rel | d1 | out-of-domain L1 (m) | "
         "seeds |\n"
         "|---|---|---|---|---|---|---|---|---|\n";
}

// Fraction f's cells over the seeds: target-only, pretrain + finetune, source-only and the mean image.
FractionValues fractionValues(Output& out, const Scale& sc, const DataSpec& calibrated, const DataSpec& target,
                              const DataSpec& ood, const EvalOf& evalOf, double f) {
  FractionValues fv;
  for (std::uint64_t seed : sc.seeds) {
    const std::string pre = lcRunId(calibrated, kTransferInput, sc.sourceSamples, seed, kTransferSourceFactor);
    const std::string ft = "tr_" + target.key + "_finetune_f" + percent(f) + "_s" + std::to_string(seed);
    const std::string scratch = "tr_" + target.key + "_scratch_f" + percent(f) + "_s" + std::to_string(seed);
    const Metrics none;
    const auto& ez = evalOf(pre, target.key);
    const auto& ef = evalOf(ft, target.key);
    const auto& es = evalOf(scratch, target.key);
    const auto& ozs = evalOf(pre, ood.key);
    const auto& ofs = evalOf(ft, ood.key);
    const auto& oss = evalOf(scratch, ood.key);
    const Json keys{{"group", "fraction_" + percent(f)}, {"x", f}, {"seed", seed}};
    auto add = [&](const std::string& method, const Metrics& m, const Metrics* oodM) {
      Json k = keys;
      k["row"] = method;
      out.cell(k, m);
      if (m.done)
        for (const char* metric : {"l1", "rmse", "abs_rel", "d1"})
          fv.values[method][metric].push_back(std::string(metric) == "abs_rel" || std::string(metric) == "d1"
                                                  ? m.norm.at(metric)
                                                  : m.metres.at(metric));
      if (!oodM) return;
      k["group"] = "fraction_" + percent(f) + "_ood";
      out.cell(k, *oodM);
      if (oodM->done) fv.values[method]["ood_l1"].push_back(oodM->metres.at("l1"));
    };
    add("target_only", es ? es->model : none, oss ? &oss->model : &none);
    add("pretrain_finetune", ef ? ef->model : none, ofs ? &ofs->model : &none);
    add("source_only", ez ? ez->model : none, ozs ? &ozs->model : &none);
    add("target_mean_image", es ? es->meanImage : none, nullptr);
    if (ef) fv.ftL1[seed] = ef->model.metres.at("l1");
    if (es) fv.scratchL1[seed] = es->model.metres.at("l1");
  }
  return fv;
}

// Fraction f's table rows (n target samples) and its picture row; the headline's network at the
// smallest fraction.
std::vector<double> fractionRows(const Scale& sc, FractionValues& fv, double f, std::size_t n, const Metrics& probe,
                                 const Metrics& probeOod, std::ostringstream& tbl, std::optional<AtFraction>& first) {
  std::vector<double> row{f};
  for (const auto& [method, label] : std::vector<std::pair<std::string, std::string>>{
           {"target_only", "target-only (from scratch)"},
           {"pretrain_finetune", "pretrain + finetune"},
           {"source_only", "source-only (zero-shot)"},
           {"target_mean_image", "baseline: mean image of the target subset"}}) {
    auto& v = fv.values[method];
    tbl << "| " << percent(f) << " % | " << (n ? std::to_string(n) : "-") << " | " << label << " | "
        << spreadText(spreadOf(v["l1"])) << " | " << spreadText(spreadOf(v["rmse"])) << " | "
        << spreadText(spreadOf(v["abs_rel"])) << " | " << spreadText(spreadOf(v["d1"])) << " | "
        << (method == "target_mean_image" ? "-" : spreadText(spreadOf(v["ood_l1"]))) << " | " << v["l1"].size()
        << " |\n";
    const Spread s = spreadOf(v["l1"]);
    row.insert(row.end(), {s.n ? s.mean : std::nan(""), s.n ? s.lo : std::nan(""), s.n ? s.hi : std::nan("")});
    const bool network = method == "target_only" || method == "pretrain_finetune" || method == "source_only";
    if (f == sc.fractions.front() && network && s.n && (!first || s.mean < first->l1.mean)) {
      Metrics mean;
      if (!fv.values["target_mean_image"]["l1"].empty()) {
        mean.done = true;
        mean.metres["l1"] = spreadOf(fv.values["target_mean_image"]["l1"]).mean;
      }
      first = AtFraction{method,
                         method == "source_only"
                             ? label + ", no target data (against the baselines of " + percent(f) + " % of the target)"
                             : label + " at " + percent(f) + " % of the target",
                         s, probe, mean};
    }
  }
  tbl << "| " << percent(f) << " % | " << (n ? std::to_string(n) : "-")
      << " | baseline: ridge probe on the target subset | " << cellText(probe, "l1", true) << " | "
      << cellText(probe, "rmse", true) << " | " << cellText(probe, "abs_rel", false) << " | "
      << cellText(probe, "d1", false) << " | " << cellText(probeOod, "l1", true) << " | - |\n";
  return row;
}

// The gain of pretraining at fraction f, paired by seed: a line of the list and its JSON.
void gainLine(Output& out, FractionValues& fv, double f, std::ostringstream& gains) {
  std::vector<double> diff;
  for (const auto& [seed, l] : fv.ftL1)
    if (fv.scratchL1.count(seed)) diff.push_back(fv.scratchL1[seed] - l);
  const Spread g = spreadOf(diff);
  gains << "- " << percent(f) << " %: pretrain + finetune is ";
  if (g.n == 0) {
    gains << "pending\n";
  } else {
    const bool consistent = g.lo > 0 || g.hi < 0;
    const double scratchMean = spreadOf(fv.values["target_only"]["l1"]).mean;
    gains << fmt(std::abs(g.mean)) << " m (" << fmt(100 * std::abs(g.mean) / scratchMean, 1) << " %) "
          << (g.mean > 0 ? "better" : "worse") << " than target-only in L1"
          << (g.n > 1 ? " (per-seed differences " + fmt(g.lo) + " to " + fmt(g.hi) + " m; " +
                            (consistent ? "the same sign for every seed"
                                        : "inside the spread: the sign changes between seeds") +
                            ")"
                      : " (one seed: no spread)")
          << "\n";
  }
  out.json["gain_m"][percent(f)] =
      g.n ? Json{{"mean", g.mean}, {"sd", g.sd}, {"min", g.lo}, {"max", g.hi}, {"seeds", g.n}} : Json(nullptr);
}

// The pictures: L1 against the target fraction, and the validation L1 against the optimiser step
// (seed 0: how fast each starts and where it ends).
void transferPictures(Engine& engine, Output& out, const Scale& sc, const DataSpec& target,
                      const std::vector<std::vector<double>>& curve, const std::string& figDir) {
  std::string tics;
  for (double f : sc.fractions)
    tics += (tics.empty() ? "" : ", ") + plot::quoted(percent(f) + " %%") + " " +
            plot::number(f);  // tic labels are formats
  writePicture(figDir, "transfer_curve",
               plot::dataBlock("t", curve) +
                   "set logscale x\nset grid\nset xlabel 'target fraction of its training split'\nset ylabel 'test "
                   "depth L1 (m)'\n"
                   "set xtics (" +
                   tics +
                   ")\nset key top right\nset offsets graph 0.05, graph 0.05, 0, 0\n"
                   "plot $t using 1:2:3:4 with yerrorlines lw 2 pt 7 lc rgb '#c03020' title 'target-only', "
                   "$t using 1:5:6:7 with yerrorlines lw 2 pt 5 lc rgb '#1f5fa8' title 'pretrain + finetune', "
                   "$t using 1:8:9:10 with yerrorlines lw 2 pt 9 lc rgb '#2a9d3a' title 'source-only (zero-shot)', "
                   "$t using 1:11 with lines dt 2 lw 2 lc rgb '#555555' title 'mean image of the target subset'\n",
               900, 520, anyFinite(curve));
  out.pictures.push_back("transfer_curve");
  std::string loss, lossCmd;
  int k = 0;
  for (double f : sc.fractions)
    for (const std::string method : {"finetune", "scratch"}) {
      const std::string id =
          "tr_" + target.key + "_" + method + "_f" + percent(f) + "_s" + std::to_string(sc.seeds.front());
      std::vector<std::vector<double>> pts;
      const std::string path = engine.runDir(id) + "/metrics.jsonl";
      if (fileExists(path)) {
        std::istringstream in(readFile(path));
        for (std::string line; std::getline(in, line);)
          if (!line.empty()) {
            const Json j = Json::parse(line);
            if (j.contains("val_l1_m")) pts.push_back({j.at("step").get<double>(), j.at("val_l1_m").get<double>()});
          }
      }
      if (pts.empty()) continue;
      const std::string b = "loss" + std::to_string(k++);
      loss += plot::dataBlock(b, pts);
      lossCmd += std::string(lossCmd.empty() ? "plot " : ", ") + "$" + b + " using 1:2 with linespoints lw 2 " +
                 (method == std::string("finetune") ? "dt 1 lc rgb '#1f5fa8'" : "dt 2 lc rgb '#c03020'") + " title " +
                 plot::quoted((method == std::string("finetune") ? "finetune " : "target-only ") + percent(f) + " %");
    }
  if (!lossCmd.empty()) {
    writePicture(figDir, "transfer_loss",
                 loss + "set grid\nset xlabel 'optimiser step'\nset ylabel 'val depth L1 (m)'\nset key top right\n" +
                     lossCmd + "\n");
    out.pictures.push_back("transfer_loss");
  }
  out.md << "![transfer](transfer_curve.png)\n";
  if (!lossCmd.empty()) out.md << "![validation L1 by step](transfer_loss.png)\n";
}

}  // namespace

void transferTable(
    Engine& engine, Output& out, const Scale& sc, const DataSpec& calibrated, const DataSpec& target,
    const DataSpec& ood,
    const std::function<const std::optional<Evaluation>&(const std::string&, const std::string&)>& evalOf,
    bool computeMissing, const std::string& figDir) {
  std::ostringstream tbl, gains;
  transferIntro(engine, sc, calibrated, target, ood, tbl);
  const std::size_t targetTrain = engine.trainSize(target);
  std::vector<std::vector<double>> curve;
  const bool ready = computeMissing && engine.dataReady(target) && engine.dataReady(ood) && targetTrain > 0;
  std::optional<AtFraction> first;
  for (double f : sc.fractions) {
    FractionValues fv = fractionValues(out, sc, calibrated, target, ood, evalOf, f);
    const std::size_t n = targetTrain ? std::max<std::size_t>(2, std::llround(f * targetTrain)) : 0;
    // The ridge probe on the same share of the target's training split.
    Metrics probe, probeOod;
    const ProbeSpec ps = lcProbe(target, n, 0);
    if (n > 0 && (ready || fileExists(engine.root() + "/probes/" + ps.id + "/probe.json")))
      probe = engine.probe(ps, target, ready, &ood, &probeOod);
    out.cell({{"group", "fraction_" + percent(f)}, {"row", "ridge_probe"}, {"x", f}, {"seed", 0}}, probe);
    out.cell({{"group", "fraction_" + percent(f) + "_ood"}, {"row", "ridge_probe"}, {"x", f}, {"seed", 0}}, probeOod);
    curve.push_back(fractionRows(sc, fv, f, n, probe, probeOod, tbl, first));
    gainLine(out, fv, f, gains);
  }
  out.md << (first ? headline(out, first->method, first->label, first->l1, first->probe, first->mean, "target-test")
                   : headline(out, "", "", Spread{}, Metrics{}, Metrics{}))
         << "\n\n"
         << tbl.str();
  out.md << "\nGain of pretraining (target-only L1 minus pretrain + finetune L1, paired by seed; the share of "
            "target-only's L1):\n\n"
         << gains.str() << "\n";
  transferPictures(engine, out, sc, target, curve, figDir);
}

}  // namespace bv::experiments::detail

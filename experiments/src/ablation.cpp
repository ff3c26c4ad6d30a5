// The ablation: the training recipe taken apart.
#include "experiment_detail.h"

namespace bv::experiments::detail {

// The screen (one seed each), then the finalists' other seeds.
void planAblation(Plan& plan, const Scale& sc) {
  auto add = [&](const AblationRow& row, std::uint64_t seed) {
    plan.add(ablationRun(sc, plan.abData, row, seed), {&plan.abData, &plan.ood});
  };
  const std::vector<AblationRow> rows = ablationRows();
  for (const AblationRow& row : rows) {
    add(row, sc.abSeeds.front());
    for (const AblationRow& early : rows)
      if (early.finalist && early.seedsAfter == row.id)
        for (std::size_t k = 1; k < sc.abSeeds.size(); ++k) add(early, sc.abSeeds[k]);
  }
  for (const AblationRow& row : rows)
    if (row.finalist && row.seedsAfter.empty())
      for (std::size_t k = 1; k < sc.abSeeds.size(); ++k) add(row, sc.abSeeds[k]);
}

namespace {

// One row of the table over its seeds.
struct RowStats {
  AblationRow row;
  std::vector<double> l1, d1, rmse, oodL1, oodD1;
  std::vector<std::uint64_t> seeds;
};

// The baselines: the ridge probe on the whole training split, in- and out-of-domain, and the mean
// images of the first evaluations.
struct Baselines {
  Metrics probe, probeOod, meanIn, meanOod;
};

Metrics ablationProbe(Engine& engine, const DataSpec& abData, const DataSpec& ood, bool computeMissing,
                      Metrics& probeOod) {
  const bool ready = computeMissing && engine.dataReady(abData) && engine.dataReady(ood);
  const bool haveProbeFile = fileExists(engine.root() + "/probes/ab_calibrated_probe/probe.json");
  ProbeSpec ps;
  ps.id = "ab_calibrated_probe";
  ps.data = abData.key;
  ps.samples = std::numeric_limits<std::size_t>::max();  // the whole training split, as every run
  return (ready || haveProbeFile) ? engine.probe(ps, abData, ready, &ood, &probeOod) : Metrics{};
}

// Every row over its seeds (a finalist's every seed, the others' first), their cells; the mean
// images into b.
std::vector<RowStats> rowStats(Output& out, const Scale& sc, const DataSpec& abData, const DataSpec& ood,
                               const EvalOf& evalOf, Baselines& b) {
  std::optional<Evaluation> anyIn, anyOod;
  std::vector<RowStats> stats;
  for (const AblationRow& row : ablationRows()) {
    RowStats st;
    st.row = row;
    for (std::uint64_t seed : row.finalist ? sc.abSeeds : std::vector<std::uint64_t>{sc.abSeeds.front()}) {
      const RunSpec r = ablationRun(sc, abData, row, seed);
      const Metrics none;
      const auto& ei = evalOf(r.id, abData.key);
      const auto& eo = evalOf(r.id, ood.key);
      out.cell({{"group", "in_domain"}, {"row", row.id}, {"x", 0}, {"seed", seed}}, ei ? ei->model : none);
      out.cell({{"group", "out_of_domain"}, {"row", row.id}, {"x", 0}, {"seed", seed}}, eo ? eo->model : none);
      if (ei && !anyIn) anyIn = ei;
      if (eo && !anyOod) anyOod = eo;
      if (ei && eo) {
        st.seeds.push_back(seed);
        st.l1.push_back(ei->model.metres.at("l1"));
        st.d1.push_back(ei->model.norm.at("d1"));
        st.rmse.push_back(ei->model.metres.at("rmse"));
        st.oodL1.push_back(eo->model.metres.at("l1"));
        st.oodD1.push_back(eo->model.norm.at("d1"));
      }
    }
    stats.push_back(std::move(st));
  }
  const Metrics none;
  b.meanIn = anyIn ? anyIn->meanImage : none;
  b.meanOod = anyOod ? anyOod->meanImage : none;
  return stats;
}

// The table's introduction and its rows; the picture's bars (index, in-domain mean, out-of-domain
// mean) and tick labels.
void rowsTable(Engine& engine, Output& out, const Scale& sc, const DataSpec& abData, const DataSpec& ood,
               const std::vector<RowStats>& stats, const Baselines& b, std::vector<std::vector<double>>& bars,
               std::vector<std::string>& labels) {
  const Metrics &probe = b.probe, &probeOod = b.probeOod, &meanIn = b.meanIn, &meanOod = b.meanOod;
  out.md
      << "RRDB generator without the GAN, "
      << (sc.abSteps > 0 ? std::to_string(sc.abSteps) + " steps" : "the epoch schedule")
      << " a run, validated on every val scene "
      << (sc.abValEvery > 0 ? "every " + std::to_string(sc.abValEvery) + " steps" : "at epoch ends")
      << " (the best checkpoint by val L1; never chosen on test); the training keys `" <<
      [&] {
        Json shared = sc.train;
        shared.merge_patch(
            {{"val_batches", 0}, {"val_every_steps", sc.abValEvery}, {"patience", 0}, {"max_steps", sc.abSteps}});
        return shared.dump();
      }()
      << "` under each row's recipe (training.h). Dataset: " << abData.description << " (" << engine.dataDir(abData)
      << "). In-domain: its held-out test scenes (every preset trained on). Out-of-domain: " << ood.description
      << ". L1 and RMSE in metres; d1 = share of pixels within 1.25x. Rows with several seeds: mean ± sd (min-max).\n\n"
      << "| row | input | seeds | in-domain L1 (m) | vs probe | vs mean image | d1 | RMSE (m) | out-of-domain L1 (m) | "
         "OOD d1 |\n"
         "|---|---|---|---|---|---|---|---|---|---|\n";
  for (const RowStats& st : stats) {
    const Spread l1 = spreadOf(st.l1);
    out.md << "| " << st.row.label << " | " << inputLabel(st.row.input) << " | " << st.l1.size() << " | "
           << spreadText(l1) << " | " << (l1.n ? relativeL1(l1.mean, probe) : "pending") << " | "
           << (l1.n ? relativeL1(l1.mean, meanIn) : "pending") << " | " << spreadText(spreadOf(st.d1)) << " | "
           << spreadText(spreadOf(st.rmse)) << " | " << spreadText(spreadOf(st.oodL1)) << " | "
           << spreadText(spreadOf(st.oodD1)) << " |\n";
    std::string tick = st.row.id;  // gnuplot's enhanced text reads '_' as a subscript
    std::replace(tick.begin(), tick.end(), '_', '-');
    labels.push_back(tick);
    const Spread o = spreadOf(st.oodL1);
    bars.push_back({static_cast<double>(bars.size()), l1.n ? l1.mean : std::nan(""), o.n ? o.mean : std::nan("")});
  }
  for (const auto& [label, in, oo] : std::vector<std::tuple<std::string, const Metrics*, const Metrics*>>{
           {"baseline: mean depth image of the training split", &meanIn, &meanOod},
           {"baseline: ridge probe on the log echo envelope", &probe, &probeOod}})
    out.md << "| " << label << " | - | - | " << cellText(*in, "l1", true) << " | | | " << cellText(*in, "d1", false)
           << " | " << cellText(*in, "rmse", true) << " | " << cellText(*oo, "l1", true) << " | "
           << cellText(*oo, "d1", false) << " |\n";
}

// What moved the numbers: each factor's effect on the echoes recipe (taken out) and on the
// paper's (put in), and the additions to the echoes recipe, seed 0 against seed 0.
void factorTables(Output& out, const Scale& sc, const std::vector<RowStats>& stats) {
  auto seed0 = [&](const std::string& id) {
    for (const RowStats& st : stats)
      if (st.row.id == id && !st.seeds.empty() && st.seeds.front() == sc.abSeeds.front()) return st.l1.front();
    return std::nan("");
  };
  const double e0 = seed0("echoes"), p0 = seed0("paper");
  out.md << "Each factor, seed " << sc.abSeeds.front() << " (in-domain L1 in metres; positive: the factor helps):\n\n"
         << "| factor | taken out of echoes | put into paper |\n|---|---|---|\n";
  for (const auto& [factor, outId, inId] : std::vector<std::tuple<std::string, std::string, std::string>>{
           {"noise at 20-40 dB SNR instead of full-scale variance", "echoes_fullscale_noise", "paper_snr_noise"},
           {"+-1.5 % start jitter keeping the direct sound instead of +-30 %", "echoes_wide_jitter",
            "paper_small_jitter"},
           {"both augmentation fixes", "", "paper_fixed_augmentation"},
           {"linear GCC instead of circular", "echoes_circular_gcc", "paper_linear_gcc"},
           {"mu-law compression", "echoes_linear_amplitude", "paper_mu_law"},
           {"cosine learning-rate schedule", "echoes_constant_lr", ""},
           {"augmentation at all (echoes' own)", "echoes_no_augmentation", ""}}) {
    auto effect = [&](double with, double without) {
      return std::isfinite(with) && std::isfinite(without)
                 ? (without >= with ? "+" : "-") + fmt(std::abs(without - with)) + " m"
                 : std::string(outId.empty() && inId.empty() ? "-" : "pending");
    };
    out.md << "| " << factor << " | " << (outId.empty() ? "-" : effect(e0, seed0(outId))) << " | "
           << (inId.empty() ? "-" : effect(seed0(inId), p0)) << " |\n";
  }
  // The factors added to the echoes recipe rather than taken out of it.
  out.md << "\nAdded to the echoes recipe, seed " << sc.abSeeds.front()
         << " (positive: it helps):\n\n| addition | effect |\n|---|---|\n";
  for (const auto& [label, id] : std::vector<std::pair<std::string, std::string>>{
           {"GCC against the recordings' direct sound instead of the source", "echoes_direct_sound_reference"},
           {"grayscale weight 0.1 instead of 1", "echoes_gray_0.1"},
           {"depth prior (a residual over the mean image)", "echoes_depth_prior"},
           {"3 x the steps", "echoes_3x"},
           {"depth prior and 3 x the steps", "echoes_prior_3x"},
           {"waveform input instead of GCC-PHAT", "echoes_waveform"},
           {"spectrogram input instead of GCC-PHAT", "echoes_spectrogram"},
           {"log-envelope input instead of GCC-PHAT", "echoes_envelope"},
           {"spectrogram input and 3 x the steps", "echoes_spectrogram_3x"}}) {
    const double v = seed0(id);
    out.md << "| " << label << " | "
           << (std::isfinite(v) && std::isfinite(e0) ? (v <= e0 ? "+" : "-") + fmt(std::abs(e0 - v)) + " m"
                                                     : std::string("pending"))
           << " |\n";
  }
  out.md << "\n";
}

void ablationPicture(Output& out, const Baselines& b, const std::vector<std::vector<double>>& bars,
                     const std::vector<std::string>& labels, const std::string& figDir) {
  const Metrics &probe = b.probe, &meanIn = b.meanIn;
  std::string xt;
  for (std::size_t i = 0; i < labels.size(); ++i)
    xt += (i ? ", " : "") + plot::quoted(labels[i]) + " " + std::to_string(i);
  const std::string lines = baselineLines(probe, meanIn);
  writePicture(figDir, "ablation",
               plot::dataBlock("b", bars) +
                   "set style fill solid 0.8 border -1\nset boxwidth 0.35\nset grid ytics\n"
                   "set ylabel 'test depth L1 (m)'\nset xtics (" +
                   xt + ") rotate by -35 font ',9'\nset xrange [-0.6:" + std::to_string(labels.size() - 0.4) +
                   "]\nset yrange [0:*]\nset key outside top center horizontal\nset bmargin 9\n"
                   "plot $b using ($1-0.18):2 with boxes lc rgb '#1f5fa8' title 'in-domain (held-out scenes)', "
                   "$b using ($1+0.18):3 with boxes lc rgb '#c03020' title 'out-of-domain (open-plan)'" +
                   lines + "\n",
               1300, 620, anyFinite(bars));
  out.pictures.push_back("ablation");
  out.md << "![ablation](ablation.png)\n";
}

}  // namespace

void ablationTable(
    Engine& engine, Output& out, const Scale& sc, const DataSpec& abData, const DataSpec& ood,
    const std::function<const std::optional<Evaluation>&(const std::string&, const std::string&)>& evalOf,
    bool computeMissing, const std::string& figDir) {
  Baselines b;
  b.probe = ablationProbe(engine, abData, ood, computeMissing, b.probeOod);
  const std::vector<RowStats> stats = rowStats(out, sc, abData, ood, evalOf, b);
  out.cell({{"group", "in_domain"}, {"row", "mean_image"}, {"x", 0}, {"seed", 0}}, b.meanIn);
  out.cell({{"group", "out_of_domain"}, {"row", "mean_image"}, {"x", 0}, {"seed", 0}}, b.meanOod);
  out.cell({{"group", "in_domain"}, {"row", "ridge_probe"}, {"x", 0}, {"seed", 0}}, b.probe);
  out.cell({{"group", "out_of_domain"}, {"row", "ridge_probe"}, {"x", 0}, {"seed", 0}}, b.probeOod);
  // The headline: the best row (by its mean in-domain L1) against the probe and the mean image.
  const RowStats* best = nullptr;
  for (const RowStats& st : stats)
    if (!st.l1.empty() && (!best || spreadOf(st.l1).mean < spreadOf(best->l1).mean)) best = &st;
  out.md << headline(out, best ? best->row.id : "",
                     best ? best->row.label + " (" + inputLabel(best->row.input) + ")" : "",
                     best ? spreadOf(best->l1) : Spread{}, b.probe, b.meanIn)
         << "\n\n";
  std::vector<std::vector<double>> bars;
  std::vector<std::string> labels;
  rowsTable(engine, out, sc, abData, ood, stats, b, bars, labels);
  out.md << "\n";
  factorTables(out, sc, stats);
  ablationPicture(out, b, bars, labels, figDir);
}

}  // namespace bv::experiments::detail

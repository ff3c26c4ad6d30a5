// The learning experiments (experiment.h): plans, resumable execution, tables and pictures.
// libtorch-free: training and evaluation go through training.h, the probe through probe.h.
#include "bv/experiments/experiment.h"

#include "experiment_detail.h"

namespace bv::experiments {

using namespace detail;

ExperimentKind parseExperimentKind(const std::string& name, const std::string& source) {
  if (name == "learning-curve") return ExperimentKind::LearningCurve;
  if (name == "transfer") return ExperimentKind::Transfer;
  if (name == "seed-table") return ExperimentKind::SeedTable;
  if (name == "ablation") return ExperimentKind::Ablation;
  throw InputError("unknown experiment '" + name + "'", {source, "", "learning-curve, transfer, seed-table or ablation"});
}

ExperimentScale parseExperimentScale(const std::string& name, const std::string& source) {
  if (name == "smoke") return ExperimentScale::Smoke;
  if (name == "small") return ExperimentScale::Small;
  if (name == "paper") return ExperimentScale::Paper;
  throw InputError("unknown scale '" + name + "'", {source, "", "smoke, small or paper"});
}

const char* experimentName(ExperimentKind kind) {
  switch (kind) {
    case ExperimentKind::LearningCurve: return "learning-curve";
    case ExperimentKind::Transfer: return "transfer";
    case ExperimentKind::SeedTable: return "seed-table";
    case ExperimentKind::Ablation: return "ablation";
  }
  return "?";
}

const char* scaleName(ExperimentScale scale) {
  switch (scale) {
    case ExperimentScale::Smoke: return "smoke";
    case ExperimentScale::Small: return "small";
    case ExperimentScale::Paper: return "paper";
  }
  return "?";
}

ExperimentSummary runExperiment(const ExperimentRequest& request) {
  if (request.outDir.empty()) throw InputError("no output folder given", {"--out"});
  if (!request.targetDir.empty() && request.kind != ExperimentKind::Transfer)
    throw InputError("--target is for the transfer experiment", {request.targetDir, "--target"});
  makeDirectories(request.outDir);
  DirectoryLock lock(request.outDir);
  installStopHandlers();  // a signal during an evaluation or a probe stops before the next run
  Engine engine(request, scaleFor(request.scale));
  const Scale& sc = engine.scale();
  const std::string name = experimentName(request.kind);
  const std::string expDir = request.outDir + "/" + name;
  const bool compute = !request.planOnly;
  const auto started = std::chrono::steady_clock::now();

  const DataSpec calibrated = sourceData(sc), curve = curveData(sc);
  DataSpec target;
  if (request.kind == ExperimentKind::Transfer) {
    if (request.targetDir.empty()) {
      target = realLikeTarget(sc);
    } else {
      target.key = "target";
      target.externalDir = request.targetDir;
      target.description = "the dataset given with --target";
    }
  }
  std::map<std::string, DataSpec> data{{calibrated.key, calibrated}, {curve.key, curve}};
  if (!target.key.empty()) data[target.key] = target;
  const DataSpec abData = ablationData(sc), ood = outOfDomainData(sc);
  data[ood.key] = ood;  // every experiment's out-of-domain column
  if (request.kind == ExperimentKind::Ablation) data[abData.key] = abData;

  std::vector<DataSpec> needed;
  if (request.kind == ExperimentKind::LearningCurve) needed = {curve, ood};
  if (request.kind == ExperimentKind::Transfer) needed = {calibrated, target, ood};
  if (request.kind == ExperimentKind::SeedTable) needed = {calibrated, ood};
  if (request.kind == ExperimentKind::Ablation) needed = {abData, ood};
  // The learning curve makes its dataset when its first run needs it; the others need theirs
  // before planning.
  if (compute && request.kind != ExperimentKind::LearningCurve)
    for (const DataSpec& d : needed) engine.ensureData(d);
  const std::size_t largest = sc.sourceSamples;

  // The plan: every run and evaluation, in the order they run (the probes go with the tables).
  std::vector<RunSpec> runs;
  std::vector<std::pair<std::string, std::string>> evals;  // (run id, data key)
  if (request.kind == ExperimentKind::LearningCurve) {
    for (const std::string& input : curveInputs())
      for (std::size_t n : sc.sizes) {
        runs.push_back(lcRun(sc, curve, input, n, 0, "rrdb", false, kCurveFactor));
        if (sc.curveValEvery > 0) runs.back().config["val_every_steps"] = sc.curveValEvery;
        evals.emplace_back(runs.back().id, curve.key);
        evals.emplace_back(runs.back().id, ood.key);
      }
  } else if (request.kind == ExperimentKind::Transfer) {
    const std::size_t targetTrain = engine.trainSize(target);
    const double sourceDepth = engine.dataReady(calibrated) ? engine.maxDepth(calibrated) : 0;
    // The source networks first (the seed table's best runs, in a shared root), then each
    // fraction with every seed, the smallest first: a plan cut short has its hardest case complete.
    for (std::uint64_t seed : sc.seeds) {
      runs.push_back(lcRun(sc, calibrated, kTransferInput, largest, seed, "rrdb", false, kTransferSourceFactor));
      evals.emplace_back(runs.back().id, target.key);
      evals.emplace_back(runs.back().id, ood.key);
    }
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
        runs.push_back(ft);
        evals.emplace_back(ft.id, target.key);
        evals.emplace_back(ft.id, ood.key);
        RunSpec scratch;
        scratch.id = "tr_" + target.key + "_scratch_f" + percent(f) + "_s" + std::to_string(seed);
        scratch.data = target.key;
        scratch.config = modelConfig(sc, kTransferInput, "rrdb", false);
        scratch.config["fraction"] = f;
        scratch.config["seed"] = seed;
        scratch.config["max_steps"] = sc.transferSteps;
        scratch.config["max_depth_m"] = sourceDepth;  // the source's depth scale, as the finetune has
        scratch.description = "target-only from scratch on " + percent(f) + " % of the target";
        runs.push_back(scratch);
        evals.emplace_back(scratch.id, target.key);
        evals.emplace_back(scratch.id, ood.key);
      }
  } else if (request.kind == ExperimentKind::Ablation) {
    // The screen (one seed each), then the finalists' other seeds.
    auto add = [&](const AblationRow& row, std::uint64_t seed) {
      runs.push_back(ablationRun(sc, abData, row, seed));
      evals.emplace_back(runs.back().id, abData.key);
      evals.emplace_back(runs.back().id, ood.key);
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
        for (std::size_t k = 1; k < sc.abSeeds.size(); ++k) {
          runs.push_back(ablationRun(sc, abData, row, sc.abSeeds[k]));
          evals.emplace_back(runs.back().id, abData.key);
          evals.emplace_back(runs.back().id, ood.key);
        }
  } else {
    // The three inputs on the RRDB generator with every seed, seed by seed (a plan cut short has a
    // full ranking first); then the same with 3 x the steps; then the rest of the seed paper's
    // Table 1 (the BatVision network, the GAN) at the first seed.
    for (std::uint64_t seed : sc.seeds)
      for (const std::string& input : seedTableInputs()) {
        runs.push_back(lcRun(sc, calibrated, input, largest, seed));
        evals.emplace_back(runs.back().id, calibrated.key);
        evals.emplace_back(runs.back().id, ood.key);
      }
    // The three inputs again with 3 x the steps, every seed of the best input first.
    for (const std::string& input : seedTableLongInputs())
      for (std::uint64_t seed : sc.seeds) {
        runs.push_back(lcRun(sc, calibrated, input, largest, seed, "rrdb", false, kSeedTableLongFactor));
        evals.emplace_back(runs.back().id, calibrated.key);
        evals.emplace_back(runs.back().id, ood.key);
      }
    for (const auto& [arch, input] : tableOneRows())
      for (bool gan : {false, true}) {
        if (arch == "rrdb" && !gan) continue;  // above
        runs.push_back(lcRun(sc, calibrated, input, largest, sc.seeds.front(), arch, gan));
        evals.emplace_back(runs.back().id, calibrated.key);
      }
  }
  std::map<std::string, RunSpec> runById;
  for (const RunSpec& r : runs) runById[r.id] = r;

  // plan.md: the scale, the datasets and every run with its state.
  auto planText = [&]() {
    std::ostringstream p;
    p << "# Plan: " << name << " at scale " << scaleName(request.scale) << "\n\n"
      << "Expected time: " << sc.expected << ".\n\n## Datasets\n\n| key | folder | samples | scenes | state | what |\n|---|---|---|---|---|---|\n";
    for (const DataSpec& d : needed)
      p << "| " << d.key << " | " << engine.dataDir(d) << " | " << (d.externalDir.empty() ? std::to_string(d.options.samples) : "-")
        << " | " << (d.externalDir.empty() ? std::to_string(d.options.scenes.size()) : "-") << " | "
        << (engine.dataReady(d) ? "ready" : "to make") << " | " << d.description << " |\n";
    p << "\n## Runs (" << runs.size() << ")\n\n| run | state | what |\n|---|---|---|\n";
    for (const RunSpec& r : runs)
      p << "| " << r.id << " | " << (engine.runDone(r) ? "done" : fileExists(engine.runDir(r.id) + "/last.ckpt") ? "started" : "pending")
        << " | " << r.description << " |\n";
    p << "\nEvery run's training config is its folder's plan.json (and config.json once it ran). Training configs"
         " share: `" << sc.train.dump() << "`; model: `" << sc.model.dump() << "`.\n";
    return p.str();
  };

  // The tables, from whatever is finished (computing evaluations and probes when asked).
  auto tables = [&](bool computeMissing) {
    Output out;
    out.md << "# " << name << " (scale " << scaleName(request.scale) << ")\n\n";
    std::map<std::pair<std::string, std::string>, std::optional<Evaluation>> ev;
    for (const auto& [id, key] : evals) ev[{id, key}] = engine.evaluation(runById.at(id), data.at(key), computeMissing);
    auto evalOf = [&](const std::string& id, const std::string& key) -> const std::optional<Evaluation>& { return ev.at({id, key}); };
    const std::string figDir = expDir;
    makeDirectories(figDir);

    if (request.kind == ExperimentKind::LearningCurve) {
      learningCurveTable(engine, out, sc, curve, ood, evalOf, computeMissing, figDir);
    } else if (request.kind == ExperimentKind::Transfer) {
      transferTable(engine, out, sc, calibrated, target, ood, evalOf, computeMissing, figDir);
    } else if (request.kind == ExperimentKind::Ablation) {
      ablationTable(engine, out, sc, abData, ood, evalOf, computeMissing, figDir);
    } else {
      seedTable(engine, out, sc, calibrated, ood, evalOf, computeMissing, figDir);
    }
    out.md << "\n" << (out.pending ? std::to_string(out.pending) + " cell(s) pending: run the command again to continue.\n" : "All cells done.\n");
    writeOutputs(expDir, request, out, planText());
    return out;
  };

  // --only: the selected runs, each with its source done or selected too (checked before any work).
  auto selected = [&](const RunSpec& r) {
    if (request.only.empty()) return true;
    for (const std::string& text : request.only)
      if (r.id.find(text) != std::string::npos) return true;
    return false;
  };
  for (const std::string& text : request.only) {
    bool any = false;
    for (const RunSpec& r : runs) any = any || r.id.find(text) != std::string::npos;
    if (!any)
      throw InputError("--only '" + text + "' names no run of this plan (plan.md lists the " + std::to_string(runs.size()) +
                           " run ids)",
                       {expDir});
  }
  if (compute)
    for (const RunSpec& r : runs)
      if (selected(r) && !engine.runDone(r) && !r.from.empty() && !selected(runById.at(r.from)) &&
          !engine.runDone(runById.at(r.from)))
        throw InputError("run " + r.id + " starts from run " + r.from + ", which is not done: add it to --only", {expDir});

  ExperimentSummary summary;
  summary.runs = static_cast<int>(runs.size());
  if (compute) {
    // The evaluations and probes of what is already trained come before more training, so a
    // table resumed for a short while gains its baselines first.
    tables(true);
    std::size_t k = 0;
    for (const RunSpec& r : runs) {
      ++k;
      if (engine.runDone(r) || !selected(r)) continue;
      if (stopRequested())
        throw Interrupted("experiment " + name + " stopped before run " + r.id + "; run it again to continue");
      if (!r.from.empty() && !engine.runDone(runById.at(r.from)))
        throw InputError("internal plan order: " + r.from + " must run before " + r.id, {expDir});
      const bool trained = engine.ensureRun(r, data);
      if (trained) {
        const double perRun = engine.secondsTrained() / engine.trainedNow();
        std::size_t left = 0;
        for (const RunSpec& q : runs) left += engine.runDone(q) || !selected(q) ? 0 : 1;
        log::info("experiment {}: run {}/{} done ({}); {} left, about {:.0f} min at this pace", name, k, runs.size(), r.id,
                  left, left * perRun / 60.0);
        tables(true);  // the tables so far (evaluations of finished runs included)
      }
    }
  }
  const Output out = tables(compute);
  for (const RunSpec& r : runs) summary.runsDone += engine.runDone(r) ? 1 : 0;
  summary.runsTrainedNow = engine.trainedNow();
  summary.markdown = out.md.str();

  // The transfer study's domains side by side (the sim-vs-real report, the target as "real"), with
  // every experiment table of this root.
  if (compute && out.pending == 0 && request.kind == ExperimentKind::Transfer) {
    simreal::ReportRequest rr;
    rr.simDir = engine.dataDir(calibrated);
    rr.realDir = engine.dataDir(target);
    for (const char* e : {"learning-curve", "transfer", "seed-table"})
      if (fileExists(request.outDir + "/" + e + "/table.md")) rr.experiments.push_back(request.outDir + "/" + e);
    rr.runs.push_back(engine.runDir(runs.front().id));
    rr.outDir = expDir + "/report";
    simreal::writeReport(rr);
  }
  log::info("experiment {}: {} of {} runs done ({} trained now) in {:.0f} s; tables in {}/table.md", name,
            summary.runsDone, summary.runs, summary.runsTrainedNow,
            std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count(), expDir);
  return summary;
}

}  // namespace bv::experiments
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
  throw InputError("unknown experiment '" + name + "'",
                   {source, "", "learning-curve, transfer, seed-table or ablation"});
}

ExperimentScale parseExperimentScale(const std::string& name, const std::string& source) {
  if (name == "smoke") return ExperimentScale::Smoke;
  if (name == "small") return ExperimentScale::Small;
  if (name == "paper") return ExperimentScale::Paper;
  throw InputError("unknown scale '" + name + "'", {source, "", "smoke, small or paper"});
}

const char* experimentName(ExperimentKind kind) {
  switch (kind) {
    case ExperimentKind::LearningCurve:
      return "learning-curve";
    case ExperimentKind::Transfer:
      return "transfer";
    case ExperimentKind::SeedTable:
      return "seed-table";
    case ExperimentKind::Ablation:
      return "ablation";
  }
  return "?";
}

const char* scaleName(ExperimentScale scale) {
  switch (scale) {
    case ExperimentScale::Smoke:
      return "smoke";
    case ExperimentScale::Small:
      return "small";
    case ExperimentScale::Paper:
      return "paper";
  }
  return "?";
}

namespace {

// The datasets of the plan: every experiment's out-of-domain set, and this kind's own.
Plan planData(const ExperimentRequest& request, const Scale& sc) {
  Plan plan;
  plan.calibrated = sourceData(sc);
  plan.curve = curveData(sc);
  if (request.kind == ExperimentKind::Transfer) {
    if (request.targetDir.empty()) {
      plan.target = realLikeTarget(sc);
    } else {
      plan.target.key = "target";
      plan.target.externalDir = request.targetDir;
      plan.target.description = "the dataset given with --target";
    }
  }
  plan.data = {{plan.calibrated.key, plan.calibrated}, {plan.curve.key, plan.curve}};
  if (!plan.target.key.empty()) plan.data[plan.target.key] = plan.target;
  plan.abData = ablationData(sc);
  plan.ood = outOfDomainData(sc);
  plan.data[plan.ood.key] = plan.ood;  // every experiment's out-of-domain column
  if (request.kind == ExperimentKind::Ablation) plan.data[plan.abData.key] = plan.abData;
  if (request.kind == ExperimentKind::LearningCurve) plan.needed = {plan.curve, plan.ood};
  if (request.kind == ExperimentKind::Transfer) plan.needed = {plan.calibrated, plan.target, plan.ood};
  if (request.kind == ExperimentKind::SeedTable) plan.needed = {plan.calibrated, plan.ood};
  if (request.kind == ExperimentKind::Ablation) plan.needed = {plan.abData, plan.ood};
  return plan;
}

void planRuns(Plan& plan, const ExperimentRequest& request, Engine& engine, const Scale& sc) {
  switch (request.kind) {
    case ExperimentKind::LearningCurve:
      planLearningCurve(plan, sc);
      break;
    case ExperimentKind::Transfer:
      planTransfer(plan, engine, sc);
      break;
    case ExperimentKind::Ablation:
      planAblation(plan, sc);
      break;
    case ExperimentKind::SeedTable:
      planSeedTable(plan, sc);
      break;
  }
  for (const RunSpec& r : plan.runs) plan.runById[r.id] = r;
}

// plan.md: the scale, the datasets and every run with its state.
std::string planMarkdown(const Plan& plan, const ExperimentRequest& request, Engine& engine) {
  const Scale& sc = engine.scale();
  std::ostringstream p;
  p << "# Plan: " << experimentName(request.kind) << " at scale " << scaleName(request.scale) << "\n\n"
    << "Expected time: " << sc.expected
    << ".\n\n## Datasets\n\n| key | folder | samples | scenes | state | what |\n|---|---|---|---|---|---|\n";
  for (const DataSpec& d : plan.needed)
    p << "| " << d.key << " | " << engine.dataDir(d) << " | "
      << (d.externalDir.empty() ? std::to_string(d.options.samples) : "-") << " | "
      << (d.externalDir.empty() ? std::to_string(d.options.scenes.size()) : "-") << " | "
      << (engine.dataReady(d) ? "ready" : "to make") << " | " << d.description << " |\n";
  p << "\n## Runs (" << plan.runs.size() << ")\n\n| run | state | what |\n|---|---|---|\n";
  for (const RunSpec& r : plan.runs)
    p << "| " << r.id << " | "
      << (engine.runDone(r)                                ? "done"
          : fileExists(engine.runDir(r.id) + "/last.ckpt") ? "started"
                                                           : "pending")
      << " | " << r.description << " |\n";
  p << "\nEvery run's training config is its folder's plan.json (and config.json once it ran). Training configs"
       " share: `"
    << sc.train.dump() << "`; model: `" << sc.model.dump() << "`.\n";
  return p.str();
}

// The tables, from whatever is finished (computing evaluations and probes when asked), written.
Output writeTables(const Plan& plan, const ExperimentRequest& request, Engine& engine, bool computeMissing) {
  const Scale& sc = engine.scale();
  const std::string name = experimentName(request.kind);
  const std::string expDir = request.outDir + "/" + name;
  Output out;
  out.md << "# " << name << " (scale " << scaleName(request.scale) << ")\n\n";
  std::map<std::pair<std::string, std::string>, std::optional<Evaluation>> ev;
  for (const auto& [id, key] : plan.evals)
    ev[{id, key}] = engine.evaluation(plan.runById.at(id), plan.data.at(key), computeMissing);
  auto evalOf = [&](const std::string& id, const std::string& key) -> const std::optional<Evaluation>& {
    return ev.at({id, key});
  };
  makeDirectories(expDir);
  switch (request.kind) {
    case ExperimentKind::LearningCurve:
      learningCurveTable(engine, out, sc, plan.curve, plan.ood, evalOf, computeMissing, expDir);
      break;
    case ExperimentKind::Transfer:
      transferTable(engine, out, sc, plan.calibrated, plan.target, plan.ood, evalOf, computeMissing, expDir);
      break;
    case ExperimentKind::Ablation:
      ablationTable(engine, out, sc, plan.abData, plan.ood, evalOf, computeMissing, expDir);
      break;
    case ExperimentKind::SeedTable:
      seedTable(engine, out, sc, plan.calibrated, plan.ood, evalOf, computeMissing, expDir);
      break;
  }
  out.md << "\n"
         << (out.pending ? std::to_string(out.pending) + " cell(s) pending: run the command again to continue.\n"
                         : "All cells done.\n");
  writeOutputs(expDir, request, out, planMarkdown(plan, request, engine));
  return out;
}

// --only: whether it selects r (every run when it is empty).
bool selected(const ExperimentRequest& request, const RunSpec& r) {
  if (request.only.empty()) return true;
  for (const std::string& text : request.only)
    if (r.id.find(text) != std::string::npos) return true;
  return false;
}

// --only's names each select a run, and each selected run's source is done or selected too
// (checked before any work).
void checkSelection(const Plan& plan, const ExperimentRequest& request, Engine& engine, const std::string& expDir) {
  for (const std::string& text : request.only) {
    bool any = false;
    for (const RunSpec& r : plan.runs) any = any || r.id.find(text) != std::string::npos;
    if (!any)
      throw InputError("--only '" + text + "' names no run of this plan (plan.md lists the " +
                           std::to_string(plan.runs.size()) + " run ids)",
                       {expDir});
  }
  if (request.planOnly) return;
  for (const RunSpec& r : plan.runs)
    if (selected(request, r) && !engine.runDone(r) && !r.from.empty() && !selected(request, plan.runById.at(r.from)) &&
        !engine.runDone(plan.runById.at(r.from)))
      throw InputError("run " + r.id + " starts from run " + r.from + ", which is not done: add it to --only",
                       {expDir});
}

// Every selected run not done, in the plan's order, the tables rewritten after each. The
// evaluations and probes of what is already trained come first, so a table resumed for a short
// while gains its baselines first.
void trainPlan(const Plan& plan, const ExperimentRequest& request, Engine& engine, const std::string& expDir) {
  const std::string name = experimentName(request.kind);
  writeTables(plan, request, engine, true);
  std::size_t k = 0;
  for (const RunSpec& r : plan.runs) {
    ++k;
    if (engine.runDone(r) || !selected(request, r)) continue;
    if (stopRequested())
      throw Interrupted("experiment " + name + " stopped before run " + r.id + "; run it again to continue");
    if (!r.from.empty() && !engine.runDone(plan.runById.at(r.from)))
      throw InputError("internal plan order: " + r.from + " must run before " + r.id, {expDir});
    if (!engine.ensureRun(r, plan.data)) continue;
    const double perRun = engine.secondsTrained() / engine.trainedNow();
    std::size_t left = 0;
    for (const RunSpec& q : plan.runs) left += engine.runDone(q) || !selected(request, q) ? 0 : 1;
    log::info("experiment {}: run {}/{} done ({}); {} left, about {:.0f} min at this pace", name, k, plan.runs.size(),
              r.id, left, left * perRun / 60.0);
    writeTables(plan, request, engine, true);  // the tables so far (evaluations of finished runs included)
  }
}

// The transfer study's domains side by side (the sim-vs-real report, the target as "real"), with
// every experiment table of this root.
void writeTransferReport(const Plan& plan, const ExperimentRequest& request, Engine& engine,
                         const std::string& expDir) {
  simreal::ReportRequest rr;
  rr.simDir = engine.dataDir(plan.calibrated);
  rr.realDir = engine.dataDir(plan.target);
  for (const char* e : {"learning-curve", "transfer", "seed-table"})
    if (fileExists(request.outDir + "/" + e + "/" + io::kAttachmentFile))
      rr.attachments.push_back(request.outDir + "/" + e);
  rr.attachments.push_back(engine.runDir(plan.runs.front().id));
  rr.outDir = expDir + "/report";
  simreal::writeReport(rr);
}

}  // namespace

ExperimentSummary runExperiment(const ExperimentRequest& request) {
  if (request.outDir.empty()) throw InputError("no output folder given", {"--out"});
  if (!request.targetDir.empty() && request.kind != ExperimentKind::Transfer)
    throw InputError("--target is for the transfer experiment", {request.targetDir, "--target"});
  makeDirectories(request.outDir);
  DirectoryLock lock(request.outDir);
  installStopHandlers();  // a signal during an evaluation or a probe stops before the next run
  Engine engine(request, scaleFor(request.scale));
  const std::string name = experimentName(request.kind);
  const std::string expDir = request.outDir + "/" + name;
  const bool compute = !request.planOnly;
  const auto started = std::chrono::steady_clock::now();

  Plan plan = planData(request, engine.scale());
  // The learning curve makes its dataset when its first run needs it; the others need theirs
  // before planning.
  if (compute && request.kind != ExperimentKind::LearningCurve)
    for (const DataSpec& d : plan.needed) engine.ensureData(d);
  planRuns(plan, request, engine, engine.scale());
  checkSelection(plan, request, engine, expDir);

  ExperimentSummary summary;
  summary.runs = static_cast<int>(plan.runs.size());
  if (compute) trainPlan(plan, request, engine, expDir);
  const Output out = writeTables(plan, request, engine, compute);
  for (const RunSpec& r : plan.runs) summary.runsDone += engine.runDone(r) ? 1 : 0;
  summary.runsTrainedNow = engine.trainedNow();
  summary.markdown = out.md.str();
  if (compute && out.pending == 0 && request.kind == ExperimentKind::Transfer)
    writeTransferReport(plan, request, engine, expDir);
  log::info("experiment {}: {} of {} runs done ({} trained now) in {:.0f} s; tables in {}/table.md", name,
            summary.runsDone, summary.runs, summary.runsTrainedNow,
            std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count(), expDir);
  return summary;
}

}  // namespace bv::experiments

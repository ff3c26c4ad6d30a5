// batvision experiment learning-curve | transfer | seed-table | ablation --out ROOT [--scale smoke|small|paper]
//                      [--target DIR] [--threads N] [--plan] [--only TEXT ...]
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "bv/experiments/experiment.h"

#include "commands.h"

namespace bv::app {

Command addExperimentCommand(CLI::App& app) {
  struct Options {
    std::string kind, scale = "small", out, target;
    std::vector<std::string> only;
    int threads = 0;
    bool plan = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cli = app.add_subcommand("experiment", kExperimentDescription);
  cli->add_option("kind", o->kind, "learning-curve, transfer, seed-table or ablation")
      ->required()
      ->check(CLI::IsMember({"learning-curve", "transfer", "seed-table", "ablation"}));
  cli->add_option("--out", o->out, "experiment root (data/, runs/, probes/, <experiment>/); shared by the three")
      ->required();
  cli->add_option("--scale", o->scale, "smoke (seconds), small (a 2-core CPU, hours) or paper (a GPU or a cluster)")
      ->capture_default_str()
      ->check(CLI::IsMember({"smoke", "small", "paper"}));
  cli->add_option("--target", o->target, "transfer: a real dataset (BatVision V1 / V2) as the target domain");
  cli->add_option("--threads", o->threads, "threads for generation and libtorch (0: all); results do not depend on it")
      ->check(CLI::Range(0, 4096));
  cli->add_flag("--plan", o->plan, "write plan.md and the tables of what is finished; train nothing");
  cli->add_option("--only", o->only,
                  "train only the planned runs whose id contains this text (repeatable; plan.md lists the ids); the "
                  "other cells stay pending");
  return {cli, [o] {
            experiments::ExperimentRequest r;
            r.kind = experiments::parseExperimentKind(o->kind, "kind");
            r.scale = experiments::parseExperimentScale(o->scale, "--scale");
            r.outDir = o->out;
            r.targetDir = o->target;
            r.threads = o->threads;
            r.planOnly = o->plan;
            r.only = o->only;
            const experiments::ExperimentSummary s = experiments::runExperiment(r);
            std::fputs(s.markdown.c_str(), stdout);
            std::printf("\n%s: %d of %d runs done (%d trained now); tables in %s/%s/\n", o->kind.c_str(), s.runsDone,
                        s.runs, s.runsTrainedNow, o->out.c_str(), o->kind.c_str());
            return 0;
          }};
}

}  // namespace bv::app

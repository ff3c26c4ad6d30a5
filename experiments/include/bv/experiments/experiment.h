#pragma once
// The learning experiments: `batvision experiment learning-curve | transfer | seed-table`.
// libtorch-free header (the apps include it); the runs go through train(), evaluate() and
// ridgeProbe(), the datasets through dataset::generateShard(), exactly as the commands do.
//
//   learning-curve  GCC-PHAT and waveform (RRDB generator, no GAN) trained on keyed subsets of
//                   1k, 2k, 4k and 8k samples of one dataset of 36 scenes, made twice: with the
//                   physical defaults and with the calibrated ones. Each is evaluated on held-out
//                   scenes against the mean-image and per-row baselines and the ridge probe (all
//                   three fitted on the same subset); the headline is the smallest subset at which
//                   the network beats every baseline.
//   transfer        source: the calibrated learning-curve dataset; target: the dataset given with
//                   --target (real BatVision V1 / V2 data), by default a "real-like" synthetic
//                   domain (hallways and conference rooms of other seeds, materials at 2.5 x the
//                   training jitter, another speaker equaliser and microphone response, more
//                   latency and noise, the depth-sensor model on). For target fractions 10, 30 and
//                   100 % of its training split and 3 seeds: target-only from scratch, pretrain on
//                   the source then finetune, and source-only (zero-shot), all evaluated on the
//                   target's test split.
//   seed-table      the seed paper's Table 1 rows (BatVision + waveform / spectrogram / GCC-PHAT,
//                   RRDB + waveform / GCC-PHAT; each generator-only and with the GAN) on the
//                   calibrated dataset's held-out scenes, with the baselines and the paper's numbers.
//   ablation        the training recipe taken apart (RRDB + GCC-PHAT, generator only): the paper's
//                   recipe and the "echoes" one (training.h), and each factor that separates them
//                   (noise model, start jitter, linear GCC, compression, lr schedule; augmentation
//                   off; the GCC against the direct sound; the grayscale weight; waveform and
//                   spectrogram input) switched one at a time, on a dataset of four presets with splits stratified by
//                   preset, evaluated on its held-out scenes (in-domain) and on a preset never trained on (open-plan:
//                   out-of-domain), with the mean image and the ridge probe as rows; one seed for
//                   the screen, three for the two recipes. Every run validates on every val scene
//                   at fixed step intervals, so the rows differ only in the factor named.
//
// Scales, one code path: "smoke" (a few samples and one step per run: the CI test), "small"
// (a 2-core CPU: tiny widths, 64 x 64 output, a bounded step budget per run), "paper" (the paper's
// model sizes and schedules, for a GPU or a cluster). The plan (every dataset, run and its config)
// follows from (experiment, scale, target) alone.
//
// Layout under --out ROOT (shared by the three experiments, so a run two plans need is made once):
//   data/<key>/                 the datasets (make-dataset's layout)
//   runs/<id>/                  training runs (train()'s folder) with plan.json (what the plan asked
//                               for), done.json once finished, eval_<data>/ (evaluate()'s tables)
//   probes/<id>/probe.json      ridge probes
//   <experiment>/               table.md, table.csv, table.json, plan.md and the pictures
//                               (<name>.png and .svg), rewritten after every finished run, with
//                               cells still to run marked "pending"
// Resumable: a finished dataset, run, evaluation or probe is reused; a run with a last.ckpt and
// no done.json resumes exactly (train()'s resume); a dataset resumes through generateShard. A
// folder whose plan.json differs from what the plan asks is refused (another --out is needed).
// One writer: the root is locked for the whole command.
#include <string>
#include <vector>

namespace bv::experiments {

enum class ExperimentKind { LearningCurve, Transfer, SeedTable, Ablation };
enum class ExperimentScale { Smoke, Small, Paper };

ExperimentKind parseExperimentKind(const std::string& name, const std::string& source);
ExperimentScale parseExperimentScale(const std::string& name, const std::string& source);
const char* experimentName(ExperimentKind kind);  // "learning-curve", "transfer", "seed-table", "ablation"
const char* scaleName(ExperimentScale scale);     // "smoke", "small", "paper"

struct ExperimentRequest {
  ExperimentKind kind = ExperimentKind::LearningCurve;
  ExperimentScale scale = ExperimentScale::Small;
  std::string outDir;
  std::string targetDir;  // transfer: a real dataset to use as the target domain
  int threads = 0;        // dataset generation and libtorch threads (0: all)
  bool planOnly = false;  // write plan.md and the tables of what is done, train nothing
  // Train only the planned runs whose id contains one of these (empty: every run); the others keep
  // their state and their cells stay pending. A selected run whose source run is neither done nor
  // selected is refused before anything trains.
  std::vector<std::string> only;
};

struct ExperimentSummary {
  std::string markdown;  // table.md
  int runs = 0, runsDone = 0, runsTrainedNow = 0;
};

ExperimentSummary runExperiment(const ExperimentRequest& request);

}  // namespace bv::experiments

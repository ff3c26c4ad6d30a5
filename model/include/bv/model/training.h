#pragma once
// Training, evaluation and prediction: what `batvision pretrain | finetune | evaluate | predict` run.
// libtorch-free: the apps include this header only.
//
// Training (train()): the generator side (audio encoder + image generator) learns
//   L_G = L1_depth + gray_weight * L1_gray [+ lambda * LSGAN_G]
// with L1_depth over valid pixels only (the mask travels with the batch), L1_gray over all pixels,
// and, with the GAN, an unconditional PatchGAN on depth trained with
//   L_D = 0.5 (mean (D(real) - 1)^2 + mean D(fake)^2)
// (least squares; the fake depth is masked with the real sample's valid pixels, so D cannot tell the
// two apart by the sensor's holes). Adam for both. One step = one D update then one G update.
// Each epoch ends with validation on the dataset's val split: L1 and the seed's metrics
// (metrics.h), a PNG grid of a few validation samples, and the metrics log (metrics.csv,
// metrics.jsonl). The best checkpoint (best.ckpt) is the one with the lowest validation depth L1,
// never chosen on test; last.ckpt is written at every epoch end and every checkpoint_every_steps.
// Early stopping ends the run after `patience` epochs without improvement.
//
// Determinism: the batch stream depends only on (seed, epoch) (loader.h); weights are initialised
// from torch::manual_seed(seed). A run resumed from last.ckpt (resume = true) continues exactly:
// the checkpoint holds both networks (buffers included), both optimisers, the step counters and
// the position in the epoch (no generator state is needed: see checkpoint.h), and on CPU the resumed run's losses equal
// the uninterrupted run's to the last bit (same thread count).
//
// Data-parallel: with torchrun's environment (RANK, WORLD_SIZE, MASTER_ADDR, MASTER_PORT) each
// process is one rank of a c10d Gloo group: it trains on its piece of every global batch of
// batch_size x WORLD_SIZE samples, gradients are averaged, buffers follow rank 0, and rank 0 alone
// writes the run folder. With a frozen encoder (no BatchNorm in training mode) a step equals a
// single process's step on the union of the ranks' batches, up to float rounding.
//
// Outputs in the run folder (one writer at a time: a lock file): config.json (the effective training
// config), model.json (the network's ModelSpec), best.ckpt, last.ckpt, best.weights.pt (the generator side's state dict
// for PyTorch: torch.load gives a dict of tensors for SoundToVision's load_state_dict; in Python
// `reference_model.load_run(RUN_DIR)` builds the network from model.json and loads them), metrics.csv, metrics.jsonl,
// val_<epoch>.png, train.log lines on stderr.
#include <cstdint>
#include <string>
#include <vector>

#include "bv/core/config.h"
#include "bv/dataset/pipeline.h"
#include "bv/dataset/reader.h"
#include "bv/model/metrics.h"
#include "bv/model/spec.h"

namespace bv::model {

// Config keys (a JSON file, all optional; unknown keys are errors naming the file and the key):
//   recipe                 string  the defaults every other key starts from (docs/results/ablation-small):
//                                  "echoes" (the default): noise at an SNR of 20-40 dB over the window's
//                                    own level, +-1.5 % start jitter that keeps the direct sound, a linear
//                                    GCC, mu-law compressed input, lr 5e-4 on a cosine schedule, patience 10;
//                                  "paper": the seed paper's recipe as this project first ran it: noise of
//                                    variance [0, 0.1) in full-scale units, +-30 % start jitter, the
//                                    circular GCC, linear amplitudes, a constant lr 1e-4
//   model                  object  the network (spec.h)
//   input                  string  gcc | waveform | spectrogram; default the recipe's: echoes spectrogram
//                                  (the seed table's best), paper gcc (--input overrides)
//   arch                   string  rrdb | unet | direct; default rrdb (--arch overrides)
//   gan                    bool    train with the discriminator; default false (--gan sets it)
//   lambda_gan             double  weight of the generator's GAN term; default 0.1 (the seed's)
//   gray_weight            double  weight of the grayscale L1; default 1
//   lr, lr_d               double  Adam learning rates of G and D (their peak on a schedule); echoes 5e-4,
//                                  paper 1e-4
//   lr_schedule            string  constant | cosine (from lr down to lr * lr_min_fraction over the run's
//                                  steps: max_steps, or epochs x batches); echoes cosine, paper constant
//   lr_min_fraction        double  (0, 1]; default 0.02
//   lr_decay_steps         int     the cosine's length in steps (0: fixed at the run's first start to
//                                  max_steps, or epochs x batches; a resumed run keeps its length)
//   beta1, beta2           double  Adam betas; default 0.5, 0.999
//   weight_decay           double  L2 penalty in Adam (both networks); default 0
//   batch_size             int     per process; default 16
//   epochs                 int     default 100
//   max_steps              int     stop after this many steps (0: no limit); default 0
//   patience               int     early stopping: validations without a better val L1 (0: off); default 10
//   min_delta              double  an improvement must exceed this (normalised L1); default 0
//   seed                   uint64  weights, order, augmentation and subsets; default 0
//   threads                int     torch intra-op threads (0: OMP_NUM_THREADS if set, else all cores); default 0
//   workers                int     loader threads; default 2
//   prefetch               int     batches made ahead; default 4
//   augment                bool    window jitter and noise (data pipeline); default true
//   swap_ears              bool    left-right swap augmentation; default true
//   checkpoint_every_steps int     also write last.ckpt every so many steps (0: epoch ends only)
//   log_every_steps        int     progress line interval; default 10
//   val_pictures           int     samples in the validation picture; default 4
//   val_batches            int     validate on at most this many batches (0: the whole split, default)
//   val_every_steps        int     validate (and keep the best) every so many steps and after the last
//                                  one, instead of at epoch ends (0, the default: epoch ends)
//   fraction               double  keep this keyed fraction of the training split; default 1
//   freeze_encoder         bool    train the generator only (finetuning); default false
//   pipeline               object  window, augmentation, linear GCC, GCC reference, compression
//                                  (dataset::PipelineConfig keys except "encoding", which follows
//                                  "input"); its defaults are the recipe's
//   max_depth_m            double  the depth scale (0: the dataset's); default 0
enum class LrSchedule { Constant, Cosine };

struct TrainConfig {
  std::string recipe = "echoes";
  ModelSpec model;
  dataset::PipelineConfig pipeline;
  bool gan = false;
  double lambdaGan = 0.1, grayWeight = 1.0;
  double lr = 1e-4, lrD = 1e-4, beta1 = 0.5, beta2 = 0.999, weightDecay = 0.0;
  LrSchedule lrSchedule = LrSchedule::Constant;
  double lrMinFraction = 0.02;
  std::int64_t lrDecaySteps = 0;
  int batchSize = 16, epochs = 100;
  std::int64_t maxSteps = 0;
  int patience = 10;
  double minDelta = 0.0;
  std::uint64_t seed = 0;
  int threads = 0, workers = 2, prefetch = 4;
  bool augment = true, swapEars = true;
  int checkpointEverySteps = 0, logEverySteps = 10, valPictures = 4, valBatches = 0, valEverySteps = 0;
  double fraction = 1.0;
  bool freezeEncoder = false;
  double maxDepthM = 0.0;

  // Whether the input, the architecture or the model section were given (config or command line):
  // a finetune takes them from its checkpoint and refuses a different explicit choice.
  bool inputSet = false, archSet = false, modelSet = false;

  // Reads the keys above from `node` and finishes it (unknown keys throw).
  static TrainConfig fromConfig(const ConfigNode& node);
  static TrainConfig fromFile(const std::string& path);
  static TrainConfig defaults();
  // A recipe's defaults ("echoes" or "paper"; InputError naming `source` otherwise).
  static TrainConfig recipeDefaults(const std::string& name, const std::string& source);
  // The effective configuration as JSON (every key, defaults included): config.json of a run.
  std::string toJson() const;
};

// The learning-rate multiplier of 0-based step `step`: 1 for a constant schedule; for the cosine
// one lr_min_fraction + (1 - lr_min_fraction) (1 + cos(pi min(step / lr_decay_steps, 1))) / 2.
double learningRateFactor(const TrainConfig& config, std::int64_t step);

struct TrainRequest {
  std::string dataDir;
  std::string outDir;
  std::string fromCheckpoint;  // finetune: start from these weights (a new run, new optimisers)
  bool resume = false;         // continue outDir's last.ckpt exactly
  TrainConfig config;
};

struct TrainResult {
  int epochs = 0;  // epochs completed
  std::int64_t steps = 0;
  double bestValL1 = 0;  // normalised depth L1 on the val split
  int bestEpoch = -1;    // the epoch of the best validation (its step with val_every_steps)
  bool stoppedEarly = false;
  std::vector<double> trainLosses;     // the G loss of every step run by this call, in order
  double loaderWaitFraction = 0;       // share of the step time spent waiting for data
  double rankParameterDifference = 0;  // data-parallel: max |p - p_rank0| at the end (0)
  bool validated = true;               // false: no val split, bestValL1 is the training L1
};

TrainResult train(const TrainRequest& request);

struct EvaluateRequest {
  std::vector<std::string> checkpoints;
  std::string dataDir;
  dataset::Split split = dataset::Split::Test;
  std::string outDir;  // eval.md, eval.csv, eval.json (and per-distance errors)
  int batchSize = 16;
  int workers = 2;
  int threads = 0;  // libtorch intra-op threads (0: OMP_NUM_THREADS if set, else all cores)
};

// Writes the tables and returns the markdown.
std::string evaluate(const EvaluateRequest& request);

struct PredictRequest {
  std::string checkpoint;
  std::string audioPath;  // a two-ear wav at the checkpoint's sample rate
  std::string outPath;    // the coloured depth PNG; beside it <stem>.exr (metres) and <stem>_gray.png
  // Optional: the true depth of the recording (a BatVision V2 .npy in millimetres, or an EXR in
  // metres); then the depth L1 and RMSE (metres, as evaluate computes them), and the mean-image
  // baseline's, are logged and returned, and <stem>_truth.png is written beside, in the same
  // colours and range.
  std::string depthPath;
};

struct PredictResult {
  bool haveTruth = false;
  DepthMetrics metres;           // against depthPath's depth, resized to the output size
  DepthMetrics meanImageMetres;  // the checkpoint's mean-image baseline against the same depth
};

PredictResult predict(const PredictRequest& request);

}  // namespace bv::model

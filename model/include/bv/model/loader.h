#pragma once
// Batches for training and evaluation, made by worker threads ahead of the training step.
//
// Order: an epoch visits the loader's sample list (all of a split, or a keyed subset) in a
// permutation drawn from Rng::keyed(seed, "shuffle", epoch) (Fisher-Yates), or in list order when
// shuffling is off. A distributed run (worldSize > 1) cuts each global batch of batchSize x
// worldSize samples into worldSize consecutive pieces, rank r taking piece r, so the union over ranks
// is the single-process batch of batchSize x worldSize. Batches are numbered and always returned
// in order, whatever thread made them, so the stream is the same for any worker count.
//
// Augmentation (training only): the window jitter and noise of the data pipeline, keyed by
// (pipeline seed, epoch, sample index), and a left-right swap keyed by (seed, "swap", epoch,
// sample index) with probability 1/2: the ears are exchanged and the target images mirrored
// (the rig is symmetric up to its calibrated per-ear differences).
//
// Memory: at most `prefetch` batches are made ahead of the consumer.
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "bv/dataset/pipeline.h"

namespace bv::model {

struct Batch {
  std::size_t index = 0;         // batch number within the epoch
  int size = 0;                  // samples
  std::vector<int> audioShape;   // one sample's shape ({2, N} or {2, bins, frames})
  std::vector<float> audio;      // size x prod(audioShape)
  std::vector<float> depth;      // size x H x W, normalised depth, 0 invalid
  std::vector<float> mask;       // size x H x W, 1 valid
  std::vector<float> grayscale;  // size x H x W
  int height = 0, width = 0;
  std::vector<std::size_t> samples;  // the reader's sample indices
};

struct LoaderConfig {
  int batchSize = 16;
  int workers = 2;   // threads making batches (>= 1)
  int prefetch = 4;  // batches made ahead (>= 1)
  bool shuffle = true;
  bool swapEars = false;  // the left-right augmentation (training only)
  bool dropLast = true;   // drop a last partial global batch, unless it would leave none
  std::uint64_t seed = 0;
  int rank = 0, worldSize = 1;
};

// A keyed subset of a training split of n samples: the first max(2, round(fraction n)) of a
// permutation drawn from (seed, "fraction"), sorted; all n when fraction >= 1. Smaller fractions
// are subsets of larger ones, and the same (n, fraction, seed) always gives the same samples (the
// training run's, its baselines' and the linear probe's).
std::vector<std::size_t> trainingSubset(std::size_t n, double fraction, std::uint64_t seed);

// Mirror a [H, W] image left-right in place.
void mirrorRows(float* image, int height, int width);
// Exchange the two ears of one encoded sample ({2, ...}: the first half with the second) in place.
void swapEarChannels(float* audio, std::size_t values);

class BatchLoader {
 public:
  // `samples`: the reader indices this loader serves (the training subset). The pipeline must
  // outlive the loader.
  BatchLoader(const dataset::SamplePipeline& pipeline, std::vector<std::size_t> samples, const LoaderConfig& config);
  ~BatchLoader();
  BatchLoader(const BatchLoader&) = delete;
  BatchLoader& operator=(const BatchLoader&) = delete;

  // Batches per epoch for this rank.
  std::size_t batchesPerEpoch() const;
  // Starts (or restarts) an epoch at batch `firstBatch` (resume mid-epoch); stops any epoch running.
  void startEpoch(std::uint64_t epoch, std::size_t firstBatch = 0);
  // The next batch of the epoch (blocks until made); nullopt when the epoch is done. A worker's
  // exception (a damaged file) is rethrown here.
  std::optional<Batch> next();
  // Seconds next() spent waiting for a batch since the loader was made.
  double waitSeconds() const { return waitSeconds_; }

  // The sample order of an epoch (rank-independent, before sharding).
  std::vector<std::size_t> epochOrder(std::uint64_t epoch) const;

 private:
  // Batch `batch` of an epoch with sample order `order`, this rank's piece.
  Batch makeBatch(std::uint64_t epoch, const std::vector<std::size_t>& order, std::size_t batch) const;
  void stop();
  void work();

  const dataset::SamplePipeline& pipeline_;
  std::vector<std::size_t> samples_;
  LoaderConfig config_;

  std::mutex mutex_;
  std::condition_variable madeCv_, spaceCv_;
  std::vector<std::thread> threads_;
  std::map<std::size_t, Batch> ready_;
  std::exception_ptr error_;
  std::vector<std::size_t> order_;
  std::uint64_t epoch_ = 0;
  std::size_t nextToMake_ = 0, nextToGive_ = 0, end_ = 0;
  bool stopping_ = false;
  double waitSeconds_ = 0;
};

}  // namespace bv::model

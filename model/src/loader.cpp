#include "bv/model/loader.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>

#include "bv/core/check.h"
#include "bv/core/error.h"
#include "bv/core/rng.h"

namespace bv::model {

namespace {
constexpr std::uint64_t kShuffleStream = 0x73687566666c65ull;  // "shuffle"
constexpr std::uint64_t kSwapStream = 0x73776170ull;           // "swap"
}  // namespace

std::vector<std::size_t> trainingSubset(std::size_t n, double fraction, std::uint64_t seed) {
  constexpr std::uint64_t kFractionStream = 0x6672616374696f6eull;  // "fraction"
  std::vector<std::size_t> order(n);
  for (std::size_t i = 0; i < n; ++i) order[i] = i;
  if (fraction >= 1.0) return order;
  Rng rng = Rng::keyed(seed, kFractionStream);
  for (std::size_t i = n; i > 1; --i) std::swap(order[i - 1], order[rng.below(static_cast<std::uint32_t>(i))]);
  const auto keep = std::max<std::size_t>(2, static_cast<std::size_t>(std::llround(fraction * n)));
  order.resize(std::min(keep, n));
  std::sort(order.begin(), order.end());
  return order;
}

void mirrorRows(float* image, int height, int width) {
  for (int y = 0; y < height; ++y)
    std::reverse(image + static_cast<std::size_t>(y) * width, image + static_cast<std::size_t>(y + 1) * width);
}

void swapEarChannels(float* audio, std::size_t values) {
  const std::size_t half = values / 2;
  std::swap_ranges(audio, audio + half, audio + half);
}

BatchLoader::BatchLoader(const dataset::SamplePipeline& pipeline, std::vector<std::size_t> samples,
                         const LoaderConfig& config)
    : pipeline_(pipeline), samples_(std::move(samples)), config_(config) {
  BV_CHECK_GT(config_.batchSize, 0);
  BV_CHECK_GT(config_.workers, 0);
  BV_CHECK_GT(config_.prefetch, 0);
  BV_CHECK(config_.worldSize >= 1 && config_.rank >= 0 && config_.rank < config_.worldSize);
}

BatchLoader::~BatchLoader() {
  stop();
}

std::size_t BatchLoader::batchesPerEpoch() const {
  const std::size_t global = static_cast<std::size_t>(config_.batchSize) * config_.worldSize;
  const std::size_t full = samples_.size() / global;
  if (config_.dropLast && full > 0) return full;
  return (samples_.size() + global - 1) / global;
}

std::vector<std::size_t> BatchLoader::epochOrder(std::uint64_t epoch) const {
  std::vector<std::size_t> order = samples_;
  if (!config_.shuffle) return order;
  Rng rng = Rng::keyed(config_.seed, kShuffleStream, epoch);
  for (std::size_t i = order.size(); i > 1; --i) {
    const std::size_t j = rng.below(static_cast<std::uint32_t>(i));
    std::swap(order[i - 1], order[j]);
  }
  return order;
}

Batch BatchLoader::makeBatch(std::uint64_t epoch, const std::vector<std::size_t>& order, std::size_t b) const {
  const std::size_t global = static_cast<std::size_t>(config_.batchSize) * config_.worldSize;
  const std::size_t globalEnd = std::min((b + 1) * global, order.size());
  const std::size_t begin =
      std::min(b * global + static_cast<std::size_t>(config_.rank) * config_.batchSize, globalEnd);
  const std::size_t end = std::min(begin + config_.batchSize, globalEnd);
  Batch batch;
  batch.index = b;
  batch.size = static_cast<int>(end - begin);
  for (std::size_t k = begin; k < end; ++k) {
    const std::size_t sample = order[k];
    dataset::TrainingItem item = pipeline_.get(sample, epoch);
    for (float v : item.audio)
      if (!std::isfinite(v))
        throw InputError("the recording holds non-finite samples (NaN or infinity)",
                         {item.info.audioPath, "", "finite samples", item.info.csvLine});
    if (batch.samples.empty()) {
      batch.audioShape = item.audioShape;
      batch.height = item.targetHeight;
      batch.width = item.targetWidth;
      const std::size_t n = static_cast<std::size_t>(batch.size);
      batch.audio.reserve(n * item.audio.size());
      batch.depth.reserve(n * item.depth.size());
      batch.mask.reserve(n * item.mask.size());
      batch.grayscale.reserve(n * item.grayscale.size());
    }
    if (config_.swapEars && Rng::keyed(config_.seed, kSwapStream, epoch, sample).uniform() < 0.5) {
      swapEarChannels(item.audio.data(), item.audio.size());
      mirrorRows(item.depth.data(), item.targetHeight, item.targetWidth);
      mirrorRows(item.mask.data(), item.targetHeight, item.targetWidth);
      mirrorRows(item.grayscale.data(), item.targetHeight, item.targetWidth);
    }
    batch.audio.insert(batch.audio.end(), item.audio.begin(), item.audio.end());
    batch.depth.insert(batch.depth.end(), item.depth.begin(), item.depth.end());
    batch.mask.insert(batch.mask.end(), item.mask.begin(), item.mask.end());
    batch.grayscale.insert(batch.grayscale.end(), item.grayscale.begin(), item.grayscale.end());
    batch.samples.push_back(sample);
  }
  return batch;
}

void BatchLoader::stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  madeCv_.notify_all();
  spaceCv_.notify_all();
  for (auto& t : threads_) t.join();
  threads_.clear();
  ready_.clear();
  error_ = nullptr;
  stopping_ = false;
}

void BatchLoader::startEpoch(std::uint64_t epoch, std::size_t firstBatch) {
  stop();
  epoch_ = epoch;
  order_ = epochOrder(epoch);
  end_ = batchesPerEpoch();
  nextToMake_ = nextToGive_ = std::min(firstBatch, end_);
  for (int i = 0; i < config_.workers; ++i) threads_.emplace_back([this] { work(); });
}

void BatchLoader::work() {
  for (;;) {
    std::size_t b;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      spaceCv_.wait(lock, [&] {
        return stopping_ || error_ || nextToMake_ >= end_ ||
               nextToMake_ < nextToGive_ + static_cast<std::size_t>(config_.prefetch);
      });
      if (stopping_ || error_ || nextToMake_ >= end_) return;
      b = nextToMake_++;
    }
    try {
      Batch batch = makeBatch(epoch_, order_, b);
      std::lock_guard<std::mutex> lock(mutex_);
      ready_.emplace(b, std::move(batch));
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!error_) error_ = std::current_exception();
    }
    madeCv_.notify_all();
  }
}

std::optional<Batch> BatchLoader::next() {
  const auto t0 = std::chrono::steady_clock::now();
  std::unique_lock<std::mutex> lock(mutex_);
  if (nextToGive_ >= end_) return std::nullopt;
  madeCv_.wait(lock, [&] { return error_ || ready_.count(nextToGive_) > 0; });
  waitSeconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (error_) std::rethrow_exception(error_);
  auto it = ready_.find(nextToGive_);
  Batch batch = std::move(it->second);
  ready_.erase(it);
  ++nextToGive_;
  lock.unlock();
  spaceCv_.notify_all();
  return batch;
}

}  // namespace bv::model

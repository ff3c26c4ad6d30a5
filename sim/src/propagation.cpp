#include "bv/sim/propagation.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <optional>

#include "bv/core/error.h"

#include "early_grid.h"
#include "propagation_detail.h"
#include "ray_batch.h"

namespace bv::sim {

using namespace detail;

double Directivity::energyGain(const Vec3& forward, const Vec3& direction) const {
  const double a = omniFraction;
  const double p = a + (1.0 - a) * forward.dot(direction);
  // Mean of (a + (1 - a) mu)^2 over mu uniform in [-1, 1].
  const double mean = a * a + (1.0 - a) * (1.0 - a) / 3.0;
  return p * p / mean;
}

// Every key's range, physical or practical: values outside them describe no room, air or rig (or
// ask for a request no machine finishes), so they are errors, not outputs. The message names the
// value and the range.
void validate(const PropagationConfig& c) {
  auto fail = [](const std::string& field, const std::string& expected) {
    throw InputError("invalid simulation setting", {"", field, expected});
  };
  auto within = [](const std::string& field, double v, double lo, double hi, const std::string& expected) {
    if (!(v >= lo && v <= hi)) {
      char text[96];
      std::snprintf(text, sizeof text, "is %.6g, out of range", v);
      throw InputError(text, {"", field, expected});
    }
  };
  if (c.rays < 1) fail("rays", "at least 1");
  if (c.batchRays < 1) fail("batch_rays", "at least 1");
  if (c.maxOrder < 0) fail("max_order", ">= 0 (0: no limit)");
  if (c.specularOrder < 0 || c.specularOrder > PropagationConfig::kMaxSpecularOrder)
    fail("specular_order", "0 ... " + std::to_string(PropagationConfig::kMaxSpecularOrder));
  // The enumeration keeps a P x P table (8 bytes a pair): 1e7 bounds it at 80 MB.
  if (c.specularCompleteBudget > 10'000'000) fail("specular_complete_budget", "0 ... 1e7 plane sequences");
  // 1 ms (a few dozen samples) to 30 s (three times a cathedral's reverberation time).
  within("duration_s", c.durationSeconds, 1e-3, 30.0, "1e-3 ... 30 s");
  within("split_time_s", c.splitTimeSeconds, 0.0, 30.0, "0 ... 30 s (at or past duration_s: no late field)");
  // From below one sample at 96 kHz to 0.1 s (coarser bins would blur the decay they carry).
  within("late_bin_s", c.lateBinSeconds, 1e-5, 0.1, "1e-5 ... 0.1 s");
  if (!(c.lateSmoothing >= 0 && c.lateSmoothing <= 1)) fail("late_smoothing", "0 (off) ... 1");
  within("early_bin_s", c.earlyBinSeconds, 0.0, 0.01, "0 (every early arrival kept) ... 0.01 s");
  if (c.earlyDirectionCells < 1 || c.earlyDirectionCells > 64) fail("early_direction_cells", "1 ... 64");
  // The grid's cells bound its memory (4 bytes of index each, 100 bytes where occupied): at most 1e7.
  if (c.earlyBinSeconds > 0 && std::min(c.splitTimeSeconds, c.durationSeconds) / c.earlyBinSeconds * 6.0 *
                                       c.earlyDirectionCells * c.earlyDirectionCells >
                                   1e7)
    fail("early_bin_s", "min(split_time_s, duration_s) / early_bin_s x 6 early_direction_cells^2 at most 1e7 cells");
  // A sphere around the head: it shrinks to the nearest surface anyway; 2 m is past any rig.
  if (!(c.receiverRadiusMetres > 0)) fail("receiver_radius_m", "> 0");
  within("receiver_radius_m", c.receiverRadiusMetres, 0.0, 2.0, "(0, 2] m");
  // 300 dB is past the dynamic range of doubles' use here (and of any recording by 150 dB).
  within("energy_threshold_db", c.energyThresholdDb, -300.0, 0.0, "-300 ... 0 dB, below 0");
  if (!(c.energyThresholdDb < 0)) fail("energy_threshold_db", "< 0");
  if (!(c.rouletteDb <= 0 && c.rouletteDb > -300)) fail("roulette_db", "0 (off) or in (-300, 0)");
  if (!(c.air.relativeHumidity >= 0 && c.air.relativeHumidity <= 100)) fail("air.humidity_percent", "0 ... 100");
  // Air a rig can drive in: indoor and outdoor temperatures, pressures from sea level to 5 km up.
  within("air.temperature_c", c.air.temperatureC, -50.0, 60.0, "-50 ... 60 C");
  within("air.pressure_kpa", c.air.pressureKPa, 50.0, 120.0, "50 ... 120 kPa");
  if (c.threads < 0 || c.threads > 4096) fail("threads", "0 (all) ... 4096");
  // From a tenth of a sample at 96 kHz to two samples at 44.1 kHz (coarser bins smooth the highest band).
  within("diffraction_bin_s", c.diffractionBinSeconds, 1e-6, 5e-5, "1e-6 ... 5e-5 s");
}

namespace {

// An empty late field of the config's bins, from the split time to the duration.
LateField emptyLateField(const PropagationConfig& config) {
  LateField late;
  late.startSeconds = std::min(config.splitTimeSeconds, config.durationSeconds);
  late.binSeconds = config.lateBinSeconds;
  late.binCount = static_cast<int>(std::ceil((config.durationSeconds - late.startSeconds) / late.binSeconds));
  late.energy.assign(static_cast<std::size_t>(late.binCount) * LateField::kDirectionBins * kBands, 0.0);
  return late;
}

std::vector<MaterialTerms> materialTerms(const scenes::Scene& scene) {
  std::vector<MaterialTerms> materials(scene.materials.size());
  for (std::size_t i = 0; i < materials.size(); ++i) {
    const scenes::Material& m = scene.materials[i];
    MaterialTerms& mt = materials[i];
    for (int b = 0; b < kBands; ++b) mt.sBar += m.scattering[b];
    mt.sBar /= kBands;
    for (int b = 0; b < kBands; ++b) {
      const double reflected = 1.0 - m.absorption[b];
      mt.rain[b] = reflected * m.scattering[b];
      mt.reflected[b] = reflected;
      // Each only where that continuation can happen (sBar > 0, resp. sBar < 1).
      if (mt.sBar > 0.0) mt.diffuseKeep[b] = reflected * (m.scattering[b] / mt.sBar);
      if (mt.sBar < 1.0) mt.specularKeep[b] = reflected * ((1.0 - m.scattering[b]) / (1.0 - mt.sBar));
    }
  }
  return materials;
}

// What one call sets up before it traces, and the Context that points into it (so it stays put).
struct CallState {
  CallState() = default;
  CallState(const CallState&) = delete;
  CallState& operator=(const CallState&) = delete;

  std::vector<MaterialTerms> materials;
  std::optional<AirTable> airTable;
  std::optional<WeightWindow> window;
  std::optional<SecondaryCalibration> calibration;
  Context ctx{};
};

void setUp(CallState& call, const AcousticScene& scene, const Source& source, const Vec3& receiverWorld,
           const PropagationConfig& config, Propagation& result) {
  Context& ctx = call.ctx;
  ctx.scene = &scene;
  ctx.source = &source;
  ctx.receiver = receiverWorld;
  ctx.config = &config;
  ctx.c = result.speedOfSound;
  ctx.secondarySources = config.lateEstimator == PropagationConfig::LateEstimator::SecondarySources;
  if (config.weightWindow) ctx.window = &call.window.emplace(config.durationSeconds);
  if (ctx.secondarySources) ctx.calibration = &call.calibration.emplace(config.durationSeconds);
  ctx.convexInside =
      scene.insideConvex(source.positionWorld, kSurfaceEps) && scene.insideConvex(receiverWorld, kSurfaceEps);
  if (config.airAbsorption) {
    const scenes::BandArray m = airAbsorptionPerMetre(config.air);
    for (int b = 0; b < kBands; ++b) ctx.air[b] = m[b];
    ctx.minAir = *std::min_element(ctx.air.begin(), ctx.air.end());
    ctx.noAir = std::all_of(ctx.air.begin(), ctx.air.end(), [](double a) { return a == 0.0; });
  }
  // Statistical deposits have path lengths below the duration's (the ray loop stops there).
  ctx.airTable = &call.airTable.emplace(ctx.air, config.durationSeconds * result.speedOfSound);
  ctx.lateShape = &result.late;
  // The sphere stays in free air: a part behind a surface would see no rays and bias the
  // fluence estimate low by the volume it loses.
  ctx.receiverRadius =
      std::max(kMinReceiverRadius, scene.tracer().nearestSurfaceDistance(receiverWorld, config.receiverRadiusMetres));
  ctx.receiverVolume = 4.0 / 3.0 * kPi * std::pow(ctx.receiverRadius, 3);
  result.stats.receiverRadiusMetres = ctx.receiverRadius;
  call.materials = materialTerms(scene.scene());
  ctx.materials = &call.materials;
  ctx.completeOrder = completeOrderFor(scene.planes().size(), config);
  result.stats.specularCompleteOrder = ctx.completeOrder;
}

// The direct path, when asked for, within the duration and unoccluded.
void addDirect(const Context& ctx, Arrivals& arrivals) {
  const Source& source = *ctx.source;
  const Vec3 d = ctx.receiver - source.positionWorld;
  const double r = d.norm();
  if (!(r > 0 && r / ctx.c < ctx.config->durationSeconds && segmentClear(ctx, source.positionWorld, ctx.receiver)))
    return;
  Arrival a;
  a.delaySeconds = r / ctx.c;
  const double g = source.directivity.energyGain(source.forwardWorld, d / r);
  for (int b = 0; b < kBands; ++b) a.energy[b] = static_cast<float>(g * std::exp(-ctx.air[b] * r) / (r * r));
  a.directionWorld = -d / r;
  a.kind = ArrivalKind::Direct;
  arrivals.push_back(a);
}

// The config's threads: a task arena of that many, or all (threads = 0).
class Threads {
 public:
  explicit Threads(int threads) {
    if (threads > 0) arena_.emplace(threads);
  }
  template <class F>
  void run(const F& f) {
    if (arena_)
      arena_->execute(f);
    else
      f();
  }

 private:
  std::optional<tbb::task_arena> arena_;
};

// The rays of one call in batches. They run as a pipeline: traced in parallel, then one at a
// time, in batch order, their early arrivals added to the grid, their image-source proposals to
// the reduction's list, their late field and tallies to the totals, and their buffers released.
// At most `live` batches are in flight, so memory follows the thread count, not the rays; batch i
// uses buffer slot i mod live (the last stage is in order, so batch i has left before batch
// i + live enters), reused without fresh pages. The sums run in batch order, as one pass over all
// batches would: the bytes do not depend on the thread count. No thread waits at a barrier between
// groups of batches, and the in-order work overlaps the tracing.
class RayBatches {
 public:
  RayBatches(const Context& ctx, LateField& late, EarlyGrid* grid, SecondaryCalibration* calibration,
             WeightWindow* window)
      : ctx_(ctx),
        late_(late),
        grid_(grid),
        calibration_(calibration),
        window_(window),
        batchSize_(static_cast<std::uint64_t>(ctx.config->batchRays)),
        batches_(static_cast<std::size_t>((ctx.config->rays + batchSize_ - 1) / batchSize_)) {}

  // Every batch; with the weight window, its pilot (the first eighth) first, then the rest with
  // the pilot's means.
  void traceAll() {
    const std::size_t count = batches_.size();
    if (!window_) return trace(0, count, false);
    const std::size_t pilot = std::min(count, std::max<std::size_t>(1, count / 8));
    trace(0, pilot, true);
    window_->finish();
    trace(pilot, count, false);
  }
  std::vector<BatchResult>& batches() { return batches_; }
  std::vector<SpecularPath> takeProposed() { return std::move(proposed_); }
  void addStats(PropagationStats& s) const {
    for (const BatchResult& b : batches_) {
      s.closestHitRays += b.stats.closestHitRays;
      s.shadowRays += b.stats.shadowRays;
      s.validationRays += b.stats.validationRays;
      s.candidatesTested += b.stats.candidatesTested;
      s.splitRays += b.stats.splitRays;
    }
  }

 private:
  void trace(std::size_t first, std::size_t last, bool pilot) {
    const std::size_t live = std::min<std::size_t>(
        last - first, 4 * static_cast<std::size_t>(std::max(1, tbb::this_task_arena::max_concurrency())));
    if (live == 0) return;
    lateBuffers_.assign(live, {});
    tallyBuffers_.assign(live, {});
    std::size_t next = first;
    tbb::parallel_pipeline(
        live, tbb::make_filter<void, std::size_t>(tbb::filter_mode::serial_in_order,
                                                  [&](tbb::flow_control& control) -> std::size_t {
                                                    if (next == last) {
                                                      control.stop();
                                                      return 0;
                                                    }
                                                    return next++;
                                                  }) &
                  tbb::make_filter<std::size_t, std::size_t>(tbb::filter_mode::parallel,
                                                             [&](std::size_t i) {
                                                               traceOne(i, i % live, pilot);
                                                               return i;
                                                             }) &
                  tbb::make_filter<std::size_t, void>(tbb::filter_mode::serial_in_order,
                                                      [&](std::size_t i) { reduceOne(i, i % live, pilot); }));
  }

  // The parallel stage: batch i traced into its slot's buffers.
  void traceOne(std::size_t i, std::size_t slot, bool pilot) {
    BatchResult& out = batches_[i];
    out.late.swap(lateBuffers_[slot]);
    out.late.assign(late_.energy.size(), 0.0);
    if (calibration_) {
      out.tallies.swap(tallyBuffers_[slot]);
      out.tallies.assign(calibration_->emptyTallies().size(), 0.0);
    }
    if (pilot) out.pilot = window_->emptyTallies();
    const std::uint64_t rays = ctx_.config->rays;
    traceBatch(ctx_, i * batchSize_, std::min<std::uint64_t>(rays, (i + 1) * batchSize_), scratch_.local(), out);
    // Sorted here, in parallel, so that the reduction only merges.
    if (!grid_)
      std::stable_sort(out.early.begin(), out.early.end(),
                       [](const Arrival& a, const Arrival& b) { return a.delaySeconds < b.delaySeconds; });
  }

  // The in-order stage: batch i into the totals, its buffers back to the slot.
  void reduceOne(std::size_t i, std::size_t slot, bool pilot) {
    BatchResult& out = batches_[i];
    if (grid_) {
      grid_->add(out.early);
      Arrivals().swap(out.early);
    }
    proposed_.insert(proposed_.end(), out.specular.begin(), out.specular.end());
    std::vector<SpecularPath>().swap(out.specular);
    if (proposed_.size() > 2 * proposedDistinct_ + 4096) {
      uniqueBySequence(proposed_);
      proposedDistinct_ = proposed_.size();
    }
    for (std::size_t k = 0; k < late_.energy.size(); ++k) late_.energy[k] += out.late[k];
    out.late.swap(lateBuffers_[slot]);
    if (calibration_) {
      calibration_->reduce(out.tallies);
      out.tallies.swap(tallyBuffers_[slot]);
    }
    if (pilot) {
      window_->reduce(out.pilot);
      std::vector<double>().swap(out.pilot);
    }
  }

  const Context& ctx_;
  LateField& late_;
  EarlyGrid* grid_;
  SecondaryCalibration* calibration_;
  WeightWindow* window_;
  std::uint64_t batchSize_;
  std::vector<BatchResult> batches_;
  tbb::enumerable_thread_specific<Scratch> scratch_;
  std::vector<SpecularPath> proposed_;  // the rays' image-source proposals, compacted as they come
  std::size_t proposedDistinct_ = 0;
  std::vector<std::vector<double>> lateBuffers_, tallyBuffers_;
};

// The image-source paths as arrivals, sorted by delay: each plane sequence once (canonical
// order), then each image once (sequences through an edge or a corner, (x, y) and (y, x), give
// the same image and the same physical path; the canonical, smaller, sequence is kept).
Arrivals distinctSpecularArrivals(std::vector<SpecularPath> specular, const Context& ctx, PropagationStats& stats) {
  uniqueBySequence(specular);
  std::vector<std::size_t> byLength(specular.size());
  std::iota(byLength.begin(), byLength.end(), std::size_t{0});
  std::stable_sort(byLength.begin(), byLength.end(), [&](std::size_t a, std::size_t b) {
    return specular[a].arrival.delaySeconds < specular[b].arrival.delaySeconds;
  });
  const double imageTol = 1e-6;  // metres
  std::vector<char> duplicate(specular.size(), 0);
  for (std::size_t i = 0; i < byLength.size(); ++i) {
    const SpecularPath& a = specular[byLength[i]];
    for (std::size_t j = i + 1; j < byLength.size(); ++j) {
      const SpecularPath& b = specular[byLength[j]];
      if ((b.arrival.delaySeconds - a.arrival.delaySeconds) * ctx.c > imageTol) break;
      if ((a.image - b.image).norm() > imageTol) continue;
      duplicate[b.sequence < a.sequence ? byLength[i] : byLength[j]] = 1;
    }
  }
  Arrivals arrivals;
  for (std::size_t i = 0; i < specular.size(); ++i) {
    if (duplicate[i] || specular[i].arrival.delaySeconds >= ctx.config->durationSeconds) continue;
    arrivals.push_back(specular[i].arrival);
    ++stats.specularPaths;
  }
  std::stable_sort(arrivals.begin(), arrivals.end(),
                   [](const Arrival& a, const Arrival& b) { return a.delaySeconds < b.delaySeconds; });
  return arrivals;
}

// The secondary sources' level, per band and time, calibrated to the sphere's: the late field and
// the early statistical arrivals.
void calibrateLevels(const SecondaryCalibration& calibration, LateField& late,
                     const std::vector<Arrivals*>& statistical) {
  for (int i = 0; i < late.binCount; ++i) {
    const double t = late.startSeconds + (i + 0.5) * late.binSeconds;
    for (int d = 0; d < LateField::kDirectionBins; ++d)
      for (int b = 0; b < kBands; ++b) late.at(i, d, b) *= calibration.factor(b, t);
  }
  for (Arrivals* arrivals : statistical)
    for (Arrival& a : *arrivals)
      for (int b = 0; b < kBands; ++b)
        a.energy[b] = static_cast<float>(a.energy[b] * calibration.factor(b, a.delaySeconds));
}

// Runs sorted by delay merged into one, stably over the runs' order. The merge is cut into pieces
// at delays taken from the quantiles of the largest run; a piece holds every arrival with delay in
// [edge p, edge p+1), so equal delays never straddle pieces and each piece is sorted on its own
// (stably, its part of every run copied in run order), in parallel.
Arrivals mergeByDelay(const std::vector<const Arrivals*>& runs, Threads& threads) {
  std::size_t total = 0;
  const Arrivals* largest = runs[0];
  for (const Arrivals* r : runs) {
    total += r->size();
    if (r->size() > largest->size()) largest = r;
  }
  const std::size_t pieces = std::clamp<std::size_t>(total / 1024, 1, 4096);
  std::vector<double> edges(pieces + 1);
  edges.front() = -std::numeric_limits<double>::infinity();
  edges.back() = std::numeric_limits<double>::infinity();
  for (std::size_t p = 1; p < pieces; ++p) edges[p] = (*largest)[p * largest->size() / pieces].delaySeconds;
  auto startOf = [](const Arrivals& run, double edge) {
    return static_cast<std::size_t>(
        std::lower_bound(run.begin(), run.end(), edge, [](const Arrival& a, double d) { return a.delaySeconds < d; }) -
        run.begin());
  };
  Arrivals all(total);
  threads.run([&] {
    tbb::parallel_for(std::size_t{0}, pieces, [&](std::size_t p) {
      std::size_t offset = 0;
      for (const Arrivals* r : runs) offset += startOf(*r, edges[p]);
      const auto first = all.begin() + static_cast<std::ptrdiff_t>(offset);
      auto out = first;
      for (const Arrivals* r : runs)
        out = std::copy(r->begin() + static_cast<std::ptrdiff_t>(startOf(*r, edges[p])),
                        r->begin() + static_cast<std::ptrdiff_t>(startOf(*r, edges[p + 1])), out);
      std::stable_sort(first, out, [](const Arrival& a, const Arrival& b) { return a.delaySeconds < b.delaySeconds; });
    });
  });
  return all;
}

}  // namespace

Propagation propagate(const AcousticScene& scene, const Source& source, const Vec3& receiverWorld,
                      const PropagationConfig& config) {
  validate(config);
  const auto start = std::chrono::steady_clock::now();
  Propagation result;
  result.speedOfSound = speedOfSound(config.air.temperatureC);
  result.late = emptyLateField(config);
  CallState call;
  setUp(call, scene, source, receiverWorld, config, result);
  const Context& ctx = call.ctx;
  if (config.direct) addDirect(ctx, result.arrivals);

  // The rays, then the exhaustive image sources, in the config's threads.
  Threads threads(config.threads);
  std::optional<EarlyGrid> grid;
  if (config.earlyBinSeconds > 0)
    grid.emplace(config.earlyBinSeconds, config.earlyDirectionCells,
                 std::min(config.splitTimeSeconds, config.durationSeconds));
  RayBatches rays(ctx, result.late, grid ? &*grid : nullptr, call.calibration ? &*call.calibration : nullptr,
                  call.window ? &*call.window : nullptr);
  std::vector<SpecularPath> specular;
  Arrivals diffracted;
  threads.run([&] {
    rays.traceAll();
    specular = enumerateSpecular(ctx, result.stats);
    if (config.diffraction) diffracted = diffractedArrivals(ctx, result.stats);
  });
  rays.addStats(result.stats);
  std::vector<SpecularPath> proposed = rays.takeProposed();
  specular.insert(specular.end(), proposed.begin(), proposed.end());
  std::vector<SpecularPath>().swap(proposed);
  const Arrivals specularArrivals = distinctSpecularArrivals(std::move(specular), ctx, result.stats);

  // The statistical arrivals (merged per cell, or per batch as traced), calibrated.
  Arrivals merged;
  std::vector<Arrivals*> statistical;
  if (grid) {
    merged = grid->arrivals(config.seed);
    grid.reset();
    statistical.push_back(&merged);
  } else {
    for (BatchResult& b : rays.batches()) statistical.push_back(&b.early);
  }
  if (call.calibration) {
    call.calibration->finish();
    calibrateLevels(*call.calibration, result.late, statistical);
  }

  // All arrivals sorted by delay, stably over the order direct, statistical, image sources, diffracted.
  std::vector<const Arrivals*> runs{&result.arrivals};
  runs.insert(runs.end(), statistical.begin(), statistical.end());
  runs.push_back(&specularArrivals);
  runs.push_back(&diffracted);
  result.arrivals = mergeByDelay(runs, threads);
  smoothLateField(result.late, config.lateSmoothing);
  result.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace bv::sim

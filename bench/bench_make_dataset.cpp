// make-dataset's throughput, today's defaults against the method before them, interleaved in one
// process on the same machine: samples per second of generateShard (scene, propagation, two-ear
// rendering, recording, camera, files) on the default office with the shipped calibrated config,
// all threads.
//  - before: a 0.15 m receiver sphere, 20 000 rays, the late field unsmoothed and every early
//    arrival kept (no merging grid), the method when issue 13 was filed (as far as config keys
//    can bring it back; the code's other speed-ups since apply to it too);
//  - today:  the defaults (a 0.3 m sphere, shrunk near surfaces, the late field smoothed, 7 000
//    rays), which reach every error of "before" in the office (tail level, early, tail and late
//    L2) in about a third of its propagation time (bench_time_to_error);
//  - 14 000 rays: today's at the ray count before it halved, the accuracy bought back with time;
//  - roulette: today's with Russian roulette from -20 dB (roulette_db), which reaches today's office
//    tail error in about 0.6 of its time but not the shoebox's (bench_time_to_error): not a default.
// Each round makes a fresh dataset of each kind in a temporary folder; the best round counts.
// Usage: bv_bench_make_dataset [samples per dataset (default 12)] [rounds (default 3)]
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "bv/dataset/generator.h"
#include "bv/sim/defaults.h"

namespace {

using namespace bv;

// The shipped calibrated config with these top-level keys set (replacing any it has).
std::string withKeys(const std::string& config, const nlohmann::json& keys) {
  nlohmann::json j = nlohmann::json::parse(config);
  j.update(keys);
  return j.dump();
}

}  // namespace

int main(int argc, char** argv) {
  const std::uint64_t samples = argc > 1 ? std::strtoull(argv[1], nullptr, 10) : 12;
  const int rounds = argc > 2 ? std::atoi(argv[2]) : 3;
  const std::string today = sim::shippedCalibratedConfig();
  struct Kind {
    const char* name;
    std::string config;
    double best = 0;
  };
  std::vector<Kind> kinds = {
      {"before",
       withKeys(today, {{"rays", 20000}, {"receiver_radius_m", 0.15}, {"late_smoothing", 0.0}, {"early_bin_s", 0.0}})},
      {"today", today},
      {"14k", withKeys(today, {{"rays", 14000}})},
      {"roulette", withKeys(today, {{"roulette_db", -20}})}};
  const std::filesystem::path root =
      std::filesystem::temp_directory_path() / ("bv_bench_make_dataset-" + std::to_string(::getpid()));
  for (int round = 0; round < rounds; ++round) {
    for (Kind& kind : kinds) {
      dataset::GeneratorOptions o;
      o.samples = samples;
      o.configText = kind.config;
      o.configSource = std::string("<") + kind.name + ">";
      const std::string out = (root / (std::to_string(round) + "-" + kind.name)).string();
      const dataset::GeneratorTimings t = dataset::generateShard(o, out, dataset::Shard{});
      const double rate = static_cast<double>(t.generated) / t.wallSeconds;
      kind.best = std::max(kind.best, rate);
      std::printf(
          "round %d %-8s: %llu samples in %.1f s, %.2f samples/s (propagation %.1f s, synthesis %.1f s, camera %.1f s, "
          "files %.1f s)\n",
          round, kind.name, static_cast<unsigned long long>(t.generated), t.wallSeconds, rate, t.propagationSeconds,
          t.synthesisSeconds, t.cameraSeconds, t.ioSeconds);
      std::error_code ec;
      std::filesystem::remove_all(out, ec);
    }
  }
  std::error_code ec;
  std::filesystem::remove_all(root, ec);
  std::printf("make-dataset, default office, calibrated config, all threads, best of %d rounds:\n", rounds);
  std::printf("  before   (0.15 m sphere, 20 000 rays, unsmoothed, unmerged): %.2f samples/s\n", kinds[0].best);
  std::printf("  today    (0.3 m sphere, smoothed, merged, 7 000 rays):        %.2f samples/s\n", kinds[1].best);
  std::printf("  today at 14 000 rays:                                       %.2f samples/s\n", kinds[2].best);
  std::printf("  roulette (today + roulette_db -20):                         %.2f samples/s\n", kinds[3].best);
  std::printf(
      "  ratio today / before: %.2f (goal 2, issue 13; every office error of before met or bettered), "
      "14 000 rays / before: %.2f, roulette / before: %.2f\n",
      kinds[1].best / kinds[0].best, kinds[2].best / kinds[0].best, kinds[3].best / kinds[0].best);
  return 0;
}

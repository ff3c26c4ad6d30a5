// The cost of first-order edge diffraction (PropagationConfig::diffraction) on the default office,
// measured in one run against propagate() without it: the bench office's pose (seed 1) and the
// pose of the time-to-error study (office seed 7, 4.093, 0.737, 0.300, heading 15.7 degrees).
// Repetitions interleave the two settings; medians. Prints per pose the scene's wedges, the edges
// that diffract, the arrivals they add, the propagation time with and without, and their ratio
// (the default is on only where it costs at most 20 %), and the same for the omnidirectional
// impulse response's synthesis. Usage: bv_bench_diffraction [threads (default 1)] [repetitions (default 7)]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "bv/core/config.h"
#include "bv/scenes/generator.h"
#include "bv/sim/propagation.h"
#include "bv/sim/sim_config.h"
#include "bv/sim/synthesis.h"

#include "bench_office.h"

namespace {

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

struct Case {
  const char* name;
  bv::scenes::Scene scene;
  bv::RigPose pose;
};

}  // namespace

int main(int argc, char** argv) {
  using namespace bv;
  const int threads = argc > 1 ? std::atoi(argv[1]) : 1;
  const int repetitions = argc > 2 ? std::max(1, std::atoi(argv[2])) : 7;
  const sim::SimConfig config = sim::parseSimConfig(ConfigNode::empty("<defaults>"));

  std::vector<Case> cases;
  {
    bench::Office o = bench::defaultOffice();
    cases.push_back({"bench office (seed 1)", std::move(o.scene), o.pose});
    RigPose pose;
    pose.headWorld = Vec3(4.093, 0.737, 0.300);
    pose.yawRadians = degToRad(15.7);
    cases.push_back({"office seed 7, the study's pose",
                     scenes::buildScene(scenes::generateFloorPlan(scenes::OfficeParams{}, 7)), pose});
  }
  const sim::EmbreeDevice device;
  std::printf("threads %d, %d repetitions each, interleaved; median times\n", threads, repetitions);
  for (const Case& c : cases) {
    const sim::AcousticScene acoustic(device, c.scene);
    const sim::Source speaker = sim::speakerAt(config, c.pose);
    sim::PropagationConfig pc = config.propagation;
    pc.threads = threads;
    const auto frames = static_cast<std::size_t>(std::ceil(pc.durationSeconds * config.synthesis.sampleRate));
    std::vector<double> trace[2], synth[2];
    std::size_t arrivals[2] = {0, 0}, diffracted = 0;
    sim::PropagationStats stats;
    for (int rep = 0; rep < repetitions; ++rep)
      for (int on = 0; on < 2; ++on) {
        pc.diffraction = on == 1;
        const sim::Propagation p = sim::propagate(acoustic, speaker, c.pose.headWorld, pc);
        const double t0 = now();
        const sim::AudioBuffer ir = sim::synthesizeImpulseResponse(p, config.synthesis, frames, pc.seed);
        synth[on].push_back(now() - t0);
        trace[on].push_back(p.stats.seconds);
        arrivals[on] = p.arrivals.size();
        if (on) {
          stats = p.stats;
          diffracted =
              static_cast<std::size_t>(std::count_if(p.arrivals.begin(), p.arrivals.end(), [](const sim::Arrival& a) {
                return a.kind == sim::ArrivalKind::Diffracted;
              }));
        }
      }
    const double off = median(trace[0]), with = median(trace[1]);
    std::printf(
        "%s: %zu triangles, %zu wedges; %llu diffract (%llu visibility rays), %zu diffracted arrivals (%zu -> %zu in "
        "all)\n",
        c.name, c.scene.triangleCount(), acoustic.wedges().size(),
        static_cast<unsigned long long>(stats.diffractingEdges), static_cast<unsigned long long>(stats.diffractionRays),
        diffracted, arrivals[0], arrivals[1]);
    std::printf("  propagation: %.4f s without, %.4f s with diffraction: ratio %.3f\n", off, with, with / off);
    std::printf("  synthesis:   %.4f s without, %.4f s with: ratio %.3f; propagation + synthesis ratio %.3f\n",
                median(synth[0]), median(synth[1]), median(synth[1]) / median(synth[0]),
                (with + median(synth[1])) / (off + median(synth[0])));
  }
  return 0;
}

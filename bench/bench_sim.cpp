// The acoustic renderer against bare Embree, in one run on the same scene and thread count:
//  (a) a bare closest-hit loop over random rays from the head (the ray tracer's batch interface,
//      rays generated outside the timed region),
//  (b) the full renderer (propagate + synthesizeImpulseResponse) on the default office at the
//      default quality.
// Prints rays per second of both and their ratio (goal >= 0.7, issue 13), time per simulated pose and the
// tracing / synthesis split. The renderer issues two kinds of queries: closest hits (bounces) and
// occlusion tests (diffuse-rain shadow rays, image-source validation), which are cheaper; bare
// Embree is timed on both, and the headline ratio compares the renderer's tracing time with the
// time bare Embree needs for the same mix of queries (so cheap shadow rays are not counted as if
// they were closest hits). A second closest-hit baseline starts its rays on surfaces, as the
// renderer's bounce rays do. Usage: bv_bench_sim [threads (0 = all)] [repetitions]
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "bv/core/math.h"
#include "bv/core/rng.h"
#include "bv/sim/camera.h"
#include "bv/sim/propagation.h"
#include "bv/sim/sim_config.h"
#include "bv/sim/synthesis.h"

#include "bench_office.h"

namespace {

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

int main(int argc, char** argv) {
  using namespace bv;
  const int threads = argc > 1 ? std::atoi(argv[1]) : 0;
  const int repetitions = argc > 2 ? std::max(1, std::atoi(argv[2])) : 3;
  std::unique_ptr<tbb::global_control> limit;
  if (threads > 0) limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, threads);

  const bench::Office office = bench::defaultOffice();
  const scenes::Scene& scene = office.scene;
  const RigPose& pose = office.pose;
  const sim::SimConfig config = sim::parseSimConfig(ConfigNode::empty("<defaults>"));
  sim::PropagationConfig pc = config.propagation;
  pc.threads = threads;

  const sim::EmbreeDevice device;
  const sim::AcousticScene acoustic(device, scene);
  std::printf("scene %s: %zu triangles, %zu planes; pose (%.2f, %.2f, %.2f); threads %d\n", scene.name.c_str(),
              scene.triangleCount(), acoustic.planes().size(), pose.headWorld.x(), pose.headWorld.y(),
              pose.headWorld.z(), threads);

  // (a) bare Embree: incoherent rays from the head, in batches of the renderer's size.
  const std::size_t rayCount = 2'000'000, batch = static_cast<std::size_t>(pc.batchRays);
  std::vector<sim::TraceRay> rays(rayCount);
  Rng rng = Rng::keyed(99, 1);
  for (sim::TraceRay& r : rays) {
    Vec3 d(rng.normal(), rng.normal(), rng.normal());
    r.origin = pose.headWorld.cast<float>();
    r.direction = d.normalized().cast<float>();
  }
  std::vector<sim::TraceHit> hits(rayCount);
  double bare = 0;
  for (int rep = 0; rep < repetitions; ++rep) {
    const double t0 = now();
    tbb::parallel_for(std::size_t{0}, (rayCount + batch - 1) / batch, [&](std::size_t i) {
      const std::size_t begin = i * batch, n = std::min(batch, rayCount - begin);
      acoustic.tracer().closestHits(rays.data() + begin, hits.data() + begin, n);
    });
    bare = std::max(bare, rayCount / (now() - t0));
  }

  // (a'') bare Embree closest hit from surfaces: from each hit point above into a random direction
  // of the hemisphere it faces, like the renderer's bounce rays (which start on walls and trace
  // slower than rays from the middle of a room).
  std::vector<sim::TraceRay> bounces;
  bounces.reserve(rayCount);
  for (std::size_t i = 0; i < rayCount; ++i) {
    if (!hits[i].hit()) continue;
    Vec3f n = hits[i].geometricNormal.normalized();
    if (n.dot(rays[i].direction) > 0) n = -n;
    Vec3f d(static_cast<float>(rng.normal()), static_cast<float>(rng.normal()), static_cast<float>(rng.normal()));
    d.normalize();
    if (d.dot(n) < 0) d = -d;
    sim::TraceRay r;
    r.origin = rays[i].origin + hits[i].t * rays[i].direction + 1e-4f * n;
    r.direction = d;
    bounces.push_back(r);
  }
  std::vector<sim::TraceHit> bounceHits(bounces.size());
  double bareSurface = 0;
  for (int rep = 0; rep < repetitions; ++rep) {
    const double t0 = now();
    tbb::parallel_for(std::size_t{0}, (bounces.size() + batch - 1) / batch, [&](std::size_t i) {
      const std::size_t begin = i * batch, n = std::min(batch, bounces.size() - begin);
      acoustic.tracer().closestHits(bounces.data() + begin, bounceHits.data() + begin, n);
    });
    bareSurface = std::max(bareSurface, bounces.size() / (now() - t0));
  }

  // (a') bare Embree occlusion: segments between pairs of the hit points above (shadow-ray-like).
  std::vector<sim::TraceRay> shadows;
  shadows.reserve(rayCount);
  for (std::size_t i = 0; i + 1 < rayCount; i += 1) {
    if (!hits[i].hit() || !hits[(i * 7919 + 1) % rayCount].hit()) continue;
    const std::size_t j = (i * 7919 + 1) % rayCount;
    const Vec3f a = rays[i].origin + hits[i].t * rays[i].direction, b = rays[j].origin + hits[j].t * rays[j].direction;
    sim::TraceRay r;
    r.origin = a;
    r.direction = b - a;
    r.tNear = 1e-4f;
    r.tFar = 1.0f - 1e-4f;
    shadows.push_back(r);
  }
  std::vector<std::uint8_t> blocked(shadows.size());
  double bareOcclusion = 0;
  for (int rep = 0; rep < repetitions; ++rep) {
    const double t0 = now();
    tbb::parallel_for(std::size_t{0}, (shadows.size() + batch - 1) / batch, [&](std::size_t i) {
      const std::size_t begin = i * batch, n = std::min(batch, shadows.size() - begin);
      acoustic.tracer().occluded(shadows.data() + begin, blocked.data() + begin, n);
    });
    bareOcclusion = std::max(bareOcclusion, shadows.size() / (now() - t0));
  }

  // (b) the renderer.
  const sim::Source speaker = sim::speakerAt(config, pose);
  const auto frames = static_cast<std::size_t>(std::ceil(pc.durationSeconds * config.synthesis.sampleRate));
  double bestTrace = 1e30, bestSynth = 1e30, renderer = 0;
  sim::PropagationStats stats;
  std::size_t arrivals = 0;
  for (int rep = 0; rep < repetitions; ++rep) {
    const sim::Propagation p = sim::propagate(acoustic, speaker, pose.headWorld, pc);
    const double t0 = now();
    const sim::AudioBuffer ir = sim::synthesizeImpulseResponse(p, config.synthesis, frames, pc.seed);
    const double synth = now() - t0;
    if (p.stats.seconds < bestTrace) {
      bestTrace = p.stats.seconds;
      stats = p.stats;
      renderer = p.stats.embreeQueries() / p.stats.seconds;
      arrivals = p.arrivals.size();
    }
    bestSynth = std::min(bestSynth, synth);
  }
  const double total = bestTrace + bestSynth;
  const double occlusionQueries = static_cast<double>(stats.shadowRays + stats.validationRays);
  const double bareSeconds = stats.closestHitRays / bare + occlusionQueries / bareOcclusion;
  const double bareSurfaceSeconds = stats.closestHitRays / bareSurface + occlusionQueries / bareOcclusion;
  std::printf("bare Embree closest hit : %.2f M rays/s from the head, %.2f M rays/s from surfaces\n", bare / 1e6,
              bareSurface / 1e6);
  std::printf("bare Embree occlusion   : %.2f M rays/s\n", bareOcclusion / 1e6);
  std::printf(
      "renderer (all queries)  : %.2f M rays/s (%llu bounce + %llu shadow + %llu validation rays, %llu rays from the "
      "speaker)\n",
      renderer / 1e6, static_cast<unsigned long long>(stats.closestHitRays),
      static_cast<unsigned long long>(stats.shadowRays), static_cast<unsigned long long>(stats.validationRays),
      static_cast<unsigned long long>(pc.rays));
  std::printf(
      "ratio renderer / bare   : %.2f (goal >= 0.7): bare Embree would trace the renderer's queries in %.3f s, "
      "the renderer took %.3f s\n",
      bareSeconds / bestTrace, bareSeconds, bestTrace);
  std::printf("ratio renderer / bare, bounce rays from surfaces as the renderer's are: %.2f (bare: %.3f s)\n",
              bareSurfaceSeconds / bestTrace, bareSurfaceSeconds);
  std::printf(
      "  (all queries counted as closest hits: %.2f; closest hits alone: %.2f M rays/s in the renderer's time)\n",
      renderer / bare, stats.closestHitRays / bestTrace / 1e6);
  std::printf("arrivals %zu, specular paths %llu (of %llu candidate sequences)\n", arrivals,
              static_cast<unsigned long long>(stats.specularPaths),
              static_cast<unsigned long long>(stats.candidatesTested));
  std::printf(
      "time per simulated pose: %.3f s = tracing %.3f s + synthesis %.3f s (%.0f %% tracing); %.2f us per output frame "
      "(%zu frames)\n",
      total, bestTrace, bestSynth, 100 * bestTrace / total, 1e6 * total / frames, frames);
  std::printf("ratio synthesis / tracing: %.2f\n", bestSynth / bestTrace);

  // (c) the camera's primary rays (the default 1280 x 720 frame from the rig's camera, one row a
  // batch as renderCamera traces them), traced as coherent packets and as incoherent rays,
  // interleaved; the hits must agree.
  const sim::CameraConfig cam;  // the defaults
  const Vec3 eye = config.rig.cameraWorld(pose);
  const Eigen::Matrix3d axes = worldFromRig(pose).linear();
  const double tanH = std::tan(degToRad(cam.hfovDeg) / 2), tanV = std::tan(degToRad(cam.vfovDeg) / 2);
  const auto pixels = static_cast<std::size_t>(cam.width) * cam.height;
  std::vector<sim::TraceRay> primary(pixels);
  for (int r = 0; r < cam.height; ++r)
    for (int c = 0; c < cam.width; ++c) {
      sim::TraceRay& ray = primary[static_cast<std::size_t>(r) * cam.width + c];
      const double px = 2.0 * (c + 0.5) / cam.width - 1.0, py = 1.0 - 2.0 * (r + 0.5) / cam.height;
      ray.origin = eye.cast<float>();
      ray.direction = (axes * Vec3(1.0, -px * tanH, py * tanV)).cast<float>();
      ray.tFar = static_cast<float>(cam.maxRangeM);
    }
  std::vector<sim::TraceHit> camHits[2] = {std::vector<sim::TraceHit>(pixels), std::vector<sim::TraceHit>(pixels)};
  double camBest[2] = {1e30, 1e30};
  for (int rep = 0; rep < repetitions; ++rep)
    for (int coherent = 0; coherent < 2; ++coherent) {
      const double t0 = now();
      tbb::parallel_for(0, cam.height, [&](int r) {
        const std::size_t begin = static_cast<std::size_t>(r) * cam.width;
        acoustic.tracer().closestHits(primary.data() + begin, camHits[coherent].data() + begin, cam.width,
                                      coherent == 1);
      });
      camBest[coherent] = std::min(camBest[coherent], now() - t0);
    }
  std::size_t differ = 0;
  for (std::size_t i = 0; i < pixels; ++i)
    differ += camHits[0][i].triangle != camHits[1][i].triangle || camHits[0][i].t != camHits[1][i].t;
  std::printf(
      "camera %d x %d primary rays: incoherent %.1f ms, coherent %.1f ms (ratio %.2f); %zu of %zu hits differ\n",
      cam.width, cam.height, 1e3 * camBest[0], 1e3 * camBest[1], camBest[0] / camBest[1], differ, pixels);
  return 0;
}

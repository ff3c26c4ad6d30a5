// Speed of the scenes module. Target: generating a 20-room office takes well under a second.
// Baselines in the same run: a 4-room office, and building the mesh of a ready plan. Export: a
// 200-room open plan (about 170,000 triangles) as glb and gltf (tinygltf) against obj (assimp),
// the sidecar included in each.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "bv/scenes/generator.h"
#include "bv/scenes/mesh_io.h"
#include "bv/scenes/poses.h"

namespace {

void BM_GenerateOffice(benchmark::State& state) {
  bv::scenes::OfficeParams p;
  p.preset = "office";
  p.rooms = static_cast<int>(state.range(0));
  bv::scenes::MaterialLibrary::shipped();  // loaded once, outside the timing
  std::uint64_t seed = 0;
  std::size_t triangles = 0;
  for (auto _ : state) {
    const bv::scenes::Scene s = bv::scenes::generateOffice(p, seed++);
    triangles = s.triangleCount();
    benchmark::DoNotOptimize(triangles);
  }
  state.counters["triangles"] = static_cast<double>(triangles);
}
BENCHMARK(BM_GenerateOffice)->Arg(4)->Arg(20)->Unit(benchmark::kMillisecond);

void BM_GenerateMixed(benchmark::State& state) {
  bv::scenes::OfficeParams p;
  p.preset = "mixed";
  p.rooms = 20;
  std::uint64_t seed = 0;
  for (auto _ : state) benchmark::DoNotOptimize(bv::scenes::generateOffice(p, seed++).triangleCount());
}
BENCHMARK(BM_GenerateMixed)->Unit(benchmark::kMillisecond);

void BM_BuildSceneOnly(benchmark::State& state) {
  bv::scenes::OfficeParams p;
  p.rooms = 20;
  const bv::scenes::FloorPlan plan = bv::scenes::generateFloorPlan(p, 1);
  for (auto _ : state) benchmark::DoNotOptimize(bv::scenes::buildScene(plan).triangleCount());
}
BENCHMARK(BM_BuildSceneOnly)->Unit(benchmark::kMillisecond);

void BM_ExportScene(benchmark::State& state, const char* extension) {
  bv::scenes::OfficeParams p;
  p.preset = "open-plan";
  p.rooms = 200;
  static const bv::scenes::Scene scene = bv::scenes::generateOffice(p, 1);
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("bv_bench_export_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string out = (dir / (std::string("scene") + extension)).string();
  for (auto _ : state) bv::scenes::exportScene(scene, out);
  std::filesystem::remove_all(dir);
  state.counters["triangles"] = static_cast<double>(scene.triangleCount());
}
BENCHMARK_CAPTURE(BM_ExportScene, glb, ".glb")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ExportScene, gltf, ".gltf")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ExportScene, obj, ".obj")->Unit(benchmark::kMillisecond);

void BM_SampleUniformPoses(benchmark::State& state) {
  bv::scenes::OfficeParams p;
  p.rooms = 20;
  const bv::scenes::Scene scene = bv::scenes::generateOffice(p, 1);
  const bv::scenes::SceneQuery query(scene);
  bv::scenes::PoseSamplerConfig c;
  c.count = 100;
  const bv::scenes::PoseSampler sampler(query, c);
  std::uint64_t seed = 0;
  for (auto _ : state) benchmark::DoNotOptimize(sampler.sample(seed++).size());
  state.SetItemsProcessed(state.iterations() * c.count);
}
BENCHMARK(BM_SampleUniformPoses)->Unit(benchmark::kMillisecond);

}  // namespace

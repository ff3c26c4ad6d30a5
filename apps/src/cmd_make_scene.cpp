// batvision make-scene: generate (or load) a scene, write its mesh and sidecar, and optionally a
// top-down plan picture with sampled rig poses.
//
//   batvision make-scene --preset office --seed 7 --out office.glb --preview plan.png
//   batvision make-scene --scene l-office --out l.obj
//   batvision make-scene --scene my_scan.ply --unit-scale 0.001 --default-material painted_plasterboard --out scan.glb
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "bv/core/error.h"
#include "bv/core/log.h"
#include "bv/scenes/generator.h"
#include "bv/scenes/load.h"
#include "bv/scenes/mesh_io.h"
#include "bv/scenes/poses.h"
#include "bv/scenes/preview.h"

#include "commands.h"

namespace bv::app {

namespace {

struct MakeSceneOptions {
  std::string preset = "office";
  std::string scene;
  std::uint64_t seed = 0;
  int rooms = 0;
  double density = 1.0;
  bool noJitter = false;
  std::string out;
  std::string preview;
  int poses = 24;
  std::string poseMode = "uniform";
  double clearance = scenes::PoseSamplerConfig{}.clearanceRadiusM;
  double headHeight = scenes::PoseSamplerConfig{}.headHeightM;  // also the rig's (sim::Rig{})
  ImportFlags import;
};

// The preview's pose sampler; it and the preview's name are checked when there is a preview.
scenes::PoseSamplerConfig previewPoseConfig(const MakeSceneOptions& o) {
  scenes::PoseSamplerConfig pc;
  pc.count = o.poses;
  pc.clearanceRadiusM = o.clearance;
  pc.headHeightM = o.headHeight;
  pc.stepM = std::min(pc.stepM, pc.clearanceRadiusM);
  if (o.poseMode == "trajectory")
    pc.mode = scenes::PoseSamplerConfig::Mode::Trajectory;
  else if (o.poseMode != "uniform")
    throw ConfigError("unknown pose mode '" + o.poseMode + "'", {"--pose-mode", "", "uniform or trajectory"});
  if (!o.preview.empty()) {
    pc.validate("--poses/--clearance/--head-height");
    const std::string ext = std::filesystem::path(o.preview).extension().string();
    if (ext != ".png" && ext != ".PNG")
      throw ConfigError("the plan picture is a PNG file", {o.preview, "--preview", "a name ending in .png"});
  }
  return pc;
}

// The scene to write: generated from the preset flags, or loaded from --scene (what its import
// dropped or defaulted is logged).
scenes::LoadedScene makeOrLoadScene(const MakeSceneOptions& o) {
  scenes::LoadedScene loaded;
  if (o.scene.empty()) {
    scenes::OfficeParams params;
    params.preset = o.preset;
    params.rooms = o.rooms;
    params.furnitureDensity = o.density;
    if (o.noJitter) params.jitter = scenes::MaterialJitter{};
    params.validate("--preset/--rooms/--density");
    loaded.plan = scenes::generateFloorPlan(params, o.seed);
    loaded.scene = scenes::buildScene(*loaded.plan);
  } else {
    loaded = scenes::loadSceneDetailed(o.scene, importOptions(o.import));
    const auto& rep = loaded.importReport;
    if (rep.degenerateDropped) log::warn("{}: dropped {} degenerate triangles", o.scene, rep.degenerateDropped);
    if (rep.nonTrianglePrimitives) log::warn("{}: ignored {} points/lines", o.scene, rep.nonTrianglePrimitives);
    for (const auto& [name, count] : rep.defaultedNames)
      log::warn("{}: {} triangles of '{}' got the default material", o.scene, count, name);
  }
  return loaded;
}

// The top-down plan picture with the poses `pc` samples.
void writePreview(const MakeSceneOptions& o, const scenes::Scene& scene, const scenes::PoseSamplerConfig& pc) {
  const scenes::SceneQuery query(scene);
  const std::vector<RigPose> poses = scenes::PoseSampler(query, pc).sample(o.seed);
  scenes::PreviewOptions po;
  po.poseRadiusM = o.clearance;
  scenes::writePlanPng(scenes::renderPlan(scene, poses, po),
                       "Plan of " + (scene.name.empty() ? o.out : scene.name) +
                           ": walls black, windows blue, doors brown, " + std::to_string(poses.size()) +
                           " rig poses red",
                       o.preview);
  log::info("wrote {} ({} poses)", o.preview, poses.size());
}

int runMakeScene(const MakeSceneOptions& o) {
  // Every option is checked before anything is written.
  const scenes::PoseSamplerConfig pc = previewPoseConfig(o);
  const scenes::LoadedScene loaded = makeOrLoadScene(o);
  const scenes::Scene& scene = loaded.scene;
  scenes::exportScene(scene, o.out);
  log::info("wrote {} ({} triangles, {} materials{}) and {}", o.out, scene.triangleCount(), scene.materials.size(),
            loaded.plan ? ", " + std::to_string(loaded.plan->rooms.size()) + " rooms, " +
                              std::to_string(loaded.plan->items.size()) + " items"
                        : std::string(),
            scenes::sidecarPath(o.out));
  if (!o.preview.empty()) writePreview(o, scene, pc);
  return 0;
}

}  // namespace

Command addMakeSceneCommand(CLI::App& app) {
  auto o = std::make_shared<MakeSceneOptions>();
  CLI::App* cmd = app.add_subcommand("make-scene", "Generate or convert a scene: mesh + sidecar (+ plan preview)");
  cmd->add_option("--preset", o->preset, "Generator preset: office, hallway, conference, open-plan, mixed")
      ->capture_default_str();
  cmd->add_option("--scene", o->scene,
                  "Instead of generating: a shipped scene (plate, shoebox, l-office), a .plan.json, a mesh file, "
                  "or preset:<name>?seed=N&rooms=M");
  cmd->add_option("--seed", o->seed, "Generator and pose seed")->capture_default_str()->check(nonNegativeInteger());
  cmd->add_option("--rooms", o->rooms, "Number of rooms (0: the preset's default)")->capture_default_str();
  cmd->add_option("--density", o->density, "Furniture density in [0, 2]")->capture_default_str();
  cmd->add_flag("--no-jitter", o->noJitter, "Use the library materials without domain randomisation");
  cmd->add_option("--out", o->out, "Output mesh (.glb, .gltf or .obj); the sidecar goes to <out>.scene.json")
      ->required();
  cmd->add_option("--preview", o->preview, "Top-down plan picture (.png) with sampled poses");
  cmd->add_option("--poses", o->poses, "Poses drawn in the preview")->capture_default_str();
  cmd->add_option("--pose-mode", o->poseMode, "uniform or trajectory")->capture_default_str();
  cmd->add_option("--clearance", o->clearance, "Pose clearance radius, metres")->capture_default_str();
  cmd->add_option("--head-height", o->headHeight, "Rig head centre above the floor, metres")->capture_default_str();
  addImportFlags(cmd, o->import);

  Run run = [o]() { return runMakeScene(*o); };
  return {cmd, run};
}

}  // namespace bv::app

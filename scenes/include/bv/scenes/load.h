#pragma once
// One way for every command to get a scene from a user's string.
//
//   "preset:office?seed=7&rooms=20&density=1.5"   the procedural generator (keys: seed, rooms,
//                                                  density, ceiling_min, ceiling_max,
//                                                  wall_thickness, jitter: a scale of the
//                                                  material randomisation's default bounds in
//                                                  [0, 3]; 0 turns it off)
//   "plate", "shoebox", "l-office"                 scenes shipped in scenes/data/scenes/
//   "rooms/my.plan.json"                           a hand-written floor plan (plan.h)
//   "meshes/office.glb" (.gltf .obj .ply .fbx .stl ...)   a mesh file, with its sidecar if present
//
// Shipped scenes: "plate" is a 20 m x 20 m rigid plate (material rigid_plate: scattering 0 and
// the low absorption of unpainted concrete) in the plane x = 2 m centred at (2, 0, 0), facing -x
// (one specular echo for a rig at the origin facing +x); "shoebox" a closed
// 6 x 4 x 3 m room [0, 6] x [0, 4] x [0, 3], all painted plasterboard; "l-office" a small furnished
// L-shaped office (two cells merged into one room).
#include <optional>
#include <string>
#include <vector>

#include "bv/scenes/mesh_io.h"
#include "bv/scenes/plan.h"
#include "bv/scenes/scene.h"

namespace bv::scenes {

struct LoadedScene {
  Scene scene;
  std::optional<FloorPlan> plan;  // for generated and plan-file scenes
  ImportReport importReport;      // for mesh files
};

// Throws ConfigError for a malformed preset spec, InputError/IoError for files.
LoadedScene loadSceneDetailed(const std::string& spec, const ImportOptions& importOptions = {});
Scene loadScene(const std::string& spec);

std::vector<std::string> shippedSceneNames();
// The file behind a shipped scene name, or "" when `name` is not one.
std::string shippedScenePath(const std::string& name);

// The shipped plate, as code (the shipped file is this scene exported; a test keeps them equal).
Scene makeShippedPlate();

}  // namespace bv::scenes

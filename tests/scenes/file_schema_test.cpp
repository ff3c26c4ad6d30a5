// The scene files' every key, from their own readers, against the values no key may hold
// (tests/config_schema.h): a floor plan, a material library, a material mapping and a mesh's
// sidecar, each walked from a small valid document through its arrays (rooms[0].lo, ...) by the
// reader that parses the file (readPlan, fromConfig, applySidecar).
#include <filesystem>
#include <fstream>

#include "bv/core/config.h"
#include "bv/scenes/materials.h"
#include "bv/scenes/mesh_io.h"
#include "bv/scenes/plan.h"

#include "../config_schema.h"
#include "../temp_dir.h"

namespace bv::scenes {
namespace {

// Every array a plan can hold, each with one element that sets every optional key.
const char* kPlan = R"({"format": "batvision-plan", "version": 1, "comment": "schema walk", "name": "walk",
  "rooms": [
    {"kind": "office", "lo": [0, 0], "hi": [4, 3], "ceiling_height_m": 2.7,
     "wall": "painted_plasterboard", "floor": "carpet_on_concrete", "ceiling": "acoustic_ceiling_tile"},
    {"kind": "corridor", "lo": [0, 3], "hi": [4, 5], "ceiling_height_m": 2.7,
     "wall": "painted_plasterboard", "floor": "carpet_on_concrete", "ceiling": "acoustic_ceiling_tile"}],
  "openings": [{"rooms": [0, 1], "u": [1, 2], "height_m": 2.1}],
  "panels": [{"room": 0, "side": "south", "u": [1, 2], "z": [0.9, 2.0], "label": "window", "material": "glass_window"}],
  "items": [{"room": 0, "label": "desk", "parts": [
    {"lo": [1, 0.1, 0.7], "hi": [2, 0.8, 0.74], "label": "desk", "material": "wood_laminate"}]}]})";

TEST(FileSchema, EveryPlanKeyHasARangeAndAType) {
  const MaterialLibrary& library = MaterialLibrary::shipped();
  testing::walkSchema(
      "walk.plan.json", [&](const ConfigNode& n) { (void)readPlan(n, library); }, {}, kPlan);
}

const char* kLibrary = R"({"format": "batvision-materials", "version": 1,
  "band_centres_hz": [125, 250, 500, 1000, 2000, 4000, 8000, 16000],
  "sources": {"book": "A. Author, A Book of Coefficients"},
  "materials": {"plaster": {"description": "a wall",
    "absorption": [0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1], "absorption_source": "book: plaster",
    "scattering": [0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1], "scattering_source": "book: plaster",
    "transmission": [0, 0, 0, 0, 0, 0, 0, 0], "transmission_source": "book: plaster",
    "albedo": 0.7, "albedo_source": "book: plaster"}}})";

TEST(FileSchema, EveryMaterialLibraryKeyHasARangeAndAType) {
  testing::walkSchema(
      "materials.json", [](const ConfigNode& n) { (void)MaterialLibrary::fromConfig(n); }, {}, kLibrary);
}

const char* kMapping = R"({"format": "batvision-material-mapping", "version": 1, "comment": "schema walk",
  "rules": [{"pattern": "glass", "material": "glass_window", "label": "window"}],
  "default": "painted_plasterboard"})";

TEST(FileSchema, EveryMaterialMappingKeyHasARangeAndAType) {
  const MaterialLibrary& library = MaterialLibrary::shipped();
  testing::walkSchema(
      "mapping.json", [&](const ConfigNode& n) { (void)MaterialMapping::fromConfig(n, library); }, {}, kMapping);
}

TEST(FileSchema, EverySidecarKeyHasARangeAndAType) {
  // The shipped plate (two triangles), imported without its sidecar; each bad sidecar applied to it.
  testing::TempDir dir;
  const std::filesystem::path shipped = std::filesystem::path(dataDirectory()) / "scenes";
  for (const char* f : {"plate.obj", "plate.mtl"}) std::filesystem::copy_file(shipped / f, dir.file(f));
  ImportOptions options;
  options.defaultMaterial = "concrete_wall";
  const Scene plate = importMesh(dir.file("plate.obj"), options);
  std::ifstream in(shipped / "plate.obj.scene.json");
  const std::string base((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  testing::walkSchema(
      "plate.obj.scene.json",
      [&](const ConfigNode& n) {
        Scene scene = plate;
        applySidecar(scene, n, "plate.obj");
      },
      {}, base);
}

}  // namespace
}  // namespace bv::scenes

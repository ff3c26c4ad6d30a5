#include "bv/scenes/load.h"

#include <cstdlib>
#include <set>
#include <sstream>

#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/scenes/generator.h"
#include "bv/scenes/materials.h"

namespace bv::scenes {
namespace {

bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

double number(const std::string& spec, const std::string& key, const std::string& value) {
  char* end = nullptr;
  const double v = std::strtod(value.c_str(), &end);
  if (value.empty() || *end != '\0') throw ConfigError("'" + value + "' is not a number", {spec, key, "a number"});
  return v;
}

LoadedScene loadPreset(const std::string& spec) {
  const std::string body = spec.substr(std::string("preset:").size());
  const auto q = body.find('?');
  OfficeParams params;
  params.preset = body.substr(0, q);
  std::uint64_t seed = 0;
  if (q != std::string::npos) {
    std::stringstream ss(body.substr(q + 1));
    std::string pair;
    std::set<std::string> seen;
    while (std::getline(ss, pair, '&')) {
      const auto eq = pair.find('=');
      if (eq == std::string::npos) throw ConfigError("expected key=value, found '" + pair + "'", {spec});
      const std::string key = pair.substr(0, eq), value = pair.substr(eq + 1);
      if (!seen.insert(key).second)
        throw ConfigError("the key appears twice in the scene spec", {spec, key, "each key once"});
      const double v = number(spec, key, value);
      if (key == "seed") {
        if (v < 0 || v != static_cast<double>(static_cast<std::uint64_t>(v)))
          throw ConfigError("seed must be a non-negative integer", {spec, key});
        seed = static_cast<std::uint64_t>(v);
      } else if (key == "rooms") {
        params.rooms = static_cast<int>(v);
        if (v != params.rooms) throw ConfigError("rooms must be an integer", {spec, key});
      } else if (key == "density")
        params.furnitureDensity = v;
      else if (key == "ceiling_min")
        params.ceilingMinM = v;
      else if (key == "ceiling_max")
        params.ceilingMaxM = v;
      else if (key == "wall_thickness")
        params.wallThicknessM = v;
      else if (key == "jitter") {
        // A scale of the default bounds: 0 off, 1 the default, up to 3 (domains beyond the training jitter).
        if (!(v >= 0 && v <= 3))
          throw ConfigError("jitter must be a scale of the default bounds in [0, 3]", {spec, key});
        params.jitter.absorptionRelative *= v;
        params.jitter.scatteringAbsolute *= v;
        params.jitter.albedoAbsolute *= v;
      } else
        throw ConfigError("unknown key",
                          {spec, key, "seed, rooms, density, ceiling_min, ceiling_max, wall_thickness, jitter"});
    }
  }
  params.validate(spec);
  LoadedScene out;
  out.plan = generateFloorPlan(params, seed);
  out.scene = buildScene(*out.plan);
  return out;
}

}  // namespace

std::vector<std::string> shippedSceneNames() {
  return {"plate", "shoebox", "l-office"};
}

std::string shippedScenePath(const std::string& name) {
  const std::string dir = dataDirectory() + "/scenes/";
  if (name == "plate") return dir + "plate.obj";
  if (name == "shoebox") return dir + "shoebox.plan.json";
  if (name == "l-office") return dir + "l_office.plan.json";
  return "";
}

Scene makeShippedPlate() {
  // The idealised rigid plate (scattering 0): the plate-echo acceptance test's scene.
  Scene s = makePlate(Vec3(2, 0, 0), Vec3(-1, 0, 0), 20.0, MaterialLibrary::shipped().get("rigid_plate"));
  s.name = "plate";
  return s;
}

LoadedScene loadSceneDetailed(const std::string& spec, const ImportOptions& importOptions) {
  if (spec.rfind("preset:", 0) == 0) return loadPreset(spec);
  std::string path = shippedScenePath(spec);
  if (path.empty()) path = spec;
  LoadedScene out;
  if (endsWith(path, ".plan.json")) {
    out.plan = readPlanFile(path, MaterialLibrary::shipped());
    out.scene = buildScene(*out.plan);
    return out;
  }
  if (!fileExists(path)) {
    // A bare preset name ("office", "office?seed=3") is what users type first: it means the preset,
    // unless a file of that name exists (checked above).
    const std::string name = spec.substr(0, spec.find('?'));
    for (const char* preset : {"office", "hallway", "conference", "open-plan", "mixed"})
      if (name == preset) return loadPreset("preset:" + spec);
    std::string names;
    for (const std::string& n : shippedSceneNames()) names += (names.empty() ? "" : ", ") + n;
    throw InputError("no such scene file",
                     {spec, "",
                      "a mesh or .plan.json file, a preset (office, hallway, conference, open-plan, mixed; "
                      "also as preset:<name>?seed=N), or one of " +
                          names});
  }
  out.scene = importMesh(path, importOptions, &out.importReport);
  return out;
}

Scene loadScene(const std::string& spec) {
  return loadSceneDetailed(spec).scene;
}

}  // namespace bv::scenes

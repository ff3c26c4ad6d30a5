// OfficeParams (generator.h): read from a config object and checked, each key that is off named.
#include <string>
#include <utility>

#include "bv/core/config.h"
#include "bv/core/error.h"
#include "bv/scenes/generator.h"

namespace bv::scenes {

OfficeParams OfficeParams::fromConfig(const ConfigNode& node) {
  OfficeParams p;
  p.preset = node.get("preset", p.preset);
  p.rooms = node.get("rooms", p.rooms);
  p.furnitureDensity = node.get("furniture_density", p.furnitureDensity);
  p.ceilingMinM = node.get("ceiling_min_m", p.ceilingMinM);
  p.ceilingMaxM = node.get("ceiling_max_m", p.ceilingMaxM);
  p.wallThicknessM = node.get("wall_thickness_m", p.wallThicknessM);
  const ConfigNode j = node.child("jitter");
  p.jitter.absorptionRelative = j.get("absorption_relative", p.jitter.absorptionRelative);
  p.jitter.scatteringAbsolute = j.get("scattering_absolute", p.jitter.scatteringAbsolute);
  p.jitter.albedoAbsolute = j.get("albedo_absolute", p.jitter.albedoAbsolute);
  p.validate(node.file(), node.path());
  return p;
}

void OfficeParams::validate(const std::string& source, const std::string& keyPath) const {
  auto fail = [&](const std::string& field, const std::string& message, const std::string& expected) {
    throw ConfigError(message, {source, keyPath.empty() ? field : keyPath + "." + field, expected});
  };
  if (preset != "office" && preset != "hallway" && preset != "conference" && preset != "open-plan" && preset != "mixed")
    fail("preset", "unknown preset '" + preset + "'", "one of office, hallway, conference, open-plan, mixed");
  if (rooms < 0 || rooms > 200) fail("rooms", "out of range", "0 (preset default) ... 200");
  if (!(furnitureDensity >= 0 && furnitureDensity <= 2)) fail("furniture_density", "out of range", "[0, 2]");
  // Each bound on its own first (so the message names the key that is off), then their order.
  for (const auto& [name, v] :
       {std::pair<const char*, double>{"ceiling_min_m", ceilingMinM}, {"ceiling_max_m", ceilingMaxM}})
    if (!(v >= 2.2 && v <= 6.0))
      fail(name, "is " + formatNumber(v) + " m, out of range", "2.2 ... 6.0 m (doors are 2.1 m high)");
  if (!(ceilingMinM <= ceilingMaxM))
    fail("ceiling_min_m", "ceiling range [" + formatNumber(ceilingMinM) + ", " + formatNumber(ceilingMaxM) + "] m",
         "min <= max");
  if (!(wallThicknessM > 0 && wallThicknessM <= 0.5)) fail("wall_thickness_m", "out of range", "(0, 0.5] m");
  for (auto [name, v] : {std::pair{"jitter.absorption_relative", jitter.absorptionRelative},
                         std::pair{"jitter.scattering_absolute", jitter.scatteringAbsolute},
                         std::pair{"jitter.albedo_absolute", jitter.albedoAbsolute}})
    if (!(v >= 0 && v <= 0.5)) fail(name, "out of range", "[0, 0.5]");
}

}  // namespace bv::scenes

#pragma once
// The procedural office generator: floor plans of rooms along a corridor (or an open area),
// connected by door openings, with windows, pillars and furniture, deterministic by seed.
//
// Presets (OfficeParams::preset):
//   office      a corridor with offices on both sides (default 8 rooms)
//   hallway     a long L-shaped corridor (two corridor cells merged at the corner) with a few
//               offices along it (default 3 rooms)
//   conference  a corridor with a conference room (table and chairs) and small rooms (default 3)
//   open-plan   a large open area with desk clusters and pillars, meeting rooms along one side
//               (default 3 rooms)
//   mixed       a corridor with offices, conference rooms, lounges and an open-plan area (default 8)
//
// Sizes (metres): corridors 1.6-2.6 wide; offices 2.8-4.5 x 3.5-5.5; conference rooms 6-9 x 5-7;
// open areas 14-22 x 8-14; ceilings uniform in [ceilingMinM, ceilingMaxM] per room (merged cells
// share theirs); doors 0.85-1.0 wide, 2.1 high, with the leaf open at 90 degrees; windows 1.0-1.6
// wide, sill 0.8-1.0 m, head 2.0-2.3 m. Furniture (typical catalogue sizes): desks 1.2-1.8 x
// 0.6-0.8, top at 0.72-0.76 m, with a monitor and a chair (seat 0.44-0.50 m); shelves 0.8-1.0 x
// 0.3-0.4 x 1.8-2.0; cabinets 0.8-1.2 x 0.45-0.6 x 0.75-1.3; couches 1.6-2.2 x 0.8-0.95; plants
// 0.5-0.7 wide, 1.1-1.6 high; whiteboards 1.2-2.0 x 1.0-1.2 at 0.9 m; conference tables
// 2.4-4.8 x 1.0-1.4; pillars 0.4-0.6 square on a 5.5-7.5 m grid. Items never intersect each other
// or the walls, and keep a clear zone in front of every door.
//
// Randomness: bv::Rng::keyed(seed, stream, room ...), so the same (params, seed) gives the same
// plan and byte-identical mesh on any machine with the same floating-point behaviour.
#include <cstdint>
#include <string>

#include "bv/scenes/materials.h"
#include "bv/scenes/plan.h"

namespace bv {
class ConfigNode;
}

namespace bv::scenes {

struct OfficeParams {
  std::string preset = "office";
  int rooms = 0;                  // number of rooms besides corridors / the open area; 0: preset default
  double furnitureDensity = 1.0;  // scales the number of furniture items, [0, 2]; 0: empty rooms
  double ceilingMinM = 2.4;       // ceiling height range, metres, within [2.0, 6.0]
  double ceilingMaxM = 3.2;
  double wallThicknessM = 0.12;  // gap between neighbouring rooms, (0, 0.5]
  // Domain randomisation of every room's and its furniture's materials (bounds in materials.h);
  // all zero: the library values themselves.
  MaterialJitter jitter{0.15, 0.05, 0.05};

  // Reads {"preset", "rooms", "furniture_density", "ceiling_min_m", "ceiling_max_m",
  // "wall_thickness_m", "jitter": {"absorption_relative", "scattering_absolute", "albedo_absolute"}}.
  static OfficeParams fromConfig(const ConfigNode& node);
  // Throws ConfigError for an unknown preset or a value out of range, naming `source` (a file, or
  // what the values came from) and the key, prefixed with `keyPath` (the config object's path)
  // when given.
  void validate(const std::string& source, const std::string& keyPath = "") const;
};

// Throws ConfigError for bad parameters (see validate).
FloorPlan generateFloorPlan(const OfficeParams& params, std::uint64_t seed,
                            const MaterialLibrary& library = MaterialLibrary::shipped());
// buildScene(generateFloorPlan(...)), named "<preset>-seed<seed>".
Scene generateOffice(const OfficeParams& params, std::uint64_t seed,
                     const MaterialLibrary& library = MaterialLibrary::shipped());

}  // namespace bv::scenes

#pragma once
// One acoustic arrival at the receiver (the head centre): what the propagation step produces and
// the impulse-response and binaural synthesis steps consume.
#include <cstdint>
#include <vector>

#include "bv/core/math.h"
#include "bv/scenes/scene.h"

namespace bv::sim {

// Diffracted: one time bin of an edge's first-order diffraction (PropagationConfig::diffraction).
enum class ArrivalKind : std::uint8_t { Direct, Specular, Diffuse, Diffracted };

struct Arrival {
  double delaySeconds = 0.0;  // propagation time from the speaker to the head centre
  // Energy per octave band relative to the source's energy at 1 m (so a direct path at r metres
  // without air absorption carries 1/r^2 in every band).
  scenes::BandArray energy{};
  // Sign of the pressure (+1 / -1): deterministic for direct and specular paths (a reflection
  // keeps the sign for a real, positive reflection factor); random from the keyed RNG for diffuse
  // arrivals so that coincident contributions add in energy.
  float sign = 1.0f;
  // Unit vector from the head centre towards where the sound comes from, world frame.
  Vec3 directionWorld = Vec3::UnitX();
  ArrivalKind kind = ArrivalKind::Direct;
  std::uint8_t order = 0;  // number of reflections
};

using Arrivals = std::vector<Arrival>;

}  // namespace bv::sim

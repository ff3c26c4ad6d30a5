#pragma once
// Physical constants of sound in air, in one place: the speed of sound and the ISO 9613-1
// atmospheric absorption per octave band. Everything else in sim/ asks these functions.
#include "bv/scenes/scene.h"

namespace bv::sim {

// State of the air a simulation runs in.
struct AirState {
  double temperatureC = 20.0;      // degrees Celsius
  double relativeHumidity = 50.0;  // percent, [0, 100]
  double pressureKPa = 101.325;    // kilopascal
};

// c = 331.3 sqrt(1 + T / 273.15) m/s (343.2 m/s at 20 C).
double speedOfSound(double temperatureC);

// ISO 9613-1:1993 pure-tone atmospheric absorption at `frequencyHz`, in dB per metre.
double airAbsorptionDbPerMetre(double frequencyHz, const AirState& air);

// Energy attenuation coefficient m per octave band (evaluated at the band's centre frequency), in
// 1/m: the energy of a wave that travelled d metres is multiplied by exp(-m d).
scenes::BandArray airAbsorptionPerMetre(const AirState& air);

}  // namespace bv::sim

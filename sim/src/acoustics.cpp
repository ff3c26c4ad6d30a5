#include "bv/sim/acoustics.h"

#include <cmath>

namespace bv::sim {

double speedOfSound(double temperatureC) {
  return 331.3 * std::sqrt(1.0 + temperatureC / 273.15);
}

double airAbsorptionDbPerMetre(double frequencyHz, const AirState& air) {
  // ISO 9613-1, equations (1)-(5) and annex B (saturation vapour pressure).
  constexpr double kReferencePressureKPa = 101.325;
  constexpr double kReferenceTemperatureK = 293.15;
  constexpr double kTriplePointK = 273.16;
  const double temperatureK = air.temperatureC + 273.15;
  const double pa = air.pressureKPa / kReferencePressureKPa;
  const double tr = temperatureK / kReferenceTemperatureK;
  const double c = -6.8346 * std::pow(kTriplePointK / temperatureK, 1.261) + 4.6151;
  const double psat = std::pow(10.0, c);              // saturation pressure / reference pressure
  const double h = air.relativeHumidity * psat / pa;  // molar concentration of water vapour, %
  const double frO = pa * (24.0 + 4.04e4 * h * (0.02 + h) / (0.391 + h));
  const double frN = pa / std::sqrt(tr) * (9.0 + 280.0 * h * std::exp(-4.170 * (std::pow(tr, -1.0 / 3.0) - 1.0)));
  const double f2 = frequencyHz * frequencyHz;
  return 8.686 * f2 *
         (1.84e-11 / pa * std::sqrt(tr) +
          std::pow(tr, -2.5) * (0.01275 * std::exp(-2239.1 / temperatureK) / (frO + f2 / frO) +
                                0.1068 * std::exp(-3352.0 / temperatureK) / (frN + f2 / frN)));
}

scenes::BandArray airAbsorptionPerMetre(const AirState& air) {
  // dB -> natural energy units: 10 log10(e) dB per neper of energy.
  const double dbPerNeper = 10.0 / std::log(10.0);
  scenes::BandArray m{};
  for (int b = 0; b < scenes::kNumBands; ++b)
    m[b] = static_cast<float>(airAbsorptionDbPerMetre(scenes::kBandCentresHz[b], air) / dbPerNeper);
  return m;
}

}  // namespace bv::sim

#pragma once
// Human-readable outputs of a propagation: the arrivals as CSV and an echogram picture.
#include <string>

#include "bv/core/plot.h"
#include "bv/sim/propagation.h"

namespace bv::sim {

// One row per arrival, sorted by delay, columns:
//   kind (direct|specular|diffuse), order, delay_s, delay_samples (at `sampleRate`), sign,
//   dir_x, dir_y, dir_z (world frame, towards the source of the sound), energy_125 ... energy_16000
// (Arrival units: relative to the source at 1 m). Written atomically.
void writeArrivalsCsv(const std::string& path, const Propagation& propagation, int sampleRate);

struct EchogramOptions {
  double binSeconds = 0.0005;  // time per pixel column
  double rangeDb = 60.0;       // dynamic range shown below the loudest bin
};

// PNG (gnuplot): on top the energy per time bin, the mean over the octave bands, in dB re the
// loudest bin (early arrivals and the late field together), with the direct sound (blue) and the
// specular arrivals (red) as stems; below, the energy per octave band and bin as an image with a
// colour bar. Axes in milliseconds after emission. Written atomically.
void writeEchogramPng(const std::string& path, const Propagation& propagation, double durationSeconds,
                      const EchogramOptions& options = {});
// The same figure, to render later (several figures may render concurrently).
plot::Figure echogramFigure(const Propagation& propagation, double durationSeconds,
                            const EchogramOptions& options = {});

}  // namespace bv::sim

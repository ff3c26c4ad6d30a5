#include "bv/sim/echogram.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/core/plot.h"

namespace bv::sim {
namespace {

constexpr int kBands = scenes::kNumBands;

const char* kindName(ArrivalKind k) {
  switch (k) {
    case ArrivalKind::Direct:
      return "direct";
    case ArrivalKind::Specular:
      return "specular";
    case ArrivalKind::Diffuse:
      return "diffuse";
    case ArrivalKind::Diffracted:
      return "diffracted";
  }
  return "?";
}

}  // namespace

void writeArrivalsCsv(const std::string& path, const Propagation& p, int sampleRate) {
  std::string out = "kind,order,delay_s,delay_samples,sign,dir_x,dir_y,dir_z";
  for (double f : scenes::kBandCentresHz) out += ",energy_" + std::to_string(static_cast<int>(f));
  out += "\n";
  char line[512];
  for (const Arrival& a : p.arrivals) {
    int n = std::snprintf(line, sizeof line, "%s,%d,%.12g,%.6f,%g,%.9g,%.9g,%.9g", kindName(a.kind), a.order,
                          a.delaySeconds, a.delaySeconds * sampleRate, static_cast<double>(a.sign),
                          a.directionWorld.x(), a.directionWorld.y(), a.directionWorld.z());
    out.append(line, static_cast<std::size_t>(n));
    for (float e : a.energy) {
      n = std::snprintf(line, sizeof line, ",%.9g", static_cast<double>(e));
      out.append(line, static_cast<std::size_t>(n));
    }
    out += "\n";
  }
  writeFileAtomic(path, out);
}

void writeEchogramPng(const std::string& path, const Propagation& p, double durationSeconds, const EchogramOptions& o) {
  echogramFigure(p, durationSeconds, o).writePng(path);
}

plot::Figure echogramFigure(const Propagation& p, double durationSeconds, const EchogramOptions& o) {
  // Energy per time bin and band (early arrivals and the late field together).
  const int width = std::max(1, static_cast<int>(std::ceil(durationSeconds / o.binSeconds)));
  std::vector<std::array<double, kBands>> energy(static_cast<std::size_t>(width));
  for (auto& e : energy) e.fill(0.0);
  auto column = [&](double t) { return static_cast<int>(t / o.binSeconds); };
  for (const Arrival& a : p.arrivals) {
    const int c = column(a.delaySeconds);
    if (c >= 0 && c < width)
      for (int b = 0; b < kBands; ++b) energy[c][b] += a.energy[b];
  }
  const LateField& late = p.late;
  for (int i = 0; i < late.binCount; ++i) {
    // Spread each late bin over the columns it covers.
    const double t0 = late.startSeconds + i * late.binSeconds;
    const int c0 = column(t0), c1 = std::max(c0 + 1, column(t0 + late.binSeconds));
    for (int b = 0; b < kBands; ++b) {
      double e = 0;
      for (int d = 0; d < LateField::kDirectionBins; ++d) e += late.at(i, d, b);
      for (int c = c0; c < c1 && c < width; ++c) energy[c][b] += e / (c1 - c0);
    }
  }
  double peak = 0;
  for (const auto& e : energy)
    for (double v : e) peak = std::max(peak, v);
  const double floorDb = -o.rangeDb;
  auto dbRe = [&](double e) { return peak > 0 && e > 0 ? std::max(floorDb, 10 * std::log10(e / peak)) : floorDb; };

  plot::Figure f(1100, 760);
  // Top: the band-averaged energy per bin, with the exact direct and specular arrivals as stems.
  std::vector<std::vector<double>> bins, direct, specular;
  for (int x = 0; x < width; ++x) {
    double e = 0;
    for (int b = 0; b < kBands; ++b) e += energy[x][b] / kBands;
    bins.push_back({1000 * (x + 0.5) * o.binSeconds, dbRe(e)});
  }
  for (const Arrival& a : p.arrivals) {
    if (a.kind == ArrivalKind::Diffuse || a.kind == ArrivalKind::Diffracted || a.delaySeconds >= durationSeconds)
      continue;
    double e = 0;
    for (int b = 0; b < kBands; ++b) e += a.energy[b] / kBands;
    (a.kind == ArrivalKind::Direct ? direct : specular).push_back({1000 * a.delaySeconds, dbRe(e)});
  }
  const bool hasDirect = !direct.empty();  // the near-field rig model renders it outside the propagation
  if (direct.empty()) direct.push_back({NAN, NAN});
  if (specular.empty()) specular.push_back({NAN, NAN});
  // Bottom: energy per octave band and bin (rows: bands, 125 Hz at the bottom).
  std::vector<float> image(static_cast<std::size_t>(width) * kBands);
  for (int b = 0; b < kBands; ++b)
    for (int x = 0; x < width; ++x)
      image[static_cast<std::size_t>(b) * width + x] = static_cast<float>(dbRe(energy[x][b]));
  const std::string img = f.floatArray(image, width, kBands);
  const double binMs = 1000 * o.binSeconds, endMs = 1000 * durationSeconds;
  f << plot::dataBlock("bins", bins) << plot::dataBlock("direct", direct) << plot::dataBlock("specular", specular)
    << "set multiplot layout 2,1 margins 0.08,0.88,0.08,0.95 spacing 0,0.1\n"
    << "set title 'Echogram: energy per " + plot::number(binMs) +
           " ms bin, mean over the octave bands (re the loudest bin)'\n"
    << "set xlabel 'time after emission (ms)'\nset ylabel 'energy (dB)'\nset grid\nset key top right\n"
    << "set xrange [0:" + plot::number(endMs) + "]\nset yrange [" + plot::number(floorDb) + ":3]\n"
    << "plot $bins using 1:2 with steps lw 1 lc rgb '#505050' title 'all arrivals and the late field', "
       "$specular using 1:2 with impulses lw 2 lc rgb '#d02020' title 'specular (image sources)'" +
           std::string(hasDirect ? ", $direct using 1:2 with impulses lw 3 lc rgb '#2040d0' title 'direct'" : "") + "\n"
    << "set title 'Energy per octave band'\nset ylabel 'octave band'\nunset grid\n"
    << "set ytics ('125 Hz' 0, '250' 1, '500' 2, '1 k' 3, '2 k' 4, '4 k' 5, '8 k' 6, '16 kHz' 7)\n"
    << "set yrange [-0.5:7.5]\nset cbrange [" + plot::number(floorDb) + ":0]\nset cblabel 'dB re the loudest bin'\n"
    << plot::kMagmaPalette
    << "plot " + img + " dx=" + plot::number(binMs) + " dy=1 origin=(" + plot::number(binMs / 2) +
           ",0) with image notitle\n"
    << "unset multiplot\n";
  return f;
}

}  // namespace bv::sim

// Time to error: how much time the renderer needs for a given accuracy, the figure users judge a
// generator by (samples per hour at a quality they trust). For the default office and the
// pyroomacoustics shoebox, in one run:
//  - a reference made with 700 000 rays (50 x the defaults when they were 14 000; a fixed count, so a
//    change of the defaults does not weaken it), a -80 dB ray cut-off and the receiver sphere of
//    0.3 m, unsmoothed (the unbiased late estimator);
//  - the seed-to-seed spread of the defaults (five seeds) per octave band and window, for each
//    late estimator, beside its level error against the reference (seed_spread.png);
//  - for each setting (rays x late estimator x Russian roulette x late-field smoothing), the time of
//    propagate() on one thread and the error of its energy response against the reference, per octave band, in the
//    early window (0-20 ms) and in the tail (20 ms to the end);
//  - the time at which each setting family reaches the error of today's defaults (log-log
//    interpolation between its ray counts), as a ratio to the defaults' time, and the time today's
//    settings need for the error of the defaults before (0.15 m sphere, 20 000 rays);
//  - the shoebox figures of the pyroomacoustics comparison (6 x 4 x 3 m, absorption 0.2 and
//    scattering 0.5 in every band, air absorption off, source and receiver 10 cm apart 0.3 m above
//    the floor, image sources to order 3, -70 dB cut-off, 1 s): CPU time per RIR at 10k, 30k and
//    100k rays, propagation and synthesis of the omnidirectional RIR, one thread.
// The errors are those of the energy-time response: energy per band, per 1 ms bin and per
// direction of arrival (the six cube faces the late field uses), relative L2 over the window,
//   e = sqrt(sum (E - E_ref)^2) / sqrt(sum E_ref^2),
// and, the headline, the tail's level error in dB (10 ms bins within 60 dB of the loudest), which
// also sees a tail cut short by the ray cut-off (the L2 is dominated by the loudest bins).
// It is the Monte Carlo estimator's own error, before the diffuse arrivals get their random signs
// (two renderings of the same energies differ in phase noise that no ray count removes). The
// reference's own error is about 1/sqrt(100) = 10 % of the defaults' (7 000 rays).
// Usage: bv_bench_time_to_error [--spread] [out_dir] [seed] (--spread: the references, the
//        reference's own noise (a second reference) and the seed spread alone, a few minutes)
//        bv_bench_time_to_error [out_dir] [seed] (writes time_to_error.csv and time_to_error.png
//        there; seed: of every run but the reference's, to see the errors' own Monte Carlo spread)
//        bv_bench_time_to_error --shoebox (the pyroomacoustics shoebox figures alone, seconds, to
//        rerun beside pyroomacoustics)
//        bv_bench_time_to_error --rays-scaling (the office's spread at 1, 2, 4 and 8 x the rays)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "bv/core/fs.h"
#include "bv/core/plot.h"
#include "bv/sim/propagation.h"
#include "bv/sim/sim_config.h"
#include "bv/sim/synthesis.h"

#include "bench_office.h"

namespace {

using namespace bv;
constexpr int kBands = scenes::kNumBands;
constexpr double kBin = 0.001;       // seconds
constexpr double kEarlyEnd = 0.020;  // seconds
// The defaults before the receiver sphere grew (the bench's before/after).
constexpr double kSphereBefore = 0.15;  // metres
constexpr std::uint64_t kRaysBefore = 20000;
constexpr std::uint64_t kReferenceRays = 700000;

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct Case {
  std::string name;
  scenes::Scene scene;
  sim::Source source;
  Vec3 receiver;
  sim::PropagationConfig config;  // today's defaults for this case
};

// Energy per (band, direction, 1 ms bin) of the direct, image-source, early diffuse and late parts.
std::vector<double> energyResponse(const sim::Propagation& p, double duration) {
  const int bins = static_cast<int>(std::ceil(duration / kBin));
  std::vector<double> e(static_cast<std::size_t>(kBands) * sim::LateField::kDirectionBins * bins, 0.0);
  auto at = [&](int band, int dir, int bin) -> double& {
    return e[(static_cast<std::size_t>(band) * sim::LateField::kDirectionBins + dir) * bins + bin];
  };
  for (const sim::Arrival& a : p.arrivals) {
    const int bin = static_cast<int>(a.delaySeconds / kBin);
    if (bin < 0 || bin >= bins) continue;
    const int dir = sim::LateField::directionBin(a.directionWorld);
    for (int b = 0; b < kBands; ++b) at(b, dir, bin) += a.energy[b];
  }
  const sim::LateField& late = p.late;
  for (int i = 0; i < late.binCount; ++i) {
    const int bin = static_cast<int>((late.startSeconds + (i + 0.5) * late.binSeconds) / kBin);
    if (bin < 0 || bin >= bins) continue;
    for (int d = 0; d < sim::LateField::kDirectionBins; ++d)
      for (int b = 0; b < kBands; ++b) at(b, d, bin) += late.at(i, d, b);
  }
  return e;
}

// Relative L2 error per band over bins [from, to).
std::vector<double> bandErrors(const std::vector<double>& e, const std::vector<double>& ref, double duration,
                               double from, double to) {
  const int bins = static_cast<int>(std::ceil(duration / kBin));
  const int b0 = static_cast<int>(from / kBin), b1 = std::min(bins, static_cast<int>(std::ceil(to / kBin)));
  std::vector<double> out(kBands);
  for (int b = 0; b < kBands; ++b) {
    double num = 0, den = 0;
    for (int d = 0; d < sim::LateField::kDirectionBins; ++d)
      for (int i = b0; i < b1; ++i) {
        const std::size_t k = (static_cast<std::size_t>(b) * sim::LateField::kDirectionBins + d) * bins + i;
        num += (e[k] - ref[k]) * (e[k] - ref[k]);
        den += ref[k] * ref[k];
      }
    out[b] = den > 0 ? std::sqrt(num / den) : 0.0;
  }
  return out;
}

// The tail's error per band in dB: the energy envelope summed over directions in 10 ms bins from
// `from` to the end, RMS over the bins where the reference lies within 60 dB of its loudest tail
// bin of 10 log10(E / E_ref) (an empty bin counts as 60 dB low). Level-blind where the relative
// L2 is not: a tail cut 40 dB down by the ray cut-off shows here, not in the L2.
std::vector<double> tailDb(const std::vector<double>& e, const std::vector<double>& ref, double duration, double from) {
  const int bins = static_cast<int>(std::ceil(duration / kBin));
  constexpr int kCoarse = 10;
  std::vector<double> out(kBands);
  for (int b = 0; b < kBands; ++b) {
    std::vector<double> a, r;
    for (int i0 = static_cast<int>(from / kBin); i0 + kCoarse <= bins; i0 += kCoarse) {
      double ea = 0, er = 0;
      for (int d = 0; d < sim::LateField::kDirectionBins; ++d)
        for (int i = i0; i < i0 + kCoarse; ++i) {
          const std::size_t k = (static_cast<std::size_t>(b) * sim::LateField::kDirectionBins + d) * bins + i;
          ea += e[k];
          er += ref[k];
        }
      a.push_back(ea);
      r.push_back(er);
    }
    const double loudest = r.empty() ? 0.0 : *std::max_element(r.begin(), r.end());
    double sum = 0;
    int n = 0;
    for (std::size_t i = 0; i < r.size(); ++i) {
      if (!(r[i] > 1e-6 * loudest)) continue;
      const double db = a[i] > 0 ? std::min(60.0, std::abs(10.0 * std::log10(a[i] / r[i]))) : 60.0;
      sum += db * db;
      ++n;
    }
    out[b] = n ? std::sqrt(sum / n) : 0.0;
  }
  return out;
}

double rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return std::sqrt(s / static_cast<double>(v.size()));
}

Case officeCase() {
  Case c;
  c.name = "office";
  bench::Office office = bench::defaultOffice();
  c.scene = std::move(office.scene);
  const RigPose pose = office.pose;
  const sim::SimConfig config = sim::parseSimConfig(ConfigNode::empty("<defaults>"));
  c.config = config.propagation;
  c.source = sim::speakerAt(config, pose);
  c.receiver = pose.headWorld;
  return c;
}

// The pyroomacoustics comparison's room.
Case shoeboxCase() {
  Case c;
  c.name = "shoebox";
  scenes::Material m;
  m.name = "wall";
  m.absorption.fill(0.2f);
  m.scattering.fill(0.5f);
  const std::uint16_t mat = c.scene.addMaterial(m);
  const Vec3 L(6, 4, 3);
  auto p = [&](double x, double y, double z) { return Vec3(x * L.x(), y * L.y(), z * L.z()); };
  using scenes::Label;
  c.scene.addQuad(p(0, 0, 0), p(0, 0, 1), p(0, 1, 1), p(0, 1, 0), mat, Label::Wall);
  c.scene.addQuad(p(1, 0, 0), p(1, 1, 0), p(1, 1, 1), p(1, 0, 1), mat, Label::Wall);
  c.scene.addQuad(p(0, 0, 0), p(1, 0, 0), p(1, 0, 1), p(0, 0, 1), mat, Label::Wall);
  c.scene.addQuad(p(0, 1, 0), p(0, 1, 1), p(1, 1, 1), p(1, 1, 0), mat, Label::Wall);
  c.scene.addQuad(p(0, 0, 0), p(0, 1, 0), p(1, 1, 0), p(1, 0, 0), mat, Label::Floor);
  c.scene.addQuad(p(0, 0, 1), p(1, 0, 1), p(1, 1, 1), p(0, 1, 1), mat, Label::Ceiling);
  c.source.positionWorld = Vec3(2.45, 1.9, 0.3);
  c.receiver = Vec3(2.55, 1.9, 0.3);
  c.config.specularOrder = 3;
  c.config.energyThresholdDb = -70;
  c.config.durationSeconds = 1.0;
  c.config.airAbsorption = false;
  return c;
}

// A setting family: the ray cut-off, the receiver sphere and Russian roulette (0: off).
struct Family {
  double thresholdDb;
  double sphereMetres;  // receiver sphere radius asked for
  double rouletteDb;
  double smoothing;     // late-field smoothing (0: off)
  bool sphere = false;  // the receiver sphere for the late specular remainder (else secondary sources)
  bool operator==(const Family& o) const {
    return thresholdDb == o.thresholdDb && sphereMetres == o.sphereMetres && rouletteDb == o.rouletteDb &&
           smoothing == o.smoothing && sphere == o.sphere;
  }
  std::string label() const {
    std::string s = "cut-off " + std::to_string(static_cast<int>(thresholdDb)) + " dB, " +
                    (sphere ? "sphere " + plot::number(sphereMetres) + " m" : std::string("secondary sources"));
    if (rouletteDb < 0) s += ", roulette " + std::to_string(static_cast<int>(rouletteDb)) + " dB";
    s += smoothing > 0 ? ", smoothing " + plot::number(smoothing) : ", no smoothing";
    return s;
  }
};

struct Measured {
  std::string caseName;
  Family family;
  std::uint64_t rays;
  double seconds;
  std::vector<double> early, tail;  // relative L2 of the 1 ms energy response per band
  std::vector<double> tailLevel;    // dB, the 10 ms envelope of the tail per band
  std::vector<double> late;         // relative L2 as early and tail, from the split time on (the late field alone)
  double headline() const;          // the tail level error, RMS over bands (dB)
};

double Measured::headline() const {
  return rms(tailLevel);
}

// The seed-to-seed spread: the level of one 10 ms bin of the omnidirectional energy response,
// per octave band, across five seeds of today's defaults, per window of the response, beside each
// window's level error against the reference; for each late estimator. The bins are those within
// 60 dB of the reference's loudest 10 ms bin after 20 ms (an empty bin counts as 60 dB low).
// It is the estimator's spread, measured on energies: a rendered waveform adds the random-phase
// spread of noise, about 4.34 / sqrt(B T) dB for bandwidth B and bin T (2 B T degrees of freedom; two
// renderings of the same energies differ by it; no ray count removes it).
struct Window {
  double from, to;
};
const std::vector<Window> kWindows = {{0.0, 0.02}, {0.02, 0.08}, {0.08, 0.2}, {0.2, 0.4}};
constexpr int kSpreadSeeds = 5;
// The octave bands the late field's target covers: 250 Hz (index 1) to 8 kHz (index 6).
constexpr int kTargetLowBand = 1, kTargetHighBand = 6;

struct Spread {
  std::string caseName, estimator;
  double seconds = 0;  // mean propagate() time per pose, one thread
  // [band][window]: RMS over bins of the across-seed sd (dB), its largest bin, and the RMS level
  // error against the reference over seeds and bins (dB).
  std::vector<std::vector<double>> sd, sdMax, error, bias;
  // [band][window]: the across-seed sd of the level of the window's whole energy (dB): the floor
  // of any smoothing in time within the window.
  std::vector<std::vector<double>> totalSd;
  double tailError = 0;  // the headline tail level error (tailDb from 20 ms, RMS over bands), mean over seeds
};

// 10 ms envelope per band, summed over directions.
std::vector<std::vector<double>> envelope10ms(const std::vector<double>& e, double duration) {
  const int bins = static_cast<int>(std::ceil(duration / kBin));
  constexpr int kCoarse = 10;
  std::vector<std::vector<double>> out(kBands, std::vector<double>(bins / kCoarse, 0.0));
  for (int b = 0; b < kBands; ++b)
    for (int d = 0; d < sim::LateField::kDirectionBins; ++d)
      for (int i = 0; i < bins / kCoarse * kCoarse; ++i)
        out[b][i / kCoarse] += e[(static_cast<std::size_t>(b) * sim::LateField::kDirectionBins + d) * bins + i];
  return out;
}

// The reference: 700 000 rays, a -80 dB cut-off, the raw (unsmoothed) late field of the receiver
// sphere (the unbiased estimator: the secondary sources are judged against it), all threads.
std::vector<double> reference(const sim::AcousticScene& acoustic, const Case& c, std::uint64_t seed = 977) {
  sim::PropagationConfig refConfig = c.config;
  refConfig.rays = kReferenceRays;
  refConfig.energyThresholdDb = -80;
  refConfig.threads = 0;
  refConfig.seed = seed;
  refConfig.lateSmoothing = 0.0;  // the raw estimate: smoothing is judged against it
  refConfig.lateEstimator = sim::PropagationConfig::LateEstimator::ReceiverSphere;
  refConfig.weightWindow = false;  // the plain method, independent of the ones it judges
  const double t0 = now();
  std::vector<double> ref =
      energyResponse(sim::propagate(acoustic, c.source, c.receiver, refConfig), c.config.durationSeconds);
  std::printf("%s: %zu triangles; reference %llu rays (seed %llu), -80 dB, receiver sphere, in %.1f s (all threads)\n",
              c.name.c_str(), c.scene.triangleCount(), static_cast<unsigned long long>(refConfig.rays),
              static_cast<unsigned long long>(seed), now() - t0);
  return ref;
}

// A late estimator's setting: the estimator and the weight window.
struct LateSetting {
  std::string label;
  sim::PropagationConfig::LateEstimator estimator;
  bool weightWindow;
};
const std::vector<LateSetting> kLateSettings = {
    {"secondary sources + weight window (default)", sim::PropagationConfig::LateEstimator::SecondarySources, true},
    {"secondary sources", sim::PropagationConfig::LateEstimator::SecondarySources, false},
    {"receiver sphere (before)", sim::PropagationConfig::LateEstimator::ReceiverSphere, false}};

Spread measureSpread(const sim::AcousticScene& acoustic, const Case& c, const LateSetting& setting,
                     const std::vector<double>& ref) {
  Spread s;
  s.caseName = c.name;
  s.estimator = setting.label;
  const double duration = c.config.durationSeconds;
  std::vector<std::vector<std::vector<double>>> env;  // [seed][band][bin]
  for (int k = 0; k < kSpreadSeeds; ++k) {
    sim::PropagationConfig cfg = c.config;
    cfg.threads = 1;
    cfg.seed = static_cast<std::uint64_t>(k + 1);
    cfg.lateEstimator = setting.estimator;
    cfg.weightWindow = setting.weightWindow;
    const double t0 = now();
    const sim::Propagation p = sim::propagate(acoustic, c.source, c.receiver, cfg);
    s.seconds += (now() - t0) / kSpreadSeeds;
    const std::vector<double> e = energyResponse(p, duration);
    s.tailError += rms(tailDb(e, ref, duration, kEarlyEnd)) / kSpreadSeeds;
    env.push_back(envelope10ms(e, duration));
  }
  const std::vector<std::vector<double>> r = envelope10ms(ref, duration);
  s.sd.assign(kBands, std::vector<double>(kWindows.size(), 0.0));
  s.sdMax = s.error = s.bias = s.totalSd = s.sd;
  for (int b = 0; b < kBands; ++b)
    for (std::size_t w = 0; w < kWindows.size(); ++w) {
      std::vector<double> levels;
      for (int k = 0; k < kSpreadSeeds; ++k) {
        double total = 0;
        for (std::size_t i = 0; i < env[k][b].size(); ++i) {
          const double t = (static_cast<double>(i) + 0.5) * 0.01;
          if (t >= kWindows[w].from && t < kWindows[w].to) total += env[k][b][i];
        }
        levels.push_back(10.0 * std::log10(std::max(total, 1e-300)));
      }
      double mean = 0, sq = 0;
      for (double l : levels) mean += l / kSpreadSeeds;
      for (double l : levels) sq += (l - mean) * (l - mean);
      s.totalSd[b][w] = std::sqrt(sq / (kSpreadSeeds - 1));
    }
  for (int b = 0; b < kBands; ++b) {
    double loudest = 0;
    for (std::size_t i = 2; i < r[b].size(); ++i) loudest = std::max(loudest, r[b][i]);
    for (std::size_t w = 0; w < kWindows.size(); ++w) {
      double sdSum = 0, errSum = 0, biasSum = 0;
      int n = 0;
      for (std::size_t i = 0; i < r[b].size(); ++i) {
        const double t = (static_cast<double>(i) + 0.5) * 0.01;
        if (t < kWindows[w].from || t >= kWindows[w].to || !(r[b][i] > 1e-6 * loudest)) continue;
        double mean = 0, sq = 0;
        std::vector<double> levels;
        for (int k = 0; k < kSpreadSeeds; ++k) {
          const double e = std::max(env[k][b][i], 1e-6 * r[b][i]);
          levels.push_back(10.0 * std::log10(e / r[b][i]));
          mean += levels.back() / kSpreadSeeds;
          errSum += levels.back() * levels.back() / kSpreadSeeds;
        }
        biasSum += mean;
        for (double l : levels) sq += (l - mean) * (l - mean);
        const double sd = std::sqrt(sq / (kSpreadSeeds - 1));
        sdSum += sd * sd;
        s.sdMax[b][w] = std::max(s.sdMax[b][w], sd);
        ++n;
      }
      s.sd[b][w] = n ? std::sqrt(sdSum / n) : 0.0;
      s.error[b][w] = n ? std::sqrt(errSum / n) : 0.0;
      s.bias[b][w] = n ? biasSum / n : 0.0;
    }
  }
  return s;
}

// The reference's own noise: a second reference with another seed against the first, per band and
// window, as the RMS over the 10 ms bins of their level difference and as the level difference of
// the window's whole energy (dB). An estimator's err column cannot fall below the first.
void reportReferenceNoise(const Case& c, const std::vector<double>& ref, const std::vector<double>& ref2) {
  const double duration = c.config.durationSeconds;
  const std::vector<std::vector<double>> r = envelope10ms(ref, duration), r2 = envelope10ms(ref2, duration);
  std::printf(
      "%s: the reference's own noise (seed 978 against 977): RMS 10 ms-bin level difference / window total "
      "difference (dB)\n  %7s",
      c.name.c_str(), "band Hz");
  for (const Window& w : kWindows) std::printf("  %3.0f-%3.0f ms: bins total", w.from * 1e3, w.to * 1e3);
  std::printf("\n");
  for (int b = 0; b < kBands; ++b) {
    double loudest = 0;
    for (std::size_t i = 2; i < r[b].size(); ++i) loudest = std::max(loudest, r[b][i]);
    std::printf("  %7.0f", scenes::kBandCentresHz[b]);
    for (const Window& w : kWindows) {
      double sq = 0, t1 = 0, t2 = 0;
      int n = 0;
      for (std::size_t i = 0; i < r[b].size(); ++i) {
        const double t = (static_cast<double>(i) + 0.5) * 0.01;
        if (t < w.from || t >= w.to || !(r[b][i] > 1e-6 * loudest)) continue;
        const double d = 10.0 * std::log10(std::max(r2[b][i], 1e-6 * r[b][i]) / r[b][i]);
        sq += d * d;
        t1 += r[b][i], t2 += r2[b][i];
        ++n;
      }
      std::printf("  %13.2f %5.2f", n ? std::sqrt(sq / n) : 0.0, t1 > 0 && t2 > 0 ? 10.0 * std::log10(t2 / t1) : 0.0);
    }
    std::printf("\n");
  }
}

// The spread table and its picture (seed_spread.png): the sd per window, per band, per estimator.
void reportSpread(const std::vector<Spread>& spreads, const std::string& outDir) {
  std::printf(
      "\nseed-to-seed spread of the 10 ms-bin level, %d seeds of the defaults, per octave band and window:\n"
      "sd = RMS over the window's bins of the across-seed sd (dB), (max: its largest bin); err = RMS level\n"
      "error against the reference over seeds and bins (dB); bias = its mean, signed (dB)\n",
      kSpreadSeeds);
  for (const Spread& s : spreads) {
    std::printf("%s, %s: %.3f s a pose on one thread, tail level error %.2f dB (mean of the seeds)\n",
                s.caseName.c_str(), s.estimator.c_str(), s.seconds, s.tailError);
    std::printf("  %7s", "band Hz");
    for (const Window& w : kWindows) std::printf("  %3.0f-%3.0f ms: sd (max)  err  bias", w.from * 1e3, w.to * 1e3);
    std::printf("\n");
    double worst = 0;
    for (int b = 0; b < kBands; ++b) {
      std::printf("  %7.0f", scenes::kBandCentresHz[b]);
      for (std::size_t w = 0; w < kWindows.size(); ++w) {
        std::printf("  %12.2f (%5.2f) %5.2f %5.2f", s.sd[b][w], s.sdMax[b][w], s.error[b][w], s.bias[b][w]);
        if (b >= kTargetLowBand && b <= kTargetHighBand && w >= 1) worst = std::max(worst, s.sd[b][w]);
      }
      std::printf("\n");
    }
    std::printf("  largest sd, 250 Hz-8 kHz, 20-400 ms: %.2f dB (target: at most 1 dB)\n", worst);
    std::printf(
        "  sd over seeds of the level of each window's whole energy (dB; no smoothing in time goes below it):\n");
    for (int b = 0; b < kBands; ++b) {
      std::printf("  %7.0f", scenes::kBandCentresHz[b]);
      for (std::size_t w = 0; w < kWindows.size(); ++w) std::printf("  %12.2f", s.totalSd[b][w]);
      std::printf("\n");
    }
  }
  plot::Figure fig(1000, 620);
  fig << "set termoption noenhanced\nset logscale y\nset grid\nset key outside right\nset xlabel 'window centre (ms)'\n"
         "set ylabel 'seed-to-seed sd of the 10 ms-bin level (dB)'\n"
         "set title 'seed spread per octave band (250 Hz-8 kHz), per late estimator, 5 seeds of the defaults'\n";
  std::string plotCmd = "plot ";
  int block = 0;
  for (const Spread& s : spreads)
    for (int b = kTargetLowBand; b <= kTargetHighBand; ++b) {
      if (s.caseName == "shoebox" && b != 3) continue;  // one material, the same in every band
      std::vector<std::vector<double>> pts;
      for (std::size_t w = 0; w < kWindows.size(); ++w)
        pts.push_back({0.5e3 * (kWindows[w].from + kWindows[w].to), std::max(1e-3, s.sd[b][w])});
      const std::string id = "$s" + std::to_string(block++);
      fig << plot::dataBlock(id.substr(1), pts);
      const bool shoebox = s.caseName == "shoebox";
      const std::size_t setting = static_cast<std::size_t>(&s - &spreads.front()) % kLateSettings.size();
      if (setting == 1) continue;  // the picture: the default against the sphere
      plotCmd += std::string(block > 1 ? ", " : "") + id + " with linespoints lw 2 lc " +
                 std::to_string(shoebox ? 8 : b) + " dt " + (setting == 0 ? "1" : "2") + " title " +
                 plot::quoted(s.caseName + ", " + s.estimator + ", " +
                              (shoebox ? std::string("every band") : plot::number(scenes::kBandCentresHz[b]) + " Hz"));
    }
  fig << plotCmd << ", 1 with lines lw 1 lc 'black' title 'the target, 1 dB'\n";
  fig.writePng(outDir + "/seed_spread.png");
}

// How the defaults' spread falls with the ray count (office, the default estimator): per ray count,
// the time a pose, and per window the largest sd over 250 Hz-8 kHz of the 10 ms bins and of the
// window's whole energy. For a Monte Carlo estimator both fall as 1 / sqrt(rays) once the rays
// are many; the table says what the 1 dB target of the late windows costs.
void reportRayScaling(const sim::EmbreeDevice& device) {
  Case c = officeCase();
  const sim::AcousticScene acoustic(device, c.scene);
  const std::vector<double> ref = reference(acoustic, c);
  std::printf(
      "\noffice, secondary sources + weight window (default), 5 seeds per ray count: largest over "
      "250 Hz-8 kHz of the sd of the 10 ms bins / of the window's whole energy (dB)\n");
  std::printf("    rays  s a pose (1 thread)");
  for (const Window& w : kWindows) std::printf("   %3.0f-%3.0f ms: bins total", w.from * 1e3, w.to * 1e3);
  std::printf("\n");
  const std::uint64_t defaults = c.config.rays;
  for (const std::uint64_t factor : {1, 2, 4, 8}) {
    c.config.rays = defaults * factor;
    const Spread s = measureSpread(acoustic, c, kLateSettings.front(), ref);
    std::printf("%8llu  %8.3f           ", static_cast<unsigned long long>(c.config.rays), s.seconds);
    for (std::size_t w = 0; w < kWindows.size(); ++w) {
      double bins = 0, total = 0;
      for (int b = kTargetLowBand; b <= kTargetHighBand; ++b)
        bins = std::max(bins, s.sd[b][w]), total = std::max(total, s.totalSd[b][w]);
      std::printf("         %5.2f %5.2f", bins, total);
    }
    std::printf("\n");
    std::fflush(stdout);
  }
}

}  // namespace

// The pyroomacoustics figures: CPU time per RIR (propagation and synthesis of the omnidirectional
// RIR), one thread, best of two.
void printShoeboxFigures(const sim::EmbreeDevice& device) {
  std::printf(
      "\nshoebox 6 x 4 x 3 m (absorption 0.2, scattering 0.5, air off, ISM order 3, -70 dB, 1 s), one thread:\n");
  Case box = shoeboxCase();
  const sim::AcousticScene acoustic(device, box.scene);
  const sim::SynthesisConfig synthesis;
  for (std::uint64_t rays : {10000ull, 30000ull, 100000ull}) {
    sim::PropagationConfig cfg = box.config;
    cfg.rays = rays;
    cfg.threads = 1;
    double best = 1e30, bestTrace = 0;
    for (int rep = 0; rep < 2; ++rep) {
      const double s0 = now();
      const sim::Propagation p = sim::propagate(acoustic, box.source, box.receiver, cfg);
      const double s1 = now();
      const sim::AudioBuffer ir = sim::synthesizeImpulseResponse(
          p, synthesis, static_cast<std::size_t>(std::ceil(cfg.durationSeconds * synthesis.sampleRate)), cfg.seed);
      if (now() - s0 < best) {
        best = now() - s0;
        bestTrace = s1 - s0;
      }
    }
    std::printf(
        "  %6llu rays: %.3f s per RIR (propagation %.3f s); pyroomacoustics %s s (issue 13's measurement on this "
        "machine kind, not rerun here)\n",
        static_cast<unsigned long long>(rays), best, bestTrace,
        rays == 10000   ? "0.19"
        : rays == 30000 ? "0.50"
                        : "1.47");
  }
}

int main(int argc, char** argv) {
  if (argc > 1 && std::string(argv[1]) == "--shoebox") {  // the side-by-side figures alone
    printShoeboxFigures(sim::EmbreeDevice());
    return 0;
  }
  if (argc > 1 && std::string(argv[1]) == "--rays-scaling") {  // the spread against the ray count alone
    reportRayScaling(sim::EmbreeDevice());
    return 0;
  }
  const bool spreadOnly = argc > 1 && std::string(argv[1]) == "--spread";  // the seed spread alone
  if (spreadOnly) {
    --argc;
    ++argv;
  }
  const std::string outDir = argc > 1 ? argv[1] : ".";
  std::uint64_t seed = sim::PropagationConfig{}.seed;
  if (argc > 2) {
    char* end = nullptr;
    seed = std::strtoull(argv[2], &end, 10);
    if (end == argv[2] || *end != '\0' || seed == 977) {
      std::fprintf(stderr, "bv_bench_time_to_error: seed '%s' is not a number other than 977 (the reference's)\n",
                   argv[2]);
      return 2;
    }
  }
  makeDirectories(outDir);
  const sim::EmbreeDevice device;
  std::vector<Measured> rows;
  std::vector<std::pair<std::string, double>> reached;
  std::vector<Spread> spreads;  // "case threshold" -> time ratio at the defaults' error

  for (Case c : {officeCase(), shoeboxCase()}) {
    const sim::AcousticScene acoustic(device, c.scene);
    sim::PropagationConfig base = c.config;
    base.threads = 1;
    base.seed = seed;
    const std::vector<double> ref = reference(acoustic, c);
    if (spreadOnly) reportReferenceNoise(c, ref, reference(acoustic, c, 978));
    for (const LateSetting& setting : kLateSettings) spreads.push_back(measureSpread(acoustic, c, setting, ref));
    if (spreadOnly) continue;

    const std::uint64_t d = c.config.rays;
    // The families: today's defaults; the late field unsmoothed (the method before smoothing),
    // half and twice the smoothing; Russian roulette from -20 and -30 dB; and the defaults before
    // the sphere grew (the 0.15 m sphere and 20 000 rays, unsmoothed, last), each at 1/8 ... 2 x
    // its own default rays.
    const double cut = c.config.energyThresholdDb, radius = c.config.receiverRadiusMetres,
                 roulette = c.config.rouletteDb;
    const double smooth = c.config.lateSmoothing;
    const std::vector<Family> families = {
        {cut, radius, roulette, smooth},       {cut, radius, roulette, 0.0},      {cut, radius, roulette, smooth / 2},
        {cut, radius, roulette, smooth * 2},   {cut, radius, -20, smooth},        {cut, radius, -30, smooth},
        {cut, radius, roulette, smooth, true}, {cut, kSphereBefore, 0, 0.0, true}};
    double defaultError = 0, defaultSeconds = 0;
    std::vector<std::vector<std::pair<double, double>>> curves;  // per family: (seconds, error)
    for (const Family& family : families) {
      std::vector<std::pair<double, double>>& curve = curves.emplace_back();
      const std::uint64_t own = family.sphereMetres == kSphereBefore ? kRaysBefore : d;
      for (std::uint64_t rays : {own / 8, own / 4, own / 2, own, 2 * own}) {
        sim::PropagationConfig cfg = base;
        cfg.rays = rays;
        cfg.energyThresholdDb = family.thresholdDb;
        cfg.receiverRadiusMetres = family.sphereMetres;
        cfg.rouletteDb = family.rouletteDb;
        cfg.lateSmoothing = family.smoothing;
        cfg.lateEstimator = family.sphere ? sim::PropagationConfig::LateEstimator::ReceiverSphere
                                          : sim::PropagationConfig::LateEstimator::SecondarySources;
        cfg.weightWindow = !family.sphere;  // the sphere families: the method before, as it was
        double best = 1e30;
        std::vector<double> e;
        for (int rep = 0; rep < 2; ++rep) {  // the faster of two: the machine is shared
          const double s0 = now();
          const sim::Propagation p = sim::propagate(acoustic, c.source, c.receiver, cfg);
          best = std::min(best, now() - s0);
          if (rep == 0) e = energyResponse(p, base.durationSeconds);
        }
        Measured m{c.name,
                   family,
                   rays,
                   best,
                   bandErrors(e, ref, base.durationSeconds, 0, kEarlyEnd),
                   bandErrors(e, ref, base.durationSeconds, kEarlyEnd, base.durationSeconds),
                   tailDb(e, ref, base.durationSeconds, kEarlyEnd),
                   bandErrors(e, ref, base.durationSeconds, base.splitTimeSeconds, base.durationSeconds)};
        curve.emplace_back(best, m.headline());
        if (family == families.front() && rays == d) {
          defaultError = m.headline();
          defaultSeconds = best;
        }
        rows.push_back(m);
      }
    }
    // The time a family needs for an error (log-log interpolation between its ray counts; beyond
    // its largest: not reached), as a ratio to the defaults' time.
    auto timeFor = [&](const std::vector<std::pair<double, double>>& curve, double error) {
      for (std::size_t i = 0; i + 1 < curve.size(); ++i) {
        const auto [ta, ea] = curve[i];
        const auto [tb, eb] = curve[i + 1];
        if ((ea - error) * (eb - error) <= 0 && ea != eb) {
          const double f = std::log(ea / error) / std::log(ea / eb);
          return std::exp(std::log(ta) + f * (std::log(tb) - std::log(ta))) / defaultSeconds;
        }
      }
      return static_cast<double>(NAN);
    };
    for (std::size_t f = 1; f < families.size(); ++f)
      reached.emplace_back(c.name + ", " + families[f].label(), timeFor(curves[f], defaultError));
    // Before and after: the time today's settings need for the error an earlier method had at its
    // own default rays, as a ratio to that method's time.
    auto beforeAfter = [&](std::size_t family, const char* what) {
      const auto [beforeSeconds, before] = curves[family][3];
      const double ratio = timeFor(curves.front(), before) * defaultSeconds / beforeSeconds;
      std::printf("%s: before (%s, %s): %.3f dB in %.3f s; today's reaches it in %s of that time\n", c.name.c_str(),
                  what, families[family].label().c_str(), before, beforeSeconds,
                  std::isnan(ratio) ? "more than 2x" : plot::number(ratio).c_str());
    };
    beforeAfter(1, "the late field unsmoothed");
    beforeAfter(families.size() - 2, "the receiver sphere, smoothed");
    beforeAfter(families.size() - 1, "the 0.15 m sphere and 20 000 rays");
    // Every column, not just the headline: today's defaults against the defaults before the sphere
    // grew, each at its own default rays.
    auto find = [&](const Family& family, std::uint64_t rays) -> const Measured& {
      for (const Measured& m : rows)
        if (m.caseName == c.name && m.family == family && m.rays == rays) return m;
      throw std::logic_error("no row for " + c.name);
    };
    const Measured& now0 = find(families.front(), d);
    const Measured& then = find(families.back(), kRaysBefore);
    auto column = [](const char* name, double today, double before) {
      std::printf(" %s %.4g vs %.4g (%s),", name, today, before, today <= before ? "met" : "NOT met");
    };
    std::printf("%s: every column, today (%llu rays) vs before (0.15 m, 20 000 rays) in %.2f of its time:",
                c.name.c_str(), static_cast<unsigned long long>(d), now0.seconds / then.seconds);
    column("tail dB", now0.headline(), then.headline());
    column("early L2", rms(now0.early), rms(then.early));
    column("tail L2", rms(now0.tail), rms(then.tail));
    column("late L2", rms(now0.late), rms(then.late));
    std::printf("\n");
    std::printf("%s defaults (%llu rays, %s): %.3f s on one thread, tail level error %.3f dB\n", c.name.c_str(),
                static_cast<unsigned long long>(d), families.front().label().c_str(), defaultSeconds, defaultError);
  }

  reportSpread(spreads, outDir);
  if (spreadOnly) return 0;
  std::printf("\n%-8s %7s %7s %9s %9s %7s %8s %8s %9s %9s %9s\n", "case", "cut dB", "sphere", "roulette", "smoothing",
              "rays", "time s", "tail dB", "early L2", "tail L2", "late L2");
  std::printf(
      "(L2: relative L2 of the 1 ms energy response, RMS over bands; early 0-20 ms, tail 20 ms to the end, late\n"
      " from the split time, the late field alone; per band in time_to_error.csv)\n");
  std::ofstream csv(outDir + "/time_to_error.csv.tmp");
  csv << "case,estimator,threshold_db,sphere_m,roulette_db,smoothing,rays,seconds";
  for (const char* w : {"early", "tail", "tail_db", "late"})
    for (int b = 0; b < kBands; ++b) csv << "," << w << "_band" << b;
  csv << "\n";
  for (const Measured& m : rows) {
    std::printf("%-8s %7.0f %7.2f %9.0f %9.2f %7llu %8.3f %8.3f %9.4f %9.4f %9.4f\n", m.caseName.c_str(),
                m.family.thresholdDb, m.family.sphereMetres, m.family.rouletteDb, m.family.smoothing,
                static_cast<unsigned long long>(m.rays), m.seconds, m.headline(), rms(m.early), rms(m.tail),
                rms(m.late));
    csv << m.caseName << "," << (m.family.sphere ? "receiver_sphere" : "secondary_sources") << ","
        << m.family.thresholdDb << "," << m.family.sphereMetres << "," << m.family.rouletteDb << ","
        << m.family.smoothing << "," << m.rays << "," << m.seconds;
    for (const std::vector<double>* v : {&m.early, &m.tail, &m.tailLevel, &m.late})
      for (double x : *v) csv << "," << x;
    csv << "\n";
  }
  csv.close();
  std::rename((outDir + "/time_to_error.csv.tmp").c_str(), (outDir + "/time_to_error.csv").c_str());
  std::printf("\ntime to reach the defaults' error, as a ratio to the defaults' time (< 1: faster):\n");
  for (const auto& [what, ratio] : reached)
    std::printf("  %-56s %s\n", what.c_str(),
                std::isnan(ratio) ? "not reached within 2x the default rays" : (std::to_string(ratio)).c_str());

  // The curve.
  plot::Figure fig(1000, 620);
  fig << "set logscale xy\nset grid\nset key outside right\nset xlabel 'time of propagate() on one thread (s)'\n"
         "set ylabel 'tail level error, RMS over bands and 10 ms bins (dB)'\n"
         "set title 'time to error: rays 1/8 ... 2 x the defaults, per receiver sphere, roulette and late-field "
         "smoothing'\n";
  std::string plotCmd = "plot ";
  int block = 0;
  for (const std::string name : {"office", "shoebox"}) {
    std::vector<Family> families;  // in the order measured
    for (const Measured& m : rows)
      if (m.caseName == name && std::find(families.begin(), families.end(), m.family) == families.end())
        families.push_back(m.family);
    for (const Family& family : families) {
      std::vector<std::vector<double>> pts;
      for (const Measured& m : rows)
        if (m.caseName == name && m.family == family) pts.push_back({m.seconds, m.headline()});
      const std::string id = "$c" + std::to_string(block++);
      fig << plot::dataBlock(id.substr(1), pts);
      plotCmd += std::string(block > 1 ? ", " : "") + id + " with linespoints lw 2 title " +
                 plot::quoted(std::string(name) + ", " + family.label());
    }
  }
  fig << plotCmd << "\n";
  fig.writePng(outDir + "/time_to_error.png");
  std::printf("wrote %s/time_to_error.csv and time_to_error.png\n", outDir.c_str());

  printShoeboxFigures(device);
  return 0;
}

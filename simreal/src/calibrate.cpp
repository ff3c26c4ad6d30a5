// Calibration of the simulator to real recordings (calibrate.h).
#include "bv/simreal/calibrate.h"

#include <nlohmann/json.hpp>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <set>
#include <sstream>

#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/core/log.h"
#include "bv/core/rng.h"
#include "bv/scenes/load.h"
#include "bv/scenes/poses.h"
#include "bv/scenes/query.h"
#include "bv/sim/simulator.h"
#include "bv/simreal/sim_real.h"

namespace bv::simreal {

using namespace dataset;  // the readers, depth and encodings this module works on

using Json = nlohmann::json;

namespace {

const std::vector<std::string> kGroups = {"latency", "gain",     "chirp", "direct",   "ears",        "speaker_eq",
                                          "mic_low", "mic_high", "noise", "noise_eq", "directivity", "depth"};

// One pose's simulation, split so that the sensor and the direct path can be refitted without
// simulating again.
struct PoseSim {
  sim::AudioBuffer reflections;  // the binaural IR without the rig's direct path
  sim::AudioBuffer direct;       // the rig's direct path at the pass's direct gains
  SampleStats depthStats;        // the depth image's statistics (they do not change within a pass)
};

struct Pass {
  std::vector<PoseSim> poses;
  std::array<double, 2> directGainDb{0, 0};  // the direct gains the pass was simulated with
};

struct ScenePoses {
  scenes::Scene scene;
  std::vector<RigPose> poses;
};

sim::SimulationConfig configFrom(const Json& cfg, const std::string& source) {
  return sim::SimulationConfig::fromConfig(ConfigNode::parseString(cfg.dump(), source));
}

double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

Json& at(Json& j, std::initializer_list<const char*> path) {
  Json* p = &j;
  for (const char* k : path) {
    if (!p->is_object()) *p = Json::object();
    p = &(*p)[k];
  }
  return *p;
}

double number(const Json& j, std::initializer_list<const char*> path, double fallback) {
  const Json* p = &j;
  for (const char* k : path) {
    if (!p->is_object() || !p->contains(k)) return fallback;
    p = &(*p)[k];
  }
  return p->is_number() ? p->get<double>() : fallback;
}

std::vector<double> numbers(const Json& j, std::initializer_list<const char*> path, std::vector<double> fallback) {
  const Json* p = &j;
  for (const char* k : path) {
    if (!p->is_object() || !p->contains(k)) return fallback;
    p = &(*p)[k];
  }
  return p->is_array() ? p->get<std::vector<double>>() : fallback;
}

class Calibrator {
 public:
  Calibrator(const CalibrationRequest& r, const Section& real) : r_(r), real_(real) {
    for (const std::string& spec : r.scenes) {
      ScenePoses s;
      s.scene = scenes::loadScene(spec);
      scenes_.push_back(std::move(s));
    }
  }

  // Samples the poses once (with the base config's pose settings).
  void samplePoses(const sim::SimulationConfig& config) {
    const std::size_t k = scenes_.size();
    for (std::size_t s = 0; s < k; ++s) {
      const int count = r_.poses / static_cast<int>(k) + (static_cast<int>(s) < r_.poses % static_cast<int>(k) ? 1 : 0);
      if (count == 0) continue;
      scenes::PoseSamplerConfig pc = config.poses;
      pc.count = count;
      const scenes::SceneQuery query(scenes_[s].scene);
      scenes_[s].poses = scenes::PoseSampler(query, pc).sample(streamKey(r_.seed, {0x63616c6962ull /* "calib" */, s}));
    }
  }

  Pass simulate(const Json& cfg, const char* what) const {
    const auto t0 = std::chrono::steady_clock::now();
    const sim::SimulationConfig config = configFrom(cfg, r_.configSource);
    const sim::SimulationResources resources = sim::SimulationResources::load(config);
    Pass pass;
    pass.directGainDb = config.acoustics.rig.direct.gainDb;
    std::uint64_t index = 0;
    for (const ScenePoses& s : scenes_) {
      if (s.poses.empty()) continue;
      const sim::Simulator simulator(s.scene, config, resources);
      for (const RigPose& pose : s.poses) {
        sim::SimulatedSample sample = simulator.simulate(pose, r_.seed, index++);
        PoseSim p;
        p.reflections = std::move(sample.binauralIr);
        p.direct = std::move(sample.directIr);
        if (p.direct.channelCount() == 2)
          for (int e = 0; e < 2; ++e)
            for (std::size_t n = 0; n < p.reflections.frameCount(); ++n)
              p.reflections.channels[e][n] -= p.direct.channels[e][n];
        analyseDepth(depthFromRaw(sample.camera.width, sample.camera.height, sample.camera.depthM, 1.0), p.depthStats);
        pass.poses.push_back(std::move(p));
      }
    }
    log::info("calibrate: simulated {} poses ({}) in {:.1f} s", pass.poses.size(), what, secondsSince(t0));
    return pass;
  }

  // The statistics of the pass's poses recorded through `cfg`'s sensor and direct gains.
  Section evaluate(const Json& cfg, const Pass& pass) const {
    const sim::SimulationConfig config = configFrom(cfg, r_.configSource);
    const sim::Recorder recorder(config.recording, config.acoustics.synthesis.sampleRate);
    const GccPhat gcc(3200, recorder.sourceSignal());
    const bool direct =
        config.acoustics.rig.direct.model == sim::DirectModel::HeadShadow && config.acoustics.propagation.direct;
    std::vector<SampleStats> stats(pass.poses.size());
    // Each pose writes its own slot: the same result on any thread count.
    tbb::parallel_for(std::size_t(0), pass.poses.size(), [&](std::size_t i) {
      const PoseSim& p = pass.poses[i];
      sim::AudioBuffer ir = p.reflections;
      if (direct && p.direct.channelCount() == 2)
        for (int e = 0; e < 2; ++e) {
          const auto g =
              static_cast<float>(std::pow(10.0, (config.acoustics.rig.direct.gainDb[e] - pass.directGainDb[e]) / 20.0));
          for (std::size_t n = 0; n < ir.frameCount(); ++n) ir.channels[e][n] += g * p.direct.channels[e][n];
        }
      const sim::Recording rec = recorder.record(ir, r_.seed, i);
      stats[i] = p.depthStats;
      analyseAudio(rec.audio, gcc, stats[i]);
    });
    return summariseAll(stats);
  }

  // The objective (calibrate.h): residuals over their tolerances, squared and summed.
  double objective(const Section& s) const {
    double j = 0;
    auto scalar = [&](const char* key, double tolerance) {
      const double d = (s.scalars.at(key).median - real_.scalars.at(key).median) / tolerance;
      j += std::isfinite(d) ? d * d : 1e6;
    };
    auto bandsOf = [&](const char* key, double tolerance) {
      for (int b = 1; b < scenes::kNumBands; ++b) {
        const double d = (s.vectors.at(key)[b].median - real_.vectors.at(key)[b].median) / tolerance;
        j += std::isfinite(d) ? d * d : 1e6;
      }
    };
    bandsOf("early_band_db", 4.0);
    bandsOf("noise_band_db", 4.0);
    scalar("direct_to_echo_db", 4.0);
    scalar("noise_floor_db", 2.0);
    scalar("interaural_correlation", 0.2);
    scalar("onset_ms", 0.1);
    scalar("peak_dbfs", 1.0);
    // The envelope bin by bin (its acceptance is an rms of 5 dB): as many terms as bins.
    const std::vector<Summary>& es = s.vectors.at("envelope_db");
    const std::vector<Summary>& er = real_.vectors.at("envelope_db");
    for (std::size_t k = 0; k < es.size() && k < er.size(); ++k) {
      const double d = (es[k].median - er[k].median) / 5.0;
      j += std::isfinite(d) ? d * d : 1e6;
    }
    return j;
  }

  bool fits(const std::string& group) const { return groups_.count(group) > 0; }
  void setGroups(std::set<std::string> g) { groups_ = std::move(g); }

  // Rounds of updates of the sensor and direct-path parameters on one pass; returns the best
  // configuration seen and its objective.
  std::pair<Json, double> fitSensor(Json cfg, const Pass& pass) const {
    FitState st{cfg, evaluate(cfg, pass), 0, 0, cfg};
    st.bestJ = st.currentJ = objective(st.s);
    coarseScan(st, pass);
    for (int round = 0; round < r_.rounds; ++round) {
      fitRound(st, pass);
      const std::vector<double> dg = numbers(st.cfg, {"rig", "direct", "gain_db"}, {0.0, 0.0});
      log::info(
          "calibrate: round {}: objective {:.3f} (best {:.3f}); chirp {:.1f} ms, direct-to-echo {:.1f} dB (real "
          "{:.1f}), peak {:.1f} dBFS, "
          "gain {:.1f} dB, direct gain {:.1f} dB, noise floor {:.1f} dB (real {:.1f})",
          round + 1, st.currentJ, st.bestJ, 1000 * number(st.cfg, {"recording", "source", "duration_s"}, 0.003),
          st.s.scalars.at("direct_to_echo_db").median, realScalar("direct_to_echo_db"),
          st.s.scalars.at("peak_dbfs").median, number(st.cfg, {"recording", "sensor", "gain_db"}, -25.6),
          0.5 * (dg[0] + dg[1]), st.s.scalars.at("noise_floor_db").median, realScalar("noise_floor_db"));
    }
    return {st.best, st.bestJ};
  }

 private:
  // Where a fit stands: the current configuration and its statistics and objective, and the best
  // configuration seen.
  struct FitState {
    Json cfg;
    Section s;
    double currentJ, bestJ;
    Json best;
  };

  // Fixed-point steps always move (the best configuration seen is kept); searches move only when
  // they improve on where they started.
  void take(FitState& st, const Pass& pass, const Json& candidate, bool onlyIfBetter = false) const {
    const Section cs = evaluate(candidate, pass);
    const double j = objective(cs);
    if (onlyIfBetter && !(j < st.currentJ)) return;
    st.cfg = candidate;
    st.s = cs;
    st.currentJ = j;
    if (j < st.bestJ) st.bestJ = j, st.best = candidate;
  }

  double realScalar(const char* k) const { return real_.scalars.at(k).median; }

  // A coarse scan of the chirp's length and the direct gain first: together they set the envelope
  // and the direct-to-echo ratio, and the objective has local minima along each alone.
  void coarseScan(FitState& st, const Pass& pass) const {
    const std::vector<double> chirps =
        fits("chirp") ? std::vector<double>{0.003, 0.006, 0.012, 0.024} : std::vector<double>{-1};
    const std::vector<double> directs =
        fits("direct") ? std::vector<double>{-60, -40, -25, -10, 0, 10} : std::vector<double>{1e9};
    Json scanBest;
    double scanJ = INFINITY;
    for (double chirp : chirps)
      for (double direct : directs) {
        Json c = st.cfg;
        if (chirp > 0) at(c, {"recording", "source", "duration_s"}) = chirp;
        if (direct < 1e8) at(c, {"rig", "direct", "gain_db"}) = std::vector<double>{direct, direct};
        const double j = objective(evaluate(c, pass));
        if (j < scanJ) scanJ = j, scanBest = c;
      }
    if (chirps.size() * directs.size() > 1) take(st, pass, scanBest);
  }

  // One round: each fitted group's update in turn, each from where the previous left the fit.
  void fitRound(FitState& st, const Pass& pass) const {
    const double rate = 44100.0 / 1000.0;  // samples per ms (the synthesis rate is checked to be 44.1 kHz)
    auto takeCandidate = [&](const Json& candidate, bool onlyIfBetter = false) {
      take(st, pass, candidate, onlyIfBetter);
    };
    auto simScalar = [&](const char* k) { return st.s.scalars.at(k).median; };
    if (fits("latency")) {
      Json c = st.cfg;
      const double shift = std::round((realScalar("onset_ms") - simScalar("onset_ms")) * rate);
      const double latency = std::max(0.0, number(c, {"recording", "sensor", "latency_samples"}, 208) + shift);
      at(c, {"recording", "sensor", "latency_samples"}) = static_cast<int>(latency);
      if (shift != 0) takeCandidate(c);
    }
    if (fits("speaker_eq"))
      takeCandidate(equaliserStep(st.cfg, st.s, {"recording", "sensor", "speaker", "eq_db"}, "early_band_db"));
    if (fits("direct")) {
      // Both ears by the same amount (their difference is the ears group's), in dB.
      const std::vector<double> g = numbers(st.cfg, {"rig", "direct", "gain_db"}, {0.0, 0.0});
      const double diff = 0.5 * (g[0] - g[1]);
      golden(
          st.cfg, pass, -70.0 + std::abs(diff), 20.0 - std::abs(diff),
          [diff](Json& c, double x) {
            at(c, {"rig", "direct", "gain_db"}) =
                std::vector<double>{std::round((x + diff) * 100) / 100, std::round((x - diff) * 100) / 100};
          },
          takeCandidate);
    }
    if (fits("ears")) {
      Json c = st.cfg;
      std::vector<double> ears = numbers(c, {"recording", "sensor", "ear_gain_db"}, {0.0, 0.0});
      ears[1] = std::clamp(ears[1] - (realScalar("ild_db") - simScalar("ild_db")), -20.0, 20.0);
      at(c, {"recording", "sensor", "ear_gain_db"}) = ears;
      takeCandidate(c);
    }
    if (fits("chirp")) {
      golden(
          st.cfg, pass, std::log(0.001), std::log(0.03),
          [](Json& c, double x) {
            at(c, {"recording", "source", "duration_s"}) = std::round(std::exp(x) * 1e4) / 1e4;
          },
          takeCandidate);
    }
    fitMicrophone(st, pass, takeCandidate);
    fitLevels(st, takeCandidate);
  }

  template <typename Take>
  void fitMicrophone(FitState& st, const Pass& pass, Take& takeCandidate) const {
    if (fits("mic_low")) {
      const double high = number(st.cfg, {"recording", "sensor", "microphone", "high_hz"}, 8000.0);
      golden(
          st.cfg, pass, std::log(100.0), std::log(std::min(6000.0, 0.8 * high)),
          [](Json& c, double x) {
            at(c, {"recording", "sensor", "microphone", "low_hz"}) = std::round(std::exp(x));
          },
          takeCandidate);
    }
    if (fits("mic_high")) {
      const double low = number(st.cfg, {"recording", "sensor", "microphone", "low_hz"}, 3500.0);
      golden(
          st.cfg, pass, std::log(std::max(3000.0, 1.25 * low)), std::log(20000.0),
          [](Json& c, double x) {
            at(c, {"recording", "sensor", "microphone", "high_hz"}) = std::round(std::exp(x));
          },
          takeCandidate);
    }
  }

  // The levels: the gain to the real peak, the ambient noise's spectrum to the real noise shape
  // and its level to the real noise floor (its ratio to the direct sound).
  template <typename Take>
  void fitLevels(FitState& st, Take& takeCandidate) const {
    auto simScalar = [&](const char* k) { return st.s.scalars.at(k).median; };
    if (fits("gain")) {
      Json c = st.cfg;
      const double gain =
          number(c, {"recording", "sensor", "gain_db"}, -25.6) + realScalar("peak_dbfs") - simScalar("peak_dbfs");
      at(c, {"recording", "sensor", "gain_db"}) = std::clamp(gain, -200.0, 100.0);
      takeCandidate(c);
    }
    if (fits("noise_eq"))
      takeCandidate(equaliserStep(st.cfg, st.s, {"recording", "sensor", "noise", "ambient_eq_db"}, "noise_band_db"));
    const double noiseStep = realScalar("noise_floor_db") - simScalar("noise_floor_db");
    if (fits("noise") && std::isfinite(noiseStep)) {  // NaN: recordings start at their chirp
      Json c = st.cfg;
      const double level = number(c, {"recording", "sensor", "noise", "ambient_noise_dbfs"}, -60) + noiseStep;
      at(c, {"recording", "sensor", "noise", "ambient_noise_dbfs"}) =
          std::clamp(std::round(level * 100) / 100, -190.0, 20.0);
      takeCandidate(c);
    }
  }

  // An octave equaliser at `path` moved by 0.8 x (real - sim) of the band shares `bands` (a
  // fixed-point step: the shares are relative, so the gains are kept at zero mean; the level is
  // the gain's).
  Json equaliserStep(const Json& cfg, const Section& s, std::initializer_list<const char*> path,
                     const char* bands) const {
    Json c = cfg;
    std::vector<double> eq = numbers(c, path, std::vector<double>(scenes::kNumBands, 0.0));
    double mean = 0;
    for (int b = 0; b < scenes::kNumBands; ++b) {
      const double d = real_.vectors.at(bands)[b].median - s.vectors.at(bands)[b].median;
      if (std::isfinite(d)) eq[b] += 0.8 * d;
      eq[b] = std::clamp(eq[b], -40.0, 40.0);
      mean += eq[b] / scenes::kNumBands;
    }
    for (double& g : eq) g = std::clamp(std::round((g - mean) * 100) / 100, -40.0, 40.0);
    at(c, path) = eq;
    return c;
  }

  // One parameter by golden-section search of the objective over x in [lo, hi]; `set` writes the
  // parameter for x into a config. The result is taken only when it improves the objective.
  template <typename Set, typename Take>
  void golden(const Json& cfg, const Pass& pass, double lo, double hi, Set set, Take& take) const {
    if (!(lo < hi)) return;
    double a = lo, b = hi;
    auto jAt = [&](double x) {
      Json c = cfg;
      set(c, x);
      return objective(evaluate(c, pass));
    };
    const double phi = 0.5 * (std::sqrt(5.0) - 1.0);
    double x1 = b - phi * (b - a), x2 = a + phi * (b - a), f1 = jAt(x1), f2 = jAt(x2);
    for (int i = 0; i < 12; ++i) {
      if (f1 < f2)
        b = x2, x2 = x1, f2 = f1, x1 = b - phi * (b - a), f1 = jAt(x1);
      else
        a = x1, x1 = x2, f1 = f2, x2 = a + phi * (b - a), f2 = jAt(x2);
    }
    Json c = cfg;
    set(c, 0.5 * (a + b));
    take(c, true);
  }

  const CalibrationRequest& r_;
  const Section& real_;
  std::vector<ScenePoses> scenes_;
  std::set<std::string> groups_;
};

std::string fmt(double v, int digits = 2) {
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

Json distancesJson(const ReportDistances& d) {
  return Json{{"early_band_max_db", d.earlyBandMaxDb},     {"direct_to_echo_db", d.directToEchoDb},
              {"envelope_rms_db", d.envelopeRmsDb},        {"noise_floor_db", d.noiseFloorDb},
              {"noise_shape_max_db", d.noiseShapeMaxDb},   {"interaural_corr", d.interauralCorrelation},
              {"valid_pixels_points", d.validPixelsPoints}};
}

// The depth sensor's edge bands from the real depth's invalid columns: the leading (trailing) bins
// that are mostly invalid, their invalid fractions summed.
std::pair<double, double> edgeBands(const Section& real) {
  const std::vector<Summary>& col = real.vectors.at("column_invalid");
  double left = 0, right = 0;
  for (int b = 0; b < kColumnBins && col[b].median >= 0.5; ++b) left += col[b].median / kColumnBins;
  for (int b = kColumnBins - 1; b >= 0 && col[b].median >= 0.5; --b) right += col[b].median / kColumnBins;
  return {std::min(left, 0.5), std::min(right, 0.5)};
}

// The request's checks; returns the parameter groups to fit.
std::set<std::string> checkRequest(const CalibrationRequest& r) {
  if (r.outPath.empty()) throw InputError("no output file given", {"", "--out", "a .json path"});
  if (r.scenes.empty()) throw InputError("no scenes given", {"", "--scenes", "scene files or presets"});
  if (r.poses < 1) throw InputError("needs at least one pose", {"", "--poses", ">= 1"});
  if (r.rounds < 1) throw InputError("needs at least one round", {"", "--rounds", ">= 1"});
  std::set<std::string> groups;
  for (const std::string& g : r.fit) {
    if (std::find(kGroups.begin(), kGroups.end(), g) == kGroups.end()) {
      std::string all;
      for (const std::string& k : kGroups) all += (all.empty() ? "" : ", ") + k;
      throw InputError("unknown parameter group '" + g + "'", {"", "--fit", all});
    }
    groups.insert(g);
  }
  if (groups.empty())
    for (const std::string& g : kGroups)
      if (g != "mic_low" && g != "mic_high") groups.insert(g);
  for (double a : r.omniFractions)
    if (!(a >= 0 && a <= 1))
      throw InputError("omni fraction " + fmt(a) + " out of range", {"", "--omni-fractions", "0 ... 1"});
  return groups;
}

// The base config as JSON, its own provenance moved to `provenance` (the lines of its
// "calibration" array, when it is one of strings).
Json readBase(const CalibrationRequest& r, std::vector<std::string>& provenance) {
  Json base;
  try {
    base = Json::parse(r.configText);
  } catch (const Json::exception& e) {
    throw ConfigError(e.what(), {r.configSource});
  }
  if (!base.is_object()) throw ConfigError("the config is not a JSON object", {r.configSource});
  provenance.clear();
  if (base.contains("calibration") && base["calibration"].is_array())
    for (const Json& line : base["calibration"])
      if (line.is_string()) provenance.push_back(line.get<std::string>());
  base.erase("calibration");
  return base;
}

struct GridFit {
  Json best;
  double bestJ = INFINITY;
  Json grid = Json::array();    // {omni_fraction, objective} per directivity tried
  std::optional<double> holes;  // the depth sensor's hole fraction (depth group)
};

// The sensor fit at each speaker directivity of the grid (or the base pattern alone), each from
// the previous best.
GridFit fitOverDirectivity(Calibrator& cal, const CalibrationRequest& r, const std::set<std::string>& groups,
                           const Json& cfg, double baseOmniFraction, const Section& real) {
  std::vector<double> grid = groups.count("directivity") ? r.omniFractions : std::vector<double>{};
  if (grid.empty()) grid.push_back(baseOmniFraction);
  GridFit g;
  for (double a : grid) {
    Json c = g.best.is_null() ? cfg : g.best;
    if (groups.count("directivity")) {
      if (c.contains("speaker") && c["speaker"].is_object()) c["speaker"].erase("directivity");
      at(c, {"speaker", "omni_fraction"}) = a;
    }
    char what[64];
    std::snprintf(what, sizeof what, "omni fraction %.2f", a);
    const Pass pass = cal.simulate(c, what);
    if (groups.count("depth") && !g.holes) {
      // Holes cover an independent random share of the image: valid = valid_now x (1 - holes).
      const double now = cal.evaluate(c, pass).scalars.at("valid_pixel_fraction").median;
      const double target = real.scalars.at("valid_pixel_fraction").median;
      g.holes = std::clamp(1.0 - target / now, 0.0, 0.9);
    }
    auto [fitted, j] = cal.fitSensor(c, pass);
    log::info("calibrate: {}: objective {:.3f}", what, j);
    g.grid.push_back(Json{{"omni_fraction", a}, {"objective", j}});
    if (j < g.bestJ) g.bestJ = j, g.best = fitted;
  }
  return g;
}

// calibrated.md: what was fitted, the distances before and after, the directivity grid, the config.
std::string reportMarkdown(const CalibrationResult& result, const std::string& what, const std::string& groupList,
                           const Json& gridJson, std::size_t realCount) {
  std::ostringstream md;
  md << "# Calibration\n\n" << what << ".\n\nFitted groups: " << groupList << ".\n\n";
  md << "| distance | acceptance | base config | calibrated |\n|---|---|---|---|\n";
  const Json b = distancesJson(result.before), f = distancesJson(result.after);
  const std::vector<std::pair<std::string, double>> tolerances = {
      {"early_band_max_db", 4},  {"direct_to_echo_db", 4}, {"envelope_rms_db", 5},     {"noise_floor_db", 2},
      {"noise_shape_max_db", 4}, {"interaural_corr", 0.2}, {"valid_pixels_points", 10}};
  for (const auto& [k, tol] : tolerances)
    md << "| " << k << " | " << fmt(tol) << " | " << fmt(b[k].get<double>()) << " | " << fmt(f[k].get<double>())
       << " |\n";
  md << "| objective | | " << fmt(result.objectiveBefore) << " | " << fmt(result.objectiveAfter) << " |\n\n";
  md << "Objective at each speaker directivity (omni fraction; 1 = omnidirectional), the rest refitted at each:\n\n";
  md << "| omni fraction | objective |\n|---|---|\n";
  double jMin = INFINITY, jMax = -INFINITY;
  for (const Json& g : gridJson) {
    md << "| " << fmt(g["omni_fraction"].get<double>()) << " | " << fmt(g["objective"].get<double>()) << " |\n";
    jMin = std::min(jMin, g["objective"].get<double>()), jMax = std::max(jMax, g["objective"].get<double>());
  }
  if (gridJson.size() > 1)
    md << "\n"
       << (jMax - jMin < 0.25 * std::max(jMin, 1.0)
               ? "The objective hardly changes over the grid: these recordings do not pin the directivity down (a "
                 "weaker direct path does the same)."
               : "The objective changes over the grid: the recordings prefer the chosen directivity.")
       << "\n";
  if (realCount < kFewSamples)
    md << "\nFew real recordings (" << realCount
       << "): the fitted spectra and levels are those of these recordings, not of the rig in general.\n";
  md << "\nNot fitted (one recording cannot separate them): the speaker's position (the onset fixes latency + path / "
        "c), the chirp's "
        "band (the equaliser fits the product of its spectrum and the speaker's response).\n";
  md << "\n```json\n" << result.configJson << "```\n";
  return md.str();
}

}  // namespace

const std::vector<std::string>& calibrationGroups() {
  return kGroups;
}

CalibrationResult calibrate(const CalibrationRequest& r) {
  const std::set<std::string> groups = checkRequest(r);
  std::vector<std::string> baseProvenance;
  const Json given = readBase(r, baseProvenance);
  // The real recordings come with a depth camera's invalid pixels, which `make-dataset --format
  // bv2` models with the depth-sensor switch on: every pass simulates with it on, whichever groups
  // are fitted (with it off, the valid-pixel distance of a fit without the depth group compared
  // perfect synthetic depth with the real sensor's). The written config keeps the base's switch.
  const bool baseSaysSensor = given.contains("camera") && given["camera"].is_object() &&
                              given["camera"].contains("sensor") && given["camera"]["sensor"].is_object() &&
                              given["camera"]["sensor"].contains("enabled");
  Json base = given;
  if (!baseSaysSensor) at(base, {"camera", "sensor", "enabled"}) = true;
  const sim::SimulationConfig baseConfig = configFrom(base, r.configSource);  // checks every key now
  if (baseConfig.acoustics.synthesis.sampleRate != 44100)
    throw InputError("calibration runs at 44100 Hz (the real recordings' rate)",
                     {r.configSource, "synthesis.sample_rate_hz"});

  const LoadedSamples realSamples = loadSamples(r.realDir, "real", r.maxRealSamples, 0);
  const Section real = summariseAll(realSamples.samples);
  log::info("calibrate: {} real recording(s) from {}{}", realSamples.samples.size(), r.realDir,
            realSamples.samples.size() < kFewSamples ? " (few: the fit rests on them alone)" : "");

  Calibrator cal(r, real);
  cal.setGroups(groups);
  cal.samplePoses(baseConfig);

  CalibrationResult result;
  const Pass before = cal.simulate(base, "the base config");
  const Section beforeStats = cal.evaluate(base, before);
  result.before = distancesBetween(beforeStats, real);
  result.objectiveBefore = cal.objective(beforeStats);

  Json cfg = base;
  // The hole fraction comes from the first pass with the edge bands and no holes (depth group only).
  if (groups.count("depth")) {
    const auto [left, right] = edgeBands(real);
    at(cfg, {"camera", "sensor", "invalid_left_fraction"}) = std::round(left * 1000) / 1000;
    at(cfg, {"camera", "sensor", "invalid_right_fraction"}) = std::round(right * 1000) / 1000;
    at(cfg, {"camera", "sensor", "hole_fraction"}) = 0.0;
  }
  GridFit fit = fitOverDirectivity(cal, r, groups, cfg, baseConfig.acoustics.directivity.omniFraction, real);
  Json& best = fit.best;
  if (fit.holes) at(best, {"camera", "sensor", "hole_fraction"}) = std::round(*fit.holes * 1000) / 1000;

  // Provenance in the config itself.
  std::vector<std::string> fittedGroups(groups.begin(), groups.end());
  std::string groupList;
  for (const std::string& g : fittedGroups) groupList += (groupList.empty() ? "" : ", ") + g;
  std::ostringstream what;
  what << "fitted by batvision calibrate on " << realSamples.samples.size() << " real recording(s) ("
       << realSamples.note << "), " << r.poses << " simulated poses in " << r.scenes.size() << " scene(s), seed "
       << r.seed;
  std::vector<std::string> provenance{
      what.str(), "fitted groups: " + groupList,
      "every other value is the base config's (" + r.configSource + ") or the built-in default"};
  // A refit keeps the history of its base: the base's own lines follow, marked as such.
  for (const std::string& line : baseProvenance) provenance.push_back("base config: " + line);
  best["calibration"] = provenance;

  const Pass after = cal.simulate(best, "the calibrated config");
  const Section afterStats = cal.evaluate(best, after);
  result.after = distancesBetween(afterStats, real);
  result.objectiveAfter = cal.objective(afterStats);
  if (!baseSaysSensor) {
    best["camera"]["sensor"].erase("enabled");
    if (best["camera"]["sensor"].empty()) best["camera"].erase("sensor");
    if (best["camera"].empty()) best.erase("camera");
  }
  result.configJson = best.dump(2) + "\n";

  // The config, its report and its summary, each atomically.
  const std::filesystem::path out(r.outPath);
  if (!out.parent_path().empty()) makeDirectories(out.parent_path().string());
  writeFileAtomic(r.outPath, result.configJson);
  const std::string mdPath = (out.parent_path() / (out.stem().string() + ".md")).string();
  writeFileAtomic(mdPath, reportMarkdown(result, what.str(), groupList, fit.grid, realSamples.samples.size()));
  Json summary{{"before", distancesJson(result.before)},
               {"after", distancesJson(result.after)},
               {"objective_before", result.objectiveBefore},
               {"objective_after", result.objectiveAfter},
               {"directivity_grid", fit.grid},
               {"groups", fittedGroups},
               {"real_samples", realSamples.samples.size()}};
  writeFileAtomic((out.parent_path() / (out.stem().string() + ".summary.json")).string(), summary.dump(2) + "\n");
  return result;
}

}  // namespace bv::simreal

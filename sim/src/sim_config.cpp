#include "bv/sim/sim_config.h"

#include "bv/core/error.h"

namespace bv::sim {

// Keys of the simulation config (all optional; defaults are the default office quality):
//   seed                 integer   1       keys every random number (rays, diffuse signs, late noise)
//   threads              integer   0       worker threads, 0 = all; results do not depend on it
//   duration_s           seconds   0.5     length of the impulse response; later arrivals dropped
//   rays                 integer   7000    rays from the speaker
//   batch_rays           integer   256     rays per parallel batch (the unit of the fixed-order reduction)
//   max_order            integer   0       reflections after which a ray stops (0: none; a ray
//                                          stops past duration_s or below energy_threshold_db)
//   specular_order       integer   3       highest order of exact image-source paths, 0 ... 8
//   specular_complete_budget  integer 1e6  image-source paths are complete up to the highest
//                                          order whose exhaustive enumeration (P (P-1)^(k-1)
//                                          sequences per order k for P planes) fits this budget
//                                          (at most 1e7)
//   energy_threshold_db  dB        -60     a ray stops this far below its starting energy
//   roulette_db          dB        0       Russian roulette this far below a ray's start (0: off):
//                                          an unbiased end of its path (propagation.h)
//   split_time_s         seconds   0.08    statistical (diffuse) arrivals after this time form the
//                                          late field and are synthesised as noise; image-source
//                                          paths are always exact
//   early_bin_s          seconds   2e-5    early statistical arrivals (before split_time_s) merged per
//                                          cell of this width and one of 6 early_direction_cells^2
//                                          directions (energy-weighted delay and direction): memory
//                                          bounded by the cells, not the rays; 0: every one kept
//   early_direction_cells integer  8       cube-map cells per face edge of that merge, 1 ... 64
//   late_bin_s           seconds   0.001   bin width of the late field
//   late_smoothing       fraction  0.1     the late field's Monte Carlo noise smoothed in time over
//                                          +- this fraction of each bin's time, exact on
//                                          exponential decays (propagation.h); 0: off
//   late_estimator       string    "secondary_sources"  how paths ending specularly after a diffuse
//                                          reflection or beyond specular_order reach the receiver:
//                                          secondary_sources (every such reflection radiates to it
//                                          by Lambert's law) | receiver_sphere (propagation.h)
//   weight_window        bool      true    split rays far above the mean energy at their time into
//                                          independent copies, roulette those far below (unbiased;
//                                          propagation.h)
//   receiver_radius_m    metres    0.3     receiver sphere of late_estimator receiver_sphere; shrinks
//                                          to the distance of the nearest surface
//   direct               bool      true    include the direct sound
//   diffraction          bool      true    first-order edge diffraction (BTM) of the scene's convex
//                                          edges (propagation.h, diffraction.h)
//   diffraction_bin_s    seconds   1e-5    time bins of the diffracted responses, 1e-6 ... 5e-5
//   air.temperature_c    Celsius   20      speed of sound and air absorption
//   air.humidity_percent percent   50      relative humidity (air absorption)
//   air.pressure_kpa     kPa       101.325 ambient pressure (air absorption)
//   air.absorption       bool      true    apply ISO 9613-1 air absorption
//   speaker.directivity  string    "omni"  omni | subcardioid | cardioid | hypercardioid (facing rig +x)
//   speaker.omni_fraction  [0, 1]          the pattern's a (propagation.h) as a number, instead of
//                                          directivity (what `batvision calibrate` fits)
//   rig                  object            the rig geometry (speaker offset ...), parsed by parseRig (rig.h)
//   synthesis.sample_rate_hz   Hz  44100   sample rate of the impulse response
//   synthesis.filter_length    taps 4095   octave filter-bank length (odd)
//   synthesis.sinc_half_width  taps 16     fractional-delay sinc half width
//   synthesis.late_part        bool true   synthesise the late field (false drops it)
namespace {

SimConfig readKeys(const ConfigNode& node) {
  SimConfig c;
  PropagationConfig& p = c.propagation;
  p.seed = node.get<std::uint64_t>("seed", p.seed);
  p.threads = node.get("threads", p.threads);
  p.durationSeconds = node.get("duration_s", p.durationSeconds);
  p.rays = node.get<std::uint64_t>("rays", p.rays);
  p.batchRays = node.get("batch_rays", p.batchRays);
  p.maxOrder = node.get("max_order", p.maxOrder);
  p.specularOrder = node.get("specular_order", p.specularOrder);
  p.specularCompleteBudget = node.get<std::uint64_t>("specular_complete_budget", p.specularCompleteBudget);
  p.energyThresholdDb = node.get("energy_threshold_db", p.energyThresholdDb);
  p.rouletteDb = node.get("roulette_db", p.rouletteDb);
  p.splitTimeSeconds = node.get("split_time_s", p.splitTimeSeconds);
  p.lateBinSeconds = node.get("late_bin_s", p.lateBinSeconds);
  p.earlyBinSeconds = node.get("early_bin_s", p.earlyBinSeconds);
  p.earlyDirectionCells = node.get("early_direction_cells", p.earlyDirectionCells);
  p.lateSmoothing = node.get("late_smoothing", p.lateSmoothing);
  p.receiverRadiusMetres = node.get("receiver_radius_m", p.receiverRadiusMetres);
  p.weightWindow = node.get("weight_window", p.weightWindow);
  const std::string estimator = node.get("late_estimator", std::string("secondary_sources"));
  if (estimator == "secondary_sources")
    p.lateEstimator = PropagationConfig::LateEstimator::SecondarySources;
  else if (estimator == "receiver_sphere")
    p.lateEstimator = PropagationConfig::LateEstimator::ReceiverSphere;
  else
    node.fail("late_estimator", "unknown estimator '" + estimator + "'", "secondary_sources or receiver_sphere");
  p.direct = node.get("direct", p.direct);
  p.diffraction = node.get("diffraction", p.diffraction);
  p.diffractionBinSeconds = node.get("diffraction_bin_s", p.diffractionBinSeconds);

  const ConfigNode air = node.child("air");
  p.air.temperatureC = air.get("temperature_c", p.air.temperatureC);
  p.air.relativeHumidity = air.get("humidity_percent", p.air.relativeHumidity);
  p.air.pressureKPa = air.get("pressure_kpa", p.air.pressureKPa);
  p.airAbsorption = air.get("absorption", p.airAbsorption);

  const ConfigNode speaker = node.child("speaker");
  if (speaker.has("omni_fraction")) {
    if (speaker.has("directivity")) speaker.fail("omni_fraction", "given with directivity", "one of the two");
    c.directivity.omniFraction = speaker.get("omni_fraction", 1.0);
    if (!(c.directivity.omniFraction >= 0.0 && c.directivity.omniFraction <= 1.0))
      speaker.fail("omni_fraction", "out of range", "0 ... 1");
  }
  const std::string pattern = speaker.get("directivity", "omni");
  if (speaker.has("omni_fraction")) {
  } else if (pattern == "omni")
    c.directivity.omniFraction = 1.0;
  else if (pattern == "subcardioid")
    c.directivity.omniFraction = 0.7;
  else if (pattern == "cardioid")
    c.directivity.omniFraction = 0.5;
  else if (pattern == "hypercardioid")
    c.directivity.omniFraction = 0.25;
  else
    speaker.fail("directivity", "unknown pattern '" + pattern + "'", "omni, subcardioid, cardioid or hypercardioid");

  const ConfigNode syn = node.child("synthesis");
  SynthesisConfig& s = c.synthesis;
  s.sampleRate = syn.get("sample_rate_hz", s.sampleRate);
  s.filterLength = syn.get("filter_length", s.filterLength);
  s.sincHalfWidth = syn.get("sinc_half_width", s.sincHalfWidth);
  s.latePart = syn.get("late_part", s.latePart);
  c.rig = parseRig(node.child("rig"));
  return c;
}

// Range checks, reported against the file at the key's full path (the propagation's fields are
// named relative to `node`, the synthesis's relative to its section).
void checkRanges(const SimConfig& c, const ConfigNode& node) {
  const PropagationConfig& p = c.propagation;
  const SynthesisConfig& s = c.synthesis;
  try {
    validate(p);
  } catch (const InputError& e) {
    node.fail(e.context().field, e.message(), e.context().expected);
  }
  try {
    validate(s);
  } catch (const InputError& e) {
    node.fail("synthesis." + e.context().field, e.message(), e.context().expected);
  }
}

}  // namespace

SimConfig parseSimConfig(const ConfigNode& node) {
  const SimConfig c = readKeys(node);
  node.finish();
  checkRanges(c, node);
  return c;
}

SimConfig readSimConfig(const ConfigNode& node) {
  const SimConfig c = readKeys(node);
  checkRanges(c, node);
  return c;
}

SimConfig loadSimConfig(const std::string& path) {
  return parseSimConfig(ConfigNode::parseFile(path));
}

Source speakerAt(const SimConfig& config, const RigPose& pose) {
  Source s;
  s.positionWorld = config.rig.speakerWorld(pose);
  s.forwardWorld = config.rig.forwardWorld(pose);
  s.directivity = config.directivity;
  return s;
}

}  // namespace bv::sim

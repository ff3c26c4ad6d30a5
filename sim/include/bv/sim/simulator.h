#pragma once
// One pose in, one sample out: the whole simulation of the rig at a pose in a scene, as
// `batvision simulate` and the dataset generator run it:
//   propagation (arrivals at the head centre) -> binaural impulse response (HRIRs) ->
//   recording (source signal, sensor model) ; camera (depth, grayscale).
//
// The configuration file (JSON; unknown keys are errors) holds, all optional:
//   the acoustic keys of sim_config.h at the top level (rays, specular_order, air, speaker,
//   synthesis, rig, seed ...), and the sections
//   "binaural"  (binaural.h), "hrtf" (hrtf/hrir_set.h; its sample rate is the synthesis rate),
//   "recording" ({"source": signal.h, "sensor": sensor.h}), "camera" (camera.h),
//   "poses" (scenes/poses.h; the head height is the rig's, so poses.head_height_m may not differ),
//   "calibration" (an array of strings: what `batvision calibrate` fitted, on what; not used).
// Relative file paths in a config file (hrtf.sofa_path, recording.source.wav_path, the sensor's
// fir_path) are taken relative to the folder of that file.
#include <cstdint>
#include <memory>
#include <string>
#include <utility>

#include "bv/core/config.h"
#include "bv/hrtf/hrir_set.h"
#include "bv/scenes/poses.h"
#include "bv/sim/binaural.h"
#include "bv/sim/camera.h"
#include "bv/sim/propagation.h"
#include "bv/sim/recording.h"
#include "bv/sim/sim_config.h"

namespace bv::sim {

struct SimulationConfig {
  SimConfig acoustics;
  BinauralConfig binaural;
  hrtf::HrirSetOptions hrtf;
  RecordingConfig recording;
  CameraConfig camera;
  scenes::PoseSamplerConfig poses;

  // Reads every section of `root` and finishes it (unknown keys anywhere are ConfigErrors).
  static SimulationConfig fromConfig(const ConfigNode& root);
  static SimulationConfig fromFile(const std::string& path);
  static SimulationConfig defaults();
};

// What one pose costs, estimated from the configuration before anything runs (the coefficients are
// measured on an office with this code: about 20 000 source rays per second per core, 3.5 MB of
// impulse-response buffers per second of duration, 320 bytes per recording frame with its
// pictures, 10 M camera rays per second per core). SimulationConfig::fromConfig refuses a request
// above a day per pose or above the memory this machine has available, with these numbers.
struct ResourceEstimate {
  double seconds = 0;  // one pose, on `cores` cores
  double bytes = 0;    // peak memory of one pose
  int cores = 1;
  double availableBytes = 0;                                             // MemAvailable (0: unknown)
  std::vector<std::pair<std::string, double>> secondsByKey, bytesByKey;  // the terms, by config key
};
ResourceEstimate estimateResources(const SimulationConfig& config);
// Throws InputError naming `source` and the dominant key, with the estimate and the limit.
void refuseExhaustingRequests(const SimulationConfig& config, const std::string& source);

// What every scene shares: the HRIRs, the source signal and sensor responses.
class SimulationResources {
 public:
  static SimulationResources load(const SimulationConfig& config);

  const hrtf::HrirSet& hrirs() const { return *hrirs_; }
  const Recorder& recorder() const { return *recorder_; }

 private:
  std::shared_ptr<const hrtf::HrirSet> hrirs_;
  std::shared_ptr<const Recorder> recorder_;
};

struct SimulationTimings {
  double propagationSeconds = 0, synthesisSeconds = 0, recordingSeconds = 0, cameraSeconds = 0;
};

struct SimulatedSample {
  RigPose pose;
  Propagation propagation;  // arrivals at the head centre
  AudioBuffer binauralIr;   // 2 channels, recording.sensor.frames samples (the direct path included)
  AudioBuffer directIr;     // the rig's direct path alone (direct_path.h; empty for the "hrir" model)
  Recording recording;      // 2 channels, what the microphones record
  CameraImages camera;
  SimulationTimings timings;
};

// A scene prepared for simulation (Embree BVH and reflecting planes built once). `scene`,
// `config` and `resources` must outlive the simulator. simulate() is const and thread-safe.
class Simulator {
 public:
  Simulator(const scenes::Scene& scene, const SimulationConfig& config, const SimulationResources& resources);
  ~Simulator();
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  const AcousticScene& acousticScene() const;

  // Randomness keyed by (seed, config seed, sample): the same arguments give the same bytes on
  // any thread count.
  SimulatedSample simulate(const RigPose& pose, std::uint64_t seed, std::uint64_t sample) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace bv::sim

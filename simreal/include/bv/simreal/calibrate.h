#pragma once
// Calibration of the simulator to real recordings (`batvision calibrate`): the rig and recording
// parameters that the data can determine are fitted by minimising the sim-vs-real report's
// distances (sim_real.h) over a fixed set of simulated poses, and written as a simulation config
// that `simulate`, `make-dataset` and `report` runs take.
//
// What is fitted (the groups of `fit`; the default is every group but mic_low and mic_high, whose
// effect the speaker equaliser covers):
//   latency      sensor.latency_samples      <- the onset
//   gain         sensor.gain_db              <- the peak level
//   chirp        recording.source.duration_s <- the whole objective (golden section, 1 - 30 ms): the
//                                               envelope's first 15 ms and the direct-to-echo ratio
//   direct       rig.direct.gain_db (both)   <- the whole objective (golden section, -70 .. 20 dB)
//   ears         sensor.ear_gain_db (right)  <- the interaural level difference
//   speaker_eq   sensor.speaker.eq_db        <- the octave-band shares of the first 20 ms
//   mic_low      sensor.microphone.low_hz    <- the same shares and the noise's (golden section)
//   mic_high     sensor.microphone.high_hz   <- as mic_low
//   noise        sensor.noise.ambient_noise_dbfs <- the noise floor (before the chirp, re the direct sound)
//   noise_eq     sensor.noise.ambient_eq_db  <- the noise's octave-band shares
//   directivity  speaker.omni_fraction       <- the whole objective, over a grid (each value a new
//                                               simulation of the poses; the rest refitted at each)
//   depth        camera.sensor: invalid_left/right_fraction from the real depth's invalid columns,
//                hole_fraction from its valid-pixel fraction (holes are independent of the rest,
//                so valid = valid_without_holes x (1 - hole_fraction))
// The objective: the sum of squares of every residual over its acceptance tolerance (the band
// shares 250 Hz .. 16 kHz over 4 dB, the direct-to-echo ratio over 4 dB, the envelope's rms over
// 5 dB, the noise floor over 2 dB, the noise bands over 4 dB, the interaural correlation over 0.2,
// the onset over 0.1 ms, the peak over 1 dB). The updates of the level-like parameters are
// fixed-point steps (parameter += real - sim, damped); every step is evaluated and the best
// configuration seen is kept.
//
// What one recording cannot pin down, and the calibration keeps from the base config: the speaker's
// position (the onset fixes latency + path / c, not each), the chirp's band (it and the speaker's
// response act on the recording only as their product; the equaliser fits that product), and the
// split between a directional speaker and a weak direct path (both lower the direct-to-echo ratio;
// the directivity grid's objective values say how strongly the data prefer one).
//
// Every pass simulates with the depth-sensor model on (real recordings come with a depth camera's
// invalid pixels); the written config keeps the base's switch. Its "calibration" lines say what
// was fitted; a refit from a calibrated base keeps the base's lines after its own, each marked
// "base config:".
//
// Determinism: the poses, the simulations and the noise are keyed by `seed`; the result does not
// depend on the thread count.
#include <cstdint>
#include <string>
#include <vector>

#include "bv/simreal/report.h"

namespace bv::simreal {

struct CalibrationRequest {
  std::string realDir;  // a dataset or a folder of BatVision V2 files (as the report reads)
  std::vector<std::string> scenes = {"preset:office?seed=101", "preset:hallway?seed=102", "preset:conference?seed=103"};
  std::string configText = "{}";            // the base simulation config (JSON)
  std::string configSource = "<defaults>";  // its file name, for messages and relative paths
  int poses = 24;                           // simulated poses, spread over the scenes
  std::uint64_t seed = 1;
  std::vector<std::string> fit;  // groups (above); empty: the default set
  int rounds = 6;                // rounds of updates per directivity value
  std::vector<double> omniFractions = {1.0, 0.7, 0.5, 0.4, 0.3};
  int maxRealSamples = 200;
  std::string outPath;  // the calibrated config; a report <stem>.md beside it
};

struct CalibrationResult {
  ReportDistances before, after;  // of the base config and of the calibrated one (new simulations)
  double objectiveBefore = 0, objectiveAfter = 0;
  std::string configJson;  // what was written to outPath
};

// Every group name `fit` accepts, in the order of the table above.
const std::vector<std::string>& calibrationGroups();

// Throws InputError for an unknown group, a bad request, or unreadable real data.
CalibrationResult calibrate(const CalibrationRequest& request);

}  // namespace bv::simreal

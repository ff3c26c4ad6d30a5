#pragma once
// The sim-vs-real report: the statistics of recording_stats.h and of the depth images over a
// synthetic dataset and a real one, side by side, with the distances between them.
//
// Inputs: any dataset openDataset() reads (all splits pooled), or a loose folder of real samples
// named as the BatVision V2 files are (audio_<k>.wav, depth_<k>.npy, camera_<k>.jpeg), such as
// tests/data/bv2-sample/. At most `maxSamples` samples of each (the first ones).
//
// Outputs in `outDir`, written atomically:
//   report.json   every number: per dataset the median and interquartile range of each statistic
//                 (and per envelope bin and octave band), the sample count, the distances
//   report.md     the tables
//   report.html   one self-contained page (plots inline as SVG from gnuplot; opens offline)
// Distances (sim minus real, on the medians), with their definitions in the page:
//   early_band_max_db     max over the 250 Hz .. 16 kHz octaves of |share difference| of the first
//                         20 ms, dB
//   direct_to_echo_db     |difference| of the direct (0-3 ms) to echo (3-20 ms) ratio, dB
//   envelope_rms_db       rms over the 5 ms bins of 0-60 ms of the envelope difference, dB
//   noise_floor_db        |difference| of the noise floor (before the chirp) re the direct sound, dB
//   noise_shape_max_db    max over the 250 Hz .. 16 kHz octaves of |noise share difference|, dB
//   interaural_corr       |difference| of the interaural correlation
//   valid_pixels_points   |difference| of the valid-pixel percentage
// A statistic resting on fewer than 10 samples is flagged in every output.
#include <string>
#include <vector>

namespace bv::simreal {

struct ReportRequest {
  std::string simDir;
  std::string realDir;
  // Attachment folders (bv/io/attachment.h: training runs, experiments): their markdown, pictures
  // and curves, embedded after the comparison.
  std::vector<std::string> attachments;
  std::string outDir;
  int maxSamples = 200;
  double maxDepthM = 0;  // 0: each dataset's own
};

struct ReportDistances {
  double earlyBandMaxDb = 0, directToEchoDb = 0, envelopeRmsDb = 0, noiseFloorDb = 0, noiseShapeMaxDb = 0,
         interauralCorrelation = 0, validPixelsPoints = 0;
};

// Writes the three files; returns the distances.
ReportDistances writeReport(const ReportRequest& request);

}  // namespace bv::simreal

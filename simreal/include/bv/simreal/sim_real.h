#pragma once
// The statistics that compare synthetic recordings with real ones, shared by the sim-vs-real
// report (report.h) and the calibration (calibrate.h): per sample the recording's statistics
// (recording_stats.h), the depth image's and the GCC-PHAT's; per set of samples the median and
// interquartile range of each; between two sets the summary distances.
#include <map>
#include <string>
#include <vector>

#include "bv/dataset/depth.h"
#include "bv/dataset/encoding.h"
#include "bv/dataset/reader.h"
#include "bv/sim/audio.h"
#include "bv/simreal/recording_stats.h"
#include "bv/simreal/report.h"

namespace bv::simreal {

inline constexpr int kFewSamples = 10;  // a statistic on fewer samples is flagged
inline constexpr double kHistogramBinM = 0.5, kHistogramMaxM = 15.0;
inline constexpr int kGccLags = 600;            // lags of the mean GCC-PHAT kept (13.6 ms)
inline constexpr int kColumnBins = 64;          // the depth image's columns, binned
inline constexpr double kSpeedOfSound = 343.0;  // m/s: GCC-PHAT lags as range (lag x c / 2)

struct SampleStats {
  RecordingStats rec;
  double validFraction = 0, meanDepthM = 0, nearFraction = 0;
  std::vector<double> depthHistogram;
  std::vector<double> columnInvalid;  // per kColumnBins bins of the width: fraction of invalid pixels
  std::vector<double> gccAbs;         // |GCC-PHAT| of both ears averaged, first kGccLags lags
  std::vector<double> peakRangesM;    // ranges of the strongest GCC peaks after the direct one
};

// The statistics of one sample; `gcc` correlates with the chirp the speaker played. The two halves
// fill the recording's and the depth image's fields of `out`.
SampleStats analyseSample(const sim::AudioBuffer& audio, const dataset::DepthMap& depth, const dataset::GccPhat& gcc);
void analyseAudio(const sim::AudioBuffer& audio, const dataset::GccPhat& gcc, SampleStats& out);
void analyseDepth(const dataset::DepthMap& depth, SampleStats& out);

struct LoadedSamples {
  std::string name;
  std::vector<SampleStats> samples;
  std::string note;                          // what was read ("bv2 dataset DIR", "BatVision V2 files of DIR")
  std::vector<dataset::RawSample> examples;  // the first keepExamples samples as read (audio, depth, camera)
  std::vector<float> chirp;                  // the signal the speaker played (datasetChirp)
};

// Any dataset openDataset() reads (all splits pooled), or a loose folder of BatVision V2 files
// (audio_<k>.wav, depth_<k>.npy, camera_<k>.jpeg when present); the first `maxSamples` samples.
// InputError naming the folder or file when nothing can be read.
LoadedSamples loadSamples(const std::string& dir, const std::string& name, int maxSamples, double maxDepthM,
                          int keepExamples = 0);

struct Summary {
  double median = 0, q25 = 0, q75 = 0;  // NaN without finite values
  std::size_t n = 0;
};
Summary summarise(std::vector<double> values);  // non-finite values are skipped

// Every statistic of a set, by name: scalars (onset_ms, peak_dbfs, direct_db, echo_db,
// direct_to_echo_db, noise_floor_db, ild_db, itd_ms, interaural_correlation, valid_pixel_fraction,
// mean_depth_m, near_fraction_1m, gcc_peak_range_m) and vectors (envelope_db, early_band_db,
// tail_band_db, noise_band_db, depth_histogram, column_invalid, gcc_abs_mean).
struct Section {
  std::map<std::string, Summary> scalars;
  std::map<std::string, std::vector<Summary>> vectors;
};
Section summariseAll(const std::vector<SampleStats>& samples);

// The distances of report.h between the medians of two sections.
ReportDistances distancesBetween(const Section& sim, const Section& real);

}  // namespace bv::simreal

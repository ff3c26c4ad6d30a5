#pragma once
// The depth metrics of the seed paper (Eigen et al.'s set) and the L1 of its Table 2, without
// libtorch.
//
// For one image with ground truth d* and prediction d, over the valid pixels N (d* > 0):
//   Abs Rel  = mean |d - d*| / d*          Sq Rel = mean (d - d*)^2 / d*
//   RMSE     = sqrt(mean (d - d*)^2)       RMSE log = sqrt(mean (ln d - ln d*)^2)
//   delta_k  = fraction with max(d / d*, d* / d) < 1.25^k, k = 1, 2, 3
//   L1       = mean |d - d*|
// Predictions are first clamped to [minDepth, maxDepth] ("(0, max_depth]": the lower bound keeps
// the logarithm finite; it is 1e-3 of max_depth by default). Metrics are computed per image and then
// averaged over the images that have at least one valid pixel (the BatVision dataset code's rule);
// images without one are counted and skipped. The same numbers come in two scales: on depth
// normalised by max_depth (the seed's Table 1 is on this scale) and in metres. Abs Rel and the
// deltas are scale-free; Sq Rel, RMSE and L1 scale with max_depth (Sq Rel linearly); RMSE log is
// unchanged except through the clamp.
#include <cstddef>
#include <string>
#include <vector>

namespace bv::model {

struct DepthMetrics {
  double absRel = 0, sqRel = 0, rmse = 0, rmseLog = 0;
  double delta1 = 0, delta2 = 0, delta3 = 0;
  double l1 = 0;
};

// Per-image metrics; `valid` (optional, may be null) marks valid pixels, otherwise gt > 0 does.
// Returns false (and leaves `out` alone) when the image has no valid pixel.
bool imageMetrics(const float* prediction, const float* groundTruth, const float* valid, std::size_t pixels,
                  double minDepth, double maxDepth, DepthMetrics& out);

// Mean absolute error by ground-truth distance in bins of `binWidth` (metres), pooled over pixels.
struct DistanceBins {
  double binWidth = 1.0;
  std::vector<double> absErrorSum;  // per bin
  std::vector<std::size_t> count;   // per bin
  void add(double groundTruth, double absError);
  double meanAbsError(std::size_t bin) const { return count[bin] ? absErrorSum[bin] / count[bin] : 0.0; }
};

// Averages image metrics in both scales. add() takes normalised depth (prediction and target in
// units of max_depth, as the network produces them).
class MetricsAccumulator {
 public:
  explicit MetricsAccumulator(double maxDepthM, double minDepthFraction = 1e-3);
  // prediction / target: normalised depth, `pixels` values; mask: 1 valid (may be null: target > 0).
  void add(const float* prediction, const float* target, const float* mask, std::size_t pixels);

  DepthMetrics normalised() const;  // means over images
  DepthMetrics metres() const;
  std::size_t images() const { return images_; }
  std::size_t skippedImages() const { return skipped_; }
  const DistanceBins& byDistance() const { return bins_; }
  double maxDepthM() const { return maxDepthM_; }

 private:
  double maxDepthM_, minFraction_;
  DepthMetrics sumNorm_, sumMetres_;
  std::size_t images_ = 0, skipped_ = 0;
  DistanceBins bins_;
  std::vector<float> scratchPred_, scratchGt_;
};

// The metric names in table order, and a metric by name.
const std::vector<std::string>& metricNames();  // abs_rel sq_rel rmse rmse_log d1 d2 d3 l1
double metricValue(const DepthMetrics& m, const std::string& name);

}  // namespace bv::model

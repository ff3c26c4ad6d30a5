#include "bv/model/metrics.h"

#include <algorithm>
#include <cmath>

#include "bv/core/check.h"

namespace bv::model {

bool imageMetrics(const float* prediction, const float* groundTruth, const float* valid, std::size_t pixels,
                  double minDepth, double maxDepth, DepthMetrics& out) {
  double absRel = 0, sqRel = 0, sq = 0, sqLog = 0, l1 = 0;
  std::size_t n = 0, d1 = 0, d2 = 0, d3 = 0;
  for (std::size_t i = 0; i < pixels; ++i) {
    const double gt = groundTruth[i];
    if (valid ? valid[i] <= 0.5f : !(gt > 0)) continue;
    if (!(gt > 0)) continue;  // a mask that marks a zero depth valid: nothing to compare with
    const double p = std::clamp(static_cast<double>(prediction[i]), minDepth, maxDepth);
    const double diff = p - gt;
    absRel += std::abs(diff) / gt;
    sqRel += diff * diff / gt;
    sq += diff * diff;
    const double logDiff = std::log(p) - std::log(gt);
    sqLog += logDiff * logDiff;
    l1 += std::abs(diff);
    const double ratio = std::max(p / gt, gt / p);
    d1 += ratio < 1.25;
    d2 += ratio < 1.25 * 1.25;
    d3 += ratio < 1.25 * 1.25 * 1.25;
    ++n;
  }
  if (n == 0) return false;
  const double N = static_cast<double>(n);
  out.absRel = absRel / N;
  out.sqRel = sqRel / N;
  out.rmse = std::sqrt(sq / N);
  out.rmseLog = std::sqrt(sqLog / N);
  out.delta1 = d1 / N;
  out.delta2 = d2 / N;
  out.delta3 = d3 / N;
  out.l1 = l1 / N;
  return true;
}

void DistanceBins::add(double groundTruth, double absError) {
  const auto bin = static_cast<std::size_t>(std::max(0.0, std::floor(groundTruth / binWidth)));
  if (bin >= count.size()) {
    count.resize(bin + 1, 0);
    absErrorSum.resize(bin + 1, 0.0);
  }
  absErrorSum[bin] += absError;
  ++count[bin];
}

MetricsAccumulator::MetricsAccumulator(double maxDepthM, double minDepthFraction)
    : maxDepthM_(maxDepthM), minFraction_(minDepthFraction) {
  BV_CHECK_GT(maxDepthM, 0.0);
  BV_CHECK(minDepthFraction > 0 && minDepthFraction < 1);
}

namespace {
void accumulate(DepthMetrics& sum, const DepthMetrics& m) {
  sum.absRel += m.absRel;
  sum.sqRel += m.sqRel;
  sum.rmse += m.rmse;
  sum.rmseLog += m.rmseLog;
  sum.delta1 += m.delta1;
  sum.delta2 += m.delta2;
  sum.delta3 += m.delta3;
  sum.l1 += m.l1;
}
DepthMetrics divided(DepthMetrics m, std::size_t n) {
  if (n == 0) return m;
  const double k = 1.0 / static_cast<double>(n);
  m.absRel *= k, m.sqRel *= k, m.rmse *= k, m.rmseLog *= k;
  m.delta1 *= k, m.delta2 *= k, m.delta3 *= k, m.l1 *= k;
  return m;
}
}  // namespace

void MetricsAccumulator::add(const float* prediction, const float* target, const float* mask, std::size_t pixels) {
  DepthMetrics norm, metres;
  if (!imageMetrics(prediction, target, mask, pixels, minFraction_, 1.0, norm)) {
    ++skipped_;
    return;
  }
  scratchPred_.resize(pixels);
  scratchGt_.resize(pixels);
  const float k = static_cast<float>(maxDepthM_);
  for (std::size_t i = 0; i < pixels; ++i) {
    scratchPred_[i] = prediction[i] * k;
    scratchGt_[i] = target[i] * k;
  }
  imageMetrics(scratchPred_.data(), scratchGt_.data(), mask, pixels, minFraction_ * maxDepthM_, maxDepthM_, metres);
  accumulate(sumNorm_, norm);
  accumulate(sumMetres_, metres);
  ++images_;
  for (std::size_t i = 0; i < pixels; ++i) {
    const double gt = scratchGt_[i];
    if ((mask ? mask[i] <= 0.5f : !(gt > 0)) || !(gt > 0)) continue;
    const double p = std::clamp(static_cast<double>(scratchPred_[i]), minFraction_ * maxDepthM_, maxDepthM_);
    bins_.add(gt, std::abs(p - gt));
  }
}

DepthMetrics MetricsAccumulator::normalised() const {
  return divided(sumNorm_, images_);
}
DepthMetrics MetricsAccumulator::metres() const {
  return divided(sumMetres_, images_);
}

const std::vector<std::string>& metricNames() {
  static const std::vector<std::string> names{"abs_rel", "sq_rel", "rmse", "rmse_log", "d1", "d2", "d3", "l1"};
  return names;
}

double metricValue(const DepthMetrics& m, const std::string& name) {
  if (name == "abs_rel") return m.absRel;
  if (name == "sq_rel") return m.sqRel;
  if (name == "rmse") return m.rmse;
  if (name == "rmse_log") return m.rmseLog;
  if (name == "d1") return m.delta1;
  if (name == "d2") return m.delta2;
  if (name == "d3") return m.delta3;
  if (name == "l1") return m.l1;
  BV_CHECK_MSG(false, "unknown metric " + name);
  return 0;
}

}  // namespace bv::model

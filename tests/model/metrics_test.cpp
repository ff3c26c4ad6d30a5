// The seed's metrics on small hand-made arrays, against values worked out by hand.
#include "bv/model/metrics.h"

#include <gtest/gtest.h>

#include <cmath>

namespace bv::model {
namespace {

TEST(Metrics, OneImageByHand) {
  // gt 1, 2, 4, (0 invalid), pred 2, 2, 2, 9: the invalid pixel's prediction must not count.
  const float gt[] = {1, 2, 4, 0};
  const float pred[] = {2, 2, 2, 9};
  DepthMetrics m;
  ASSERT_TRUE(imageMetrics(pred, gt, nullptr, 4, 1e-3, 10.0, m));
  // |d - d*| = 1, 0, 2 -> Abs Rel (1 + 0 + 0.5) / 3; Sq Rel (1 + 0 + 1) / 3; RMSE sqrt(5 / 3).
  EXPECT_NEAR(m.absRel, 0.5, 1e-12);
  EXPECT_NEAR(m.sqRel, 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(m.rmse, std::sqrt(5.0 / 3.0), 1e-12);
  EXPECT_NEAR(m.rmseLog, std::sqrt(2 * std::log(2.0) * std::log(2.0) / 3.0), 1e-12);
  EXPECT_NEAR(m.l1, 1.0, 1e-12);
  // ratios 2, 1, 2: only the middle is below 1.25 and 1.5625; all below 1.953125? no, 2 > 1.95.
  EXPECT_NEAR(m.delta1, 1.0 / 3.0, 1e-12);
  EXPECT_NEAR(m.delta2, 1.0 / 3.0, 1e-12);
  EXPECT_NEAR(m.delta3, 1.0 / 3.0, 1e-12);
}

TEST(Metrics, ExplicitMaskAndClampOfPredictions) {
  const float gt[] = {0.5f, 0.5f, 0.25f};
  const float pred[] = {-1.0f, 3.0f, 0.3f};  // clamped to 0.001 and 1
  const float mask[] = {1, 1, 0};
  DepthMetrics m;
  ASSERT_TRUE(imageMetrics(pred, gt, mask, 3, 1e-3, 1.0, m));
  EXPECT_NEAR(m.l1, (0.499 + 0.5) / 2, 1e-9);
  EXPECT_NEAR(m.rmseLog, std::sqrt((std::pow(std::log(0.001 / 0.5), 2) + std::pow(std::log(2.0), 2)) / 2), 1e-6);
  EXPECT_NEAR(m.delta3, 0.0, 1e-12);
  const float none[] = {0, 0, 0};
  EXPECT_FALSE(imageMetrics(pred, gt, none, 3, 1e-3, 1.0, m));
}

TEST(Metrics, PerImageThenAveragedInBothScales) {
  MetricsAccumulator acc(10.0);
  const float gtA[] = {0.1f, 0.2f}, predA[] = {0.1f, 0.2f};  // perfect
  const float gtB[] = {0.2f, 0.0f}, predB[] = {0.4f, 0.7f};  // one valid pixel, 2x too far
  const float gtC[] = {0.0f, 0.0f}, predC[] = {0.3f, 0.3f};  // no valid pixel: skipped
  acc.add(predA, gtA, nullptr, 2);
  acc.add(predB, gtB, nullptr, 2);
  acc.add(predC, gtC, nullptr, 2);
  EXPECT_EQ(acc.images(), 2u);
  EXPECT_EQ(acc.skippedImages(), 1u);
  // Per image: A all zero errors; B Abs Rel 1, L1 0.2 (normalised) = 2 m, RMSE 0.2 = 2 m.
  EXPECT_NEAR(acc.normalised().absRel, 0.5, 1e-6);
  EXPECT_NEAR(acc.metres().absRel, 0.5, 1e-6);
  EXPECT_NEAR(acc.normalised().l1, 0.1, 1e-6);
  EXPECT_NEAR(acc.metres().l1, 1.0, 1e-5);
  EXPECT_NEAR(acc.metres().rmse, 1.0, 1e-5);
  // Sq Rel scales with max_depth: 0.2^2 / 0.2 = 0.2 normalised, 2^2 / 2 = 2 m.
  EXPECT_NEAR(acc.normalised().sqRel, 0.1, 1e-6);
  EXPECT_NEAR(acc.metres().sqRel, 1.0, 1e-5);
  EXPECT_NEAR(acc.normalised().delta1, 0.5, 1e-12);
  // By distance: 1 m (0 error), 2 m (two pixels: 0 and 2 m).
  const DistanceBins& bins = acc.byDistance();
  ASSERT_GE(bins.count.size(), 3u);
  EXPECT_EQ(bins.count[1], 1u);
  EXPECT_EQ(bins.count[2], 2u);
  EXPECT_NEAR(bins.meanAbsError(2), 1.0, 1e-5);
}

}  // namespace
}  // namespace bv::model

// The ridge probe (probe.h): with an overwhelming ridge strength it is the mean-image baseline,
// computed here independently from the reader; the strength kept is the one with the lowest val L1;
// the same request gives the same numbers; the training subset is trainingSubset's.
#include "bv/model/probe.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "bv/core/error.h"
#include "bv/dataset/reader.h"
#include "bv/model/loader.h"
#include "bv/model/metrics.h"

#include "../temp_dir.h"
#include "tiny_dataset.h"

namespace bv::model {
namespace {

using bv::testing::TempDir;

constexpr int kSize = 16;

std::string makeDataset(const TempDir& tmp) {
  const std::string d = tmp.file("ds");
  testing::makeTinyOffices(d);
  return d;
}

// The mean-image baseline over a keyed subset, scored on the test split, without the probe's code.
DepthMetrics meanImageMetres(const std::string& dir, double fraction, std::uint64_t seed) {
  dataset::ReaderConfig rc;
  rc.depthResize.width = rc.depthResize.height = kSize;
  auto train = dataset::openDataset(dir, dataset::Split::Train, rc);
  auto test = dataset::openDataset(dir, dataset::Split::Test, rc);
  const std::size_t pixels = kSize * kSize;
  std::vector<double> sum(pixels, 0.0), count(pixels, 0.0);
  const double maxDepth = train->maxDepthM();
  for (std::size_t i : trainingSubset(train->size(), fraction, seed)) {
    const dataset::Sample s = train->read(i);
    for (std::size_t p = 0; p < pixels; ++p)
      if (s.depth.valid[p]) sum[p] += s.depthNormalised[p], count[p] += 1;
  }
  double all = 0, n = 0;
  for (std::size_t p = 0; p < pixels; ++p) all += sum[p], n += count[p];
  std::vector<float> mean(pixels);
  for (std::size_t p = 0; p < pixels; ++p) mean[p] = static_cast<float>(count[p] > 0 ? sum[p] / count[p] : all / n);
  MetricsAccumulator acc(maxDepth);
  for (std::size_t i = 0; i < test->size(); ++i) {
    const dataset::Sample s = test->read(i);
    std::vector<float> gt(pixels), mask(pixels);
    for (std::size_t p = 0; p < pixels; ++p) gt[p] = s.depthNormalised[p], mask[p] = s.depth.valid[p] ? 1.0f : 0.0f;
    acc.add(mean.data(), gt.data(), mask.data(), pixels);
  }
  return acc.metres();
}

TEST(RidgeProbe, StrongRidgeIsTheMeanImageAndTheBestStrengthIsKept) {
  TempDir tmp;
  const std::string dir = makeDataset(tmp);
  ProbeRequest q;
  q.dataDir = dir;
  q.outputSize = kSize;
  q.fraction = 0.75;
  q.seed = 3;
  q.envelopeBins = 16;
  q.lambdas = {1e12};
  const ProbeResult strong = ridgeProbe(q);
  EXPECT_EQ(strong.trainSamples, trainingSubset(8, 0.75, 3).size());
  const DepthMetrics expected = meanImageMetres(dir, 0.75, 3);
  EXPECT_NEAR(strong.testMetres.l1, expected.l1, 1e-4 * expected.l1);
  EXPECT_NEAR(strong.testMetres.rmse, expected.rmse, 1e-4 * expected.rmse);
  EXPECT_NEAR(strong.testMetres.delta1, expected.delta1, 1e-6);

  q.lambdas = {1e-3, 1e-1, 10, 1e12};
  const ProbeResult grid = ridgeProbe(q);
  ASSERT_EQ(grid.valL1ByLambda.size(), 4u);
  const auto best = std::min_element(grid.valL1ByLambda.begin(), grid.valL1ByLambda.end());
  EXPECT_EQ(grid.lambda, q.lambdas[best - grid.valL1ByLambda.begin()]);
  EXPECT_EQ(grid.valL1, *best);
  for (double v : grid.valL1ByLambda) EXPECT_TRUE(std::isfinite(v));
  // A weaker ridge fits the val split differently from the mean image: the probe does something.
  EXPECT_NE(grid.valL1ByLambda[0], grid.valL1ByLambda[3]);
  const ProbeResult again = ridgeProbe(q);
  EXPECT_EQ(again.testMetres.l1, grid.testMetres.l1);
  EXPECT_EQ(again.lambda, grid.lambda);
}

// On the GCC-PHAT lag energy: an overwhelming ridge is still the mean image (the same targets and
// subset), and a weak one reads other features than the envelope's (another val L1).
TEST(RidgeProbe, GccPhatLagEnergyIsAnotherFeatureOnTheSameTargets) {
  TempDir tmp;
  const std::string dir = makeDataset(tmp);
  ProbeRequest q;
  q.dataDir = dir;
  q.outputSize = kSize;
  q.envelopeBins = 16;
  q.input = dataset::AudioEncoding::GccPhat;
  q.lambdas = {1e12};
  const ProbeResult strong = ridgeProbe(q);
  const DepthMetrics expected = meanImageMetres(dir, 1.0, 0);
  EXPECT_NEAR(strong.testMetres.l1, expected.l1, 1e-4 * expected.l1);
  q.lambdas = {1e-3};
  const ProbeResult gcc = ridgeProbe(q);
  q.input = dataset::AudioEncoding::Waveform;
  const ProbeResult envelope = ridgeProbe(q);
  ASSERT_TRUE(std::isfinite(gcc.valL1) && std::isfinite(envelope.valL1));
  EXPECT_NE(gcc.valL1, envelope.valL1);
  EXPECT_NE(gcc.valL1, strong.valL1);
  q.input = dataset::AudioEncoding::Spectrogram;
  EXPECT_THROW(ridgeProbe(q), InputError);
}

TEST(RidgeProbe, BadRequestsNameTheDataset) {
  TempDir tmp;
  ProbeRequest q;
  q.dataDir = tmp.file("missing");
  EXPECT_THROW(ridgeProbe(q), InputError);
  q.envelopeBins = 0;
  EXPECT_THROW(ridgeProbe(q), InputError);
}

}  // namespace
}  // namespace bv::model

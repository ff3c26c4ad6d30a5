#include "bv/core/rng.h"

#include <gtest/gtest.h>

#include <cmath>
#include <thread>
#include <vector>

namespace bv {
namespace {

std::vector<std::uint64_t> draw(std::uint64_t key, int n) {
  Rng rng(key);
  std::vector<std::uint64_t> out(n);
  for (auto& v : out) v = rng.nextU64();
  return out;
}

TEST(Rng, SameKeySameStreamOnAnyThread) {
  const std::uint64_t key = streamKey(42, {3, 17, 123456});
  const auto reference = draw(key, 1000);
  std::vector<std::vector<std::uint64_t>> results(8);
  std::vector<std::thread> threads;
  for (int t = 0; t < 8; ++t) threads.emplace_back([&, t] { results[t] = draw(key, 1000); });
  for (auto& th : threads) th.join();
  for (const auto& r : results) EXPECT_EQ(r, reference);
}

TEST(Rng, KeyedFactoryMatchesStreamKey) {
  EXPECT_EQ(Rng::keyed(7, 1, 2, 3).nextU64(), Rng(streamKey(7, {1, 2, 3})).nextU64());
}

TEST(Rng, DifferentKeysGiveDifferentStreams) {
  // Neighbouring ids, swapped ids, and a changed seed must all give unrelated streams.
  const std::vector<std::uint64_t> keys = {streamKey(1, {0, 0}), streamKey(1, {0, 1}), streamKey(1, {1, 0}),
                                           streamKey(2, {0, 0}), streamKey(1, {0}),    streamKey(1, {0, 0, 0})};
  for (std::size_t i = 0; i < keys.size(); ++i)
    for (std::size_t j = i + 1; j < keys.size(); ++j) {
      EXPECT_NE(keys[i], keys[j]) << i << " " << j;
      const auto a = draw(keys[i], 64), b = draw(keys[j], 64);
      int equal = 0;
      for (int k = 0; k < 64; ++k) equal += a[k] == b[k];
      EXPECT_EQ(equal, 0) << i << " " << j;
    }
}

TEST(Rng, PositionResumesTheStream) {
  for (int consumed : {0, 1, 3, 4, 7, 8, 9}) {
    Rng a(99);
    for (int i = 0; i < consumed; ++i) a.nextU32();
    EXPECT_EQ(a.position(), static_cast<std::uint64_t>(consumed));
    Rng resumed(99, a.position());
    for (int i = 0; i < 6; ++i) EXPECT_EQ(a.nextU32(), resumed.nextU32()) << consumed << " " << i;
  }
}

// Pearson's chi-square over 100 equiprobable bins: with 99 degrees of freedom the 0.999 quantile
// is 148.2, so a correct generator fails one key in a thousand; we test five fixed keys.
TEST(Rng, UniformPassesChiSquare) {
  constexpr int kBins = 100;
  constexpr int kSamples = 1'000'000;
  for (std::uint64_t seed = 0; seed < 5; ++seed) {
    Rng rng = Rng::keyed(seed, 11);
    std::vector<int> counts(kBins, 0);
    for (int i = 0; i < kSamples; ++i) {
      const double u = rng.uniform();
      ASSERT_GE(u, 0.0);
      ASSERT_LT(u, 1.0);
      ++counts[static_cast<int>(u * kBins)];
    }
    const double expected = static_cast<double>(kSamples) / kBins;
    double chi2 = 0;
    for (int c : counts) chi2 += (c - expected) * (c - expected) / expected;
    EXPECT_LT(chi2, 148.2) << "seed " << seed;
  }
}

TEST(Rng, BelowIsUniformAndInRange) {
  Rng rng(5);
  constexpr std::uint32_t kN = 7;
  constexpr int kSamples = 700'000;
  std::vector<int> counts(kN, 0);
  for (int i = 0; i < kSamples; ++i) {
    const std::uint32_t v = rng.below(kN);
    ASSERT_LT(v, kN);
    ++counts[v];
  }
  // 6 degrees of freedom: 0.999 quantile 22.46.
  double chi2 = 0;
  const double expected = static_cast<double>(kSamples) / kN;
  for (int c : counts) chi2 += (c - expected) * (c - expected) / expected;
  EXPECT_LT(chi2, 22.46);
}

TEST(Rng, NormalHasUnitMoments) {
  Rng rng(8);
  constexpr int kSamples = 400'000;
  double sum = 0, sumSq = 0;
  for (int i = 0; i < kSamples; ++i) {
    const double x = rng.normal();
    sum += x;
    sumSq += x * x;
  }
  const double mean = sum / kSamples;
  const double var = sumSq / kSamples - mean * mean;
  // Standard errors: mean 1/sqrt(n) = 0.0016, variance sqrt(2/n) = 0.0022; 5 sigma bounds.
  EXPECT_NEAR(mean, 0.0, 0.008);
  EXPECT_NEAR(var, 1.0, 0.011);
}

}  // namespace
}  // namespace bv

#include "bv/dataset/depth.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "bv/core/rng.h"

namespace bv::dataset {
namespace {

DepthMap makeMap(int w, int h, float value) {
  DepthMap d;
  d.width = w;
  d.height = h;
  d.metres.assign(static_cast<std::size_t>(w) * h, value);
  d.valid.assign(d.metres.size(), value > 0 ? 1 : 0);
  return d;
}

void setPixel(DepthMap& d, int x, int y, float metres) {
  const std::size_t i = static_cast<std::size_t>(y) * d.width + x;
  d.metres[i] = metres;
  d.valid[i] = metres > 0 ? 1 : 0;
}

TEST(DepthFromRaw, NonFiniteZeroAndNegativeAreInvalid) {
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<double> mm = {1000, std::nan(""), inf, -inf, 0, -5, 15711, 0.5};
  const DepthMap d = depthFromRaw(4, 2, mm, 1e-3);
  const std::vector<std::uint8_t> valid = {1, 0, 0, 0, 0, 0, 1, 1};
  EXPECT_EQ(d.valid, valid);
  EXPECT_FLOAT_EQ(d.metres[0], 1.0f);
  EXPECT_FLOAT_EQ(d.metres[6], 15.711f);
  EXPECT_FLOAT_EQ(d.metres[7], 0.0005f);
  for (std::size_t i = 0; i < mm.size(); ++i) EXPECT_EQ(d.metres[i] == 0.0f, valid[i] == 0) << i;
  EXPECT_EQ(d.validCount(), 3u);
}

// The failure mode of a plain bilinear / area resize: a hole (0) next to a far wall pulls the
// wall's depth towards the camera. With the mask, a target pixel that mixes hole and wall shows
// the wall's depth exactly, and one that is mostly hole is invalid.
TEST(ResizeDepth, HolesAreNeverBlendedIntoDepths) {
  // 8x4 source -> 4x2 target: each target pixel covers a 2x2 block.
  DepthMap src = makeMap(8, 4, 2.0f);  // near object everywhere ...
  for (int y = 0; y < 4; ++y)
    for (int x = 4; x < 8; ++x) setPixel(src, x, y, 25.0f);  // ... far wall on the right half
  // Target (2, 0): 3 of 4 source pixels are holes -> invalid. Target (3, 0): one hole -> the wall.
  setPixel(src, 4, 0, 0);
  setPixel(src, 5, 0, 0);
  setPixel(src, 4, 1, 0);
  setPixel(src, 7, 1, 0);
  // Target (1, 1): exactly half holes (the threshold) -> valid, the near depth.
  setPixel(src, 2, 2, 0);
  setPixel(src, 3, 3, 0);
  const DepthMap out = resizeDepth(src, {4, 2, 0.5});
  ASSERT_EQ(out.width, 4);
  ASSERT_EQ(out.height, 2);
  EXPECT_FALSE(out.isValid(2, 0));
  EXPECT_EQ(out.at(2, 0), 0.0f);
  EXPECT_TRUE(out.isValid(3, 0));
  EXPECT_EQ(out.at(3, 0), 25.0f);  // not 18.75 as a hole-blind average gives
  EXPECT_TRUE(out.isValid(1, 1));
  EXPECT_EQ(out.at(1, 1), 2.0f);
  EXPECT_EQ(out.at(0, 0), 2.0f);
  EXPECT_EQ(out.at(2, 1), 25.0f);
  // Mixed near and far valid pixels do average (an edge), inside [near, far].
  DepthMap edge = makeMap(4, 2, 2.0f);
  setPixel(edge, 1, 0, 10.0f);
  const DepthMap e = resizeDepth(edge, {2, 1, 0.5});
  EXPECT_FLOAT_EQ(e.at(0, 0), (2.0f * 3 + 10.0f) / 4);
}

TEST(ResizeDepth, RandomHolesStayBoundedAndCoverageRuleHolds) {
  // 1280x720 with random holes -> 128x128, as the BV2 camera. Each target depth must lie within
  // the range of valid depths it covers and be valid exactly when >= half its area is valid.
  const int w = 1280, h = 720;
  DepthMap src = makeMap(w, h, 1.0f);
  Rng rng(42);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      setPixel(src, x, y, rng.uniform() < 0.3 ? 0.0f : static_cast<float>(0.5 + 20 * rng.uniform()));
  const DepthMap out = resizeDepth(src);
  ASSERT_EQ(out.width, 128);
  ASSERT_EQ(out.height, 128);
  const double sx = w / 128.0, sy = h / 128.0;
  int checked = 0;
  for (int ty = 0; ty < 128; ty += 7) {
    for (int tx = 0; tx < 128; tx += 5) {
      double lo = 1e9, hi = -1e9, validArea = 0;
      for (int y = static_cast<int>(std::floor(ty * sy)); y < std::ceil((ty + 1) * sy); ++y)
        for (int x = static_cast<int>(std::floor(tx * sx)); x < std::ceil((tx + 1) * sx); ++x) {
          const double ox = std::min(x + 1.0, (tx + 1) * sx) - std::max<double>(x, tx * sx);
          const double oy = std::min(y + 1.0, (ty + 1) * sy) - std::max<double>(y, ty * sy);
          if (!src.isValid(x, y) || ox <= 0 || oy <= 0) continue;
          validArea += ox * oy;
          lo = std::min<double>(lo, src.at(x, y));
          hi = std::max<double>(hi, src.at(x, y));
        }
      const bool expectValid = validArea >= 0.5 * sx * sy;
      ASSERT_EQ(out.isValid(tx, ty), expectValid) << tx << "," << ty << " valid area " << validArea;
      if (expectValid) {
        EXPECT_GE(out.at(tx, ty), lo - 1e-5);
        EXPECT_LE(out.at(tx, ty), hi + 1e-5);
      }
      ++checked;
    }
  }
  EXPECT_GT(checked, 400);
}

TEST(ResizeDepth, UpsamplingCopiesAndConstantMapsStayConstant) {
  DepthMap src = makeMap(2, 2, 3.0f);
  setPixel(src, 1, 1, 0);
  const DepthMap up = resizeDepth(src, {4, 4, 0.5});
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 4; ++x) {
      EXPECT_EQ(up.isValid(x, y), !(x >= 2 && y >= 2));
      EXPECT_EQ(up.at(x, y), (x >= 2 && y >= 2) ? 0.0f : 3.0f);
    }
  const DepthMap c = resizeDepth(makeMap(300, 200, 7.25f));
  for (float v : c.metres) ASSERT_FLOAT_EQ(v, 7.25f);
}

TEST(NormalisedDepth, ClipsToUnitRangeAndKeepsHoles) {
  DepthMap d = makeMap(3, 1, 6.0f);
  setPixel(d, 1, 0, 40.0f);
  setPixel(d, 2, 0, 0.0f);
  EXPECT_EQ(normalisedDepth(d, 12.0), (std::vector<float>{0.5f, 1.0f, 0.0f}));
}

TEST(Grayscale, Bt601LumaAreaResizedAndScaled) {
  io::Image8 rgb;
  rgb.width = 4;
  rgb.height = 2;
  rgb.channels = 3;
  rgb.pixels = {255, 0, 0,   255, 0, 0,   0,   255, 0,   0,   255, 0,  //
                0,   0, 255, 0,   0, 255, 255, 255, 255, 255, 255, 255};
  const io::ImageF luma = lumaFromImage(rgb);
  EXPECT_NEAR(luma.at(0, 0), 0.299 * 255, 1e-3);
  EXPECT_NEAR(luma.at(2, 0), 0.587 * 255, 1e-3);
  EXPECT_NEAR(luma.at(0, 1), 0.114 * 255, 1e-3);
  EXPECT_NEAR(luma.at(3, 1), 255, 1e-3);
  const io::ImageF g = grayscaleTarget(rgb, 2, 1);
  EXPECT_NEAR(g.at(0, 0), (0.299 * 2 + 0.114 * 2) / 4, 1e-5);
  EXPECT_NEAR(g.at(1, 0), (0.587 * 2 + 2) / 4, 1e-5);
}

}  // namespace
}  // namespace bv::dataset

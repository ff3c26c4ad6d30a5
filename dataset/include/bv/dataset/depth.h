#pragma once
// Depth maps with a valid-pixel mask, and the preparation of the network's 128x128 targets.
//
// Resampling rule (resizeDepth): area (box) resampling that sees only valid pixels. Each target
// pixel covers a rectangle of the source image (source width / target width by source height /
// target height pixels, fractional at the edges, so up- and down-sampling use the same rule). Its
// depth is the coverage-weighted mean of the VALID source pixels inside that rectangle; invalid
// source pixels contribute neither depth nor weight. The target pixel is valid only when the
// valid pixels cover at least `minValidFraction` of its rectangle; otherwise it is invalid
// (depth 0). A hole therefore never pulls a depth towards 0, and a target pixel is never made
// from a sliver of valid data: its depth always lies between the smallest and largest valid
// depths it covers.
#include <cstdint>
#include <vector>

#include "bv/io/image_io.h"

namespace bv::dataset {

// Network target size.
constexpr int kTargetSize = 128;

// Z-depth in metres with a valid mask. Invariant: valid[i] == 0 exactly where metres[i] == 0;
// valid depths are finite and > 0.
struct DepthMap {
  int width = 0;
  int height = 0;
  std::vector<float> metres;        // height * width, row-major, top row first; 0 where invalid
  std::vector<std::uint8_t> valid;  // height * width, 1 = valid

  std::size_t size() const { return metres.size(); }
  std::size_t validCount() const;
  float at(int x, int y) const { return metres[static_cast<std::size_t>(y) * width + x]; }
  bool isValid(int x, int y) const { return valid[static_cast<std::size_t>(y) * width + x] != 0; }
};

// A depth map from raw values: depth = raw * metresPerUnit where raw is finite and > 0; NaN,
// +-inf, 0 and negative raw values are invalid. (BV1: float millimetres with NaN/+-inf holes;
// BV2: uint16 millimetres with 0 holes; synthetic EXR: metres with 0 holes.)
DepthMap depthFromRaw(int width, int height, const std::vector<double>& raw, double metresPerUnit);
DepthMap depthFromRaw(int width, int height, const std::vector<float>& raw, double metresPerUnit);

struct DepthResize {
  int width = kTargetSize;
  int height = kTargetSize;
  // Share of a target pixel's area that valid source pixels must cover for it to be valid.
  double minValidFraction = 0.5;
};

// See the rule at the top of this file.
DepthMap resizeDepth(const DepthMap& source, const DepthResize& options = {});

// depth / maxDepthM clipped to [0, 1]; 0 where invalid. Shape as the map's.
std::vector<float> normalisedDepth(const DepthMap& depth, double maxDepthM);

// Luma of an 8-bit image in 0..255 (float, not rounded): gray images are copied, RGB(A) uses the
// ITU-R BT.601 weights 0.299 R + 0.587 G + 0.114 B (what PIL's convert('L') and OpenCV use), alpha
// is ignored.
io::ImageF lumaFromImage(const io::Image8& image);

// Area (box) resampling of a float image, every pixel valid (same geometry as resizeDepth).
io::ImageF resizeArea(const io::ImageF& source, int width, int height);

// The network's grayscale target: luma, area-resized to width x height, divided by 255 (0..1).
io::ImageF grayscaleTarget(const io::Image8& camera, int width = kTargetSize, int height = kTargetSize);

}  // namespace bv::dataset

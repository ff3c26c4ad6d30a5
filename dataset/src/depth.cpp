#include "bv/dataset/depth.h"

#include <algorithm>
#include <cmath>

#include "bv/core/check.h"

namespace bv::dataset {
namespace {

// Box-filter footprint of one target index along one axis: the source pixels s whose unit interval
// [s, s + 1) overlaps [t * S / T, (t + 1) * S / T), with the overlap lengths as weights.
struct Footprint {
  std::vector<int> first;      // per target: offset into taps
  std::vector<int> count;      // per target: number of taps
  std::vector<int> source;     // tap source index
  std::vector<double> weight;  // tap weight (overlap length, in source pixels)
};

Footprint footprint(int sourceSize, int targetSize) {
  BV_CHECK_GT(sourceSize, 0);
  BV_CHECK_GT(targetSize, 0);
  Footprint f;
  f.first.resize(targetSize);
  f.count.resize(targetSize);
  const double scale = static_cast<double>(sourceSize) / targetSize;
  for (int t = 0; t < targetSize; ++t) {
    const double lo = t * scale;
    const double hi = (t + 1) * scale;
    f.first[t] = static_cast<int>(f.source.size());
    const int sBegin = static_cast<int>(std::floor(lo));
    const int sEnd = std::min(sourceSize, static_cast<int>(std::ceil(hi)));
    for (int s = sBegin; s < sEnd; ++s) {
      const double w = std::min(hi, s + 1.0) - std::max(lo, static_cast<double>(s));
      if (w <= 1e-12) continue;
      f.source.push_back(s);
      f.weight.push_back(w);
    }
    f.count[t] = static_cast<int>(f.source.size()) - f.first[t];
  }
  return f;
}

template <typename Raw>
DepthMap depthFromRawImpl(int width, int height, const std::vector<Raw>& raw, double metresPerUnit) {
  BV_CHECK_GT(width, 0);
  BV_CHECK_GT(height, 0);
  BV_CHECK_EQ(raw.size(), static_cast<std::size_t>(width) * height);
  BV_CHECK_GT(metresPerUnit, 0.0);
  DepthMap d;
  d.width = width;
  d.height = height;
  d.metres.assign(raw.size(), 0.0f);
  d.valid.assign(raw.size(), 0);
  for (std::size_t i = 0; i < raw.size(); ++i) {
    const double v = static_cast<double>(raw[i]);
    if (std::isfinite(v) && v > 0) {
      const float m = static_cast<float>(v * metresPerUnit);
      if (m > 0 && std::isfinite(m)) {
        d.metres[i] = m;
        d.valid[i] = 1;
      }
    }
  }
  return d;
}

}  // namespace

std::size_t DepthMap::validCount() const {
  return static_cast<std::size_t>(std::count(valid.begin(), valid.end(), std::uint8_t{1}));
}

DepthMap depthFromRaw(int width, int height, const std::vector<double>& raw, double metresPerUnit) {
  return depthFromRawImpl(width, height, raw, metresPerUnit);
}
DepthMap depthFromRaw(int width, int height, const std::vector<float>& raw, double metresPerUnit) {
  return depthFromRawImpl(width, height, raw, metresPerUnit);
}

DepthMap resizeDepth(const DepthMap& source, const DepthResize& options) {
  BV_CHECK_EQ(source.metres.size(), static_cast<std::size_t>(source.width) * source.height);
  BV_CHECK_EQ(source.valid.size(), source.metres.size());
  BV_CHECK(options.minValidFraction >= 0.0 && options.minValidFraction <= 1.0);
  const Footprint fx = footprint(source.width, options.width);
  const Footprint fy = footprint(source.height, options.height);
  const double area =
      (static_cast<double>(source.width) / options.width) * (static_cast<double>(source.height) / options.height);
  // A relative slack so that a target exactly at the threshold is not lost to rounding.
  const double needed = options.minValidFraction * area * (1.0 - 1e-9);
  DepthMap out;
  out.width = options.width;
  out.height = options.height;
  out.metres.assign(static_cast<std::size_t>(out.width) * out.height, 0.0f);
  out.valid.assign(out.metres.size(), 0);
  for (int ty = 0; ty < out.height; ++ty) {
    for (int tx = 0; tx < out.width; ++tx) {
      double validWeight = 0, weightedDepth = 0;
      for (int j = fy.first[ty]; j < fy.first[ty] + fy.count[ty]; ++j) {
        const std::size_t row = static_cast<std::size_t>(fy.source[j]) * source.width;
        for (int i = fx.first[tx]; i < fx.first[tx] + fx.count[tx]; ++i) {
          const std::size_t s = row + fx.source[i];
          if (!source.valid[s]) continue;
          const double w = fy.weight[j] * fx.weight[i];
          validWeight += w;
          weightedDepth += w * source.metres[s];
        }
      }
      if (validWeight > 0 && validWeight >= needed) {
        const std::size_t t = static_cast<std::size_t>(ty) * out.width + tx;
        out.metres[t] = static_cast<float>(weightedDepth / validWeight);
        out.valid[t] = 1;
      }
    }
  }
  return out;
}

std::vector<float> normalisedDepth(const DepthMap& depth, double maxDepthM) {
  BV_CHECK_GT(maxDepthM, 0.0);
  std::vector<float> out(depth.metres.size(), 0.0f);
  for (std::size_t i = 0; i < out.size(); ++i)
    if (depth.valid[i]) out[i] = static_cast<float>(std::clamp(depth.metres[i] / maxDepthM, 0.0, 1.0));
  return out;
}

io::ImageF lumaFromImage(const io::Image8& image) {
  BV_CHECK(image.channels >= 1 && image.channels <= 4);
  BV_CHECK_EQ(image.pixels.size(), static_cast<std::size_t>(image.width) * image.height * image.channels);
  io::ImageF out;
  out.width = image.width;
  out.height = image.height;
  out.pixels.resize(static_cast<std::size_t>(image.width) * image.height);
  const int c = image.channels;
  for (std::size_t i = 0; i < out.pixels.size(); ++i) {
    const std::uint8_t* p = &image.pixels[i * c];
    out.pixels[i] = c < 3 ? static_cast<float>(p[0]) : 0.299f * p[0] + 0.587f * p[1] + 0.114f * p[2];
  }
  return out;
}

io::ImageF resizeArea(const io::ImageF& source, int width, int height) {
  BV_CHECK_EQ(source.pixels.size(), static_cast<std::size_t>(source.width) * source.height);
  const Footprint fx = footprint(source.width, width);
  const Footprint fy = footprint(source.height, height);
  io::ImageF out;
  out.width = width;
  out.height = height;
  out.pixels.assign(static_cast<std::size_t>(width) * height, 0.0f);
  for (int ty = 0; ty < height; ++ty) {
    for (int tx = 0; tx < width; ++tx) {
      double sum = 0, weight = 0;
      for (int j = fy.first[ty]; j < fy.first[ty] + fy.count[ty]; ++j) {
        const std::size_t row = static_cast<std::size_t>(fy.source[j]) * source.width;
        for (int i = fx.first[tx]; i < fx.first[tx] + fx.count[tx]; ++i) {
          const double w = fy.weight[j] * fx.weight[i];
          sum += w * source.pixels[row + fx.source[i]];
          weight += w;
        }
      }
      out.pixels[static_cast<std::size_t>(ty) * width + tx] = static_cast<float>(sum / weight);
    }
  }
  return out;
}

io::ImageF grayscaleTarget(const io::Image8& camera, int width, int height) {
  io::ImageF gray = resizeArea(lumaFromImage(camera), width, height);
  for (float& v : gray.pixels) v /= 255.0f;
  return gray;
}

}  // namespace bv::dataset

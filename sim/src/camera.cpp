#include "bv/sim/camera.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <utility>

#include "bv/core/check.h"
#include "bv/core/error.h"
#include "bv/core/math.h"
#include "bv/core/rng.h"

namespace bv::sim {

CameraConfig cameraPreset(const std::string& name) {
  CameraConfig c;
  c.preset = name;
  if (name == "bv2" || name == "custom") return c;
  if (name == "bv1") {
    c.hfovDeg = 85.0;
    c.vfovDeg = 54.0;
    c.maxRangeM = 12.0;
    return c;
  }
  throw InputError("unknown camera preset '" + name + "'", {"", "camera.preset", "one of: bv2, bv1, custom"});
}

CameraConfig parseCamera(const ConfigNode& node) {
  CameraConfig c;
  try {
    c = cameraPreset(node.get("preset", "bv2"));
  } catch (const InputError& e) {
    node.fail("preset", e.message(), e.context().expected);  // located in the file, at this node
  }
  c.width = node.get("width", c.width);
  c.height = node.get("height", c.height);
  c.hfovDeg = node.get("hfov_deg", c.hfovDeg);
  c.vfovDeg = node.get("vfov_deg", c.vfovDeg);
  c.supersample = node.get("supersample", c.supersample);
  c.maxRangeM = node.get("max_range_m", c.maxRangeM);
  c.ambient = node.get("ambient", c.ambient);
  if (c.width < 1 || c.width > 16384) node.fail("width", "out of range", "1 ... 16384 pixels");
  if (c.height < 1 || c.height > 16384) node.fail("height", "out of range", "1 ... 16384 pixels");
  if (!(c.hfovDeg > 1 && c.hfovDeg < 179)) node.fail("hfov_deg", "out of range", "1 ... 179 degrees");
  if (!(c.vfovDeg > 1 && c.vfovDeg < 179)) node.fail("vfov_deg", "out of range", "1 ... 179 degrees");
  if (c.supersample < 1 || c.supersample > 8) node.fail("supersample", "out of range", "1 ... 8");
  // Indoor depth: a 1 km range is past any floor the rig drives on.
  if (!(c.maxRangeM > 0 && c.maxRangeM <= 1000))
    node.fail("max_range_m", "is " + std::to_string(c.maxRangeM) + ", out of range", "(0, 1000] m");
  if (!(c.ambient >= 0 && c.ambient <= 1)) node.fail("ambient", "out of range", "0 ... 1");
  const ConfigNode s = node.child("sensor");
  DepthSensorModel& m = c.sensor;
  m.enabled = s.get("enabled", m.enabled);
  m.grazingCosine = s.get("grazing_cosine", m.grazingCosine);
  m.edgeRelativeJump = s.get("edge_relative_jump", m.edgeRelativeJump);
  m.edgeDropProbability = s.get("edge_drop_probability", m.edgeDropProbability);
  m.noiseCoefficientPerM = s.get("noise_coefficient_per_m", m.noiseCoefficientPerM);
  m.invalidLeftFraction = s.get("invalid_left_fraction", m.invalidLeftFraction);
  m.invalidRightFraction = s.get("invalid_right_fraction", m.invalidRightFraction);
  m.holeFraction = s.get("hole_fraction", m.holeFraction);
  m.holeRadiusFraction = s.get("hole_radius_fraction", m.holeRadiusFraction);
  for (const auto& [key, v] : {std::pair<const char*, double>{"invalid_left_fraction", m.invalidLeftFraction},
                               {"invalid_right_fraction", m.invalidRightFraction}})
    if (!(v >= 0 && v <= 0.5)) s.fail(key, "out of range", "0 ... 0.5 of the width");
  if (!(m.holeFraction >= 0 && m.holeFraction <= 0.9)) s.fail("hole_fraction", "out of range", "0 ... 0.9");
  if (!(m.holeRadiusFraction > 0 && m.holeRadiusFraction <= 0.5))
    s.fail("hole_radius_fraction", "out of range", "0 < r <= 0.5 of the width");
  if (!(m.grazingCosine >= 0 && m.grazingCosine < 1)) s.fail("grazing_cosine", "out of range", "0 ... 1");
  if (!(m.edgeDropProbability >= 0 && m.edgeDropProbability <= 1))
    s.fail("edge_drop_probability", "out of range", "0 ... 1");
  // A relative depth jump (0.1: 10 %) above 100 x marks no edge; a noise sd of 1 / m gives 100 % at 1 m.
  if (!(m.edgeRelativeJump > 0 && m.edgeRelativeJump <= 100))
    s.fail("edge_relative_jump", "is " + std::to_string(m.edgeRelativeJump) + ", out of range", "(0, 100]");
  if (!(m.noiseCoefficientPerM >= 0 && m.noiseCoefficientPerM <= 1))
    s.fail("noise_coefficient_per_m", "is " + std::to_string(m.noiseCoefficientPerM) + ", out of range",
           "0 ... 1 per metre");
  return c;
}

namespace {

std::uint8_t encodeSrgbDirect(double linear) {
  linear = std::clamp(linear, 0.0, 1.0);
  const double s = linear <= 0.0031308 ? 12.92 * linear : 1.055 * std::pow(linear, 1.0 / 2.4) - 0.055;
  return static_cast<std::uint8_t>(std::lround(s * 255.0));
}

}  // namespace

// encodeSrgbDirect by table, bit for bit, without a pow per pixel: lowest[k] is the smallest
// double in [0, 1] that encodes to k or more, found by bisection over the bit patterns of
// non-negative doubles (ordered as their values); the code of x is the largest k with
// lowest[k] <= x. The formula is checked to keep one code for 64 ulps on each side of every
// boundary, so the table and the formula agree wherever the formula is monotone. A uniform grid over [0, 1] gives the
// code at the grid point below x; a step or two up the boundaries finishes it.
std::uint8_t encodeSrgb(double linear) {
  constexpr int kGrid = 4096;
  struct Tables {
    std::array<double, 257> lowest{};  // lowest[256] = +inf ends the walk
    std::array<std::uint8_t, kGrid + 1> grid{};
  };
  static const Tables tables = [] {
    Tables t;
    auto value = [](std::uint64_t bits) {
      double v;
      std::memcpy(&v, &bits, sizeof v);
      return v;
    };
    const double one = 1.0;
    std::uint64_t oneBits;
    std::memcpy(&oneBits, &one, sizeof one);
    for (int k = 1; k < 256; ++k) {
      std::uint64_t lo = 0, hi = oneBits;  // encode(value(hi)) >= k
      while (lo < hi) {
        const std::uint64_t mid = lo + (hi - lo) / 2;
        if (encodeSrgbDirect(value(mid)) >= k)
          hi = mid;
        else
          lo = mid + 1;
      }
      t.lowest[k] = value(lo);
      // The formula does not step back near the boundary (pow is not correctly rounded).
      // Codes are thousands of ulps apart, so 64 ulps on each side of the boundary keep one code.
      for (std::uint64_t u = lo - 64; u < lo + 64; ++u) BV_CHECK(encodeSrgbDirect(value(u)) == (u < lo ? k - 1 : k));
    }
    t.lowest[256] = std::numeric_limits<double>::infinity();
    for (int j = 0; j <= kGrid; ++j) t.grid[j] = encodeSrgbDirect(static_cast<double>(j) / kGrid);
    return t;
  }();
  if (!(linear > 0.0)) return 0;
  if (linear >= 1.0) return 255;
  // j / kGrid <= linear (both exact in binary), so the code at the grid point is a lower bound.
  int code = tables.grid[static_cast<int>(linear * kGrid)];
  while (tables.lowest[code + 1] <= linear) ++code;
  return static_cast<std::uint8_t>(code);
}

namespace {

// The camera's frame in the world: its centre and the directions of its axes.
struct CameraFrame {
  Vec3 origin, forward, right, up;
  double tanH, tanV;
};

// Row `row`'s pixels: their sub-pixel rays traced as one batch, as coherent packets (faster than
// incoherent rays for the same hits; bv_bench_sim measures the ratio); per pixel the depth (the
// nearest surface, or the mean where the sub-pixels agree within 2 %), the head-light shade and
// the nearest hit's incidence cosine.
void traceRow(const CameraRequest& request, const CameraFrame& f, int row, CameraImages& out,
              std::vector<float>& cosIncidence) {
  const CameraConfig& cam = request.camera;
  const scenes::Scene& scene = request.tracer->scene();
  const int w = cam.width, h = cam.height, s = cam.supersample;
  std::vector<TraceRay> rays(static_cast<std::size_t>(w) * s * s);
  std::vector<TraceHit> hits(rays.size());
  for (int c = 0; c < w; ++c)
    for (int sy = 0; sy < s; ++sy)
      for (int sx = 0; sx < s; ++sx) {
        const double px = 2.0 * (c + (sx + 0.5) / s) / w - 1.0;
        const double py = 1.0 - 2.0 * (row + (sy + 0.5) / s) / h;
        TraceRay& ray = rays[(static_cast<std::size_t>(c) * s + sy) * s + sx];
        ray.origin = f.origin.cast<float>();
        // The forward component is 1, so the hit distance t (in units of |direction|) is the z-depth.
        ray.direction = (f.forward + px * f.tanH * f.right + py * f.tanV * f.up).cast<float>();
        ray.tNear = 0.0f;
        ray.tFar = static_cast<float>(cam.maxRangeM);
      }
  request.tracer->closestHits(rays.data(), hits.data(), rays.size(), /*coherent=*/true);
  const int n = s * s;
  for (int c = 0; c < w; ++c) {
    const TraceHit* sub = &hits[static_cast<std::size_t>(c) * n];
    const TraceRay* subRays = &rays[static_cast<std::size_t>(c) * n];
    int valid = 0;
    double sum = 0, nearest = std::numeric_limits<double>::infinity(), farthest = 0, shade = 0, cosNearest = 1;
    for (int k = 0; k < n; ++k) {
      if (!sub[k].hit()) continue;
      const Vec3 d = subRays[k].direction.cast<double>();
      Vec3 normal = sub[k].geometricNormal.cast<double>().normalized();
      const double cosI = std::abs(normal.dot(d.normalized()));
      const double albedo = scene.materials[scene.triangleMaterial[sub[k].triangle]].albedo;
      // A head-light at the camera: Lambert's cosine law plus an ambient floor.
      shade += albedo * (cam.ambient + (1.0 - cam.ambient) * cosI);
      const double z = sub[k].t;
      ++valid;
      sum += z;
      farthest = std::max(farthest, z);
      if (z < nearest) nearest = z, cosNearest = cosI;
    }
    const std::size_t p = static_cast<std::size_t>(row) * w + c;
    out.gray[p] = encodeSrgb(shade / n);
    if (valid * 2 < n || valid == 0) continue;
    const double mean = sum / valid;
    const double depth = (farthest - nearest) <= 0.02 * mean ? mean : nearest;
    out.depthM[p] = static_cast<float>(depth);
    cosIncidence[p] = static_cast<float>(cosNearest);
  }
}

// The depth sensor per pixel: grazing surfaces and (with a probability) depth edges read nothing,
// the rest reads with noise growing as z^2.
void sensePixels(const CameraRequest& request, const std::vector<float>& cosIncidence, CameraImages& out) {
  const CameraConfig& cam = request.camera;
  const DepthSensorModel& m = cam.sensor;
  const int w = cam.width, h = cam.height;
  const std::vector<float> clean = out.depthM;
  tbb::parallel_for(0, h, [&](int row) {
    for (int c = 0; c < w; ++c) {
      const std::size_t p = static_cast<std::size_t>(row) * w + c;
      const float z = clean[p];
      if (z <= 0) continue;
      Rng rng = Rng::keyed(request.seed, 0x63616d657261ull /* "camera" */, request.sample, p);
      if (cosIncidence[p] < m.grazingCosine) {
        out.depthM[p] = 0;
        continue;
      }
      bool edge = false;
      for (int dr = -1; dr <= 1 && !edge; ++dr)
        for (int dc = -1; dc <= 1 && !edge; ++dc) {
          const int rr = row + dr, cc = c + dc;
          if (rr < 0 || rr >= h || cc < 0 || cc >= w) continue;
          const float zn = clean[static_cast<std::size_t>(rr) * w + cc];
          edge = zn <= 0 || std::abs(zn - z) > m.edgeRelativeJump * z;
        }
      const double u = rng.uniform();
      if (edge && u < m.edgeDropProbability) {
        out.depthM[p] = 0;
        continue;
      }
      const double noisy = z + m.noiseCoefficientPerM * z * z * rng.normal();
      out.depthM[p] = noisy > 0 && noisy <= cam.maxRangeM ? static_cast<float>(noisy) : 0.0f;
    }
  });
}

// The depth sensor's invalid side bands and its holes (discs placed at random over the frame, as
// many as cover holeFraction of it on average).
void senseBandsAndHoles(const CameraRequest& request, CameraImages& out) {
  const CameraConfig& cam = request.camera;
  const DepthSensorModel& m = cam.sensor;
  const int w = cam.width, h = cam.height;
  const int bandLeft = static_cast<int>(std::lround(m.invalidLeftFraction * w));
  const int bandRight = static_cast<int>(std::lround(m.invalidRightFraction * w));
  for (int row = 0; row < h; ++row)
    for (int c = 0; c < w; ++c)
      if (c < bandLeft || c >= w - bandRight) out.depthM[static_cast<std::size_t>(row) * w + c] = 0;
  if (!(m.holeFraction > 0)) return;
  const double radius = m.holeRadiusFraction * w;
  const double area = (w + 2 * radius) * (h + 2 * radius);
  Rng rng = Rng::keyed(request.seed, 0x686f6c6573ull /* "holes" */, request.sample);
  const auto discs = static_cast<int>(std::lround(-std::log(1.0 - m.holeFraction) * area / (kPi * radius * radius)));
  for (int i = 0; i < discs; ++i) {
    const double cx = -radius + rng.uniform() * (w + 2 * radius), cy = -radius + rng.uniform() * (h + 2 * radius);
    for (int row = std::max(0, int(std::floor(cy - radius))); row <= std::min(h - 1, int(std::ceil(cy + radius)));
         ++row)
      for (int c = std::max(0, int(std::floor(cx - radius))); c <= std::min(w - 1, int(std::ceil(cx + radius))); ++c)
        if ((c + 0.5 - cx) * (c + 0.5 - cx) + (row + 0.5 - cy) * (row + 0.5 - cy) <= radius * radius)
          out.depthM[static_cast<std::size_t>(row) * w + c] = 0;
  }
}

}  // namespace

CameraImages renderCamera(const CameraRequest& request) {
  BV_CHECK(request.tracer != nullptr);
  const CameraConfig& cam = request.camera;
  const Transform worldFromRigT = worldFromRig(request.pose);
  CameraFrame f;
  f.origin = request.rig.cameraWorld(request.pose);
  f.forward = worldFromRigT.linear() * Vec3::UnitX();
  f.right = worldFromRigT.linear() * -Vec3::UnitY();
  f.up = worldFromRigT.linear() * Vec3::UnitZ();
  f.tanH = std::tan(degToRad(cam.hfovDeg) / 2);
  f.tanV = std::tan(degToRad(cam.vfovDeg) / 2);

  CameraImages out;
  out.width = cam.width;
  out.height = cam.height;
  out.depthM.assign(static_cast<std::size_t>(cam.width) * cam.height, 0.0f);
  out.gray.assign(static_cast<std::size_t>(cam.width) * cam.height, 0);
  std::vector<float> cosIncidence(static_cast<std::size_t>(cam.width) * cam.height, 1.0f);
  tbb::parallel_for(0, cam.height, [&](int row) { traceRow(request, f, row, out, cosIncidence); });
  if (cam.sensor.enabled) {
    sensePixels(request, cosIncidence, out);
    senseBandsAndHoles(request, out);
  }
  return out;
}

}  // namespace bv::sim

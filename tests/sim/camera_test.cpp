#include "bv/sim/camera.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "bv/core/error.h"
#include "bv/core/rng.h"

namespace bv::sim {
namespace {

scenes::Material grey(float albedo) {
  scenes::Material m;
  m.name = "grey" + std::to_string(albedo);
  m.albedo = albedo;
  return m;
}

CameraConfig smallCamera(int w = 64, int h = 36) {
  CameraConfig c = cameraPreset("bv2");
  c.width = w;
  c.height = h;
  return c;
}

// Analytic z-depth of the plane {x : n.(x - p) = 0} seen from `origin` through pixel (r, c).
double planeDepth(const Vec3& origin, const Vec3& forward, const Vec3& right, const Vec3& up, const CameraConfig& cam,
                  int r, int c, const Vec3& p, const Vec3& n) {
  const double px = 2.0 * (c + 0.5) / cam.width - 1.0, py = 1.0 - 2.0 * (r + 0.5) / cam.height;
  const Vec3 d =
      forward + px * std::tan(degToRad(cam.hfovDeg) / 2) * right + py * std::tan(degToRad(cam.vfovDeg) / 2) * up;
  return n.dot(p - origin) / n.dot(d);  // d has unit forward component: t is the z-depth
}

TEST(Camera, WallFacingTheCameraHasConstantZDepth) {
  const double d = 2.5;
  const RigPose pose{Vec3(0, 0, 0.3), 0.0};
  const Rig rig;
  // A 40 m wall at x = d, facing the camera (-x), fills the whole field of view.
  const scenes::Scene scene = scenes::makePlate(Vec3(d, 0, 0.4), -Vec3::UnitX(), 40.0, grey(0.6f));
  EmbreeDevice device;
  RayTracer tracer(device, scene);
  for (int supersample : {1, 2}) {
    CameraRequest req{&tracer, pose, rig, smallCamera(), 0, 0};
    req.camera.supersample = supersample;
    const CameraImages img = renderCamera(req);
    ASSERT_EQ(img.depthM.size(), 64u * 36u);
    for (float z : img.depthM) ASSERT_NEAR(z, d, 1e-5) << "supersample " << supersample;
  }
}

TEST(Camera, TiltedPlaneMatchesAnalyticDepthWithinOneMillimetre) {
  const RigPose pose{Vec3(1, -2, 0.3), degToRad(30)};
  const Rig rig;
  const Vec3 forward = rigDirectionToWorld(pose, Vec3::UnitX());
  const Vec3 right = rigDirectionToWorld(pose, -Vec3::UnitY());
  const Vec3 up = rigDirectionToWorld(pose, Vec3::UnitZ());
  const Vec3 origin = rig.cameraWorld(pose);
  const Vec3 n = (-forward + 0.5 * right + 0.3 * up).normalized();
  const Vec3 p = origin + 3.0 * forward;
  const scenes::Scene scene = scenes::makePlate(p, n, 60.0, grey(0.5f));
  EmbreeDevice device;
  RayTracer tracer(device, scene);
  CameraRequest req{&tracer, pose, rig, smallCamera(80, 45), 0, 0};
  const CameraImages img = renderCamera(req);
  double worst = 0;
  for (int r = 0; r < img.height; ++r)
    for (int c = 0; c < img.width; ++c) {
      const double expected = planeDepth(origin, forward, right, up, req.camera, r, c, p, n);
      const float z = img.depthM[static_cast<std::size_t>(r) * img.width + c];
      ASSERT_GT(z, 0.0f);
      worst = std::max(worst, std::abs(z - expected));
    }
  EXPECT_LT(worst, 1e-3);
}

TEST(Camera, NoHitAndBeyondRangeAreInvalid) {
  const RigPose pose{Vec3(0, 0, 0.3), 0.0};
  const scenes::Scene scene = scenes::makePlate(Vec3(5, 0, 0.4), -Vec3::UnitX(), 40.0, grey(0.6f));
  EmbreeDevice device;
  RayTracer tracer(device, scene);
  CameraRequest req{&tracer, pose, Rig{}, smallCamera(), 0, 0};
  req.camera.maxRangeM = 4.0;
  for (float z : renderCamera(req).depthM) EXPECT_EQ(z, 0.0f);
  req.pose.yawRadians = kPi;  // facing away: nothing to see
  req.camera.maxRangeM = 30.0;
  const CameraImages away = renderCamera(req);
  for (float z : away.depthM) EXPECT_EQ(z, 0.0f);
  for (auto g : away.gray) EXPECT_EQ(g, 0);
}

TEST(Camera, GrayFollowsAlbedoAndIncidence) {
  const RigPose pose{Vec3(0, 0, 0.3), 0.0};
  EmbreeDevice device;
  int previous = -1;
  for (float albedo : {0.2f, 0.5f, 0.9f}) {
    const scenes::Scene scene = scenes::makePlate(Vec3(2, 0, 0.4), -Vec3::UnitX(), 40.0, grey(albedo));
    RayTracer tracer(device, scene);
    const CameraImages img = renderCamera({&tracer, pose, Rig{}, smallCamera(), 0, 0});
    const int centre = img.gray[static_cast<std::size_t>(18) * 64 + 32];
    const int corner = img.gray[0];
    EXPECT_GT(centre, previous);
    EXPECT_GT(centre, corner);  // the corner sees the wall at a more oblique angle
    previous = centre;
  }
}

// The tabulated sRGB code is the formula's, bit for bit: at a million intensities spread over
// [0, 1] on a log scale (so the dark codes, where the pieces meet, are dense), and on both sides
// of every code's boundary, one ulp apart; beyond the range it clamps.
TEST(Camera, SrgbCodeEqualsTheFormulaExactly) {
  auto formula = [](double x) {
    x = std::clamp(x, 0.0, 1.0);
    const double s = x <= 0.0031308 ? 12.92 * x : 1.055 * std::pow(x, 1.0 / 2.4) - 0.055;
    return static_cast<int>(std::lround(s * 255.0));
  };
  Rng rng(0x5267);
  int mismatches = 0;
  for (int i = 0; i < 1000000; ++i) {
    const double x = i % 2 ? rng.uniform() : std::pow(10.0, rng.uniform(-6.0, 0.0));
    mismatches += encodeSrgb(x) != formula(x);
  }
  EXPECT_EQ(mismatches, 0);
  int boundaries = 0;
  for (int k = 1; k < 256; ++k) {
    double lo = 0, hi = 1;  // formula(lo) < k <= formula(hi)
    for (int it = 0; it < 200 && std::nextafter(lo, 1.0) < hi; ++it) {
      const double mid = 0.5 * (lo + hi);
      (formula(mid) >= k ? hi : lo) = mid;
    }
    EXPECT_EQ(encodeSrgb(hi), formula(hi)) << k;
    EXPECT_EQ(encodeSrgb(lo), formula(lo)) << k;
    boundaries += formula(hi) == k && formula(lo) == k - 1;
  }
  EXPECT_EQ(boundaries, 255);
  for (double x : {-0.5, -0.0, 0.0, std::numeric_limits<double>::denorm_min(), std::numeric_limits<double>::min(),
                   std::nextafter(1.0, 0.0), 1.0, 7.0, std::numeric_limits<double>::infinity()})
    EXPECT_EQ(encodeSrgb(x), formula(x)) << x;
  EXPECT_EQ(encodeSrgb(1.0), 255);
}

TEST(Camera, SensorModelIsDeterministicAndMakesHolesAndNoise) {
  // A floor seen at grazing angles plus a wall: grazing pixels become holes.
  scenes::Scene scene = scenes::makePlate(Vec3(3, 0, 1), -Vec3::UnitX(), 6.0, grey(0.5f));
  scene.append(scenes::makePlate(Vec3(1.5, 0, 0), Vec3::UnitZ(), 40.0, grey(0.3f)));
  EmbreeDevice device;
  RayTracer tracer(device, scene);
  CameraRequest req{&tracer, RigPose{Vec3(0, 0, 0.3), 0.0}, Rig{}, smallCamera(), 7, 3};
  const CameraImages clean = renderCamera(req);
  req.camera.sensor.enabled = true;
  const CameraImages a = renderCamera(req), b = renderCamera(req);
  EXPECT_EQ(a.depthM, b.depthM);
  int cleanInvalid = 0, noisyInvalid = 0, changed = 0;
  for (std::size_t i = 0; i < a.depthM.size(); ++i) {
    cleanInvalid += clean.depthM[i] == 0;
    noisyInvalid += a.depthM[i] == 0;
    changed += a.depthM[i] != 0 && a.depthM[i] != clean.depthM[i];
  }
  EXPECT_GT(noisyInvalid, cleanInvalid);
  EXPECT_GT(changed, 0);
  req.sample = 4;
  EXPECT_NE(renderCamera(req).depthM, a.depthM);
}

// The sensor's noise is Gaussian with sigma = k z^2: with n pixels the sample standard deviation
// has a relative standard error of 1 / sqrt(2 n) (1.4 % for 2400 pixels); 5 sigma bounds.
TEST(Camera, SensorNoiseFollowsTheStereoLaw) {
  EmbreeDevice device;
  for (double d : {1.0, 4.0}) {
    const scenes::Scene scene = scenes::makePlate(Vec3(d, 0, 0.4), -Vec3::UnitX(), 200.0, grey(0.5f));
    RayTracer tracer(device, scene);
    CameraRequest req{&tracer, RigPose{Vec3(0, 0, 0.3), 0.0}, Rig{}, smallCamera(64, 38), 3, 1};
    req.camera.sensor.enabled = true;
    req.camera.sensor.noiseCoefficientPerM = 0.01;
    const CameraImages img = renderCamera(req);
    double sum = 0, sumSq = 0;
    std::size_t n = 0;
    for (float z : img.depthM) {
      ASSERT_GT(z, 0.0f);  // a frontal wall: no grazing holes, no edges
      sum += z - d;
      sumSq += (z - d) * (z - d);
      ++n;
    }
    const double sigma = 0.01 * d * d;
    const double mean = sum / n, sd = std::sqrt(sumSq / n - mean * mean);
    EXPECT_NEAR(mean, 0.0, 5 * sigma / std::sqrt(static_cast<double>(n))) << d;
    EXPECT_NEAR(sd / sigma, 1.0, 5.0 / std::sqrt(2.0 * n)) << d;
  }
}

// Holes appear exactly where the surface is seen more obliquely than the grazing threshold.
TEST(Camera, SensorGrazingHolesFollowTheIncidenceAngle) {
  const scenes::Scene scene = scenes::makePlate(Vec3(20, 0, 0), Vec3::UnitZ(), 40.0, grey(0.5f));  // the floor
  EmbreeDevice device;
  RayTracer tracer(device, scene);
  const RigPose pose{Vec3(0, 0, 0.3), 0.0};
  const Rig rig;
  CameraRequest req{&tracer, pose, rig, smallCamera(64, 36), 5, 2};
  req.camera.sensor.enabled = true;
  req.camera.sensor.grazingCosine = 0.2;
  req.camera.sensor.edgeDropProbability = 0.0;
  req.camera.sensor.noiseCoefficientPerM = 0.0;
  const CameraImages clean = [&] {
    CameraRequest c = req;
    c.camera.sensor.enabled = false;
    return renderCamera(c);
  }();
  const CameraImages img = renderCamera(req);
  const double tanH = std::tan(degToRad(req.camera.hfovDeg) / 2), tanV = std::tan(degToRad(req.camera.vfovDeg) / 2);
  int holes = 0, checked = 0;
  for (int r = 0; r < img.height; ++r)
    for (int c = 0; c < img.width; ++c) {
      const std::size_t p = static_cast<std::size_t>(r) * img.width + c;
      if (clean.depthM[p] <= 0) continue;  // sky: nothing to see
      const double px = 2.0 * (c + 0.5) / img.width - 1.0, py = 1.0 - 2.0 * (r + 0.5) / img.height;
      const Vec3 dir(1.0, -px * tanH, py * tanV);  // rig frame = world frame here
      const double cosI = std::abs(dir.z()) / dir.norm();
      if (std::abs(cosI - 0.2) < 1e-3) continue;  // too close to the threshold to judge
      ++checked;
      const bool hole = img.depthM[p] == 0;
      holes += hole;
      EXPECT_EQ(hole, cosI < 0.2) << "row " << r << " col " << c << " cos " << cosI;
    }
  EXPECT_GT(holes, 0);
  EXPECT_GT(checked - holes, 0);
}

TEST(Camera, PresetsAndConfigErrors) {
  EXPECT_EQ(cameraPreset("bv2").width, 1280);
  EXPECT_EQ(cameraPreset("bv2").height, 720);
  EXPECT_DOUBLE_EQ(cameraPreset("bv2").hfovDeg, 87.0);
  EXPECT_THROW(cameraPreset("gopro"), InputError);
  auto node = ConfigNode::parseString(R"({"preset": "bv1", "supersample": 0})", "cam.json");
  EXPECT_THROW(parseCamera(node), ConfigError);
}

}  // namespace
}  // namespace bv::sim

namespace bv::sim {
namespace {

// Edge bands are exactly the configured columns; holes cover hole_fraction of a wall that is
// otherwise all valid: over 20 samples of 64 x 36 pixels with discs of radius 0.05 x width (about
// 10 px^2 ... 32 discs a sample), the mean coverage's standard error is about 0.01; 4 sigma.
TEST(Camera, SensorEdgeBandsAndHoles) {
  const scenes::Scene scene = scenes::makePlate(Vec3(2, 0, 0.4), -Vec3::UnitX(), 200.0, grey(0.5f));
  EmbreeDevice device;
  RayTracer tracer(device, scene);
  CameraRequest req{&tracer, RigPose{Vec3(0, 0, 0.3), 0.0}, Rig{}, smallCamera(), 1, 0};
  req.camera.sensor.enabled = true;
  req.camera.sensor.edgeDropProbability = 0;
  req.camera.sensor.invalidLeftFraction = 0.125;    // 8 of 64 columns
  req.camera.sensor.invalidRightFraction = 0.0625;  // 4
  const CameraImages bands = renderCamera(req);
  for (int r = 0; r < bands.height; ++r)
    for (int c = 0; c < bands.width; ++c)
      EXPECT_EQ(bands.depthM[static_cast<std::size_t>(r) * bands.width + c] == 0, c < 8 || c >= 60) << r << " " << c;
  req.camera.sensor.invalidLeftFraction = req.camera.sensor.invalidRightFraction = 0;
  req.camera.sensor.holeFraction = 0.3;
  req.camera.sensor.holeRadiusFraction = 0.05;
  double covered = 0;
  const int samples = 20;
  for (int s = 0; s < samples; ++s) {
    req.sample = s;
    const CameraImages img = renderCamera(req);
    for (float z : img.depthM) covered += (z == 0) / static_cast<double>(img.depthM.size() * samples);
  }
  EXPECT_NEAR(covered, 0.3, 0.04);
}

}  // namespace
}  // namespace bv::sim

#pragma once
// The rig's camera, rendered with Embree primary rays: z-depth (distance along the optical axis,
// metres, 0 = invalid) and a grayscale image (Lambertian shading with the materials' albedo).
//
// Camera frame: the optical axis is the rig's forward axis (+x), image right is the rig's -y, image
// up is +z. Pixel (row r, column c) looks through the image-plane point
//   forward + tan(hfov/2) * (2 (c + 0.5) / width - 1) * right + tan(vfov/2) * (1 - 2 (r + 0.5) / height) * up,
// a pinhole model whose fields of view are the presets' (BV2: 1280x720, about 87 x 58 degrees), so
// synthetic and real images pass through the same resize to 128x128.
#include <cstdint>
#include <string>
#include <vector>

#include "bv/core/config.h"
#include "bv/core/math.h"
#include "bv/sim/raytracer.h"
#include "bv/sim/rig.h"

namespace bv::sim {

// Optional model of a stereo / structured-light depth sensor: the holes and noise that make real
// depth targets imperfect (the real BV2 sample has 21.7 % invalid pixels).
struct DepthSensorModel {
  bool enabled = false;
  double grazingCosine = 0.15;           // pixels whose surface is seen at cos(incidence) below this are invalid
  double edgeRelativeJump = 0.10;        // a pixel next to a depth jump larger than this fraction is...
  double edgeDropProbability = 0.7;      // ... invalid with this probability
  double noiseCoefficientPerM = 0.0025;  // stereo noise: sigma_z = k * z^2 (k in 1/m; 2.5 mm at 1 m)
  // Stereo depth is undefined where only one camera sees: bands at the image's left and right
  // edges, as fractions of the width (the real BV2 sample: about 3 % and 6 %).
  double invalidLeftFraction = 0.0;
  double invalidRightFraction = 0.0;
  // Holes where stereo matching fails on surfaces the renderer does not model (texture-less paint,
  // glass, dark or shiny objects): random discs of radius holeRadiusFraction x width covering
  // holeFraction of the image in expectation (n = -ln(1 - f) A / (pi r^2) centres, uniform over the
  // image grown by r, so the coverage is uniform), keyed by (seed, sample).
  double holeFraction = 0.0;
  double holeRadiusFraction = 0.03;
};

struct CameraConfig {
  std::string preset = "bv2";  // "bv2", "bv1", or "custom"
  int width = 1280;            // pixels
  int height = 720;            // pixels
  double hfovDeg = 87.0;       // horizontal field of view, degrees
  double vfovDeg = 58.0;       // vertical field of view, degrees
  int supersample = 1;         // s x s rays per pixel (gray: mean; depth: see renderCamera)
  double maxRangeM = 30.0;     // depths beyond this are invalid (0); BV2's reader clips at 30 m
  double ambient = 0.15;       // ambient term of the shading, fraction of albedo
  DepthSensorModel sensor;
};

// Presets of the real cameras. Throws bv::InputError for an unknown name.
//   bv2: BatVision V2 camera, 1280x720, 87 x 58 degrees (docs/design.md).
//   bv1: BatVision V1's ZED stereo camera in its 720p mode, 1280x720, about 85 x 54 degrees.
CameraConfig cameraPreset(const std::string& name);

// Reads a "camera" object: preset (default "bv2"; its values are the defaults of the rest),
// width, height (pixels), hfov_deg, vfov_deg (degrees), supersample (>= 1), max_range_m (m),
// ambient ([0, 1]), sensor { enabled, grazing_cosine, edge_relative_jump, edge_drop_probability,
// noise_coefficient_per_m, invalid_left_fraction, invalid_right_fraction, hole_fraction,
// hole_radius_fraction }.
CameraConfig parseCamera(const ConfigNode& node);

struct CameraImages {
  int width = 0, height = 0;
  std::vector<float> depthM;       // #rows * #cols, row-major, metres; 0 = invalid
  std::vector<std::uint8_t> gray;  // #rows * #cols, row-major, sRGB-encoded 8-bit
};

// The 8-bit sRGB code of a linear intensity (clamped to [0, 1]): round(255 (12.92 x)) up to
// x = 0.0031308, round(255 (1.055 x^(1/2.4) - 0.055)) above, exactly (by table, without a pow).
std::uint8_t encodeSrgb(double linear);

struct CameraRequest {
  const RayTracer* tracer = nullptr;
  RigPose pose;
  Rig rig;
  CameraConfig camera;
  std::uint64_t seed = 0;    // keys the sensor model's randomness
  std::uint64_t sample = 0;  // sample index (also keys the sensor model)
};

// Renders depth and grayscale. With supersampling, a pixel's depth is the mean of its sub-rays when
// they agree within 2 % (a flat patch), else the nearest sub-ray's depth (an edge keeps the
// foreground instead of inventing a depth in between); it is invalid when fewer than half the
// sub-rays hit within range. Deterministic for any thread count.
CameraImages renderCamera(const CameraRequest& request);

}  // namespace bv::sim

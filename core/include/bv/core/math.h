#pragma once
// Small math types on Eigen and the one conversion between the world and rig frames.
//
// World frame: right-handed, z up, metres. Rig frame: x forward, y left, z up (the SOFA
// convention), origin at the head centre. Names say the frame: worldFromRig maps rig coordinates
// to world coordinates.
#include <Eigen/Geometry>

namespace bv {

using Vec3 = Eigen::Vector3d;
using Vec3f = Eigen::Vector3f;
using Vec2 = Eigen::Vector2d;
using Mat3 = Eigen::Matrix3d;
using Transform = Eigen::Isometry3d;

constexpr double kPi = 3.14159265358979323846;

constexpr double degToRad(double degrees) {
  return degrees * (kPi / 180.0);
}
constexpr double radToDeg(double radians) {
  return radians * (180.0 / kPi);
}

// The Kaiser window, the project's one: I0(beta sqrt(1 - x^2)) / I0(beta) for |x| < 1, else 0.
// beta 6 gives side lobes near -60 dB, 8.6 near -90 dB. Callers that need it per filter tap
// tabulate it once.
double kaiserWindow(double x, double beta);

// Where the rig is: the head centre in world coordinates and the heading. yawRadians turns the
// rig's forward axis (+x) counter-clockwise about world +z from world +x; pitch and roll are zero
// for a car on a level floor.
struct RigPose {
  Vec3 headWorld = Vec3::Zero();
  double yawRadians = 0.0;
};

// The only place that converts between the frames.
Transform worldFromRig(const RigPose& pose);

inline Vec3 rigDirectionToWorld(const RigPose& pose, const Vec3& rigDirection) {
  return worldFromRig(pose).linear() * rigDirection;
}
inline Vec3 worldDirectionToRig(const RigPose& pose, const Vec3& worldDirection) {
  return worldFromRig(pose).linear().transpose() * worldDirection;
}

// Axis-aligned bounding box.
struct Bounds3 {
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 hi = Vec3::Constant(-std::numeric_limits<double>::infinity());

  bool empty() const { return (lo.array() > hi.array()).any(); }
  void extend(const Vec3& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  void extend(const Bounds3& b) {
    lo = lo.cwiseMin(b.lo);
    hi = hi.cwiseMax(b.hi);
  }
  Vec3 extent() const { return empty() ? Vec3::Zero() : Vec3(hi - lo); }
  Vec3 centre() const { return 0.5 * (lo + hi); }
};

}  // namespace bv

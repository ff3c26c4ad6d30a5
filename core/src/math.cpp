#include "bv/core/math.h"

#include <cmath>

namespace bv {

Transform worldFromRig(const RigPose& pose) {
  Transform t = Transform::Identity();
  t.translate(pose.headWorld);
  t.rotate(Eigen::AngleAxisd(pose.yawRadians, Vec3::UnitZ()));
  return t;
}

double kaiserWindow(double x, double beta) {
  const double r = 1.0 - x * x;
  if (r <= 0.0) return 0.0;
  return std::cyl_bessel_i(0.0, beta * std::sqrt(r)) / std::cyl_bessel_i(0.0, beta);
}

}  // namespace bv

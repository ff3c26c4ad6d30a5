#include "bv/core/math.h"

#include <gtest/gtest.h>

#include <cmath>

namespace bv {
namespace {

void expectNear(const Vec3& a, const Vec3& b, double tol = 1e-12) {
  EXPECT_LT((a - b).norm(), tol) << a.transpose() << " vs " << b.transpose();
}

TEST(Frames, RigAxesInWorld) {
  // Facing world +y (yaw 90 degrees): forward is +y, left is -x, up stays +z.
  const RigPose pose{Vec3(1, 2, 0.3), degToRad(90)};
  expectNear(rigDirectionToWorld(pose, Vec3::UnitX()), Vec3::UnitY());
  expectNear(rigDirectionToWorld(pose, Vec3::UnitY()), -Vec3::UnitX());
  expectNear(rigDirectionToWorld(pose, Vec3::UnitZ()), Vec3::UnitZ());
  expectNear(worldFromRig(pose) * Vec3(0.05, 0, -0.05), Vec3(1, 2.05, 0.25));
}

TEST(Frames, RoundTripAndHandedness) {
  const RigPose pose{Vec3(-3, 4, 1), 2.1};
  const Vec3 d = Vec3(0.3, -0.7, 0.2).normalized();
  expectNear(worldDirectionToRig(pose, rigDirectionToWorld(pose, d)), d);
  const Transform t = worldFromRig(pose);
  expectNear(t.inverse() * (t * d), d);
  // Rig frame is right-handed: forward x left = up.
  expectNear(rigDirectionToWorld(pose, Vec3::UnitX()).cross(rigDirectionToWorld(pose, Vec3::UnitY())),
             rigDirectionToWorld(pose, Vec3::UnitZ()));
}

TEST(Bounds, ExtendAndEmpty) {
  Bounds3 b;
  EXPECT_TRUE(b.empty());
  b.extend(Vec3(1, 2, 3));
  b.extend(Vec3(-1, 0, 5));
  EXPECT_FALSE(b.empty());
  expectNear(b.extent(), Vec3(2, 2, 2));
  expectNear(b.centre(), Vec3(0, 1, 4));
}

// The window against I0's power series summed here (sum of (x^2/4)^k / (k!)^2), independent of
// the library's Bessel function.
TEST(KaiserWindow, MatchesThePowerSeriesAndVanishesAtTheEdges) {
  auto i0 = [](double x) {
    double sum = 1.0, term = 1.0;
    for (int k = 1; k < 80; ++k) {
      term *= x * x / 4.0 / (double(k) * k);
      sum += term;
    }
    return sum;
  };
  for (double beta : {6.0, 8.0, 8.6}) {
    EXPECT_DOUBLE_EQ(kaiserWindow(0.0, beta), 1.0);
    EXPECT_EQ(kaiserWindow(1.0, beta), 0.0);
    EXPECT_EQ(kaiserWindow(-1.5, beta), 0.0);
    for (double x : {0.1, 0.37, 0.5, 0.9, 0.999}) {
      const double expected = i0(beta * std::sqrt(1 - x * x)) / i0(beta);
      EXPECT_NEAR(kaiserWindow(x, beta), expected, 1e-14) << "beta " << beta << " x " << x;
      EXPECT_EQ(kaiserWindow(x, beta), kaiserWindow(-x, beta));
    }
  }
  // The edge value of beta 8.6 is I0(0) / I0(8.6): about 1.3e-3 of the peak, just inside.
  EXPECT_NEAR(kaiserWindow(0.999999, 8.6), 1.0 / i0(8.6), 1e-6);
}

}  // namespace
}  // namespace bv

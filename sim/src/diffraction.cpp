#include "bv/sim/diffraction.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace bv::sim {
namespace {

// Gauss-Legendre nodes and weights on [-1, 1] (Newton on P_n from the Chebyshev guesses).
template <int N>
struct GaussLegendre {
  std::array<double, N> x{}, w{};
  GaussLegendre() {
    for (int i = 0; i < N; ++i) {
      double t = std::cos(kPi * (i + 0.75) / (N + 0.5));
      double dp = 1.0;
      for (int it = 0; it < 100; ++it) {
        double p0 = 1.0, p1 = t;
        for (int k = 2; k <= N; ++k) {
          const double p2 = ((2.0 * k - 1.0) * t * p1 - (k - 1.0) * p0) / k;
          p0 = p1;
          p1 = p2;
        }
        dp = N * (t * p1 - p0) / (t * t - 1.0);
        const double step = p1 / dp;
        t -= step;
        if (std::abs(step) < 1e-16) break;
      }
      x[i] = t;
      w[i] = 2.0 / ((1.0 - t * t) * dp * dp);
    }
  }
};

const GaussLegendre<16>& fineRule() {
  static const GaussLegendre<16> rule;
  return rule;
}
const GaussLegendre<4>& coarseRule() {
  static const GaussLegendre<4> rule;
  return rule;
}

// One source-receiver pair about one wedge: the integrand, its apex approximation and their
// integrals over stretches of the edge.
class EdgeIntegral {
 public:
  EdgeIntegral(const Wedge::Cylindrical& s, const Wedge::Cylindrical& r, double exteriorAngle)
      : rS_(s.r), zS_(s.z), rR_(r.r), zR_(r.z), nu_(kPi / exteriorAngle) {
    const std::array<double, 4> phi = {kPi + s.theta + r.theta, kPi + s.theta - r.theta, kPi - s.theta + r.theta,
                                       kPi - s.theta - r.theta};
    for (int i = 0; i < 4; ++i) {
      const double psi = std::remainder(nu_ * phi[i], 2.0 * kPi);  // (-pi, pi]: the singular term at psi = 0
      sinPsi_[i] = std::sin(psi);
      const double h = std::sin(0.5 * psi);
      halfCos_[i] = 2.0 * h * h;  // 1 - cos(psi), without cancellation
    }
    apexZ_ = (rS_ * zR_ + rR_ * zS_) / (rS_ + rR_);
    const double ma = std::hypot(rS_, apexZ_ - zS_), la = std::hypot(rR_, apexZ_ - zR_);
    apexInvMl_ = 1.0 / (ma * la);
    const double k = nu_ * (ma + la) * apexInvMl_;
    q_ = 0.5 * k * k;
  }

  double apexZ() const { return apexZ_; }
  double pathLength(double z) const { return std::hypot(rS_, z - zS_) + std::hypot(rR_, z - zR_); }
  double slope(double z) const { return (z - zS_) / std::hypot(rS_, z - zS_) + (z - zR_) / std::hypot(rR_, z - zR_); }

  // The integral of sum_i beta_i / (m l) over [u, v].
  template <int N>
  double integrate(double u, double v, const GaussLegendre<N>& rule) const {
    if (!(v > u)) return 0.0;
    const double half = 0.5 * (v - u), mid = 0.5 * (u + v);
    double sum = 0.0;
    for (int j = 0; j < N; ++j) sum += rule.w[j] * smoothPart(mid + half * rule.x[j]);
    return sum * half + singularPart(u, v);
  }

 private:
  // The integrand less its apex approximation sin(psi) / ((q (z - z_a)^2 + 1 - cos psi) m_a l_a).
  double smoothPart(double z) const {
    const double a = z - zS_, b = z - zR_;
    const double m = std::hypot(rS_, a), l = std::hypot(rR_, b);
    // cosh(eta) - 1 = (r_S b + r_R a)^2 / (r_S r_R (m l + r_S r_R - a b)), r_S b + r_R a = (r_S + r_R)(z - z_a):
    // no cancellation near the apex.
    const double d = (rS_ + rR_) * (z - apexZ_);
    const double cm1 = d * d / (rS_ * rR_ * (m * l + rS_ * rR_ - a * b));
    const double eta = std::log1p(cm1 + std::sqrt(cm1 * (cm1 + 2.0)));
    const double sh = std::sinh(0.5 * nu_ * eta);
    const double denom = 2.0 * sh * sh;  // cosh(nu eta) - 1
    const double dz = z - apexZ_;
    const double approx = q_ * dz * dz;
    const double invMl = 1.0 / (m * l);
    double sum = 0.0;
    for (int i = 0; i < 4; ++i) {
      if (sinPsi_[i] == 0.0) continue;
      sum += sinPsi_[i] * (invMl / (denom + halfCos_[i]) - apexInvMl_ / (approx + halfCos_[i]));
    }
    return sum;
  }

  // The apex approximation's integral over [u, v], in closed form.
  double singularPart(double u, double v) const {
    double sum = 0.0;
    for (int i = 0; i < 4; ++i) {
      if (sinPsi_[i] == 0.0 || halfCos_[i] == 0.0) continue;
      const double s = std::sqrt(q_ / halfCos_[i]);
      sum += sinPsi_[i] / std::sqrt(q_ * halfCos_[i]) * (std::atan((v - apexZ_) * s) - std::atan((u - apexZ_) * s));
    }
    return sum * apexInvMl_;
  }

  double rS_, zS_, rR_, zR_, nu_;
  std::array<double, 4> sinPsi_{}, halfCos_{};
  double apexZ_ = 0.0, apexInvMl_ = 0.0, q_ = 0.0;
};

// The z in [lo, hi] where the path length reaches `target`, on a stretch where it is monotone
// (rising with z when `rising`); the path is convex in z, so Newton from the far end never
// overshoots inside the bracket, and bisection guards the flat apex.
double solveOnBranch(const EdgeIntegral& e, double target, double lo, double hi, bool rising) {
  double z = rising ? hi : lo;
  for (int it = 0; it < 60; ++it) {
    const double g = e.pathLength(z) - target;
    if (std::abs(g) < 1e-13 * target) break;
    // Keep the bracket: [lo, hi] holds the root.
    if ((g > 0) == rising)
      hi = z;
    else
      lo = z;
    const double s = e.slope(z);
    double next = s != 0.0 ? z - g / s : 0.5 * (lo + hi);
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    if (hi - lo < 1e-15 * (1.0 + std::abs(z))) break;
    z = next;
  }
  return z;
}

}  // namespace

Wedge::Cylindrical Wedge::cylindrical(const Vec3& p) const {
  const Vec3 w = p - start;
  Cylindrical c;
  c.z = w.dot(direction);
  const Vec3 perp = w - c.z * direction;
  c.r = perp.norm();
  c.theta = std::atan2(perp.dot(normal1), perp.dot(face1));
  if (c.theta < 0) c.theta += 2.0 * kPi;
  return c;
}

Vec3 Wedge::bisector() const {
  const double h = 0.5 * exteriorAngle;
  return (std::cos(h) * face1 + std::sin(h) * normal1).normalized();
}

std::vector<EdgeResponseBin> edgeResponse(const Wedge& wedge, const Vec3& source, const Vec3& receiver, double c,
                                          const EdgeResponseConfig& config) {
  std::vector<EdgeResponseBin> bins;
  const Wedge::Cylindrical s = wedge.cylindrical(source), r = wedge.cylindrical(receiver);
  constexpr double kOnEdge = 1e-6, kAngleTol = 1e-9;
  if (!(s.r > kOnEdge && r.r > kOnEdge) || s.theta > wedge.exteriorAngle + kAngleTol ||
      r.theta > wedge.exteriorAngle + kAngleTol)
    return bins;
  const EdgeIntegral e(s, r, wedge.exteriorAngle);
  const double L = wedge.length, dt = config.binSeconds;
  const double z0 = std::clamp(e.apexZ(), 0.0, L);
  const double tau0 = e.pathLength(z0) / c;
  if (!(tau0 < config.maxSeconds)) return bins;
  const double scale = -(kPi / wedge.exteriorAngle) / (4.0 * kPi);

  // Two branches from the apex: up (z0 to L) and down (z0 to 0), each monotone in time.
  double up = z0, down = z0;
  bool upDone = !(z0 < L), downDone = !(z0 > 0.0);
  const double upEnd = e.pathLength(L), downEnd = e.pathLength(0.0);
  double largest = 0.0;
  int quiet = 0;
  for (long k = 0; !(upDone && downDone); ++k) {
    const double t0 = tau0 + static_cast<double>(k) * dt;
    if (!(t0 < config.maxSeconds)) break;
    const double target = c * (t0 + dt);
    double upPart = 0.0, downPart = 0.0, upMid = up, downMid = down;
    auto integrate = [&](double u, double v) {
      return k < 4 ? e.integrate(u, v, fineRule()) : e.integrate(u, v, coarseRule());
    };
    if (!upDone) {
      double next = L;
      if (upEnd > target)
        next = solveOnBranch(e, target, up, L, true);
      else
        upDone = true;
      upPart = integrate(up, next);
      upMid = 0.5 * (up + next);
      up = next;
    }
    if (!downDone) {
      double next = 0.0;
      if (downEnd > target)
        next = solveOnBranch(e, target, 0.0, down, false);
      else
        downDone = true;
      downPart = integrate(next, down);
      downMid = 0.5 * (next + down);
      down = next;
    }
    EdgeResponseBin bin;
    bin.amplitude = scale * (upPart + downPart);
    bin.delaySeconds = k == 0 ? tau0 + 0.25 * dt : t0 + 0.5 * dt;
    bin.z = std::abs(upPart) >= std::abs(downPart) ? upMid : downMid;
    bins.push_back(bin);
    const double mag = std::abs(bin.amplitude);
    largest = std::max(largest, mag);
    // A tail below the floor for 8 bins in a row ends the response (one small bin may be a zero crossing).
    quiet = k > 0 && mag < config.relativeFloor * largest ? quiet + 1 : 0;
    if (quiet >= 8) break;
  }
  return bins;
}

}  // namespace bv::sim

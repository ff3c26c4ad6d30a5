#pragma once
// First-order edge diffraction of a rigid wedge by the Biot-Tolstoy-Medwin (BTM) line integral
// (U. P. Svensson, R. I. Fred, J. Vanderkooy, "An analytic secondary source model of edge
// diffraction impulse responses", JASA 106, 1999): a point source S and a receiver R beside a
// wedge whose edge runs from z = 0 to z = length; the diffracted impulse response is
//
//   h(t) = -(nu / 4 pi) sum_i integral over the edge of delta(t - (m + l) / c) beta_i / (m l) dz
//   beta_i = sin(nu phi_i) / (cosh(nu eta) - cos(nu phi_i)),  nu = pi / exteriorAngle,
//   phi = pi +- theta_S +- theta_R,  cosh eta = (m l + (z - z_S)(z - z_R)) / (r_S r_R),
//
// m and l the distances from S and R to the edge point z, (r, theta, z) cylindrical coordinates
// about the edge, theta measured from face 1 through the air. Units: those of a free-field direct
// path, delta(t - R / c) / R, so that the direct sound, its specular reflections off the faces
// and this response add to the wedge's exact field (continuous across the shadow and reflection
// boundaries, where the response takes over half of the sound that vanishes).
//
// The response is returned integrated over time bins: bin k holds the integral of h over
// [tau0 + k dt, tau0 + (k + 1) dt], tau0 the earliest arrival (the apex, where m + l is least on
// the edge). Each bin integrates over the edge points whose path falls in it; the 1 / (z - z_a)^2
// singularity of beta at the apex, where R lies on a shadow or reflection boundary, is subtracted
// and integrated in closed form (an arctangent), the smooth rest by Gauss-Legendre quadrature.
#include <vector>

#include "bv/core/math.h"

namespace bv::sim {

// A wedge: its edge and its two faces. The faces are half-planes from the edge, face 1 along
// `face1`, face 2 at `exteriorAngle` from it through the air (rotating from `face1` towards
// `normal1`).
struct Wedge {
  Vec3 start = Vec3::Zero();         // the edge's end at z = 0, metres
  Vec3 direction = Vec3::UnitZ();    // unit vector along the edge
  double length = 1.0;               // metres
  Vec3 face1 = Vec3::UnitX();        // unit, perpendicular to the edge, pointing into face 1
  Vec3 normal1 = Vec3::UnitY();      // unit normal of face 1 towards the air
  double exteriorAngle = 2.0 * kPi;  // radians, (0, 2 pi]: 2 pi a thin half-plane, 3 pi / 2 a box's edge

  struct Cylindrical {
    double r = 0.0;      // distance from the edge's line, metres
    double theta = 0.0;  // angle from face 1 through the air, [0, 2 pi)
    double z = 0.0;      // position along the edge from `start`, metres
  };
  Cylindrical cylindrical(const Vec3& p) const;
  Vec3 point(double z) const { return start + z * direction; }
  // The unit vector half way between the faces, through the air.
  Vec3 bisector() const;
};

struct EdgeResponseConfig {
  double binSeconds = 1e-5;  // dt: half a sample at 48 kHz, so the bins' box smoothing costs < 0.15 dB at 11 kHz
  double maxSeconds = 1.0;   // bins starting at or after this time are not computed
  // The response stops at the first bin (after the first) whose magnitude falls below this
  // fraction of the largest so far (0: only at the edge's ends or maxSeconds).
  double relativeFloor = 1e-4;
};

struct EdgeResponseBin {
  double delaySeconds =
      0.0;  // where the bin's integral is placed: its middle (the first: dt / 4 after tau0, near its centroid)
  double amplitude = 0.0;  // integral of h over the bin, in units of a direct path (1 / metres)
  double z = 0.0;          // the edge point whose path arrives at the bin's middle, metres along the edge
};

// The diffracted response from `source` to `receiver` (world frame), c the speed of sound (m/s).
// Empty when either point lies on the edge's line (within 1e-6 m) or inside the wedge (theta
// beyond exteriorAngle), or the apex arrives after maxSeconds.
std::vector<EdgeResponseBin> edgeResponse(const Wedge& wedge, const Vec3& source, const Vec3& receiver,
                                          double speedOfSound, const EdgeResponseConfig& config = {});

}  // namespace bv::sim

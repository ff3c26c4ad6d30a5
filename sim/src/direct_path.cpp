#include "bv/sim/direct_path.h"

#include <algorithm>
#include <cmath>

#include "bv/sim/synthesis.h"

namespace bv::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

// The ear on the head sphere: left +y, right -y (rig frame, head centre at the origin).
Vec3 earPosition(const Rig& rig, int ear) {
  return Vec3(0.0, ear == 0 ? rig.headRadiusM : -rig.headRadiusM, 0.0);
}

}  // namespace

EarPath earPath(const Rig& rig, int ear) {
  EarPath p;
  const Vec3 s = rig.speakerOffsetRig;
  const Vec3 e = earPosition(rig, ear);
  const double r = rig.headRadiusM;
  const double d = s.norm();
  const Vec3 sHat = s / d;
  p.shadowAngleRad = std::acos(std::clamp(sHat.dot(e.normalized()), -1.0, 1.0));
  // The ear is visible from the speaker when the angle at the centre between them is at most the
  // tangent angle acos(r / d); a head of radius 0 hides nothing.
  const double beta = r > 0 ? std::acos(std::clamp(r / d, -1.0, 1.0)) : kPi;
  const double gamma = r > 0 ? std::acos(std::clamp(sHat.dot(e / r), -1.0, 1.0)) : 0.0;
  if (gamma <= beta) {
    p.lengthM = (e - s).norm();
    p.emissionRig = (e - s) / p.lengthM;
    return p;
  }
  p.aroundHead = true;
  // The tangent point lies in the plane of the centre, the speaker and the ear, at angle beta from
  // the speaker's direction towards the ear.
  Vec3 towardsEar = e - e.dot(sHat) * sHat;
  towardsEar = towardsEar.norm() > 0 ? towardsEar.normalized() : Vec3(sHat.y(), -sHat.x(), 0.0).normalized();
  const Vec3 tangentPoint = r * (std::cos(beta) * sHat + std::sin(beta) * towardsEar);
  const double tangentLength = std::sqrt(std::max(0.0, d * d - r * r));
  p.lengthM = tangentLength + r * (gamma - beta);
  p.emissionRig = (tangentPoint - s).normalized();
  return p;
}

double headShadowAlpha(double thetaRad) {
  constexpr double alphaMin = 0.1, thetaMin = 150.0 * kPi / 180.0;
  return (1.0 + alphaMin / 2.0) + (1.0 - alphaMin / 2.0) * std::cos(thetaRad / thetaMin * kPi);
}

AudioBuffer renderDirectPath(const Rig& rig, const Directivity& directivity, double speedOfSound, int sampleRate,
                             std::size_t frames, double timeZeroSamples) {
  AudioBuffer out;
  out.sampleRate = sampleRate;
  out.channels.assign(2, std::vector<float>(frames, 0.0f));
  if (rig.direct.model != DirectModel::HeadShadow) return out;
  const FractionalDelay& delay = FractionalDelay::shared();
  for (int ear = 0; ear < 2; ++ear) {
    const EarPath p = earPath(rig, ear);
    const double amplitude = std::sqrt(directivity.energyGain(Vec3::UnitX(), p.emissionRig)) / p.lengthM *
                             std::pow(10.0, rig.direct.gainDb[ear] / 20.0);
    std::vector<float>& impulse = out.channels[ear];
    delay.add(impulse.data(), frames, p.lengthM / speedOfSound * sampleRate + timeZeroSamples,
              static_cast<float>(amplitude));
    // Head shadow: H(s) = (1 + alpha s / (2 w0)) / (1 + s / (2 w0)) by the bilinear transform
    // s = K (1 - z^-1) / (1 + z^-1), K = 2 fs. A head of radius 0 casts no shadow.
    if (rig.headRadiusM > 0) {
      const double alpha = headShadowAlpha(p.shadowAngleRad);
      const double k = 2.0 * sampleRate / (2.0 * speedOfSound / rig.headRadiusM);
      const double a0 = 1.0 + k, a1 = 1.0 - k, b0 = 1.0 + alpha * k, b1 = 1.0 - alpha * k;
      double xPrev = 0, yPrev = 0;
      for (float& v : impulse) {
        const double x = v;
        const double y = (b0 * x + b1 * xPrev - a1 * yPrev) / a0;
        xPrev = x;
        yPrev = y;
        v = static_cast<float>(y);
      }
    }
  }
  return out;
}

}  // namespace bv::sim

#pragma once
// The rig's own direct path: the speaker a few centimetres from the ears, past the head.
//
// Far-field HRIRs describe a source metres away; the rig's speaker sits about 13 cm from the head
// centre, so the direct sound is modelled as what it is (docs/design.md, "The rig"):
//   - per ear, the shortest path from the speaker to the ear around the head sphere (the ears sit
//     on the sphere at +-90 degrees azimuth): straight where the ear is visible from the speaker,
//     else the tangent from the speaker to the sphere plus the great-circle arc to the ear;
//   - spherical spreading 1 / length in pressure (the source's pressure is 1 at 1 m), the speaker's
//     directivity towards the path's first leg, and the per-ear gain of the config;
//   - head shadow: the spherical-head model of Brown and Duda (IEEE Trans. Speech Audio Proc. 6(5),
//     1998), a first-order shelf H(w) = (1 + j alpha w / (2 w0)) / (1 + j w / (2 w0)), w0 = c / a,
//     alpha(theta) = (1 + alpha_min / 2) + (1 - alpha_min / 2) cos(theta / theta_min * 180 deg),
//     alpha_min = 0.1, theta_min = 150 deg, theta the angle between the ear's axis and the
//     direction of the speaker from the head centre (bilinear transform);
//   - a fractional delay (Kaiser-windowed sinc) at length / c after emission, plus `timeZeroSamples`
//     so that it shares the time axis of the HRIR-rendered arrivals (the HRIR set's frontal onset).
// The model "hrir" instead renders the direct arrival at the head centre with the far-field HRIR of
// its direction (the propagation's direct arrival, as every other arrival); "none" drops it.
#include <array>
#include <string>

#include "bv/core/math.h"
#include "bv/sim/audio.h"
#include "bv/sim/propagation.h"
#include "bv/sim/rig.h"

namespace bv::sim {

// The geometry of one ear's direct path.
struct EarPath {
  double lengthM = 0;         // speaker to ear, around the head where it must go
  Vec3 emissionRig;           // unit vector: the path's first leg, leaving the speaker (rig frame)
  double shadowAngleRad = 0;  // theta of the head-shadow model
  bool aroundHead = false;    // the ear is not visible from the speaker
};

// Ear 0 is the left (+y), 1 the right (-y).
EarPath earPath(const Rig& rig, int ear);

// The Brown-Duda head-shadow alpha(theta).
double headShadowAlpha(double thetaRad);

// The rig's direct transfer for both ears (2 channels, `frames` samples at `sampleRate`), with the
// rig's direct.gain_db applied. Zero for the "hrir" and "none" models.
AudioBuffer renderDirectPath(const Rig& rig, const Directivity& directivity, double speedOfSound, int sampleRate,
                             std::size_t frames, double timeZeroSamples);

}  // namespace bv::sim

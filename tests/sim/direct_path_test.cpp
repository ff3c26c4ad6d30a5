// The rig's direct path (direct_path.h): geometry around the head sphere against closed forms, the
// Brown-Duda head shadow's limits, the delay, per-ear gains, and the config keys; the sensor's
// octave equaliser; the depth sensor's edge bands and holes.
#include "bv/sim/direct_path.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>

#include "bv/core/config.h"
#include "bv/core/error.h"
#include "bv/core/math.h"
#include "bv/sim/sensor.h"
#include "bv/sim/sim_config.h"

namespace bv::sim {
namespace {

// |H| of a signal at `f` by DFT.
double magnitudeAt(const std::vector<float>& h, double f, int rate) {
  std::complex<double> s = 0.0;
  for (std::size_t n = 0; n < h.size(); ++n) s += double(h[n]) * std::polar(1.0, -2 * kPi * f * n / rate);
  return std::abs(s);
}

TEST(DirectPath, AroundTheHeadIsTangentPlusArc) {
  Rig rig;  // speaker (0.12, 0, -0.06), head radius 0.0875
  const double r = rig.headRadiusM, d = rig.speakerOffsetRig.norm();
  // The speaker lies in the median plane, so the angle at the centre between it and either ear
  // is 90 degrees; the tangent point is acos(r / d) from the speaker's direction.
  const double expected = std::sqrt(d * d - r * r) + r * (kPi / 2 - std::acos(r / d));
  for (int ear = 0; ear < 2; ++ear) {
    const EarPath p = earPath(rig, ear);
    EXPECT_TRUE(p.aroundHead);
    EXPECT_NEAR(p.lengthM, expected, 1e-12);
    EXPECT_GT(p.lengthM, (Vec3(0, ear == 0 ? r : -r, 0) - rig.speakerOffsetRig).norm());
    EXPECT_NEAR(p.emissionRig.norm(), 1.0, 1e-12);
    EXPECT_NEAR(p.shadowAngleRad, kPi / 2, 1e-12);
    // The first leg is tangent to the sphere: perpendicular to the radius at the tangent point.
    const Vec3 t = rig.speakerOffsetRig + std::sqrt(d * d - r * r) * p.emissionRig;
    EXPECT_NEAR(t.norm(), r, 1e-9);
    EXPECT_NEAR(t.dot(p.emissionRig), 0.0, 1e-9);
  }
}

TEST(DirectPath, VisibleEarIsAStraightLine) {
  Rig rig;
  rig.speakerOffsetRig = Vec3(0.0, 0.20, 0.0);  // beside the left ear
  const EarPath left = earPath(rig, 0);
  EXPECT_FALSE(left.aroundHead);
  EXPECT_NEAR(left.lengthM, 0.20 - rig.headRadiusM, 1e-12);
  EXPECT_NEAR(left.shadowAngleRad, 0.0, 1e-12);
  const EarPath right = earPath(rig, 1);
  EXPECT_TRUE(right.aroundHead);
  // Tangent plus the arc from the tangent point over to the far side.
  const double r = rig.headRadiusM, d = 0.20;
  EXPECT_NEAR(right.lengthM, std::sqrt(d * d - r * r) + r * (kPi - std::acos(r / d)), 1e-12);
}

TEST(DirectPath, HeadShadowAlphaLimits) {
  EXPECT_NEAR(headShadowAlpha(0.0), 2.0, 1e-12);                  // +6 dB facing the source
  EXPECT_NEAR(headShadowAlpha(150.0 * kPi / 180.0), 0.1, 1e-12);  // the deepest shadow
}

TEST(DirectPath, DelayLevelAndShadowOfTheRenderedPath) {
  Rig rig;
  const int rate = 44100;
  const double c = 343.0, t0 = 38.0;
  const AudioBuffer a = renderDirectPath(rig, Directivity{}, c, rate, 4096, t0);
  ASSERT_EQ(a.channelCount(), 2);
  const EarPath p = earPath(rig, 0);
  const double delay = p.lengthM / c * rate + t0;
  for (int ear = 0; ear < 2; ++ear) {
    const std::vector<float>& h = a.channels[ear];
    // Low frequencies pass at the spreading gain 1 / length; high ones tend to alpha / length. The
    // bilinear transform maps f to the analog 2 fs tan(pi f / fs), where the shelf's closed form
    // |1 + j alpha W| / |1 + j W|, W = Omega / (2 w0), w0 = c / a, holds (1 % for the sinc's ripple).
    const double alpha = headShadowAlpha(p.shadowAngleRad);
    for (double f : {100.0, 1000.0, 4000.0, 10000.0}) {
      const double w = 2.0 * rate * std::tan(kPi * f / rate) / (2.0 * c / rig.headRadiusM);
      const double shelf = std::abs(std::complex<double>(1.0, alpha * w)) / std::abs(std::complex<double>(1.0, w));
      EXPECT_NEAR(magnitudeAt(h, f, rate) * p.lengthM / shelf, 1.0, 0.01) << f;
    }
    EXPECT_LT(alpha, 1.0);  // the ear faces away from the speaker: high frequencies are shadowed
    // Energy centroid near the delay (the shelf adds well under a sample's group delay at 1 kHz
    // scale; the sinc is symmetric).
    double e = 0, en = 0;
    for (std::size_t n = 0; n < h.size(); ++n) e += double(h[n]) * h[n], en += n * double(h[n]) * h[n];
    EXPECT_NEAR(en / e, delay, 1.5);
  }
  // The ears are symmetric here: the same signal in both.
  for (std::size_t n = 0; n < 4096; ++n) ASSERT_EQ(a.channels[0][n], a.channels[1][n]);
}

TEST(DirectPath, PerEarGainsAndModels) {
  Rig rig;
  const AudioBuffer base = renderDirectPath(rig, Directivity{}, 343.0, 44100, 2048, 0.0);
  rig.direct.gainDb = {0.0, -6.0};
  const AudioBuffer quieter = renderDirectPath(rig, Directivity{}, 343.0, 44100, 2048, 0.0);
  for (std::size_t n = 0; n < 2048; ++n) {
    ASSERT_EQ(quieter.channels[0][n], base.channels[0][n]);
    ASSERT_NEAR(quieter.channels[1][n], base.channels[1][n] * std::pow(10.0, -6.0 / 20.0), 1e-7);
  }
  // A directional speaker facing away from the ears sends them less.
  Directivity cardioid;
  cardioid.omniFraction = 0.5;
  rig.direct.gainDb = {0.0, 0.0};
  const AudioBuffer weaker = renderDirectPath(rig, cardioid, 343.0, 44100, 2048, 0.0);
  const EarPath p = earPath(rig, 0);
  const double expected = std::sqrt(cardioid.energyGain(Vec3::UnitX(), p.emissionRig));
  EXPECT_LT(expected, 1.0);
  EXPECT_NEAR(magnitudeAt(weaker.channels[0], 100.0, 44100) / magnitudeAt(base.channels[0], 100.0, 44100), expected,
              1e-6);
  for (DirectModel m : {DirectModel::Hrir, DirectModel::None}) {
    rig.direct.model = m;
    const AudioBuffer none = renderDirectPath(rig, Directivity{}, 343.0, 44100, 512, 0.0);
    for (int e = 0; e < 2; ++e)
      for (float v : none.channels[e]) ASSERT_EQ(v, 0.0f);
  }
}

TEST(DirectPath, ConfigKeys) {
  const SimConfig c = parseSimConfig(ConfigNode::parseString(
      R"({"rig": {"direct": {"model": "hrir", "gain_db": [-3, -9]}}, "speaker": {"omni_fraction": 0.4}})", "c.json"));
  EXPECT_EQ(c.rig.direct.model, DirectModel::Hrir);
  EXPECT_EQ(c.rig.direct.gainDb[1], -9.0);
  EXPECT_EQ(c.directivity.omniFraction, 0.4);
  for (const char* bad : {R"({"rig": {"direct": {"model": "far"}}})", R"({"rig": {"direct": {"gain_db": [0]}}})",
                          R"({"rig": {"direct": {"gain_db": [0, 30]}}})", R"({"speaker": {"omni_fraction": 1.5}})",
                          R"({"speaker": {"omni_fraction": 0.5, "directivity": "cardioid"}})"})
    EXPECT_THROW(parseSimConfig(ConfigNode::parseString(bad, "c.json")), ConfigError) << bad;
}

TEST(OctaveEqualiser, GainsAtTheBandCentres) {
  ResponseConfig c;
  c.kind = ResponseKind::None;
  c.eqDb = {0, 6, 0, -12, 0, 0, 9, 0};
  const int rate = 44100;
  const FrequencyResponse r(c, rate);
  // Isolated bands reach their gain at the centre (neighbours at 0 dB add little there).
  EXPECT_NEAR(20 * std::log10(std::abs(r.response(250.0))), 6.0, 0.6);
  EXPECT_NEAR(20 * std::log10(std::abs(r.response(1000.0))), -12.0, 0.6);
  EXPECT_NEAR(20 * std::log10(std::abs(r.response(8000.0))), 9.0, 0.6);
  EXPECT_NEAR(20 * std::log10(std::abs(r.response(60.0))), 0.0, 0.5);
  // The impulse response realises response().
  std::vector<float> h(1 << 15, 0.0f);
  h[0] = 1.0f;
  r.apply(h);
  for (double f : {250.0, 1000.0, 8000.0})
    EXPECT_NEAR(magnitudeAt(h, f, rate), std::abs(r.response(f)), 1e-3 * std::abs(r.response(f)));
  for (const char* bad : {R"({"eq_db": [1, 2]})", R"({"eq_db": [0, 0, 0, 0, 0, 0, 0, 50]})"})
    EXPECT_THROW(ResponseConfig::fromConfig(ConfigNode::parseString(bad, "c.json"), rate), ConfigError) << bad;
}

}  // namespace
}  // namespace bv::sim

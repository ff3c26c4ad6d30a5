#include "bv/hrtf/hrir_set.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "bv/core/check.h"
#include "bv/core/config.h"
#include "bv/core/error.h"

#include "hrir_set_detail.h"

namespace bv::hrtf {

using detail::fail;

// ---------------------------------------------------------------------------------------------
// Coordinates

Vec3 rigDirectionFromSofa(const std::array<double, 3>& sourcePosition, SofaCoordinateType type,
                          const std::array<double, 3>& listenerCartesian) {
  Vec3 source;
  if (type == SofaCoordinateType::Spherical) {
    const double az = degToRad(sourcePosition[0]);
    const double el = degToRad(sourcePosition[1]);
    const double r = sourcePosition[2];
    source = r * Vec3(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
  } else {
    source = Vec3(sourcePosition[0], sourcePosition[1], sourcePosition[2]);
  }
  // SOFA's listener frame with ListenerView +x and ListenerUp +z is the rig frame itself.
  const Vec3 d = source - Vec3(listenerCartesian[0], listenerCartesian[1], listenerCartesian[2]);
  const double n = d.norm();
  if (!(n > 0.0) || !std::isfinite(n))
    throw InputError("source position (" + std::to_string(sourcePosition[0]) + ", " +
                         std::to_string(sourcePosition[1]) + ", " + std::to_string(sourcePosition[2]) +
                         ") gives no direction from the listener",
                     {"", "SourcePosition", "a point away from ListenerPosition"});
  return d / n;
}

SphericalDegrees sofaSphericalFromRig(const Vec3& rigDirection) {
  const Vec3 d = rigDirection.normalized();
  SphericalDegrees s;
  s.elevationDeg = radToDeg(std::asin(std::clamp(d.z(), -1.0, 1.0)));
  double az = radToDeg(std::atan2(d.y(), d.x()));
  if (az < 0.0) az += 360.0;
  if (az >= 360.0) az -= 360.0;
  s.azimuthDeg = az;
  return s;
}

Vec3 rigDirectionFromAngles(double azimuthDeg, double elevationDeg) {
  return rigDirectionFromSofa({azimuthDeg, elevationDeg, 1.0}, SofaCoordinateType::Spherical);
}

HrirSetOptions HrirSetOptions::fromConfig(const ConfigNode& node) {
  HrirSetOptions o;
  o.sofaPath = node.get("sofa_path", std::string(kDefaultSofaPath));
  o.sampleRateHz = node.get("sample_rate_hz", o.sampleRateHz);
  if (o.sampleRateHz < 8000 || o.sampleRateHz > 768000)
    node.fail("sample_rate_hz", "sample rate " + std::to_string(o.sampleRateHz) + " Hz out of range", "8000 .. 768000");
  return o;
}

// ---------------------------------------------------------------------------------------------
// Loading

HrirSet::HrirSet(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
HrirSet::HrirSet(HrirSet&&) noexcept = default;
HrirSet& HrirSet::operator=(HrirSet&&) noexcept = default;
HrirSet::~HrirSet() = default;

HrirSet HrirSet::load(const HrirSetOptions& options) {
  return fromMeasurements(detail::readSofa(options.sofaPath), options.sampleRateHz);
}

HrirSet HrirSet::fromMeasurements(const SofaMeasurements& m, int sampleRateHz) {
  const std::string& src = m.source;
  if (sampleRateHz <= 0) fail(src, "sample_rate_hz", "non-positive target sample rate", "> 0");
  if (m.receiverCount != 2)
    fail(src, "R", "wrong dimensions: " + std::to_string(m.receiverCount) + " receivers", "2 (left and right ear)");
  if (m.measurementCount <= 0) fail(src, "M", "no measurements", "M > 0");
  if (m.sampleCount <= 0) fail(src, "N", "empty impulse responses", "N > 0");
  const std::size_t M = m.measurementCount, N = m.sampleCount;
  if (m.sourcePositions.size() != M * 3)
    fail(src, "SourcePosition", "wrong dimensions: " + std::to_string(m.sourcePositions.size()) + " values",
         std::to_string(M * 3) + " (M x C)");
  if (m.receiverPositions.size() != 6)
    fail(src, "ReceiverPosition", "wrong dimensions: " + std::to_string(m.receiverPositions.size()) + " values",
         "6 (R x C)");
  if (m.impulseResponses.size() != M * 2 * N)
    fail(src, "Data.IR", "wrong dimensions: " + std::to_string(m.impulseResponses.size()) + " values",
         std::to_string(M * 2 * N) + " (M x R x N)");
  if (!m.delaysSamples.empty() && m.delaysSamples.size() != 2 && m.delaysSamples.size() != M * 2)
    fail(src, "Data.Delay", "wrong dimensions: " + std::to_string(m.delaysSamples.size()) + " values",
         "2 (I x R) or " + std::to_string(M * 2) + " (M x R)");
  if (!(m.sampleRateHz > 0.0) || !std::isfinite(m.sampleRateHz))
    fail(src, "Data.SamplingRate", "invalid sampling rate " + std::to_string(m.sampleRateHz), "a positive number");
  for (std::size_t i = 0; i < m.impulseResponses.size(); ++i)
    if (!std::isfinite(m.impulseResponses[i]))
      fail(src, "Data.IR",
           "non-finite value at measurement " + std::to_string(i / (2 * N)) + ", receiver " +
               std::to_string((i / N) % 2) + ", sample " + std::to_string(i % N),
           "finite numbers");
  for (double d : m.delaysSamples)
    if (!std::isfinite(d) || d < 0.0) fail(src, "Data.Delay", "invalid delay " + std::to_string(d), "finite, >= 0");
  for (double v : m.sourcePositions)
    if (!std::isfinite(v)) fail(src, "SourcePosition", "non-finite value", "finite numbers");
  for (double v : m.receiverPositions)
    if (!std::isfinite(v)) fail(src, "ReceiverPosition", "non-finite value", "finite numbers");
  const double y0 = m.receiverPositions[1], y1 = m.receiverPositions[4];
  if (!((y0 > 0.0 && y1 < 0.0) || (y0 < 0.0 && y1 > 0.0)))
    fail(src, "ReceiverPosition",
         "cannot tell the ears apart (receiver y = " + std::to_string(y0) + ", " + std::to_string(y1) + ")",
         "one receiver at +y (left), one at -y (right)");
  const int leftReceiver = y0 > 0.0 ? 0 : 1;

  auto impl = std::make_unique<Impl>();
  impl->source = src;
  impl->sampleRateHz = sampleRateHz;
  double maxDelay = 0.0;
  for (double d : m.delaysSamples) maxDelay = std::max(maxDelay, d);
  const double ratio = sampleRateHz / m.sampleRateHz;
  impl->length = static_cast<int>(std::ceil((double(N) + std::ceil(maxDelay)) * ratio));
  const int L = impl->length;
  impl->directions.resize(M);
  impl->raw.assign(M * 2 * L, 0.0f);
  impl->alignedSamples.assign(M * 2 * L, 0.0f);
  impl->delays.assign(M * 2, 0.0);
  for (std::size_t i = 0; i < M; ++i) {
    try {
      impl->directions[i] =
          rigDirectionFromSofa({m.sourcePositions[i * 3], m.sourcePositions[i * 3 + 1], m.sourcePositions[i * 3 + 2]},
                               m.sourceType, m.listenerPosition);
    } catch (const InputError& e) {
      fail(src, "SourcePosition", "measurement " + std::to_string(i) + ": " + e.message());
    }
    for (int ear = 0; ear < 2; ++ear) {
      const int receiver = ear == 0 ? leftReceiver : 1 - leftReceiver;
      const float* in = m.impulseResponses.data() + (i * 2 + receiver) * N;
      double delay = 0.0;
      if (m.delaysSamples.size() == 2) delay = m.delaysSamples[receiver];
      if (m.delaysSamples.size() == M * 2) delay = m.delaysSamples[i * 2 + receiver];
      float* out = impl->raw.data() + (i * 2 + ear) * L;
      resampleImpulseResponse(in, static_cast<int>(N), m.sampleRateHz, sampleRateHz, delay, out, L);
      const double onset = onsetSamples(out, L);
      impl->delays[i * 2 + ear] = onset;
      resampleImpulseResponse(out, L, 1.0, 1.0, kAlignedOnset - onset, impl->alignedSamples.data() + (i * 2 + ear) * L,
                              L);
    }
  }
  impl->buildSearch();
  return HrirSet(std::move(impl));
}

const std::string& HrirSet::source() const {
  return impl_->source;
}
int HrirSet::sampleRateHz() const {
  return impl_->sampleRateHz;
}
int HrirSet::length() const {
  return impl_->length;
}
int HrirSet::measurementCount() const {
  return impl_->measured;
}
int HrirSet::directionCount() const {
  return static_cast<int>(impl_->directions.size());
}
const Vec3& HrirSet::direction(int m) const {
  BV_CHECK(m >= 0 && m < directionCount());
  return impl_->directions[m];
}
const float* HrirSet::hrir(int m, Ear ear) const {
  BV_CHECK(m >= 0 && m < measurementCount());
  return impl_->rawPtr(m, static_cast<int>(ear));
}
AlignedHrir HrirSet::aligned(int m, Ear ear) const {
  BV_CHECK(m >= 0 && m < directionCount());
  return {impl_->alignedPtr(m, static_cast<int>(ear)), impl_->delays[std::size_t(m) * 2 + static_cast<int>(ear)]};
}

int HrirSet::nearest(const Vec3& rigDirection) const {
  return impl_->nearest(rigDirection.normalized());
}
DirectionWeights HrirSet::weights(const Vec3& rigDirection) const {
  return impl_->weights(rigDirection);
}

HrirPair HrirSet::nearestPair(const Vec3& rigDirection) const {
  const int m = nearest(rigDirection);
  HrirPair pair;
  for (int ear = 0; ear < kEarCount; ++ear) {
    const float* h = impl_->rawPtr(m, ear);
    pair.ears[ear].assign(h, h + impl_->length);
  }
  return pair;
}

std::array<double, kEarCount> HrirSet::interpolatedAligned(
    const Vec3& rigDirection, std::array<std::vector<float>, kEarCount>& alignedOut) const {
  const DirectionWeights w = weights(rigDirection);
  std::array<double, kEarCount> delay{0.0, 0.0};
  const int L = impl_->length;
  for (int ear = 0; ear < kEarCount; ++ear) {
    alignedOut[ear].assign(L, 0.0f);
    for (int k = 0; k < w.count; ++k) {
      const float* a = impl_->alignedPtr(w.index[k], ear);
      const float wk = static_cast<float>(w.weight[k]);
      for (int n = 0; n < L; ++n) alignedOut[ear][n] += wk * a[n];
      delay[ear] += w.weight[k] * impl_->delays[std::size_t(w.index[k]) * 2 + ear];
    }
  }
  return delay;
}

HrirPair HrirSet::interpolatedPair(const Vec3& rigDirection) const {
  std::array<std::vector<float>, kEarCount> aligned;
  const auto delay = interpolatedAligned(rigDirection, aligned);
  HrirPair pair;
  for (int ear = 0; ear < kEarCount; ++ear) {
    pair.ears[ear].assign(impl_->length, 0.0f);
    resampleImpulseResponse(aligned[ear].data(), impl_->length, 1.0, 1.0, delay[ear] - kAlignedOnset,
                            pair.ears[ear].data(), impl_->length);
  }
  return pair;
}

}  // namespace bv::hrtf

#pragma once
// Head-related impulse responses (HRIRs) of one listener: the pinna, head and torso filtering of
// the two ears for a set of measured directions, read from a SOFA file (AES69,
// SimpleFreeFieldHRIR) through libmysofa and resampled to the simulation rate.
//
// Frames: directions are unit vectors in the rig frame (x forward, y left, z up, origin at the
// head centre), which is the SOFA listener frame when ListenerView is +x and ListenerUp is +z (the
// only orientation accepted). rigDirectionFromSofa() is the one conversion from SOFA coordinates.
//
// Time: sample 0 of every HRIR is the file's time zero (the instant the sound passes the head
// centre in the measurement, up to the file's own bulk delay: about 0.86 ms, 38 samples, for MIT
// KEMAR at the front). SOFA Data.Delay, when present, is folded into the HRIRs, so the HRIRs here
// carry the complete interaural delay.
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "bv/core/math.h"

namespace bv {
class ConfigNode;
}

namespace bv::hrtf {

// The MIT KEMAR normal-pinna HRIRs that libmysofa ships, and the Debian 12 package that holds
// the file (`dpkg -S` names it; libmysofa-dev depends on it).
inline constexpr const char* kDefaultSofaPath = "/usr/share/libmysofa/MIT_KEMAR_normal_pinna.sofa";
inline constexpr const char* kDefaultSofaPackage = "libmysofa1";

enum class Ear : int { Left = 0, Right = 1 };
inline constexpr int kEarCount = 2;

enum class SofaCoordinateType { Cartesian, Spherical };

// SOFA position -> unit direction in the rig frame, from the listener towards the source.
// Cartesian: (x, y, z) metres. Spherical: (azimuth degrees counter-clockwise from the front seen
// from above, elevation degrees up from the horizontal plane, radius metres). `listenerCartesian`
// is SOFA ListenerPosition (cartesian metres). Throws InputError for a zero-length direction.
Vec3 rigDirectionFromSofa(const std::array<double, 3>& sourcePosition, SofaCoordinateType type,
                          const std::array<double, 3>& listenerCartesian = {0.0, 0.0, 0.0});

// Rig direction -> SOFA spherical angles (azimuth in [0, 360), elevation in [-90, 90]), degrees.
struct SphericalDegrees {
  double azimuthDeg = 0.0;
  double elevationDeg = 0.0;
};
SphericalDegrees sofaSphericalFromRig(const Vec3& rigDirection);
// Azimuth/elevation in degrees (SOFA convention) -> unit rig direction.
Vec3 rigDirectionFromAngles(double azimuthDeg, double elevationDeg);

// Where the HRIRs come from. Config keys (all optional):
//   sofa_path      string  path of a SimpleFreeFieldHRIR SOFA file; default kDefaultSofaPath
//   sample_rate_hz int     rate the HRIRs are resampled to, Hz; default 44100 (the simulation rate;
//                          set by the simulation config, not usually by hand)
struct HrirSetOptions {
  std::string sofaPath = kDefaultSofaPath;
  int sampleRateHz = 44100;

  static HrirSetOptions fromConfig(const ConfigNode& node);
};

// Raw measurements as a SOFA file holds them (after reading, before resampling): the in-memory
// form that load() builds from the file, also usable directly for HRIRs from another source.
struct SofaMeasurements {
  std::string source;        // file name (or a description) for error messages
  int measurementCount = 0;  // SOFA M
  int receiverCount = 0;     // SOFA R; must be 2
  int sampleCount = 0;       // SOFA N, samples per HRIR
  double sampleRateHz = 0.0;
  // measurementCount x 3, SOFA SourcePosition in `sourceType` coordinates.
  std::vector<double> sourcePositions;
  SofaCoordinateType sourceType = SofaCoordinateType::Spherical;
  std::array<double, 3> listenerPosition{0.0, 0.0, 0.0};  // cartesian metres
  // receiverCount x 3 cartesian metres; the left ear is the receiver with y > 0.
  std::vector<double> receiverPositions;
  // measurementCount x receiverCount x sampleCount (SOFA Data.IR order).
  std::vector<float> impulseResponses;
  // Data.Delay in samples: empty (none), receiverCount values (I,R) or measurementCount x
  // receiverCount values (M,R).
  std::vector<double> delaysSamples;
};

// The interpolation of one direction: directions of the set (HrirSet::direction) and weights
// (summing to 1).
struct DirectionWeights {
  std::array<int, 3> index{0, 0, 0};
  std::array<double, 3> weight{1.0, 0.0, 0.0};
  int count = 1;
};

// One direction's two filters at the set's sample rate: ears[ear][sample], each length() samples.
struct HrirPair {
  std::array<std::vector<float>, kEarCount> ears;
  const std::vector<float>& operator[](Ear ear) const { return ears[static_cast<int>(ear)]; }
};

// An HRIR with its onset delay taken out: hrir(t) = aligned(t - (delaySamples - kAlignedOnset)),
// band-limited. Interpolating aligned shapes and delays separately keeps the interaural delay of
// an interpolated direction between those of its neighbours (blending unaligned HRIRs would give
// two onsets instead of one in between).
struct AlignedHrir {
  const float* samples = nullptr;  // length() samples, onset at kAlignedOnset
  double delaySamples = 0.0;       // onset in the original HRIR, samples (fractional)
};

class HrirSet {
 public:
  // Sample index where every aligned HRIR's onset sits (room for the sinc's pre-ringing).
  static constexpr int kAlignedOnset = 16;

  // Reads and validates `options.sofaPath`. Throws InputError naming the file when it is missing,
  // is not a SOFA file, is not SimpleFreeFieldHRIR, has the wrong dimensions, a non-finite value,
  // or an orientation other than view +x, up +z.
  static HrirSet load(const HrirSetOptions& options);
  // Validates and resamples in-memory measurements (same errors as load(), naming m.source).
  static HrirSet fromMeasurements(const SofaMeasurements& m, int sampleRateHz);

  HrirSet(HrirSet&&) noexcept;
  HrirSet& operator=(HrirSet&&) noexcept;
  HrirSet(const HrirSet&) = delete;
  HrirSet& operator=(const HrirSet&) = delete;
  ~HrirSet();

  const std::string& source() const;
  int sampleRateHz() const;
  int length() const;  // samples per HRIR (after resampling)
  int measurementCount() const;
  // The measured directions, then a completed pole for each polar gap (a set with no measurement
  // at the pole and a full ring nearest it, as MIT KEMAR below -40 degrees): a direction at the
  // pole whose aligned HRIR and onset are the mean of that ring's.
  int directionCount() const;
  // Direction m < directionCount(), unit vector, rig frame.
  const Vec3& direction(int m) const;
  // Measured HRIR of direction m < measurementCount(): length() samples, delays included.
  const float* hrir(int m, Ear ear) const;
  // Aligned HRIR of direction m < directionCount().
  AlignedHrir aligned(int m, Ear ear) const;

  // Index of the measured direction closest in angle (ties: the lower index).
  int nearest(const Vec3& rigDirection) const;
  // Weights of up to three directions around `rigDirection`: barycentric coordinates in the
  // spherical Delaunay triangle (the convex hull facet of the directions, completed poles
  // included) that the direction passes through; on a hull edge between two directions only those
  // two get weight; on a direction, only it.
  DirectionWeights weights(const Vec3& rigDirection) const;

  HrirPair nearestPair(const Vec3& rigDirection) const;
  // Interpolated pair: per ear, the weighted onset delay and the weighted aligned shape,
  // recombined by a band-limited fractional delay.
  HrirPair interpolatedPair(const Vec3& rigDirection) const;
  // The interpolated pair's parts, for callers that apply the delay themselves (binaural synthesis
  // folds it into the arrival's own fractional delay): `alignedOut[ear]` gets length() samples with
  // the onset at kAlignedOnset; returns each ear's onset delay in samples.
  std::array<double, kEarCount> interpolatedAligned(const Vec3& rigDirection,
                                                    std::array<std::vector<float>, kEarCount>& alignedOut) const;

 private:
  struct Impl;
  explicit HrirSet(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Band-limited interpolation of a sampled signal (Kaiser-windowed sinc, 32 zero crossings a side,
// flat within 0.1 dB to 0.9 of the lower Nyquist frequency):
//   out[m] = in((m * inputRate / outputRate - delayInputSamples)), m in [0, outCount),
// scaled so that the filter's frequency response is kept (an impulse response resampled this way
// filters a signal at the new rate as the original did at the old one).
void resampleImpulseResponse(const float* in, int inCount, double inputRateHz, double outputRateHz,
                             double delayInputSamples, float* out, int outCount);

// Onset of an impulse response: the first crossing of `fractionOfPeak` x max|h|, linearly
// interpolated between samples (fractional samples). Returns 0 for an all-zero response.
double onsetSamples(const float* h, int count, double fractionOfPeak = 0.1);

}  // namespace bv::hrtf

#pragma once
// Binaural synthesis: a propagation result (arrivals at the head centre) turned into the impulse
// responses at the two ears, each arrival filtered by the HRIR pair of its direction of arrival
// relative to the head.
//
// Every arrival is rendered as in the omnidirectional synthesis (synthesis.h): per band b an
// impulse of sign * sqrt(energy_b) at its exact delay (FractionalDelay), filtered by the band
// filter h_b (BandFilterBank). Binaurally, ear e receives
//   y_e = sum_b h_b * Z_eb,   Z_eb = sum_arrivals sign sqrt(E_b) HRIR_e(direction)(t - delay)
// so the band filters run once per ear and band, never per arrival or per direction.
//  - Direct and specular arrivals (and diffuse ones before `exactDiffuseUntilSeconds`; never the
//    many short bins of diffracted ones, which are clustered) get the
//    interpolated HRIR of their exact direction: the interpolated onset delay of each ear is
//    added to the arrival's own fractional delay, and the delay-aligned interpolated shape is
//    deposited into Z_eb.
//  - The other early (diffuse) arrivals are grouped by the nearest of `diffuseDirections`
//    cluster directions (a farthest-point subset of the measured directions; the search runs over
//    per-cell candidate lists of a cube-map grid and returns exactly the nearest); per group and
//    band an impulse train is convolved by FFT with that measured direction's HRIR pair (all groups
//    share one segment of Z and one FFT size, their products are summed in the frequency domain,
//    one inverse FFT per ear and band). Energy per arrival is kept exactly; the direction is
//    quantised to the cluster (within about sqrt(4 pi / diffuseDirections) radians).
//  - The statistical late part (LateField) per direction bin (the six world cube faces, rotated
//    into the head frame) is the omnidirectional synthesis's noise (BandTrains::addLate:
//    shaped to the fractional-delay sinc's mean power response, like the exact arrivals;
//    independent noise per bin, so energies add), band-filtered and convolved with the
//    interpolated HRIR pair of the bin's direction in the band filters' FFT (the filters'
//    pre-ringing before time 0 included, as for the early part).
// Output sample n is the pressure at time n / sampleRate after emission, as in the omnidirectional
// synthesis, plus the HRIRs' own delay (the SOFA file's time zero; about 38 samples for MIT KEMAR
// at the front).
//
// Determinism: work is split by ear, band, fixed chunks of cluster groups and late bin, each
// writing only its own buffers, and summed in a fixed order: bit-identical for any thread count.
// The renderer caches FFT plans and the band filters' spectra per FFT size (guarded by a mutex):
// render() may run concurrently on one renderer.
#include <cstdint>

#include "bv/core/math.h"
#include "bv/hrtf/hrir_set.h"
#include "bv/sim/audio.h"
#include "bv/sim/propagation.h"
#include "bv/sim/synthesis.h"

namespace bv {
class ConfigNode;
}

namespace bv::sim {

// Config keys (section "binaural", all optional):
//   diffuse_directions         int     cluster directions for diffuse arrivals, 1 .. the HRIR
//                                      set's measurement count (larger values are clamped);
//                                      default 128
//   exact_diffuse_until_s      double  diffuse arrivals earlier than this (seconds after emission)
//                                      get exact interpolated HRIRs too; default 0.0
//   late_part                  bool    render the statistical late part; default true
//   threads                    int     worker threads, 0 = all hardware threads; default 0
struct BinauralConfig {
  int diffuseDirections = 128;
  double exactDiffuseUntilSeconds = 0.0;
  bool latePart = true;
  int threads = 0;

  static BinauralConfig fromConfig(const ConfigNode& node);
};

struct BinauralStats {
  std::size_t exactArrivals = 0;
  std::size_t clusteredArrivals = 0;
  std::size_t clustersUsed = 0;
  int lateBins = 0;
  double seconds = 0.0;  // wall time of render()
};

class BinauralRenderer {
 public:
  // `hrirs` must outlive the renderer and be at synthesis.sampleRate (InputError otherwise).
  BinauralRenderer(const hrtf::HrirSet& hrirs, const SynthesisConfig& synthesis, const BinauralConfig& config);
  ~BinauralRenderer();
  BinauralRenderer(BinauralRenderer&&) noexcept;
  BinauralRenderer& operator=(BinauralRenderer&&) = delete;
  BinauralRenderer(const BinauralRenderer&) = delete;
  BinauralRenderer& operator=(const BinauralRenderer&) = delete;

  // The binaural IR (2 channels: left, right; `frames` samples at the synthesis rate) of
  // `propagation` heard by a head at `pose` (arrival directions are world vectors; the head's
  // frame is the rig frame). Late-part noise keyed by `seed`.
  AudioBuffer render(const Propagation& propagation, const RigPose& pose, std::size_t frames, std::uint64_t seed,
                     BinauralStats* stats = nullptr) const;

  // The cluster direction index (into the HRIR set) a diffuse arrival from `rigDirection` uses.
  int clusterMeasurement(const Vec3& rigDirection) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace bv::sim

#pragma once
// What a two-ear recording of a chirp looks like, in numbers that can be compared between
// simulated and real recordings (the sim-vs-real report). All times are measured from the onset.
//
//   onset            the first sample, in either ear, whose magnitude reaches onset_threshold x the
//                    recording's peak magnitude (the same rule as the network's window, encoding.h)
//   direct / echo    energy (both ears) in [onset, onset + direct_ms) and [onset + direct_ms,
//                    onset + early_ms); direct-to-echo ratio in dB
//   envelope         energy (both ears) in envelope_bin_ms bins over [onset, onset + envelope_ms), dB
//                    re the loudest bin
//   band shares      octave bands 125 Hz .. 16 kHz (edges fc / sqrt 2 .. fc sqrt 2, the top band cut
//                    at Nyquist) of one FFT of the segment (both ears summed): 10 log10(E_band /
//                    E_all), for the early part [onset, onset + early_ms), the tail [onset +
//                    early_ms, noise start) and the noise
//   noise floor      the samples before the chirp, [0, onset - noise_guard_ms), which hold the
//                    recording chain's noise alone: their RMS (both ears) in dB re the direct
//                    sound's RMS (both ears, over the direct window). A rigid rig's direct sound
//                    is the same in every pose, so this is its signal-to-noise ratio; NaN when
//                    fewer than min_noise_ms of samples precede the guard
//   noise shape      the band shares of the last noise_fraction of the recording (the window
//                    before the chirp is too short for the low octaves), where the noise meets the
//                    end of the reverberation
//   interaural       over the early part: ILD = 10 log10(E_left / E_right); the normalised cross-
//                    correlation r(k) = sum l[n] r[n + k] / sqrt(E_l E_r) for |k| <= max_itd_ms; ITD =
//                    the lag of its maximum (positive: the right ear hears later), correlation = that
//                    maximum
// Silence (a zero recording) gives onset 0 and -inf levels: callers skip non-finite values.
#include <array>
#include <vector>

#include "bv/scenes/scene.h"
#include "bv/sim/audio.h"

namespace bv::simreal {

struct RecordingAnalysisConfig {
  double onsetThreshold = 0.05;
  double directMs = 3.0;
  double earlyMs = 20.0;
  double envelopeMs = 60.0;
  double envelopeBinMs = 5.0;
  double noiseFraction = 0.25;
  double noiseGuardMs = 1.0;  // the chirp's rise and the filters' pre-ringing before the onset
  double minNoiseMs = 2.0;
  double maxItdMs = 1.0;
};

using OctaveArray = std::array<double, scenes::kNumBands>;

struct RecordingStats {
  int onsetSample = 0;
  double onsetMs = 0;
  double peakDbfs = 0;                                  // 20 log10 max |x|
  double directDb = 0, echoDb = 0, directToEchoDb = 0;  // energies in dB (full scale), and their ratio
  std::vector<double> envelopeDb;                       // one value per envelope bin
  OctaveArray earlyBandDb{}, tailBandDb{}, noiseBandDb{};
  double noiseFloorDb = 0;  // pre-onset noise RMS re the direct sound's RMS (NaN: too little before the onset)
  double ildDb = 0, itdMs = 0, interauralCorrelation = 0;
};

// Octave-band shares of a mono segment: 10 log10(E_band / E_all) per band of kBandCentresHz.
OctaveArray octaveBandShares(const std::vector<float>& segment, int sampleRate);

RecordingStats analyseRecording(const sim::AudioBuffer& recording, const RecordingAnalysisConfig& config = {});

// The `count` largest local maxima of |x| at least `minSeparation` samples apart, largest first.
std::vector<int> strongestPeaks(const std::vector<float>& x, int count, int minSeparation);

}  // namespace bv::simreal

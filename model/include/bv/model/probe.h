#pragma once
// A linear probe: ridge regression from the log echo envelope to the depth image. It is the
// baseline that says whether the echoes hold depth a linear map can read; a network that does not
// beat it has learned less than a least-squares fit.
//
// Features (per sample): the data pipeline's window of each ear (waveform encoding, no
// augmentation), cut into `envelopeBins` equal bins; each bin gives ln(mean energy + 1e-12), so
// 2 x envelopeBins numbers, standardised with the training subset's mean and spread. With
// `input` GccPhat the same bins are taken over each ear's linear GCC-PHAT against the dataset's
// emitted signal (the networks' GCC-PHAT input, uncompressed): the log energy per lag bin, the
// level PHAT keeps. Comparing the two probes measures what a linear map can still read after the
// phase transform.
// Targets: normalised depth at the model's output size; a pixel without a valid depth takes the
// training mean of that pixel (the mean-image baseline), so the fit learns deviations from it and
// invalid pixels pull towards the mean, never towards 0.
// Fit: W = (X^T X + lambda n I)^-1 X^T (Y - Ybar) on centred features, prediction Ybar + x W,
// for each lambda of `lambdas`; the one with the lowest masked depth L1 on the val split is kept
// (never chosen on test), then evaluated on the test split with the seed's metrics (metrics.h).
// The training samples are trainingSubset(n, fraction, seed), those of a training run with the
// same fraction and seed, so the probe and the run see the same data.
#include <cstdint>
#include <string>
#include <vector>

#include "bv/dataset/encoding.h"
#include "bv/model/metrics.h"

namespace bv::model {

struct ProbeRequest {
  std::string dataDir;
  int outputSize = 128;
  double maxDepthM = 0;  // 0: the dataset's
  double fraction = 1.0;
  std::uint64_t seed = 0;
  int envelopeBins = 64;
  dataset::AudioEncoding input = dataset::AudioEncoding::Waveform;  // Waveform (the envelope) or GccPhat
  std::vector<double> lambdas{1e-4, 1e-3, 1e-2, 1e-1, 1, 10, 100};
  int workers = 2;
  // Also evaluate the fitted probe on this dataset's test split (an out-of-domain column: rooms of
  // a kind never trained on), at the training data's depth scale. Empty: none.
  std::string outOfDomainDir;
};

struct ProbeResult {
  double lambda = 0;
  double valL1 = 0;  // normalised, of the chosen lambda
  std::vector<double> valL1ByLambda;
  DepthMetrics testNorm, testMetres;
  std::size_t trainSamples = 0, testImages = 0;
  double maxDepthM = 0;
  DepthMetrics oodNorm, oodMetres;  // outOfDomainDir's test split (when given)
  std::size_t oodImages = 0;
};

ProbeResult ridgeProbe(const ProbeRequest& request);

}  // namespace bv::model

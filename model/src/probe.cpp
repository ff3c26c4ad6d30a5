// The linear probe (probe.h): ridge regression on the log echo envelope (or the GCC-PHAT lag
// energy). libtorch-free (Eigen).
#include "bv/model/probe.h"

#include <Eigen/Dense>

#include <cmath>
#include <limits>

#include "bv/core/error.h"
#include "bv/core/log.h"
#include "bv/dataset/pipeline.h"
#include "bv/dataset/reader.h"
#include "bv/model/loader.h"

namespace bv::model {

namespace {

struct Rows {
  Eigen::MatrixXd features;        // samples x 2 bins
  std::vector<float> depth, mask;  // samples x pixels
  std::size_t count = 0;
};

// The features and targets of `samples` of one split, read by the batch loader's workers.
Rows readRows(const dataset::DatasetReader& reader, const std::vector<std::size_t>& samples, int bins, int workers,
              dataset::AudioEncoding input, const std::vector<float>& chirp) {
  dataset::PipelineConfig pc;
  pc.encoding = input;
  pc.encodingOptions.gccLinear = true;
  const dataset::SamplePipeline pipeline(reader, pc, chirp);
  LoaderConfig lc;
  lc.batchSize = 32;
  lc.workers = std::max(1, workers);
  lc.shuffle = false;
  lc.dropLast = false;
  BatchLoader loader(pipeline, samples, lc);
  loader.startEpoch(0);
  Rows rows;
  rows.features.resize(static_cast<Eigen::Index>(samples.size()), 2 * bins);
  while (auto batch = loader.next()) {
    const int n = batch->audioShape.at(1);
    const int width = n / bins;
    if (width < 1) throw InputError("the window is shorter than the probe's envelope bins", {reader.root()});
    const std::size_t per = 2 * static_cast<std::size_t>(n);
    for (int i = 0; i < batch->size; ++i) {
      const float* a = batch->audio.data() + i * per;
      for (int ear = 0; ear < 2; ++ear)
        for (int b = 0; b < bins; ++b) {
          double e = 0;
          for (int k = 0; k < width; ++k) {
            const double v = a[ear * n + b * width + k];
            e += v * v;
          }
          rows.features(static_cast<Eigen::Index>(rows.count), ear * bins + b) = std::log(e / width + 1e-12);
        }
      ++rows.count;
    }
    rows.depth.insert(rows.depth.end(), batch->depth.begin(), batch->depth.end());
    rows.mask.insert(rows.mask.end(), batch->mask.begin(), batch->mask.end());
  }
  return rows;
}

std::vector<std::size_t> everything(std::size_t n) {
  std::vector<std::size_t> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = i;
  return v;
}

// The ridge regression of the training rows: their features standardised, the targets less their
// per-pixel training mean over valid pixels (ybar; pixels never valid get the global mean).
struct RidgeSystem {
  Eigen::RowVectorXd mu, sd, ybar;
  Eigen::MatrixXd xtx, xty;
  Eigen::Index n = 0;

  RidgeSystem(Rows& tr, std::size_t pixels) : n(static_cast<Eigen::Index>(tr.count)) {
    const Eigen::Index d = tr.features.cols();
    mu = tr.features.colwise().mean();
    sd = ((tr.features.rowwise() - mu).array().square().colwise().sum() / static_cast<double>(n)).sqrt();
    for (Eigen::Index j = 0; j < d; ++j) sd(j) = sd(j) > 1e-9 ? sd(j) : 1.0;
    standardise(tr.features);
    ybar = Eigen::RowVectorXd::Zero(static_cast<Eigen::Index>(pixels));
    Eigen::RowVectorXd count = Eigen::RowVectorXd::Zero(static_cast<Eigen::Index>(pixels));
    for (Eigen::Index i = 0; i < n; ++i)
      for (std::size_t p = 0; p < pixels; ++p)
        if (tr.mask[i * pixels + p] > 0) ybar(p) += tr.depth[i * pixels + p], count(p) += 1;
    const double globalSum = ybar.sum(), globalCount = count.sum();
    const double global = globalCount > 0 ? globalSum / globalCount : 0.5;
    for (std::size_t p = 0; p < pixels; ++p) ybar(p) = count(p) > 0 ? ybar(p) / count(p) : global;
    Eigen::MatrixXd y(n, static_cast<Eigen::Index>(pixels));
    for (Eigen::Index i = 0; i < n; ++i)
      for (std::size_t p = 0; p < pixels; ++p)
        y(i, p) = (tr.mask[i * pixels + p] > 0 ? tr.depth[i * pixels + p] : ybar(p)) - ybar(p);
    xtx = tr.features.transpose() * tr.features;
    xty = tr.features.transpose() * y;
  }
  void standardise(Eigen::MatrixXd& x) const { x = ((x.rowwise() - mu).array().rowwise() / sd.array()).matrix(); }
  Eigen::MatrixXd solve(double lambda) const {
    Eigen::MatrixXd a = xtx;
    a.diagonal().array() += lambda * static_cast<double>(n);
    return Eigen::MatrixXd(a.ldlt().solve(xty));
  }
  // The metrics of weights w on rows whose features are standardised.
  MetricsAccumulator score(const Rows& rows, const Eigen::MatrixXd& w, double maxDepthM) const {
    const std::size_t pixels = static_cast<std::size_t>(ybar.size());
    MetricsAccumulator acc(maxDepthM);
    const Eigen::MatrixXd pred = (rows.features * w).rowwise() + ybar;
    std::vector<float> image(pixels);
    for (std::size_t i = 0; i < rows.count; ++i) {
      for (std::size_t p = 0; p < pixels; ++p) image[p] = static_cast<float>(pred(static_cast<Eigen::Index>(i), p));
      acc.add(image.data(), rows.depth.data() + i * pixels, rows.mask.data() + i * pixels, pixels);
    }
    return acc;
  }
};

void checkRequest(const ProbeRequest& request) {
  if (request.envelopeBins < 1) throw InputError("the probe needs at least one envelope bin", {request.dataDir});
  if (request.lambdas.empty()) throw InputError("the probe needs at least one ridge strength", {request.dataDir});
  if (request.input != dataset::AudioEncoding::Waveform && request.input != dataset::AudioEncoding::GccPhat)
    throw InputError("the probe reads the echo envelope (waveform) or the GCC-PHAT lag energy only", {request.dataDir});
}

}  // namespace

ProbeResult ridgeProbe(const ProbeRequest& request) {
  checkRequest(request);
  dataset::ReaderConfig rc;
  rc.maxDepthM = request.maxDepthM;
  rc.depthResize.width = request.outputSize;
  rc.depthResize.height = request.outputSize;
  auto train = dataset::openDataset(request.dataDir, dataset::Split::Train, rc);
  auto val = dataset::openDataset(request.dataDir, dataset::Split::Val, rc);
  auto test = dataset::openDataset(request.dataDir, dataset::Split::Test, rc);
  if (train->size() < 2)
    throw InputError("the probe needs at least two training samples", {request.dataDir, "train.csv"});
  if (test->size() == 0) throw InputError("the test split is empty", {request.dataDir, "test.csv"});
  const std::vector<std::size_t> subset = trainingSubset(train->size(), request.fraction, request.seed);
  const std::vector<float> chirp = request.input == dataset::AudioEncoding::GccPhat
                                       ? dataset::datasetChirp(request.dataDir, train->sampleRate())
                                       : std::vector<float>{};
  // Every sample of a split (of the subset for training) as probe rows, standardised once the
  // system is fitted.
  auto rowsOf = [&](const dataset::DatasetReader& reader, const std::vector<std::size_t>& samples) {
    return readRows(reader, samples, request.envelopeBins, request.workers, request.input, chirp);
  };
  Rows tr = rowsOf(*train, subset);
  const std::size_t pixels = static_cast<std::size_t>(request.outputSize) * request.outputSize;
  const RidgeSystem system(tr, pixels);
  const double maxDepthM = train->maxDepthM();

  ProbeResult r;
  r.trainSamples = tr.count;
  r.maxDepthM = maxDepthM;
  r.lambda = request.lambdas.front();
  r.valL1 = std::numeric_limits<double>::quiet_NaN();
  if (val->size() > 0) {
    Rows va = rowsOf(*val, everything(val->size()));
    system.standardise(va.features);
    double best = std::numeric_limits<double>::infinity();
    for (double lambda : request.lambdas) {
      const double l1 = system.score(va, system.solve(lambda), maxDepthM).normalised().l1;
      r.valL1ByLambda.push_back(l1);
      if (l1 < best) best = l1, r.lambda = lambda, r.valL1 = l1;
    }
  } else {
    log::warn("{}: no val split; the probe keeps its first ridge strength {}", request.dataDir, r.lambda);
  }
  // The fitted probe on every sample of a split (its features standardised as the training ones).
  const Eigen::MatrixXd w = system.solve(r.lambda);
  auto scoreSplit = [&](const dataset::DatasetReader& reader) {
    Rows rows = rowsOf(reader, everything(reader.size()));
    system.standardise(rows.features);
    return system.score(rows, w, maxDepthM);
  };
  const MetricsAccumulator acc = scoreSplit(*test);
  r.testNorm = acc.normalised();
  r.testMetres = acc.metres();
  r.testImages = acc.images();
  if (!request.outOfDomainDir.empty()) {
    dataset::ReaderConfig oc = rc;
    oc.maxDepthM = maxDepthM;
    auto ood = dataset::openDataset(request.outOfDomainDir, dataset::Split::Test, oc);
    if (ood->size() == 0) throw InputError("the test split is empty", {request.outOfDomainDir, "test.csv"});
    const MetricsAccumulator o = scoreSplit(*ood);
    r.oodNorm = o.normalised();
    r.oodMetres = o.metres();
    r.oodImages = o.images();
  }
  log::info(
      "{}: ridge probe on {} training samples ({} features), lambda {} (val L1 {:.4f}); test L1 {:.4f} ({:.3f} m)",
      request.dataDir, r.trainSamples, 2 * request.envelopeBins, r.lambda, r.valL1, r.testNorm.l1, r.testMetres.l1);
  return r;
}

}  // namespace bv::model

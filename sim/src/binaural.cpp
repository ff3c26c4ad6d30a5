#include "bv/sim/binaural.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <map>
#include <memory>
#include <mutex>

#include "bv/core/check.h"
#include "bv/core/config.h"
#include "bv/core/error.h"
#include "bv/sim/fft.h"
#include "bv/sim/signal.h"

namespace bv::sim {

BinauralConfig BinauralConfig::fromConfig(const ConfigNode& node) {
  BinauralConfig c;
  c.diffuseDirections = node.get("diffuse_directions", c.diffuseDirections);
  if (c.diffuseDirections < 1) node.fail("diffuse_directions", "needs at least one direction", ">= 1");
  c.exactDiffuseUntilSeconds = node.get("exact_diffuse_until_s", c.exactDiffuseUntilSeconds);
  if (!(c.exactDiffuseUntilSeconds >= 0.0 && c.exactDiffuseUntilSeconds <= 30.0))
    node.fail("exact_diffuse_until_s", "is " + std::to_string(c.exactDiffuseUntilSeconds) + ", out of range",
              "0 ... 30 s (duration_s at most)");
  c.latePart = node.get("late_part", c.latePart);
  c.threads = node.get("threads", c.threads);
  // A huge arena crashes TBB (1e6 slots): the same bound as every --threads flag.
  if (c.threads < 0 || c.threads > 4096) node.fail("threads", "out of range", "0 (all) ... 4096");
  return c;
}

namespace {

constexpr int kBands = scenes::kNumBands;
constexpr int kEars = hrtf::kEarCount;
constexpr int kMaxTaps = 2 * 256 + 1;  // FractionalDelay::taps() for its largest half width

template <typename F>
void inArena(int threads, F&& f) {
  if (threads > 0) {
    tbb::task_arena arena(threads);
    arena.execute(f);
  } else {
    f();
  }
}

// Spectrum of `x` zero-padded to fft.size(), scaled by `scale`.
std::vector<std::complex<float>> spectrumOf(const RealFft& fft, const float* x, std::size_t n, float scale = 1.0f) {
  std::vector<float> padded(static_cast<std::size_t>(fft.size()), 0.0f);
  for (std::size_t i = 0; i < n && i < padded.size(); ++i) padded[i] = x[i] * scale;
  return fft.forward(padded);
}

// acc[k] += x[k] * y[k] for n complex values, written out on the real and imaginary parts (the same
// arithmetic as std::complex's operator* for finite values, without its NaN fallback, so that it
// vectorises). std::complex<float> is layout-compatible with float[2].
void multiplyAdd(const std::complex<float>* x, const std::complex<float>* y, std::complex<float>* acc, std::size_t n) {
  const float* a = reinterpret_cast<const float*>(x);
  const float* b = reinterpret_cast<const float*>(y);
  float* c = reinterpret_cast<float*>(acc);
  for (std::size_t k = 0; k < n; ++k) {
    const float re = a[2 * k] * b[2 * k] - a[2 * k + 1] * b[2 * k + 1];
    const float im = a[2 * k] * b[2 * k + 1] + a[2 * k + 1] * b[2 * k];
    c[2 * k] += re;
    c[2 * k + 1] += im;
  }
}

}  // namespace

struct BinauralRenderer::Impl {
  const hrtf::HrirSet* hrirs;
  SynthesisConfig synthesis;
  BinauralConfig config;
  const BandFilterBank& bank;
  const FractionalDelay& delay;
  std::vector<int> clusters;  // measurement index of each cluster direction
  // Cluster directions (rig frame), structure of arrays for the nearest-cluster search.
  std::vector<double> clusterX, clusterY, clusterZ;

  // Caches shared by render() calls (which may run concurrently): FFT plans by size and the band
  // filters' spectra by FFT size (scaled by 1 / size).
  using BandSpectra = std::vector<std::vector<std::complex<float>>>;
  mutable std::mutex cacheMutex;
  mutable std::map<int, std::unique_ptr<RealFft>> ffts;
  mutable std::map<int, std::shared_ptr<const BandSpectra>> bandSpectra;

  struct Render;  // one render() call (below)

  Impl(const hrtf::HrirSet& h, const SynthesisConfig& s, const BinauralConfig& c)
      : hrirs(&h),
        synthesis(s),
        config(c),
        bank(BandFilterBank::shared(s.sampleRate, s.filterLength)),
        delay(FractionalDelay::shared(s.sincHalfWidth)) {}

  void addCluster(int measurement) {
    clusters.push_back(measurement);
    const Vec3& d = hrirs->direction(measurement);
    clusterX.push_back(d.x());
    clusterY.push_back(d.y());
    clusterZ.push_back(d.z());
  }

  // Nearest cluster by the largest dot product, ties to the lower index, over the clusters `ks`
  // (increasing).
  int nearestAmong(const Vec3& d, const int* ks, std::size_t n) const {
    int best = ks[0];
    double bestDot = -2.0;
    for (std::size_t q = 0; q < n; ++q) {
      const int k = ks[q];
      const double dot = clusterX[k] * d.x() + clusterY[k] * d.y() + clusterZ[k] * d.z();  // Vec3::dot's order
      if (dot > bestDot) bestDot = dot, best = k;
    }
    return best;
  }

  int clusterOfBruteForce(const Vec3& rigDirection) const {
    const std::size_t K = clusters.size();
    constexpr std::size_t kChunk = 64;
    std::array<double, kChunk> dots;
    int best = 0;
    double bestDot = -2.0;
    for (std::size_t k0 = 0; k0 < K; k0 += kChunk) {
      const std::size_t n = std::min(kChunk, K - k0);
      const double x = rigDirection.x(), y = rigDirection.y(), z = rigDirection.z();
      for (std::size_t k = 0; k < n; ++k)  // vectorises; the same sum order as Vec3::dot
        dots[k] = clusterX[k0 + k] * x + clusterY[k0 + k] * y + clusterZ[k0 + k] * z;
      for (std::size_t k = 0; k < n; ++k)
        if (dots[k] > bestDot) bestDot = dots[k], best = static_cast<int>(k0 + k);
    }
    return best;
  }

  // Candidate lists on a cube map of the directions (kGrid x kGrid cells per face): cell c may
  // contain a point nearest to cluster k only if angle(centre, k) <= min_j angle(centre, j) + 2 r
  // (r: the cell's angular radius), since moving within the cell changes every angle by at most r.
  // The lists keep every such cluster (with a margin far above rounding) in increasing order, so
  // the search over a cell's list returns exactly what the search over all clusters returns.
  static constexpr int kGrid = 16;
  std::vector<int> cellStart, cellClusters;  // CSR: cell c's candidates in [cellStart[c], cellStart[c + 1])
  bool useGrid = false;

  static int cellOf(const Vec3& d, double* uOut = nullptr, double* vOut = nullptr) {
    const double ax = std::abs(d.x()), ay = std::abs(d.y()), az = std::abs(d.z());
    int axis = 0;
    double m = ax, u = d.y(), v = d.z();
    if (ay > m) axis = 1, m = ay, u = d.z(), v = d.x();
    if (az > m) axis = 2, m = az, u = d.x(), v = d.y();
    const int face = 2 * axis + (d[axis] < 0 ? 1 : 0);
    u /= m;
    v /= m;
    if (uOut) *uOut = u, *vOut = v;
    auto index = [](double w) {
      return std::clamp(static_cast<int>(std::floor((w + 1.0) * 0.5 * kGrid)), 0, kGrid - 1);
    };
    return (face * kGrid + index(u)) * kGrid + index(v);
  }

  // The direction at face coordinates (u, v) (the inverse of cellOf's projection).
  static Vec3 cellPoint(int face, double u, double v) {
    const double sign = face % 2 ? -1.0 : 1.0;
    switch (face / 2) {
      case 0:
        return Vec3(sign, u, v).normalized();
      case 1:
        return Vec3(v, sign, u).normalized();
      default:
        return Vec3(u, v, sign).normalized();
    }
  }

  void buildGrid() {
    const int K = static_cast<int>(clusters.size());
    for (int k = 0; k < K; ++k) {
      const double n = std::sqrt(clusterX[k] * clusterX[k] + clusterY[k] * clusterY[k] + clusterZ[k] * clusterZ[k]);
      if (!(std::abs(n - 1.0) < 1e-9)) return;  // the bound needs unit directions: search them all
    }
    if (K < 16) return;
    cellStart.assign(1, 0);
    std::vector<double> angle(K);
    for (int face = 0; face < 6; ++face)
      for (int iu = 0; iu < kGrid; ++iu)
        for (int iv = 0; iv < kGrid; ++iv) {
          auto coord = [](int i, double t) { return -1.0 + 2.0 * (i + t) / kGrid; };
          const Vec3 centre = cellPoint(face, coord(iu, 0.5), coord(iv, 0.5));
          // Angular radius: the largest angle to points on the cell's outline (corners and edge
          // midpoints), 25 % added for the curvature in between.
          double r = 0.0;
          for (double tu : {0.0, 0.5, 1.0})
            for (double tv : {0.0, 0.5, 1.0})
              r = std::max(r,
                           std::acos(std::clamp(centre.dot(cellPoint(face, coord(iu, tu), coord(iv, tv))), -1.0, 1.0)));
          r *= 1.25;
          double nearest = 1e300;
          for (int k = 0; k < K; ++k) {
            const double c = clusterX[k] * centre.x() + clusterY[k] * centre.y() + clusterZ[k] * centre.z();
            angle[k] = std::acos(std::clamp(c, -1.0, 1.0));
            nearest = std::min(nearest, angle[k]);
          }
          for (int k = 0; k < K; ++k)
            if (angle[k] <= nearest + 2.0 * r + 1e-6) cellClusters.push_back(k);
          cellStart.push_back(static_cast<int>(cellClusters.size()));
        }
    useGrid = true;
  }

  int clusterOf(const Vec3& rigDirection) const {
    if (!useGrid || !rigDirection.allFinite() || rigDirection.cwiseAbs().maxCoeff() == 0.0)
      return clusterOfBruteForce(rigDirection);
    const int c = cellOf(rigDirection);
    return nearestAmong(rigDirection, cellClusters.data() + cellStart[c],
                        static_cast<std::size_t>(cellStart[c + 1] - cellStart[c]));
  }

  const RealFft& fft(int size) const {
    std::lock_guard<std::mutex> lock(cacheMutex);
    auto& p = ffts[size];
    if (!p) p = std::make_unique<RealFft>(size);
    return *p;
  }

  std::shared_ptr<const BandSpectra> bandSpectraFor(int size) const {
    const RealFft& f = fft(size);
    {
      std::lock_guard<std::mutex> lock(cacheMutex);
      auto it = bandSpectra.find(size);
      if (it != bandSpectra.end()) return it->second;
    }
    auto spectra = std::make_shared<BandSpectra>(kBands);
    for (int b = 0; b < kBands; ++b)
      (*spectra)[b] = spectrumOf(f, bank.band(b).data(), bank.band(b).size(), 1.0f / static_cast<float>(size));
    std::lock_guard<std::mutex> lock(cacheMutex);
    return bandSpectra.emplace(size, std::move(spectra)).first->second;  // the first one stays
  }
};

BinauralRenderer::BinauralRenderer(const hrtf::HrirSet& hrirs, const SynthesisConfig& synthesis,
                                   const BinauralConfig& config) {
  validate(synthesis);
  if (hrirs.sampleRateHz() != synthesis.sampleRate)
    throw InputError("HRIRs at " + std::to_string(hrirs.sampleRateHz()) + " Hz, synthesis at " +
                         std::to_string(synthesis.sampleRate) + " Hz",
                     {hrirs.source(), "sample_rate_hz", "the synthesis sample rate"});
  if (config.diffuseDirections < 1)
    throw InputError("needs at least one direction", {"", "binaural.diffuse_directions", ">= 1"});
  impl_ = std::make_unique<Impl>(hrirs, synthesis, config);
  // Farthest-point subset of the measured directions, from the one nearest the front; ties go to
  // the lower index, so the clusters depend only on the HRIR set and the count.
  const int M = hrirs.measurementCount();
  const int K = std::min(config.diffuseDirections, M);
  std::vector<double> far(M, 1e300);
  int next = hrirs.nearest(Vec3::UnitX());
  for (int k = 0; k < K; ++k) {
    impl_->addCluster(next);
    int best = -1;
    double bestValue = -1.0;
    for (int m = 0; m < M; ++m) {
      far[m] = std::min(far[m], 1.0 - hrirs.direction(m).dot(hrirs.direction(next)));
      if (far[m] > bestValue) bestValue = far[m], best = m;
    }
    next = best;
  }
  impl_->buildGrid();
}

BinauralRenderer::~BinauralRenderer() = default;
BinauralRenderer::BinauralRenderer(BinauralRenderer&&) noexcept = default;

int BinauralRenderer::clusterMeasurement(const Vec3& rigDirection) const {
  return impl_->clusters[impl_->clusterOf(rigDirection.normalized())];
}

// One render() call. The arrivals go into Z buffers, per ear and band: the exact ones with their
// own interpolated HRIRs, the clustered ones as impulse trains convolved with their cluster's HRIR
// pair in the frequency domain. Then one FFT pass per ear applies the band filters and adds the
// late part, its noise through each direction bin's HRIR pair.
struct BinauralRenderer::Impl::Render {
  Render(const Impl& impl, const Propagation& propagation, const RigPose& rigPose, std::size_t frameCount)
      : im(impl),
        hrirs(*impl.hrirs),
        arrivals(propagation.arrivals),
        late(propagation.late),
        pose(rigPose),
        frames(frameCount),
        fs(impl.synthesis.sampleRate),
        W(impl.delay.halfWidth()),
        L(hrirs.length()),
        latency(impl.bank.latency()),
        // Z buffers: index i holds time i - lead (samples after emission).
        lead(static_cast<std::size_t>(latency + W + hrtf::HrirSet::kAlignedOnset + 2)),
        zLength(lead + frames + static_cast<std::size_t>(latency + W + 1)),
        z(kEars * kBands, std::vector<float>(zLength, 0.0f)) {}

  // Directions in the head frame and clusters (parallel, each arrival writes its own slot), then
  // the partition in arrival order.
  void partition() {
    const std::size_t N = arrivals.size();
    rigDirections.resize(N);
    std::vector<int> clusterIndex(N, -1);
    const Eigen::Matrix3d rigFromWorld = worldFromRig(pose).linear().transpose();  // as worldDirectionToRig
    inArena(im.config.threads, [&] {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, N, 1024), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
          const Arrival& a = arrivals[i];
          rigDirections[i] = (rigFromWorld * a.directionWorld).normalized();
          // Diffracted arrivals come a hundred or more per edge, each a short time bin: clustered.
          if ((a.kind == ArrivalKind::Diffuse && !(a.delaySeconds < im.config.exactDiffuseUntilSeconds)) ||
              a.kind == ArrivalKind::Diffracted)
            clusterIndex[i] = im.clusterOf(rigDirections[i]);
        }
      });
    });
    groups.assign(im.clusters.size(), {});
    for (std::size_t i = 0; i < N; ++i) {
      if (clusterIndex[i] < 0) {
        exact.push_back(i);
      } else {
        groups[clusterIndex[i]].push_back(i);
      }
    }
    for (int g = 0; g < static_cast<int>(groups.size()); ++g)
      if (!groups[g].empty()) usedGroups.push_back(g);
  }

  // Clustered arrivals share one segment [segLo, segLo + segLength) of Z (covering the taps of all
  // of them) and one FFT size, so that per band the groups' HRIR products add up in the frequency
  // domain and one inverse FFT per ear and band returns them to Z.
  void placeSegment() {
    double lo = 1e300, hi = -1e300;
    for (int g : usedGroups)
      for (std::size_t i : groups[g]) {
        const double p = arrivals[i].delaySeconds * fs + double(lead);
        lo = std::min(lo, p);
        hi = std::max(hi, p);
      }
    if (!usedGroups.empty()) {
      segLo = static_cast<std::size_t>(std::max(0.0, std::floor(lo) - W));
      const std::size_t end = std::min(zLength, static_cast<std::size_t>(std::max(0.0, std::floor(hi) + W + 1)));
      segLength = end > segLo ? end - segLo : 0;
    }
    segFft = segLength > 0 ? &im.fft(fastFftSize(static_cast<int>(segLength) + L - 1)) : nullptr;
    // The late part is convolved with its HRIRs in the band filters' FFT, so that size holds both.
    renderSize = fastFftSize(static_cast<int>(zLength) + im.bank.length() - 1 + L - 1);
    renderFft = &im.fft(renderSize);
    bandSpectra = im.bandSpectraFor(renderSize);
    // The used groups in kChunks contiguous chunks (fixed, whatever the thread count); chunk c sums
    // its groups' spectra, per ear and band, in group order into chunkSums[c][ear * kBands + band];
    // the chunks are then added in chunk order.
    U = segFft ? usedGroups.size() : 0;
    chunks = std::min(kChunks, U);
    segBins = segFft ? static_cast<std::size_t>(segFft->bins()) : 0;
    chunkSums.resize(chunks);
    chunkHasBand.resize(chunks);
  }

  // Exact arrivals, one task per ear; clustered arrivals, one task per chunk of groups; then the
  // chunks' sums back to Z.
  void addArrivals() {
    inArena(im.config.threads, [&] {
      tbb::parallel_for(std::size_t{0}, kEars + chunks, [&](std::size_t task) {
        if (task < static_cast<std::size_t>(kEars))
          addExact(static_cast<int>(task));
        else
          addChunk(task - kEars);
      });
      tbb::parallel_for(0, segFft ? kEars * kBands : 0, [&](int eb) { chunksToZ(eb); });
    });
  }

  // Ear e's exact arrivals: the ear's interpolated onset joins the arrival's delay.
  void addExact(int e) {
    std::array<std::vector<float>, kEars> aligned;
    std::vector<float> kernel(static_cast<std::size_t>(2 * W + 2));
    std::vector<float> shifted(static_cast<std::size_t>(L + 2 * W + 1));
    for (std::size_t i : exact) {
      const Arrival& a = arrivals[i];
      const auto onset = hrirs.interpolatedAligned(rigDirections[i], aligned);
      const double p = a.delaySeconds * fs + onset[e] - hrtf::HrirSet::kAlignedOnset + double(lead);
      const double base = std::floor(p);
      std::fill(kernel.begin(), kernel.end(), 0.0f);
      im.delay.add(kernel.data(), kernel.size(), W + (p - base), 1.0f);
      std::fill(shifted.begin(), shifted.end(), 0.0f);
      const std::vector<float>& h = aligned[e];
      for (std::size_t j = 0; j < kernel.size(); ++j) {
        const float kj = kernel[j];
        if (kj == 0.0f) continue;
        for (int n = 0; n < L && j + n < shifted.size(); ++n) shifted[j + n] += kj * h[n];
      }
      const long origin = static_cast<long>(base) - W;
      for (int b = 0; b < kBands; ++b) {
        if (!(a.energy[b] > 0.0)) continue;
        const float amp = a.sign * static_cast<float>(std::sqrt(a.energy[b]));
        std::vector<float>& zb = z[e * kBands + b];
        for (std::size_t m = 0; m < shifted.size(); ++m) {
          const long idx = origin + static_cast<long>(m);
          if (idx >= 0 && idx < static_cast<long>(zLength)) zb[idx] += amp * shifted[m];
        }
      }
    }
  }

  // Chunk c of the clustered groups: per group the impulse trains of the 8 bands (the
  // fractional-delay taps computed once per arrival and shared by the bands), their spectra times
  // the group's HRIR pair, summed per ear and band.
  void addChunk(std::size_t c) {
    const std::size_t size = static_cast<std::size_t>(segFft->size());
    const long T = im.delay.taps();
    std::vector<double> k(static_cast<std::size_t>(T));
    std::array<std::vector<float>, kBands> train;
    for (auto& t : train) t.assign(size, 0.0f);
    std::array<bool, kBands> any{};
    std::vector<std::complex<float>> spectrum(segBins);
    std::array<std::vector<std::complex<float>>, kEars> hrir;
    auto& sums = chunkSums[c];
    sums.assign(kEars * kBands, std::vector<std::complex<float>>(segBins, 0.0f));
    chunkHasBand[c].fill(false);
    for (std::size_t u = c * U / chunks; u < (c + 1) * U / chunks; ++u) {
      any.fill(false);
      for (std::size_t i : groups[usedGroups[u]]) {
        const Arrival& a = arrivals[i];
        const double p = a.delaySeconds * fs + double(lead) - double(segLo);
        const double base = std::floor(p);
        im.delay.kernel(p - base, k.data());
        // Taps at [first, first + T), inside [0, segLength) but at a clipped end of Z.
        const long first = static_cast<long>(base) - W;
        const long j0 = std::max(0L, -first), j1 = std::min(T, static_cast<long>(segLength) - first);
        std::array<float, kMaxTaps> t;
        for (long j = j0; j < j1; ++j) t[j] = static_cast<float>(k[j]);
        for (int b = 0; b < kBands; ++b) {
          if (!(a.energy[b] > 0.0)) continue;
          const float amp = a.sign * static_cast<float>(std::sqrt(a.energy[b]));
          float* out = train[b].data() + (first + j0);
          for (long j = j0; j < j1; ++j) out[j - j0] += amp * t[j];
          any[b] = true;
        }
      }
      bool anyBand = false;
      for (int b = 0; b < kBands; ++b) anyBand = anyBand || any[b];
      if (!anyBand) continue;
      // HRIR spectra of the group's cluster, scaled by the inverse FFT's 1 / n.
      for (int e = 0; e < kEars; ++e)
        hrir[e] = spectrumOf(*segFft, hrirs.hrir(im.clusters[usedGroups[u]], static_cast<hrtf::Ear>(e)), L,
                             1.0f / static_cast<float>(size));
      for (int b = 0; b < kBands; ++b) {
        if (!any[b]) continue;
        segFft->forward(train[b].data(), spectrum.data());
        std::fill(train[b].begin(), train[b].begin() + static_cast<long>(segLength), 0.0f);
        for (int e = 0; e < kEars; ++e)
          multiplyAdd(spectrum.data(), hrir[e].data(), sums[e * kBands + b].data(), segBins);
        chunkHasBand[c][b] = true;
      }
    }
  }

  // The chunks' sums of ear and band eb, in chunk order, back to Z: one inverse FFT.
  void chunksToZ(int eb) {
    const int b = eb % kBands;
    std::vector<std::complex<float>> sum;
    for (std::size_t c = 0; c < chunks; ++c) {
      if (!chunkHasBand[c][b]) continue;
      if (sum.empty()) {
        sum = chunkSums[c][eb];
      } else {
        const std::vector<std::complex<float>>& s = chunkSums[c][eb];
        for (std::size_t q = 0; q < segBins; ++q) sum[q] += s[q];
      }
    }
    if (sum.empty()) return;
    std::vector<float> buffer(static_cast<std::size_t>(segFft->size()));
    segFft->inverse(sum.data(), buffer.data());
    const std::size_t outLength = std::min(segLength + L - 1, zLength - segLo);
    std::vector<float>& zb = z[eb];
    for (std::size_t m = 0; m < outLength; ++m) zb[segLo + m] += buffer[m];
  }

  // The late field's direction bins that carry energy (none when the late part is off).
  void findLateBins() {
    if (!(im.config.latePart && im.synthesis.latePart && late.binCount > 0)) return;
    for (int d = 0; d < LateField::kDirectionBins; ++d) {
      double energy = 0.0;
      for (int bin = 0; bin < late.binCount; ++bin)
        for (int b = 0; b < kBands; ++b) energy += late.at(bin, d, b);
      if (energy > 0.0) lateBins.push_back(d);
    }
  }

  // Spectra, all at renderSize: task e < kEars: sum_b H_b Z_eb of ear e; task kEars + j: late bin
  // lateBins[j], sum_b H_b N_b times its HRIR pair (ears in slots [0, kEars)). Each task writes
  // its own spectra; they are added in task order, per ear, and returned to time.
  AudioBuffer mix(std::uint64_t seed) {
    findLateBins();
    const std::size_t bins = static_cast<std::size_t>(renderFft->bins());
    const std::size_t tasks = kEars + lateBins.size();
    std::vector<std::array<std::vector<std::complex<float>>, kEars>> spectra(tasks);
    AudioBuffer out;
    out.sampleRate = im.synthesis.sampleRate;
    out.channels.assign(kEars, std::vector<float>(frames, 0.0f));
    const std::size_t offset = lead + static_cast<std::size_t>(latency);
    inArena(im.config.threads, [&] {
      tbb::parallel_for(std::size_t{0}, tasks, [&](std::size_t task) { spectraOf(task, seed, spectra[task]); });
      tbb::parallel_for(0, kEars, [&](int e) {
        std::vector<std::complex<float>> sum = std::move(spectra[e][0]);
        if (sum.empty()) sum.assign(bins, 0.0f);
        for (std::size_t task = kEars; task < tasks; ++task) {  // fixed order
          const std::vector<std::complex<float>>& s = spectra[task][e];
          for (std::size_t k = 0; k < bins; ++k) sum[k] += s[k];
        }
        std::vector<float> buffer(static_cast<std::size_t>(renderSize));
        renderFft->inverse(sum.data(), buffer.data());
        for (std::size_t n = 0; n < frames; ++n) out.channels[e][n] = buffer[n + offset];
      });
    });
    return out;
  }

  // One task of mix(): an ear's Z through the band filters, or a late bin's noise through them and
  // its HRIR pair.
  void spectraOf(std::size_t task, std::uint64_t seed,
                 std::array<std::vector<std::complex<float>>, kEars>& result) const {
    const std::size_t bins = static_cast<std::size_t>(renderFft->bins());
    std::vector<float> buffer(static_cast<std::size_t>(renderSize), 0.0f);
    std::vector<std::complex<float>> x(bins), sum(bins, 0.0f);
    // sum += H_b * spectrum(train), the train placed at `at` in the zeroed buffer.
    auto addBand = [&](int b, const std::vector<float>& train, std::size_t at) {
      std::fill(buffer.begin(), buffer.end(), 0.0f);
      std::copy(train.begin(), train.end(), buffer.begin() + static_cast<long>(at));
      renderFft->forward(buffer.data(), x.data());
      multiplyAdd(x.data(), (*bandSpectra)[b].data(), sum.data(), bins);
    };
    if (task < static_cast<std::size_t>(kEars)) {
      for (int b = 0; b < kBands; ++b) {
        const std::vector<float>& zb = z[task * kBands + b];
        if (std::all_of(zb.begin(), zb.end(), [](float v) { return v == 0.0f; })) continue;
        addBand(b, zb, 0);
      }
      result[0] = std::move(sum);
      return;
    }
    // The late part: the omnidirectional noise trains (BandTrains::addLate), index i at time
    // i - trains.lead(), moved to Z's time origin.
    const int d = lateBins[task - kEars];
    BandTrains trains(im.bank, im.delay, frames);
    trains.addLate(late, d, seed);
    BV_CHECK(trains.lead() <= lead &&
             trains.train(0).size() - trains.lead() + lead <= static_cast<std::size_t>(renderSize));
    for (int b = 0; b < kBands; ++b) {
      const std::vector<float>& t = trains.train(b);
      if (std::all_of(t.begin(), t.end(), [](float v) { return v == 0.0f; })) continue;
      addBand(b, t, lead - trains.lead());
    }
    const hrtf::HrirPair pair = hrirs.interpolatedPair(worldDirectionToRig(pose, LateField::binDirection(d)));
    for (int e = 0; e < kEars; ++e) {
      const std::vector<std::complex<float>> h = spectrumOf(*renderFft, pair.ears[e].data(), pair.ears[e].size());
      std::vector<std::complex<float>>& s = result[e];
      s.assign(bins, 0.0f);
      multiplyAdd(sum.data(), h.data(), s.data(), bins);
    }
  }

  static constexpr std::size_t kChunks = 8;
  const Impl& im;
  const hrtf::HrirSet& hrirs;
  const Arrivals& arrivals;
  const LateField& late;
  const RigPose& pose;
  const std::size_t frames;
  const double fs;
  const int W, L, latency;
  const std::size_t lead, zLength;
  std::vector<std::vector<float>> z;  // [ear * kBands + band]
  std::vector<Vec3> rigDirections;
  std::vector<std::size_t> exact;
  std::vector<std::vector<std::size_t>> groups;
  std::vector<int> usedGroups;
  std::size_t segLo = 0, segLength = 0;
  const RealFft* segFft = nullptr;
  int renderSize = 0;
  const RealFft* renderFft = nullptr;
  std::shared_ptr<const Impl::BandSpectra> bandSpectra;
  std::size_t U = 0, chunks = 0, segBins = 0;
  std::vector<std::vector<std::vector<std::complex<float>>>> chunkSums;
  std::vector<std::array<bool, kBands>> chunkHasBand;
  std::vector<int> lateBins;
};

AudioBuffer BinauralRenderer::render(const Propagation& propagation, const RigPose& pose, std::size_t frames,
                                     std::uint64_t seed, BinauralStats* stats) const {
  const auto start = std::chrono::steady_clock::now();
  Impl::Render r(*impl_, propagation, pose, frames);
  r.partition();
  r.placeSegment();
  r.addArrivals();
  AudioBuffer out = r.mix(seed);
  if (stats) {
    stats->exactArrivals = r.exact.size();
    stats->clusteredArrivals = propagation.arrivals.size() - r.exact.size();
    stats->clustersUsed = r.usedGroups.size();
    stats->lateBins = static_cast<int>(r.lateBins.size());
    stats->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  return out;
}

}  // namespace bv::sim

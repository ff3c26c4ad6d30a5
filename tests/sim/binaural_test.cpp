// Binaural synthesis against the SOFA HRIRs read here through libmysofa's raw access (not through
// the HrirSet lookup), determinism, and the default rig's direct sound in the recording.
#include "bv/sim/binaural.h"

#include <gtest/gtest.h>
#include <mysofa.h>

#include <algorithm>
#include <cmath>
#include <complex>

#include "bv/core/rng.h"
#include "bv/sim/fft.h"
#include "bv/sim/recording.h"
#include "bv/sim/rig.h"
#include "bv/sim/signal.h"

namespace bv::sim {
namespace {

struct RawSofa {
  MYSOFA_HRTF* h = nullptr;
  RawSofa() {
    int err = 0;
    h = mysofa_load(hrtf::kDefaultSofaPath, &err);
    if (err != MYSOFA_OK) h = nullptr;
  }
  ~RawSofa() {
    if (h) mysofa_free(h);
  }
  RawSofa(const RawSofa&) = delete;
  RawSofa& operator=(const RawSofa&) = delete;
  int N() const { return static_cast<int>(h->N); }
  int receiver(int ear) const {
    const int left = h->ReceiverPosition.values[1] > 0 ? 0 : 1;
    return ear == 0 ? left : 1 - left;
  }
  std::vector<float> ir(double azDeg, double elDeg, int ear) const {
    for (unsigned m = 0; m < h->M; ++m) {
      const float* p = h->SourcePosition.values + 3 * m;
      if (std::abs(p[0] - azDeg) < 1e-3 && std::abs(p[1] - elDeg) < 1e-3) {
        const float* v = h->DataIR.values + (std::size_t(m) * h->R + receiver(ear)) * h->N;
        return std::vector<float>(v, v + h->N);
      }
    }
    ADD_FAILURE() << "no measurement at " << azDeg << ", " << elDeg;
    return {};
  }
};

const hrtf::HrirSet& kemar() {
  static const hrtf::HrirSet set = hrtf::HrirSet::load({});
  return set;
}

Arrival arrivalFrom(double azDeg, double elDeg, double delaySeconds, ArrivalKind kind = ArrivalKind::Direct) {
  Arrival a;
  a.delaySeconds = delaySeconds;
  a.energy.fill(1.0);
  a.directionWorld = hrtf::rigDirectionFromAngles(azDeg, elDeg);
  a.kind = kind;
  return a;
}

AudioBuffer renderOne(const Arrival& a, std::size_t frames = 4096, const BinauralConfig& config = {}) {
  Propagation p;
  p.arrivals.push_back(a);
  const BinauralRenderer r(kemar(), SynthesisConfig{}, config);
  return r.render(p, RigPose{}, frames, 1);
}

// Lag of b relative to a by cross-correlation, parabolic refinement (samples; > 0: b later).
double lagOf(const std::vector<float>& a, const std::vector<float>& b, int maxLag = 80) {
  const int n = static_cast<int>(std::min(a.size(), b.size()));
  auto cc = [&](int lag) {
    double s = 0.0;
    for (int i = 0; i < n; ++i)
      if (i + lag >= 0 && i + lag < n) s += double(a[i]) * b[i + lag];
    return s;
  };
  int best = 0;
  double bestValue = -1e300;
  for (int lag = -maxLag; lag <= maxLag; ++lag)
    if (cc(lag) > bestValue) bestValue = cc(lag), best = lag;
  const double l = cc(best - 1), c = bestValue, r = cc(best + 1);
  const double den = l - 2 * c + r;
  return best + (den != 0 ? 0.5 * (l - r) / den : 0.0);
}

double bandEnergy(const std::vector<float>& x, double lo, double hi, int rate = 44100) {
  const int n = fastFftSize(static_cast<int>(x.size()) * 2);
  std::vector<float> p(n, 0.0f);
  std::copy(x.begin(), x.end(), p.begin());
  const auto s = RealFft(n).forward(p);
  double e = 0.0;
  for (int k = 0; k < static_cast<int>(s.size()); ++k) {
    const double f = double(k) * rate / n;
    if (f >= lo && f < hi) e += std::norm(s[k]);
  }
  return e;
}

double db(double x) {
  return 10 * std::log10(x);
}

// Acceptance: +90 degrees (left) and its mirror -90: the leading ear, the interaural delay and
// the ILD above 4 kHz as in the SOFA data.
TEST(Binaural, LateralArrivalHasTheSofaInterauralDelayAndLevel) {
  RawSofa raw;
  ASSERT_NE(raw.h, nullptr);
  for (double az : {90.0, 270.0}) {
    const std::vector<float> hl = raw.ir(az, 0, 0), hr = raw.ir(az, 0, 1);
    const double sofaItd = lagOf(hl, hr);  // > 0: right ear later
    const double sofaIld = db(bandEnergy(hl, 4000, 20000) / bandEnergy(hr, 4000, 20000));
    const AudioBuffer out = renderOne(arrivalFrom(az, 0, 0.01));
    const double itd = lagOf(out.channels[0], out.channels[1]);
    const double ild = db(bandEnergy(out.channels[0], 4000, 20000) / bandEnergy(out.channels[1], 4000, 20000));
    if (az == 90.0) {
      EXPECT_GT(sofaItd, 5.0);  // left ear leads
      EXPECT_GT(itd, 5.0);
    } else {
      EXPECT_LT(sofaItd, -5.0);
      EXPECT_LT(itd, -5.0);
    }
    EXPECT_NEAR(itd, sofaItd, 1.0) << az;
    EXPECT_NEAR(ild, sofaIld, 1.0) << az;
    // And the absolute timing: the left ear's response is the SOFA one delayed by the arrival.
    std::vector<float> shifted(out.channels[0].size(), 0.0f);
    for (int n = 0; n < raw.N(); ++n) shifted[n + 441] = hl[n];
    EXPECT_NEAR(lagOf(shifted, out.channels[0]), 0.0, 0.25) << az;
  }
}

// Acceptance: front and back differ as the HRIRs do (octave levels of each ear).
TEST(Binaural, FrontAndBackDifferAsTheHrirsDo) {
  RawSofa raw;
  const AudioBuffer front = renderOne(arrivalFrom(0, 0, 0.005));
  const AudioBuffer back = renderOne(arrivalFrom(180, 0, 0.005));
  double largest = 0.0;
  for (int ear = 0; ear < 2; ++ear) {
    const std::vector<float> hf = raw.ir(0, 0, ear), hb = raw.ir(180, 0, ear);
    for (double lo : {1000.0, 2000.0, 4000.0, 8000.0}) {
      const double hi = std::min(2 * lo, 16000.0);
      const double sofa = db(bandEnergy(hf, lo, hi) / bandEnergy(hb, lo, hi));
      const double sim = db(bandEnergy(front.channels[ear], lo, hi) / bandEnergy(back.channels[ear], lo, hi));
      EXPECT_NEAR(sim, sofa, 0.5) << "ear " << ear << " band " << lo;
      largest = std::max(largest, std::abs(sofa));
    }
  }
  EXPECT_GT(largest, 3.0);  // the pinna makes front and back distinguishable at all
}

TEST(Binaural, ArrivalEnergyScalesTheHrir) {
  RawSofa raw;
  Arrival a = arrivalFrom(40, 10, 0.003);
  const AudioBuffer unit = renderOne(a);
  a.energy.fill(0.25);
  a.sign = -1.0f;
  const AudioBuffer quarter = renderOne(a);
  for (int ear = 0; ear < 2; ++ear) {
    const std::vector<float> h = raw.ir(40, 10, ear);
    double eh = 0.0, eu = 0.0;
    for (float v : h) eh += double(v) * v;
    for (float v : unit.channels[ear]) eu += double(v) * v;
    // The band filters sum to an impulse: the arrival is the HRIR itself, up to the band above
    // 20 kHz that the fractional delays leave out.
    EXPECT_NEAR(db(eu / eh), 0.0, 0.1) << ear;
    for (std::size_t n = 0; n < unit.channels[ear].size(); ++n)
      ASSERT_NEAR(quarter.channels[ear][n], -0.5f * unit.channels[ear][n], 1e-6);
  }
}

TEST(Binaural, HeadRotationTurnsTheDirection) {
  Propagation p;
  Arrival a = arrivalFrom(90, 0, 0.004);  // world +y
  p.arrivals.push_back(a);
  const BinauralRenderer r(kemar(), SynthesisConfig{}, BinauralConfig{});
  RigPose facingY;
  facingY.yawRadians = kPi / 2;  // the head faces world +y: the sound is in front
  const AudioBuffer turned = r.render(p, facingY, 2048, 1);
  const AudioBuffer front = renderOne(arrivalFrom(0, 0, 0.004), 2048);
  for (int ear = 0; ear < 2; ++ear)
    for (std::size_t n = 0; n < 2048; ++n) ASSERT_NEAR(turned.channels[ear][n], front.channels[ear][n], 1e-5);
}

TEST(Binaural, ClusteredDiffuseArrivalUsesItsClusterHrir) {
  BinauralConfig c;
  c.diffuseDirections = 64;
  const BinauralRenderer r(kemar(), SynthesisConfig{}, c);
  const int m = r.clusterMeasurement(hrtf::rigDirectionFromAngles(100, 20));
  const Vec3 d = kemar().direction(m);
  EXPECT_GT(d.dot(hrtf::rigDirectionFromAngles(100, 20)), std::cos(degToRad(30)));
  const hrtf::SphericalDegrees s = hrtf::sofaSphericalFromRig(d);
  Propagation p;
  p.arrivals.push_back(arrivalFrom(100, 20, 0.006, ArrivalKind::Diffuse));
  const AudioBuffer clustered = r.render(p, RigPose{}, 2048, 1);
  const AudioBuffer exact = renderOne(arrivalFrom(s.azimuthDeg, s.elevationDeg, 0.006), 2048);
  for (int ear = 0; ear < 2; ++ear) {
    double err = 0.0, e = 0.0;
    for (std::size_t n = 0; n < 2048; ++n) {
      err += std::pow(double(clustered.channels[ear][n]) - exact.channels[ear][n], 2);
      e += double(exact.channels[ear][n]) * exact.channels[ear][n];
    }
    EXPECT_LT(err / e, 1e-3) << ear;  // raw HRIR vs re-aligned: differ only above 20 kHz
  }
}

// The nearest-cluster search (a candidate grid inside the renderer) against a brute-force search
// over the cluster directions, for random directions and ones on the cube-map's edges and corners.
TEST(Binaural, ClusterSearchMatchesBruteForce) {
  for (int count : {16, 128, 710}) {
    BinauralConfig c;
    c.diffuseDirections = count;
    const BinauralRenderer r(kemar(), SynthesisConfig{}, c);
    // Every cluster direction is its own nearest cluster, so this collects them all.
    std::vector<int> clusters;
    for (int m = 0; m < kemar().measurementCount(); ++m) clusters.push_back(r.clusterMeasurement(kemar().direction(m)));
    std::sort(clusters.begin(), clusters.end());
    clusters.erase(std::unique(clusters.begin(), clusters.end()), clusters.end());
    EXPECT_EQ(static_cast<int>(clusters.size()), std::min(count, kemar().measurementCount()));
    std::vector<Vec3> directions;
    Rng rng = Rng::keyed(31, count);
    for (int i = 0; i < 20000; ++i)
      directions.emplace_back(Vec3(rng.normal(), rng.normal(), rng.normal()).normalized());
    for (int a = -1; a <= 1; ++a)
      for (int b = -1; b <= 1; ++b)
        for (int d = -1; d <= 1; ++d)
          if (a || b || d) directions.emplace_back(Vec3(a, b, d).normalized());
    for (int i = 0; i < 2000; ++i) {  // on cell boundaries of a 16 x 16 face grid
      const double u = -1.0 + std::floor(17 * rng.uniform()) / 8.0, v = 2 * rng.uniform() - 1;
      directions.emplace_back(Vec3(1.0, u, v).normalized());
      directions.emplace_back(Vec3(v, -1.0, u).normalized());
    }
    for (const Vec3& direction : directions) {
      const Vec3 d = direction.normalized();  // as clusterMeasurement() does
      int best = -1;
      double bestDot = -2;
      for (int m : clusters)
        if (kemar().direction(m).dot(d) > bestDot) bestDot = kemar().direction(m).dot(d), best = m;
      const int got = r.clusterMeasurement(direction);
      // Equal, or an exact tie in the dot product (then the renderer's lower cluster index wins).
      if (got != best) {
        EXPECT_EQ(kemar().direction(got).dot(d), bestDot) << count << " " << d.transpose();
      }
    }
  }
}

Propagation busyPropagation() {
  Propagation p;
  Rng rng = Rng::keyed(77, 1);
  for (int i = 0; i < 3000; ++i) {
    Arrival a;
    a.kind = i < 40 ? ArrivalKind::Specular : ArrivalKind::Diffuse;
    a.delaySeconds = 0.001 + 0.07 * rng.uniform();
    for (auto& e : a.energy) e = static_cast<float>(1e-4 * rng.uniform());
    a.sign = rng.uniform() < 0.5 ? -1.0f : 1.0f;
    a.directionWorld = Vec3(rng.normal(), rng.normal(), rng.normal()).normalized();
    p.arrivals.push_back(a);
  }
  p.late.startSeconds = 0.08;
  p.late.binSeconds = 0.001;
  p.late.binCount = 100;
  p.late.energy.assign(std::size_t(100) * LateField::kDirectionBins * scenes::kNumBands, 0.0);
  for (double& e : p.late.energy) e = 1e-7 * rng.uniform();
  return p;
}

// Acceptance: bit-identical for any thread count.
TEST(Binaural, BitIdenticalForAnyThreadCount) {
  const Propagation p = busyPropagation();
  RigPose pose;
  pose.yawRadians = 0.3;
  AudioBuffer reference;
  for (int threads : {1, 2, 3}) {
    BinauralConfig c;
    c.threads = threads;
    const BinauralRenderer r(kemar(), SynthesisConfig{}, c);
    BinauralStats stats;
    const AudioBuffer out = r.render(p, pose, 8000, 5, &stats);
    EXPECT_EQ(stats.exactArrivals, 40u);
    EXPECT_EQ(stats.lateBins, 6);
    if (threads == 1) {
      reference = out;
    } else {
      EXPECT_EQ(out.channels, reference.channels) << threads;
    }
  }
}

// The late part against its definition composed here from the public pieces: per direction bin
// the omnidirectional noise (BandTrains::addLate, band-filtered by render()) convolved with the
// interpolated HRIR pair of the bin's direction (rotated into the head frame), summed over the
// bins; within 1e-5 of the peak (float FFT rounding).
TEST(Binaural, LatePartIsTheOmniNoiseThroughEachBinsHrir) {
  Propagation p = busyPropagation();
  p.arrivals.clear();
  RigPose pose;
  pose.yawRadians = 0.7;
  const std::size_t frames = 8000;
  const BinauralRenderer r(kemar(), SynthesisConfig{}, BinauralConfig{});
  BinauralStats stats;
  const AudioBuffer out = r.render(p, pose, frames, 9, &stats);
  ASSERT_EQ(stats.lateBins, 6);
  const SynthesisConfig sc;
  const BandFilterBank bank(sc.sampleRate, sc.filterLength);
  const FractionalDelay delay(sc.sincHalfWidth);
  for (int ear = 0; ear < 2; ++ear) {
    std::vector<double> expected(frames, 0.0);
    for (int d = 0; d < LateField::kDirectionBins; ++d) {
      BandTrains trains(bank, delay, frames);
      trains.addLate(p.late, d, 9);
      const hrtf::HrirPair pair = kemar().interpolatedPair(worldDirectionToRig(pose, LateField::binDirection(d)));
      const std::vector<float> y = fftConvolve(trains.render(), pair.ears[ear], frames);
      for (std::size_t n = 0; n < frames; ++n) expected[n] += y[n];
    }
    double peak = 0.0, energy = 0.0;
    for (double v : expected) peak = std::max(peak, std::abs(v)), energy += v * v;
    ASSERT_GT(energy, 0.0);
    for (std::size_t n = 0; n < frames; ++n)
      ASSERT_NEAR(out.channels[ear][n], expected[n], 1e-5 * peak) << ear << " " << n;
  }
}

// Energy of many random-sign diffuse arrivals in one cluster adds up as the arrivals' energies
// times the HRIR's (a statistical check: 400 arrivals, tolerance 4 standard errors).
TEST(Binaural, ClusteredEnergyIsConsistent) {
  RawSofa raw;
  const BinauralRenderer r(kemar(), SynthesisConfig{}, BinauralConfig{});
  const std::vector<float> h = raw.ir(0, 0, 0);
  double eh = 0.0;
  for (float v : h) eh += double(v) * v;
  // 24 independent sets of 400 arrivals with random delays and signs: the rendered energy over the
  // expected one. Cross terms of overlapping HRIRs average out, so the mean ratio is 1 within 4
  // standard errors of the sets, and one set's spread is below 15 %.
  constexpr int kSets = 24;
  std::vector<double> ratios;
  for (int set = 0; set < kSets; ++set) {
    Propagation p;
    Rng rng = Rng::keyed(5, static_cast<std::uint64_t>(set));
    double total = 0.0;
    for (int i = 0; i < 400; ++i) {
      Arrival a = arrivalFrom(0, 0, 0.002 + 0.05 * rng.uniform(), ArrivalKind::Diffuse);
      a.sign = rng.uniform() < 0.5 ? -1.0f : 1.0f;
      a.energy.fill(0.01);
      total += 0.01;
      p.arrivals.push_back(a);
    }
    const AudioBuffer out = r.render(p, RigPose{}, 4096, 1);
    double eo = 0.0;
    for (float v : out.channels[0]) eo += double(v) * v;
    ratios.push_back(eo / (total * eh));
  }
  double mean = 0.0, var = 0.0;
  for (double x : ratios) mean += x / kSets;
  for (double x : ratios) var += (x - mean) * (x - mean) / (kSets - 1);
  const double sd = std::sqrt(var);
  EXPECT_LT(sd, 0.15);
  EXPECT_NEAR(mean, 1.0, 4.0 * sd / std::sqrt(double(kSets))) << "sd of one set " << sd;
}

// The defaults reproduce the real BV2 sample's timing: the direct sound's onset (5 % of peak)
// near sample 286, most energy in 2-8 kHz, peak below full scale.
TEST(Binaural, DefaultRigDirectSoundLandsNearSample286) {
  // The default rig's speaker (outside the head, see rig.h).
  const Vec3 speaker = Rig{}.speakerOffsetRig;
  Propagation p;
  Arrival a;
  a.delaySeconds = speaker.norm() / 343.2;
  a.energy.fill(1.0 / speaker.squaredNorm());
  a.directionWorld = speaker.normalized();
  p.arrivals.push_back(a);
  const BinauralRenderer r(kemar(), SynthesisConfig{}, BinauralConfig{});
  const AudioBuffer ir = r.render(p, RigPose{}, 20000, 1);
  RecordingConfig rc;
  rc.sensor.noise.selfNoiseDbfs = rc.sensor.noise.ambientNoiseDbfs = -300;
  const Recorder rec(rc, 44100);
  const AudioBuffer x = rec.recordClean(ir);
  for (int ear = 0; ear < 2; ++ear) {
    const auto& c = x.channels[ear];
    float peak = 0.0f;
    for (float v : c) peak = std::max(peak, std::abs(v));
    EXPECT_GT(peak, 0.25f);
    EXPECT_LT(peak, 0.9f);
    std::size_t onset = 0;
    while (onset < c.size() && std::abs(c[onset]) < 0.05f * peak) ++onset;
    EXPECT_NEAR(double(onset), 286.0, 5.0) << ear;
    std::vector<float> first(c.begin() + onset, c.begin() + onset + 882);  // 20 ms
    const double total = bandEnergy(first, 0, 22050);
    const double mid = bandEnergy(first, 2000, 8000);
    EXPECT_GT(mid / total, 0.6) << ear;
    // The real sample: 4-8 kHz -2 dB, 2-4 kHz -6 dB, the rest -14 to -19 dB of the total.
    EXPECT_GT(db(bandEnergy(first, 4000, 8000) / total), -6.0) << ear;
    EXPECT_GT(db(bandEnergy(first, 2000, 4000) / total), -8.0) << ear;
    EXPECT_LT(db(bandEnergy(first, 0, 2000) / total), -10.0) << ear;
    EXPECT_LT(db(bandEnergy(first, 8000, 22050) / total), -8.0) << ear;
  }
}

}  // namespace
}  // namespace bv::sim

// HRIR sets: SOFA loading against libmysofa's raw data (read here, independently of the loader),
// the one SOFA -> rig conversion, lookups, interpolation, resampling and bad files.
#include "bv/hrtf/hrir_set.h"

#include <gtest/gtest.h>
#include <mysofa.h>

#include <cmath>
#include <complex>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

#include "bv/core/error.h"
#include "bv/core/rng.h"

namespace bv::hrtf {
namespace {

namespace fs = std::filesystem;

static_assert(!std::is_copy_constructible_v<HrirSet>, "HrirSet owns large buffers: move only");
static_assert(std::is_nothrow_move_constructible_v<HrirSet>);

// Raw libmysofa access for the reference values: no resampling, no normalisation, no lookup.
struct RawSofa {
  MYSOFA_HRTF* h = nullptr;
  explicit RawSofa(const std::string& path) {
    int err = 0;
    h = mysofa_load(path.c_str(), &err);
    if (err != MYSOFA_OK) h = nullptr;
  }
  ~RawSofa() {
    if (h) mysofa_free(h);
  }
  RawSofa(const RawSofa&) = delete;
  RawSofa& operator=(const RawSofa&) = delete;
  int M() const { return static_cast<int>(h->M); }
  int N() const { return static_cast<int>(h->N); }
  // Receiver index of an ear from the receiver positions (left: y > 0).
  int receiver(Ear ear) const {
    const int left = h->ReceiverPosition.values[1] > 0 ? 0 : 1;
    return ear == Ear::Left ? left : 1 - left;
  }
  const float* ir(int m, Ear ear) const { return h->DataIR.values + (std::size_t(m) * h->R + receiver(ear)) * h->N; }
  double az(int m) const { return h->SourcePosition.values[3 * m]; }
  double el(int m) const { return h->SourcePosition.values[3 * m + 1]; }
  int find(double azDeg, double elDeg) const {
    for (int m = 0; m < M(); ++m)
      if (std::abs(az(m) - azDeg) < 1e-3 && std::abs(el(m) - elDeg) < 1e-3) return m;
    return -1;
  }
};

// Interaural delay by cross-correlation with parabolic refinement: > 0 when the right ear lags.
double crossCorrelationLag(const float* left, const float* right, int n) {
  int best = 0;
  double bestValue = -1e300;
  auto cc = [&](int lag) {
    double s = 0.0;
    for (int i = 0; i < n; ++i) {
      const int j = i + lag;
      if (j >= 0 && j < n) s += double(left[i]) * right[j];
    }
    return s;
  };
  for (int lag = -60; lag <= 60; ++lag) {
    const double v = cc(lag);
    if (v > bestValue) bestValue = v, best = lag;
  }
  const double a = cc(best - 1), b = bestValue, c = cc(best + 1);
  const double den = a - 2 * b + c;
  return best + (den != 0.0 ? 0.5 * (a - c) / den : 0.0);
}

double energy(const float* h, int n) {
  double e = 0.0;
  for (int i = 0; i < n; ++i) e += double(h[i]) * h[i];
  return e;
}

std::complex<double> dft(const float* h, int n, double frequencyHz, double rateHz) {
  std::complex<double> s = 0.0;
  for (int i = 0; i < n; ++i) s += double(h[i]) * std::polar(1.0, -2.0 * kPi * frequencyHz * i / rateHz);
  return s;
}

class TempDir {
 public:
  TempDir() {
    path_ = fs::temp_directory_path() / ("bv_hrtf_test_" + std::to_string(::getpid()));
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

std::string readBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  std::string bytes(static_cast<std::size_t>(in.tellg()), '\0');
  in.seekg(0);
  in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return bytes;
}
void writeBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

// Expects an InputError whose text names `file` and contains `needle`.
template <typename F>
void expectInputError(F&& f, const std::string& file, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no InputError (expected one mentioning '" << needle << "')";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(file), std::string::npos) << what;
    EXPECT_NE(what.find(needle), std::string::npos) << what;
  }
}

const HrirSet& kemar() {
  static const HrirSet set = HrirSet::load({});
  return set;
}

// --- the one conversion ------------------------------------------------------------------------

TEST(SofaConversion, SphericalAxes) {
  EXPECT_LT((rigDirectionFromSofa({0, 0, 1.4}, SofaCoordinateType::Spherical) - Vec3(1, 0, 0)).norm(), 1e-12);
  EXPECT_LT((rigDirectionFromSofa({90, 0, 1.4}, SofaCoordinateType::Spherical) - Vec3(0, 1, 0)).norm(), 1e-12);
  EXPECT_LT((rigDirectionFromSofa({270, 0, 2}, SofaCoordinateType::Spherical) - Vec3(0, -1, 0)).norm(), 1e-12);
  EXPECT_LT((rigDirectionFromSofa({-90, 0, 2}, SofaCoordinateType::Spherical) - Vec3(0, -1, 0)).norm(), 1e-12);
  EXPECT_LT((rigDirectionFromSofa({180, 0, 1}, SofaCoordinateType::Spherical) - Vec3(-1, 0, 0)).norm(), 1e-12);
  EXPECT_LT((rigDirectionFromSofa({33, 90, 1}, SofaCoordinateType::Spherical) - Vec3(0, 0, 1)).norm(), 1e-12);
  EXPECT_LT((rigDirectionFromSofa({0, -40, 1}, SofaCoordinateType::Spherical) -
             Vec3(std::cos(degToRad(40)), 0, -std::sin(degToRad(40))))
                .norm(),
            1e-12);
}

TEST(SofaConversion, CartesianRelativeToListener) {
  EXPECT_LT((rigDirectionFromSofa({1, 2, 3}, SofaCoordinateType::Cartesian, {1, 2, 1}) - Vec3(0, 0, 1)).norm(), 1e-12);
  EXPECT_THROW(rigDirectionFromSofa({1, 2, 3}, SofaCoordinateType::Cartesian, {1, 2, 3}), InputError);
}

TEST(SofaConversion, RoundTripThroughAngles) {
  Rng rng = Rng::keyed(7, 1);
  for (int i = 0; i < 200; ++i) {
    const Vec3 d = Vec3(rng.normal(), rng.normal(), rng.normal()).normalized();
    const SphericalDegrees s = sofaSphericalFromRig(d);
    EXPECT_GE(s.azimuthDeg, 0.0);
    EXPECT_LT(s.azimuthDeg, 360.0);
    EXPECT_LT((rigDirectionFromAngles(s.azimuthDeg, s.elevationDeg) - d).norm(), 1e-12);
  }
}

// --- loading the default set -------------------------------------------------------------------

TEST(HrirSet, DefaultKemarMatchesRawSofa) {
  RawSofa raw(kDefaultSofaPath);
  ASSERT_NE(raw.h, nullptr);
  const HrirSet& set = kemar();
  EXPECT_EQ(set.sampleRateHz(), 44100);
  ASSERT_EQ(set.measurementCount(), raw.M());
  ASSERT_EQ(set.length(), raw.N());  // same rate, no Data.Delay: nothing added
  for (int m = 0; m < raw.M(); ++m) {
    // Direction from the file's spherical angles, computed here from the SOFA definition.
    const double az = degToRad(raw.az(m)), el = degToRad(raw.el(m));
    const Vec3 expected(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
    ASSERT_LT((set.direction(m) - expected).norm(), 1e-6) << m;
    for (Ear ear : {Ear::Left, Ear::Right})
      for (int n = 0; n < raw.N(); ++n) ASSERT_EQ(set.hrir(m, ear)[n], raw.ir(m, ear)[n]) << m << " " << n;
  }
  // The left ear is the one that hears a source on the left louder.
  const int left90 = raw.find(90, 0);
  ASSERT_GE(left90, 0);
  EXPECT_GT(energy(set.hrir(left90, Ear::Left), set.length()), 4 * energy(set.hrir(left90, Ear::Right), set.length()));
}

TEST(HrirSet, AlignedShapesKeepTheResponse) {
  const HrirSet& set = kemar();
  const int L = set.length();
  for (int m : {0, 100, 250, 400, 709}) {
    for (Ear ear : {Ear::Left, Ear::Right}) {
      const AlignedHrir a = set.aligned(m, ear);
      EXPECT_GT(a.delaySamples, 5.0);
      EXPECT_LT(a.delaySamples, 120.0);
      // Same magnitude response below 18 kHz (the shift is all-pass up to the sinc's transition band).
      for (double f : {500.0, 2000.0, 6000.0, 12000.0, 17000.0}) {
        const double h = std::abs(dft(set.hrir(m, ear), L, f, 44100));
        const double g = std::abs(dft(a.samples, L, f, 44100));
        EXPECT_NEAR(20 * std::log10(g / h), 0.0, 0.1) << m << " " << f;
      }
      // The aligned shape's own onset (10 % of peak) sits at kAlignedOnset.
      EXPECT_NEAR(onsetSamples(a.samples, L), HrirSet::kAlignedOnset, 0.5);
    }
  }
}

// --- lookups -----------------------------------------------------------------------------------

TEST(HrirSet, NearestOfAMeasuredDirectionIsItself) {
  const HrirSet& set = kemar();
  for (int m = 0; m < set.measurementCount(); ++m) {
    ASSERT_EQ(set.nearest(set.direction(m)), m);
    const DirectionWeights w = set.weights(set.direction(m));
    ASSERT_EQ(w.count, 1) << m;
    ASSERT_EQ(w.index[0], m);
    ASSERT_NEAR(w.weight[0], 1.0, 1e-12);
  }
}

TEST(HrirSet, WeightsAreBarycentricForAnyDirection) {
  const HrirSet& set = kemar();
  Rng rng = Rng::keyed(11, 2);
  for (int i = 0; i < 2000; ++i) {
    const Vec3 q = Vec3(rng.normal(), rng.normal(), rng.normal()).normalized();
    const DirectionWeights w = set.weights(q);
    ASSERT_GE(w.count, 1);
    double sum = 0.0;
    Vec3 combo = Vec3::Zero();
    for (int k = 0; k < w.count; ++k) {
      ASSERT_GE(w.weight[k], 0.0);
      sum += w.weight[k];
      combo += w.weight[k] * set.direction(w.index[k]);
    }
    ASSERT_NEAR(sum, 1.0, 1e-12);
    // The weighted point is on the ray q for every direction: below -40 degrees, where MIT KEMAR
    // has no data, the gap is closed by the completed pole (the -40 degree ring's mean).
    ASSERT_LT((combo.normalized() - q).norm(), 1e-9) << q.transpose();
    // Each weighted direction is near q (facets of this set are smaller than 60 degrees, save the
    // fan from the pole to the -40 degree ring).
    if (sofaSphericalFromRig(q).elevationDeg > -35.0) {
      for (int k = 0; k < w.count; ++k) ASSERT_GT(set.direction(w.index[k]).dot(q), std::cos(degToRad(20)));
    } else if (sofaSphericalFromRig(q).elevationDeg < -40.1) {
      // Below the ring's chords: the pole and q's two azimuth neighbours on the ring.
      ASSERT_EQ(w.count, 3) << q.transpose();
      int onRing = 0, pole = 0;
      for (int k = 0; k < w.count; ++k) {
        const double el = sofaSphericalFromRig(set.direction(w.index[k])).elevationDeg;
        onRing += std::abs(el + 40.0) < 1e-6;
        pole += w.index[k] >= set.measurementCount() && el < -90.0 + 1e-9;
      }
      ASSERT_EQ(onRing, 2) << q.transpose();
      ASSERT_EQ(pole, 1) << q.transpose();
    }
  }
}

// MIT KEMAR's gap below -40 degrees is closed by one completed pole straight down, the mean of the
// ring's aligned HRIRs and onsets, and nothing closes the top (KEMAR has +90 degrees).
TEST(HrirSet, TheGapBelowKemarIsClosedByTheMeanOfItsLowestRing) {
  const HrirSet& set = kemar();
  ASSERT_EQ(set.directionCount(), set.measurementCount() + 1);
  const int pole = set.measurementCount();
  EXPECT_LT((set.direction(pole) - Vec3(0, 0, -1)).norm(), 1e-15);
  std::vector<int> ring;
  for (int m = 0; m < set.measurementCount(); ++m)
    if (std::abs(sofaSphericalFromRig(set.direction(m)).elevationDeg + 40.0) < 1e-6) ring.push_back(m);
  ASSERT_EQ(ring.size(), 56u);
  for (Ear ear : {Ear::Left, Ear::Right}) {
    double delay = 0.0;
    std::vector<double> mean(set.length(), 0.0);
    for (int m : ring) {
      delay += set.aligned(m, ear).delaySamples / ring.size();
      for (int n = 0; n < set.length(); ++n) mean[n] += set.aligned(m, ear).samples[n] / double(ring.size());
    }
    EXPECT_NEAR(set.aligned(pole, ear).delaySamples, delay, 1e-9);
    for (int n = 0; n < set.length(); ++n) ASSERT_NEAR(set.aligned(pole, ear).samples[n], mean[n], 1e-6) << n;
  }
  // Straight down is the pole alone, and the ears hear it at nearly the same time (the ring's
  // interaural delays, +-0.5 ms at the sides, cancel in the mean).
  const DirectionWeights w = set.weights(Vec3(0, 0, -1));
  ASSERT_EQ(w.count, 1);
  EXPECT_EQ(w.index[0], pole);
  EXPECT_LT(std::abs(set.aligned(pole, Ear::Left).delaySamples - set.aligned(pole, Ear::Right).delaySamples), 3.0);
  EXPECT_EQ(set.nearest(Vec3(0, 0, -1)) < set.measurementCount(), true);  // nearest() is a measurement
}

// The three directions a lookup blends are a facet of the convex hull of all measured directions:
// no measured direction lies beyond the plane through them (checked here against every direction,
// not by the hull code). On a unit sphere that is the Delaunay property: the blend uses the three
// directions around q, never one from across a gap.
TEST(HrirSet, BlendedDirectionsAreAFacetOfTheHull) {
  const HrirSet& set = kemar();
  Rng rng = Rng::keyed(12, 3);
  int facets = 0;
  for (int i = 0; i < 1000; ++i) {
    const Vec3 q = Vec3(rng.normal(), rng.normal(), rng.normal()).normalized();
    const DirectionWeights w = set.weights(q);
    if (w.count != 3) continue;
    ++facets;
    const Vec3& a = set.direction(w.index[0]);
    const Vec3 n = (set.direction(w.index[1]) - a).cross(set.direction(w.index[2]) - a).normalized();
    const double side = n.dot(a) >= 0.0 ? 1.0 : -1.0;  // outwards: away from the origin
    for (int m = 0; m < set.directionCount(); ++m)
      ASSERT_LE(side * n.dot(set.direction(m) - a), 1e-9)
          << "direction " << m << " beyond the facet of " << q.transpose();
  }
  EXPECT_GT(facets, 900);
}

TEST(HrirSet, MidpointOfTwoNeighboursUsesOnlyThem) {
  const HrirSet& set = kemar();
  RawSofa raw(kDefaultSofaPath);
  const int a = raw.find(40, 0), b = raw.find(45, 0);
  ASSERT_GE(a, 0);
  ASSERT_GE(b, 0);
  const DirectionWeights w = set.weights(rigDirectionFromAngles(42.5, 0));
  ASSERT_EQ(w.count, 2);
  EXPECT_EQ(std::min(w.index[0], w.index[1]), std::min(a, b));
  EXPECT_EQ(std::max(w.index[0], w.index[1]), std::max(a, b));
  EXPECT_NEAR(w.weight[0], 0.5, 1e-9);
}

// Acceptance: interpolated lookup between two measured directions stays between them in delay
// and level. The references are libmysofa's raw HRIRs; delays by cross-correlation here.
TEST(HrirSet, InterpolationStaysBetweenNeighboursInDelayAndLevel) {
  const HrirSet& set = kemar();
  RawSofa raw(kDefaultSofaPath);
  const int N = raw.N();
  ASSERT_EQ(set.length(), N);
  struct Pair {
    double az0, az1, el;
  };
  for (const Pair& p : {Pair{40, 45, 0}, Pair{80, 85, 0}, Pair{300, 305, 0}, Pair{120, 125, 0}}) {
    const int a = raw.find(p.az0, p.el), b = raw.find(p.az1, p.el);
    ASSERT_GE(a, 0);
    ASSERT_GE(b, 0);
    const double itdA = crossCorrelationLag(raw.ir(a, Ear::Left), raw.ir(a, Ear::Right), N);
    const double itdB = crossCorrelationLag(raw.ir(b, Ear::Left), raw.ir(b, Ear::Right), N);
    double previousItd = itdA;
    for (double t : {0.25, 0.5, 0.75}) {
      const HrirPair h = set.interpolatedPair(rigDirectionFromAngles(p.az0 + t * (p.az1 - p.az0), p.el));
      const double itd = crossCorrelationLag(h[Ear::Left].data(), h[Ear::Right].data(), N);
      EXPECT_GE(itd, std::min(itdA, itdB) - 0.05) << p.az0 << " t=" << t;
      EXPECT_LE(itd, std::max(itdA, itdB) + 0.05) << p.az0 << " t=" << t;
      // Monotone along the arc (within the parabolic estimator's noise).
      if (itdB > itdA) {
        EXPECT_GE(itd, previousItd - 0.05);
      } else {
        EXPECT_LE(itd, previousItd + 0.05);
      }
      previousItd = itd;
      for (Ear ear : {Ear::Left, Ear::Right}) {
        const double eA = 10 * std::log10(energy(raw.ir(a, ear), N));
        const double eB = 10 * std::log10(energy(raw.ir(b, ear), N));
        const double e = 10 * std::log10(energy(h[ear].data(), N));
        EXPECT_GE(e, std::min(eA, eB) - 0.1) << p.az0 << " t=" << t;
        EXPECT_LE(e, std::max(eA, eB) + 0.1) << p.az0 << " t=" << t;
      }
    }
  }
}

TEST(HrirSet, InterpolatedAtAMeasurementIsTheMeasurement) {
  const HrirSet& set = kemar();
  const int m = 321;
  const HrirPair h = set.interpolatedPair(set.direction(m));
  for (Ear ear : {Ear::Left, Ear::Right}) {
    const double e = energy(set.hrir(m, ear), set.length());
    double err = 0.0;
    for (int n = 0; n < set.length(); ++n) err += std::pow(double(h[ear][n]) - set.hrir(m, ear)[n], 2);
    // Two band-limited shifts lose only the band above about 20 kHz and the pre-onset noise.
    EXPECT_LT(err / e, 1e-3);
  }
}

// --- resampling --------------------------------------------------------------------------------

TEST(Resample, FractionalDelayIsFlatAndExact) {
  // A unit impulse delayed by 0.37 samples: magnitude flat to 0.1 dB up to 0.9 Nyquist, phase
  // a pure delay.
  std::vector<float> in(256, 0.0f), out(256, 0.0f);
  in[100] = 1.0f;
  resampleImpulseResponse(in.data(), 256, 1.0, 1.0, 0.37, out.data(), 256);
  for (double f = 0.01; f <= 0.45; f += 0.02) {  // cycles per sample
    const std::complex<double> h = dft(out.data(), 256, f, 1.0) / std::polar(1.0, -2 * kPi * f * 100.0);
    EXPECT_NEAR(20 * std::log10(std::abs(h)), 0.0, 0.1) << f;
    EXPECT_NEAR(std::arg(h * std::polar(1.0, 2 * kPi * f * 0.37)), 0.0, 1e-3) << f;
  }
  // An integer delay copies exactly.
  resampleImpulseResponse(in.data(), 256, 1.0, 1.0, 3.0, out.data(), 256);
  for (int n = 0; n < 256; ++n) ASSERT_EQ(out[n], n == 103 ? 1.0f : 0.0f);
}

TEST(HrirSet, ResampledTo48kKeepsResponseAndDelays) {
  RawSofa raw(kDefaultSofaPath);
  HrirSetOptions o;
  o.sampleRateHz = 48000;
  const HrirSet set = HrirSet::load(o);
  EXPECT_EQ(set.sampleRateHz(), 48000);
  EXPECT_EQ(set.length(), static_cast<int>(std::ceil(raw.N() * 48000.0 / 44100.0)));
  for (int m : {0, 57, 300, 512}) {
    for (Ear ear : {Ear::Left, Ear::Right}) {
      for (double f : {300.0, 1000.0, 4000.0, 8000.0, 12000.0, 16000.0, 19000.0}) {
        const std::complex<double> ref = dft(raw.ir(m, ear), raw.N(), f, 44100);
        const std::complex<double> got = dft(set.hrir(m, ear), set.length(), f, 48000);
        EXPECT_NEAR(20 * std::log10(std::abs(got) / std::abs(ref)), 0.0, 0.15) << m << " " << f;
      }
      EXPECT_NEAR(set.aligned(m, ear).delaySamples / 48000.0, onsetSamples(raw.ir(m, ear), raw.N()) / 44100.0,
                  1.0 / 48000.0);
    }
  }
}

// --- bad input ---------------------------------------------------------------------------------

TEST(HrirSetErrors, MissingFile) {
  HrirSetOptions o;
  o.sofaPath = "/nonexistent/dir/ears.sofa";
  expectInputError([&] { HrirSet::load(o); }, o.sofaPath, "not found");
  // The package named is the one `dpkg -S` gives for the default file on Debian 12.
  expectInputError([&] { HrirSet::load(o); }, o.sofaPath, "in the package libmysofa1)");
}

TEST(HrirSetErrors, NotASofaFile) {
  TempDir dir;
  const std::string path = dir.file("text.sofa");
  writeBytes(path, "this is a text file, not HDF5\n");
  expectInputError([&] { HrirSet::load({path, 44100}); }, path, "not a SOFA file");
}

TEST(HrirSetErrors, TruncatedFile) {
  TempDir dir;
  const std::string bytes = readBytes(kDefaultSofaPath);
  ASSERT_GT(bytes.size(), 100000u);
  for (std::size_t keep : {bytes.size() / 2, std::size_t(4096)}) {
    const std::string path = dir.file("truncated.sofa");
    writeBytes(path, bytes.substr(0, keep));
    expectInputError([&] { HrirSet::load({path, 44100}); }, path, "not a SOFA file");
  }
}

TEST(HrirSetErrors, WrongConvention) {
  TempDir dir;
  std::string bytes = readBytes(kDefaultSofaPath);
  const std::string from = "SimpleFreeFieldHRIR", to = "SimpleFreeFieldHRTF";
  const auto at = bytes.find(from);
  ASSERT_NE(at, std::string::npos);
  bytes.replace(at, from.size(), to);
  const std::string path = dir.file("hrtf_convention.sofa");
  writeBytes(path, bytes);
  expectInputError([&] { HrirSet::load({path, 44100}); }, path, "SOFAConventions='SimpleFreeFieldHRTF'");
}

SofaMeasurements smallSet() {
  SofaMeasurements m;
  m.source = "small-set";
  m.measurementCount = 4;
  m.receiverCount = 2;
  m.sampleCount = 8;
  m.sampleRateHz = 44100;
  m.sourcePositions = {0, 0, 1, 90, 0, 1, 180, 0, 1, 270, 0, 1};
  m.receiverPositions = {0, 0.09, 0, 0, -0.09, 0};
  m.impulseResponses.assign(4 * 2 * 8, 0.0f);
  for (int i = 0; i < 8; ++i) m.impulseResponses[i * 8 + 2] = 1.0f;
  return m;
}

TEST(HrirSetErrors, WrongDimensions) {
  SofaMeasurements m = smallSet();
  m.receiverCount = 3;
  expectInputError([&] { HrirSet::fromMeasurements(m, 44100); }, "small-set", "3 receivers");
  m = smallSet();
  m.impulseResponses.pop_back();
  expectInputError([&] { HrirSet::fromMeasurements(m, 44100); }, "small-set", "Data.IR: wrong dimensions");
  m = smallSet();
  m.sourcePositions.resize(9);
  expectInputError([&] { HrirSet::fromMeasurements(m, 44100); }, "small-set", "SourcePosition: wrong dimensions");
  m = smallSet();
  m.delaysSamples = {1, 2, 3};
  expectInputError([&] { HrirSet::fromMeasurements(m, 44100); }, "small-set", "Data.Delay: wrong dimensions");
}

TEST(HrirSetErrors, NonFiniteData) {
  SofaMeasurements m = smallSet();
  m.impulseResponses[2 * 16 + 8 + 5] = std::nanf("");
  expectInputError([&] { HrirSet::fromMeasurements(m, 44100); }, "small-set",
                   "non-finite value at measurement 2, receiver 1, sample 5");
  m = smallSet();
  m.sampleRateHz = std::numeric_limits<double>::infinity();
  expectInputError([&] { HrirSet::fromMeasurements(m, 44100); }, "small-set", "Data.SamplingRate");
}

TEST(HrirSetErrors, EarsOnTheSameSide) {
  SofaMeasurements m = smallSet();
  m.receiverPositions = {0, 0.09, 0, 0, 0.09, 0};
  expectInputError([&] { HrirSet::fromMeasurements(m, 44100); }, "small-set", "cannot tell the ears apart");
}

// --- small in-memory sets ----------------------------------------------------------------------

TEST(HrirSet, HorizontalRingInterpolatesAlongTheCircle) {
  const HrirSet set = HrirSet::fromMeasurements(smallSet(), 44100);
  const DirectionWeights w = set.weights(rigDirectionFromAngles(30, 10));
  ASSERT_EQ(w.count, 2);
  EXPECT_EQ(w.index[0], 0);
  EXPECT_EQ(w.index[1], 1);
  EXPECT_NEAR(w.weight[1], 30.0 / 90.0, 1e-9);
  const DirectionWeights back = set.weights(rigDirectionFromAngles(-45, 0));
  ASSERT_EQ(back.count, 2);
  EXPECT_EQ(back.index[0], 3);
  EXPECT_EQ(back.index[1], 0);
  EXPECT_NEAR(back.weight[0], 0.5, 1e-9);
}

// A set on a grid of azimuths x elevations (spherical degrees, radius 1), each HRIR an impulse.
SofaMeasurements gridSet(const std::vector<double>& azimuths, const std::vector<double>& elevations) {
  SofaMeasurements m = smallSet();
  m.source = "grid-set";
  m.measurementCount = static_cast<int>(azimuths.size() * elevations.size());
  m.sourcePositions.clear();
  for (double el : elevations)
    for (double az : azimuths) m.sourcePositions.insert(m.sourcePositions.end(), {az, el, 1.0});
  m.impulseResponses.assign(std::size_t(m.measurementCount) * 2 * 8, 0.0f);
  for (int i = 0; i < m.measurementCount * 2; ++i) m.impulseResponses[std::size_t(i) * 8 + 2] = 1.0f;
  return m;
}

// Full rings leave gaps at both poles, and each is closed by one completed pole; an arc (a frontal
// set's rows span 120 degrees of azimuth) surrounds no pole, and nothing is added.
TEST(HrirSet, OnlyRingsAroundAPoleAreCompleted) {
  const HrirSet rings = HrirSet::fromMeasurements(gridSet({0, 60, 120, 180, 240, 300}, {-30, 0, 30}), 44100);
  ASSERT_EQ(rings.directionCount(), rings.measurementCount() + 2);
  EXPECT_LT((rings.direction(rings.measurementCount()) - Vec3(0, 0, -1)).norm(), 1e-15);
  EXPECT_LT((rings.direction(rings.measurementCount() + 1) - Vec3(0, 0, 1)).norm(), 1e-15);
  const DirectionWeights up = rings.weights(Vec3(0, 0, 1));
  ASSERT_EQ(up.count, 1);
  EXPECT_EQ(up.index[0], rings.measurementCount() + 1);
  const HrirSet arc = HrirSet::fromMeasurements(gridSet({-60, -30, 0, 30, 60}, {-30, 0, 30}), 44100);
  EXPECT_EQ(arc.directionCount(), arc.measurementCount());
  // Straight down is then blended from measurements only, as the hull's facets give it.
  const DirectionWeights down = arc.weights(Vec3(0, 0, -1));
  for (int k = 0; k < down.count; ++k) EXPECT_LT(down.index[k], arc.measurementCount());
}

TEST(HrirSet, DataDelayIsFoldedIn) {
  SofaMeasurements m = smallSet();
  m.delaysSamples = {3, 5};  // I,R: left receiver 3 samples, right 5
  const HrirSet set = HrirSet::fromMeasurements(m, 44100);
  EXPECT_EQ(set.length(), 8 + 5);
  EXPECT_EQ(set.hrir(0, Ear::Left)[5], 1.0f);
  EXPECT_EQ(set.hrir(0, Ear::Right)[7], 1.0f);
  EXPECT_NEAR(set.aligned(0, Ear::Right).delaySamples, 6.1, 1e-9);  // 10 % of the peak between samples 6 and 7
}

}  // namespace
}  // namespace bv::hrtf

#include "bv/hrtf/hrir_set.h"

#include <mysofa.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <utility>

#include "bv/core/check.h"
#include "bv/core/config.h"
#include "bv/core/error.h"
#include "bv/core/fs.h"

namespace bv::hrtf {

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
    node.fail("sample_rate_hz", "sample rate " + std::to_string(o.sampleRateHz) + " Hz out of range",
              "8000 .. 768000");
  return o;
}

// ---------------------------------------------------------------------------------------------
// Band-limited interpolation

namespace {

constexpr int kSincZeroCrossings = 32;  // one side
constexpr double kKaiserBeta = 8.6;     // about -90 dB side lobes

// The window tabulated over |t| in [0, 1] and interpolated linearly: the error (about 1e-7 of
// the peak) is below float resolution, and it saves a Bessel series per filter tap.
double kaiser(double t) {
  constexpr int kTable = 8192;
  static const std::vector<double> table = [] {
    std::vector<double> v(kTable + 2);
    for (int i = 0; i <= kTable + 1; ++i) v[i] = kaiserWindow(std::min(1.0, double(i) / kTable), kKaiserBeta);
    return v;
  }();
  const double x = std::abs(t) * kTable;
  if (x >= kTable) return 0.0;
  const int i = static_cast<int>(x);
  const double f = x - i;
  return table[i] + f * (table[i + 1] - table[i]);
}

double sinc(double x) {
  if (std::abs(x) < 1e-12) return 1.0;
  const double px = kPi * x;
  return std::sin(px) / px;
}

}  // namespace

void resampleImpulseResponse(const float* in, int inCount, double inputRateHz, double outputRateHz,
                             double delayInputSamples, float* out, int outCount) {
  BV_CHECK_GT(inputRateHz, 0.0);
  BV_CHECK_GT(outputRateHz, 0.0);
  const double step = inputRateHz / outputRateHz;  // input samples per output sample
  const double cutoff = std::min(1.0, outputRateHz / inputRateHz);  // of the input Nyquist
  const double halfWidth = kSincZeroCrossings / cutoff;             // input samples
  // Keeping the frequency response: each output sample stands for `step` input samples.
  const double gain = step * cutoff;
  // With one input sample per output sample every output uses the same taps: compute them once.
  const bool sameGrid = step == 1.0;
  const double frac0 = -delayInputSamples - std::floor(-delayInputSamples);
  std::vector<double> taps;
  if (sameGrid && frac0 > 1e-9 && frac0 < 1.0 - 1e-9) {
    for (int j = -kSincZeroCrossings; j <= kSincZeroCrossings; ++j) {
      const double x = frac0 - j;  // t - k for k = floor(t) + j
      taps.push_back(sinc(x) * kaiser(x / halfWidth));
    }
  }
  for (int m = 0; m < outCount; ++m) {
    const double t = m * step - delayInputSamples;
    if (!taps.empty()) {
      // The taps that fall inside the input, in the same order as the full sum (the others add nothing).
      const long base = static_cast<long>(std::floor(t));
      const long jlo = std::max<long>(-kSincZeroCrossings, -base);
      const long jhi = std::min<long>(kSincZeroCrossings, inCount - 1 - base);
      double acc = 0.0;
      for (long j = jlo; j <= jhi; ++j) acc += in[base + j] * taps[j + kSincZeroCrossings];
      out[m] = static_cast<float>(acc * gain);
      continue;
    }
    const double nearest = std::round(t);
    if (std::abs(t - nearest) < 1e-9 && cutoff == 1.0) {
      // On the input grid the sinc is a unit impulse: copy exactly.
      const long k = static_cast<long>(nearest);
      out[m] = (k >= 0 && k < inCount) ? static_cast<float>(in[k] * gain) : 0.0f;
      continue;
    }
    const long lo = std::max<long>(0, static_cast<long>(std::ceil(t - halfWidth)));
    const long hi = std::min<long>(inCount - 1, static_cast<long>(std::floor(t + halfWidth)));
    double acc = 0.0;
    for (long k = lo; k <= hi; ++k) {
      const double x = t - double(k);
      acc += in[k] * sinc(cutoff * x) * kaiser(x / halfWidth);
    }
    out[m] = static_cast<float>(acc * gain);
  }
}

double onsetSamples(const float* h, int count, double fractionOfPeak) {
  double peak = 0.0;
  for (int n = 0; n < count; ++n) peak = std::max(peak, double(std::abs(h[n])));
  if (peak == 0.0) return 0.0;
  const double threshold = fractionOfPeak * peak;
  for (int n = 0; n < count; ++n) {
    const double a = std::abs(h[n]);
    if (a >= threshold) {
      if (n == 0) return 0.0;
      const double b = std::abs(h[n - 1]);
      return (n - 1) + (threshold - b) / (a - b);
    }
  }
  return 0.0;
}

// ---------------------------------------------------------------------------------------------
// Direction search structure: the convex hull of the measured directions (their spherical
// Delaunay triangulation), or a circle when all directions lie in one plane.

namespace {

struct Face {
  std::array<int, 3> v;
  Vec3 normal;
  double offset;  // normal . x = offset on the face plane
  bool alive = true;
};

Face makeFace(const std::vector<Vec3>& p, int a, int b, int c) {
  Face f;
  f.v = {a, b, c};
  f.normal = (p[b] - p[a]).cross(p[c] - p[a]);
  const double n = f.normal.norm();
  if (n > 0.0) f.normal /= n;
  f.offset = f.normal.dot(p[a]);
  return f;
}

}  // namespace

struct HrirSet::Impl {
  std::string source;
  int sampleRateHz = 0;
  int length = 0;
  std::vector<Vec3> directions;  // [measurement]
  // [measurement][ear][sample], length `length`.
  std::vector<float> raw;
  std::vector<float> alignedSamples;
  std::vector<double> delays;  // [measurement][ear], samples

  // Convex hull (mode Hull) or circle (mode Circle); Nearest when the directions span less.
  enum class Mode { Hull, Circle, Nearest } mode = Mode::Nearest;
  std::vector<Face> faces;                     // alive faces only, after build
  std::vector<std::vector<int>> facesOfVertex;  // [measurement] -> face indices
  Vec3 circleNormal = Vec3::UnitZ(), circleU = Vec3::UnitX(), circleV = Vec3::UnitY();
  std::vector<std::pair<double, int>> circleAngles;  // sorted (angle, measurement)

  const float* rawPtr(int m, int ear) const { return raw.data() + (std::size_t(m) * 2 + ear) * length; }
  const float* alignedPtr(int m, int ear) const {
    return alignedSamples.data() + (std::size_t(m) * 2 + ear) * length;
  }

  void buildSearch();
  void buildHull(const std::vector<int>& unique, int i0, int i1, int i2, int i3);
  void buildCircle(const std::vector<int>& unique, int i0, int i1, int i2);
  int nearest(const Vec3& q) const;
  DirectionWeights weights(const Vec3& q) const;
};

int HrirSet::Impl::nearest(const Vec3& q) const {
  int best = 0;
  double bestDot = -2.0;
  for (int m = 0; m < static_cast<int>(directions.size()); ++m) {
    const double d = directions[m].dot(q);
    if (d > bestDot) {
      bestDot = d;
      best = m;
    }
  }
  return best;
}

void HrirSet::Impl::buildSearch() {
  // Distinct directions only (sets with several radii repeat directions); the first one stands.
  std::vector<int> unique;
  for (int m = 0; m < static_cast<int>(directions.size()); ++m) {
    bool dup = false;
    for (int u : unique)
      if (directions[u].dot(directions[m]) > 1.0 - 1e-12) {
        dup = true;
        break;
      }
    if (!dup) unique.push_back(m);
  }
  mode = Mode::Nearest;
  if (unique.size() < 3) return;
  const auto& p = directions;
  const int i0 = unique[0];
  int i1 = -1;
  double best = 1e-9;
  for (int u : unique)
    if ((p[u] - p[i0]).norm() > best) best = (p[u] - p[i0]).norm(), i1 = u;
  if (i1 < 0) return;
  int i2 = -1;
  best = 1e-9;
  const Vec3 axis = (p[i1] - p[i0]).normalized();
  for (int u : unique) {
    const double d = (p[u] - p[i0]).cross(axis).norm();
    if (d > best) best = d, i2 = u;
  }
  if (i2 < 0) return;
  int i3 = -1;
  best = 1e-9;
  const Vec3 n = (p[i1] - p[i0]).cross(p[i2] - p[i0]).normalized();
  for (int u : unique) {
    const double d = std::abs(n.dot(p[u] - p[i0]));
    if (d > best) best = d, i3 = u;
  }
  if (i3 < 0) {
    buildCircle(unique, i0, i1, i2);
  } else {
    buildHull(unique, i0, i1, i2, i3);
  }
}

void HrirSet::Impl::buildCircle(const std::vector<int>& unique, int i0, int i1, int i2) {
  const auto& p = directions;
  mode = Mode::Circle;
  circleNormal = (p[i1] - p[i0]).cross(p[i2] - p[i0]).normalized();
  // Centre of the circle the points lie on: their plane's closest point to the origin.
  const Vec3 centre = circleNormal.dot(p[i0]) * circleNormal;
  circleU = (p[i0] - centre).normalized();
  circleV = circleNormal.cross(circleU);
  circleAngles.clear();
  for (int u : unique) {
    const Vec3 r = p[u] - centre;
    circleAngles.emplace_back(std::atan2(r.dot(circleV), r.dot(circleU)), u);
  }
  std::sort(circleAngles.begin(), circleAngles.end());
}

void HrirSet::Impl::buildHull(const std::vector<int>& unique, int i0, int i1, int i2, int i3) {
  const auto& p = directions;
  mode = Mode::Hull;
  constexpr double kEps = 1e-10;
  faces.clear();
  const Vec3 inside = 0.25 * (p[i0] + p[i1] + p[i2] + p[i3]);
  auto addOriented = [&](int a, int b, int c) {
    Face f = makeFace(p, a, b, c);
    if (f.normal.dot(inside) - f.offset > 0.0) f = makeFace(p, a, c, b);
    faces.push_back(f);
  };
  addOriented(i0, i1, i2);
  addOriented(i0, i1, i3);
  addOriented(i0, i2, i3);
  addOriented(i1, i2, i3);
  for (int u : unique) {
    if (u == i0 || u == i1 || u == i2 || u == i3) continue;
    std::map<std::pair<int, int>, int> edges;  // directed edges of visible faces
    bool anyVisible = false;
    for (auto& f : faces) {
      if (!f.alive || f.normal.dot(p[u]) - f.offset <= kEps) continue;
      f.alive = false;
      anyVisible = true;
      for (int k = 0; k < 3; ++k) edges[{f.v[k], f.v[(k + 1) % 3]}] = 1;
    }
    if (!anyVisible) continue;  // inside the hull: not a vertex (cannot happen for distinct unit vectors)
    for (const auto& e : edges) {
      if (edges.count({e.first.second, e.first.first})) continue;  // interior edge of the visible region
      faces.push_back(makeFace(p, e.first.first, e.first.second, u));
    }
  }
  faces.erase(std::remove_if(faces.begin(), faces.end(), [](const Face& f) { return !f.alive; }), faces.end());
  facesOfVertex.assign(p.size(), {});
  for (int f = 0; f < static_cast<int>(faces.size()); ++f)
    for (int v : faces[f].v) facesOfVertex[v].push_back(f);
}

DirectionWeights HrirSet::Impl::weights(const Vec3& qIn) const {
  const Vec3 q = qIn.normalized();
  DirectionWeights w;
  const int nearestIndex = nearest(q);
  w.index = {nearestIndex, nearestIndex, nearestIndex};
  w.weight = {1.0, 0.0, 0.0};
  w.count = 1;
  if (mode == Mode::Nearest) return w;
  if (mode == Mode::Circle) {
    const double proj = q.dot(circleU) * q.dot(circleU) + q.dot(circleV) * q.dot(circleV);
    if (proj < 1e-18) return w;
    const double a = std::atan2(q.dot(circleV), q.dot(circleU));
    const std::size_t n = circleAngles.size();
    std::size_t hi = std::upper_bound(circleAngles.begin(), circleAngles.end(), std::make_pair(a, 1 << 30)) -
                     circleAngles.begin();
    const std::size_t lo = (hi + n - 1) % n;
    hi %= n;
    double span = circleAngles[hi].first - circleAngles[lo].first;
    double off = a - circleAngles[lo].first;
    if (span <= 0.0) span += 2.0 * kPi;
    if (off < 0.0) off += 2.0 * kPi;
    const double t = std::clamp(off / span, 0.0, 1.0);
    w.index = {circleAngles[lo].second, circleAngles[hi].second, circleAngles[hi].second};
    w.weight = {1.0 - t, t, 0.0};
    w.count = 2;
    return w;
  }
  // Barycentric coordinates of the ray q in a face: q = a v0 + b v1 + c v2.
  auto bary = [&](const Face& f, std::array<double, 3>& out) {
    const Vec3& a = directions[f.v[0]];
    const Vec3& b = directions[f.v[1]];
    const Vec3& c = directions[f.v[2]];
    const double det = a.dot(b.cross(c));
    if (!(det > 0.0)) return -1e300;
    out = {q.dot(b.cross(c)) / det, q.dot(c.cross(a)) / det, q.dot(a.cross(b)) / det};
    return std::min({out[0], out[1], out[2]});
  };
  constexpr double kInside = -1e-12;
  int bestFace = -1;
  double bestMin = -1e300;
  std::array<double, 3> bestB{};
  auto consider = [&](int fi) {
    std::array<double, 3> b{};
    const double mn = bary(faces[fi], b);
    if (mn > bestMin) bestMin = mn, bestFace = fi, bestB = b;
  };
  for (int fi : facesOfVertex[nearestIndex]) consider(fi);
  if (bestMin < kInside)
    for (int fi = 0; fi < static_cast<int>(faces.size()); ++fi) consider(fi);
  if (bestFace < 0) return w;
  // Outside every facet's cone (directions far from a partial-sphere set): clamp to the closest.
  double sum = 0.0;
  for (double& b : bestB) {
    b = std::max(b, 0.0);
    sum += b;
  }
  if (!(sum > 0.0)) return w;
  w.count = 0;
  for (int k = 0; k < 3; ++k) {
    const double wk = bestB[k] / sum;
    if (wk <= 1e-12) continue;
    w.index[w.count] = faces[bestFace].v[k];
    w.weight[w.count] = wk;
    ++w.count;
  }
  for (int k = w.count; k < 3; ++k) w.index[k] = w.index[0], w.weight[k] = 0.0;
  return w;
}

// ---------------------------------------------------------------------------------------------
// Loading

namespace {

// Move-only owner of a libmysofa HRTF structure.
class SofaHandle {
 public:
  explicit SofaHandle(MYSOFA_HRTF* h) : h_(h) {}
  ~SofaHandle() {
    if (h_) mysofa_free(h_);
  }
  SofaHandle(SofaHandle&& o) noexcept : h_(std::exchange(o.h_, nullptr)) {}
  SofaHandle& operator=(SofaHandle&& o) noexcept {
    if (this != &o) {
      if (h_) mysofa_free(h_);
      h_ = std::exchange(o.h_, nullptr);
    }
    return *this;
  }
  SofaHandle(const SofaHandle&) = delete;
  SofaHandle& operator=(const SofaHandle&) = delete;
  MYSOFA_HRTF* get() const { return h_; }
  MYSOFA_HRTF* operator->() const { return h_; }

 private:
  MYSOFA_HRTF* h_;
};

std::string attribute(MYSOFA_ATTRIBUTE* list, const char* name) {
  for (MYSOFA_ATTRIBUTE* a = list; a; a = a->next)
    if (a->name && std::strcmp(a->name, name) == 0) return a->value ? a->value : "";
  return "";
}

std::string loadErrorText(int err) {
  switch (err) {
    case MYSOFA_INVALID_FORMAT: return "not a SOFA file (no valid HDF5/netCDF-4 structure; truncated or another format)";
    case MYSOFA_UNSUPPORTED_FORMAT: return "unsupported SOFA/HDF5 feature";
    case MYSOFA_NO_MEMORY: return "out of memory while reading";
    case MYSOFA_READ_ERROR: return "read error";
    default: return "libmysofa error " + std::to_string(err);
  }
}

std::string checkErrorText(int err, MYSOFA_HRTF* h) {
  switch (err) {
    case MYSOFA_INVALID_ATTRIBUTES:
      return "not a SimpleFreeFieldHRIR file: Conventions='" + attribute(h->attributes, "Conventions") +
             "', SOFAConventions='" + attribute(h->attributes, "SOFAConventions") + "', DataType='" +
             attribute(h->attributes, "DataType") + "', RoomType='" + attribute(h->attributes, "RoomType") + "'";
    case MYSOFA_INVALID_DIMENSIONS:
      return "wrong dimensions: C=" + std::to_string(h->C) + " I=" + std::to_string(h->I) +
             " E=" + std::to_string(h->E) + " R=" + std::to_string(h->R);
    case MYSOFA_INVALID_DIMENSION_LIST: return "ListenerView has a dimension list other than I,C or M,C";
    case MYSOFA_INVALID_FORMAT: return "ListenerView is not +x (the listener must face the x axis)";
    case MYSOFA_INVALID_COORDINATE_TYPE: return "ListenerView has an unknown coordinate type";
    case MYSOFA_ONLY_EMITTER_WITH_ECI_SUPPORTED: return "EmitterPosition must be one emitter at the origin (E,C,I)";
    case MYSOFA_ONLY_DELAYS_WITH_IR_OR_MR_SUPPORTED: return "Data.Delay must have dimensions I,R or M,R";
    case MYSOFA_ONLY_THE_SAME_SAMPLING_RATE_SUPPORTED: return "Data.SamplingRate must be one value (dimension I)";
    case MYSOFA_RECEIVERS_WITH_RCI_SUPPORTED: return "ReceiverPosition must have dimensions R,C,I";
    case MYSOFA_RECEIVERS_WITH_CARTESIAN_SUPPORTED: return "ReceiverPosition must be cartesian";
    case MYSOFA_INVALID_RECEIVER_POSITIONS: return "receivers must sit at (0, +-y, 0), left ear at +y";
    case MYSOFA_ONLY_SOURCES_WITH_MC_SUPPORTED: return "SourcePosition must have dimensions M,C";
    default: return "libmysofa check error " + std::to_string(err);
  }
}

[[noreturn]] void fail(const std::string& source, const std::string& field, const std::string& message,
                       const std::string& expected = "") {
  throw InputError(message, {source, field, expected});
}

SofaMeasurements readSofa(const std::string& path) {
  if (!fileExists(path))
    fail(path, "", "HRTF file not found",
         "a SOFA file (set hrtf.sofa_path; Debian ships " + std::string(kDefaultSofaPath) + " in the package " +
             kDefaultSofaPackage + ")");
  int err = 0;
  SofaHandle h(mysofa_load(path.c_str(), &err));
  if (!h.get() || err != MYSOFA_OK) fail(path, "", loadErrorText(err));
  // Checks conventions, dimensions C, I, E, R and the orientation (ListenerView +x).
  err = mysofa_check(h.get());
  if (err != MYSOFA_OK) fail(path, "", checkErrorText(err, h.get()), "SOFA SimpleFreeFieldHRIR");

  // mysofa_check does not look at ListenerUp; the rig frame needs it to be +z.
  if (h->ListenerUp.values && h->ListenerUp.elements >= 3) {
    const float* u = h->ListenerUp.values;
    const std::string type = attribute(h->ListenerUp.attributes, "Type");
    const bool ok = type == "spherical" ? (std::abs(u[1] - 90.0f) < 1e-4f)
                                        : (std::abs(u[0]) < 1e-6f && std::abs(u[1]) < 1e-6f && u[2] > 0.0f);
    if (!ok) fail(path, "ListenerUp", "the listener's up vector is not +z", "(0, 0, 1)");
  }

  SofaMeasurements m;
  m.source = path;
  m.measurementCount = static_cast<int>(h->M);
  m.receiverCount = static_cast<int>(h->R);
  m.sampleCount = static_cast<int>(h->N);
  const std::size_t M = h->M, R = h->R, N = h->N;
  if (h->DataSamplingRate.elements != 1 || !h->DataSamplingRate.values)
    fail(path, "Data.SamplingRate", "expected one sampling rate, found " + std::to_string(h->DataSamplingRate.elements));
  const std::string rateUnits = attribute(h->DataSamplingRate.attributes, "Units");
  if (!rateUnits.empty() && rateUnits != "hertz")
    fail(path, "Data.SamplingRate", "unsupported units '" + rateUnits + "'", "hertz");
  m.sampleRateHz = h->DataSamplingRate.values[0];

  if (h->SourcePosition.elements != M * 3)
    fail(path, "SourcePosition", "has " + std::to_string(h->SourcePosition.elements) + " values",
         std::to_string(M * 3) + " (M x C)");
  const std::string type = attribute(h->SourcePosition.attributes, "Type");
  if (type == "spherical") {
    m.sourceType = SofaCoordinateType::Spherical;
  } else if (type == "cartesian") {
    m.sourceType = SofaCoordinateType::Cartesian;
  } else {
    fail(path, "SourcePosition", "unknown coordinate type '" + type + "'", "spherical or cartesian");
  }
  m.sourcePositions.assign(h->SourcePosition.values, h->SourcePosition.values + M * 3);

  if (h->ListenerPosition.values && h->ListenerPosition.elements >= 3) {
    if (attribute(h->ListenerPosition.attributes, "Type") == "spherical")
      fail(path, "ListenerPosition", "spherical listener position not supported", "cartesian");
    const bool perMeasurement = h->ListenerPosition.elements == M * 3 && M > 1;
    for (std::size_t i = 0; perMeasurement && i < M; ++i)
      for (int c = 0; c < 3; ++c)
        if (h->ListenerPosition.values[i * 3 + c] != h->ListenerPosition.values[c])
          fail(path, "ListenerPosition", "listener moves between measurements", "one listener position");
    m.listenerPosition = {h->ListenerPosition.values[0], h->ListenerPosition.values[1], h->ListenerPosition.values[2]};
  }

  // R,C,I (checked by mysofa_check; R,C,M with constant values is accepted there too).
  if (h->ReceiverPosition.elements == R * 3) {
    m.receiverPositions.assign(h->ReceiverPosition.values, h->ReceiverPosition.values + R * 3);
  } else if (h->ReceiverPosition.elements == R * 3 * M) {
    for (std::size_t i = 0; i < R * 3; ++i) m.receiverPositions.push_back(h->ReceiverPosition.values[i * M]);
  } else {
    fail(path, "ReceiverPosition", "has " + std::to_string(h->ReceiverPosition.elements) + " values",
         std::to_string(R * 3) + " (R x C)");
  }

  if (h->DataIR.elements != M * R * N || !h->DataIR.values)
    fail(path, "Data.IR", "has " + std::to_string(h->DataIR.elements) + " values",
         std::to_string(M * R * N) + " (M x R x N)");
  m.impulseResponses.assign(h->DataIR.values, h->DataIR.values + M * R * N);
  if (h->DataDelay.values && h->DataDelay.elements > 0)
    m.delaysSamples.assign(h->DataDelay.values, h->DataDelay.values + h->DataDelay.elements);
  return m;
}

}  // namespace

HrirSet::HrirSet(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
HrirSet::HrirSet(HrirSet&&) noexcept = default;
HrirSet& HrirSet::operator=(HrirSet&&) noexcept = default;
HrirSet::~HrirSet() = default;

HrirSet HrirSet::load(const HrirSetOptions& options) {
  return fromMeasurements(readSofa(options.sofaPath), options.sampleRateHz);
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
    fail(src, "ReceiverPosition", "cannot tell the ears apart (receiver y = " + std::to_string(y0) + ", " +
                                      std::to_string(y1) + ")",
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
      impl->directions[i] = rigDirectionFromSofa(
          {m.sourcePositions[i * 3], m.sourcePositions[i * 3 + 1], m.sourcePositions[i * 3 + 2]}, m.sourceType,
          m.listenerPosition);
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

const std::string& HrirSet::source() const { return impl_->source; }
int HrirSet::sampleRateHz() const { return impl_->sampleRateHz; }
int HrirSet::length() const { return impl_->length; }
int HrirSet::measurementCount() const { return static_cast<int>(impl_->directions.size()); }
const Vec3& HrirSet::direction(int m) const {
  BV_CHECK(m >= 0 && m < measurementCount());
  return impl_->directions[m];
}
const float* HrirSet::hrir(int m, Ear ear) const {
  BV_CHECK(m >= 0 && m < measurementCount());
  return impl_->rawPtr(m, static_cast<int>(ear));
}
AlignedHrir HrirSet::aligned(int m, Ear ear) const {
  BV_CHECK(m >= 0 && m < measurementCount());
  return {impl_->alignedPtr(m, static_cast<int>(ear)), impl_->delays[std::size_t(m) * 2 + static_cast<int>(ear)]};
}

int HrirSet::nearest(const Vec3& rigDirection) const { return impl_->nearest(rigDirection.normalized()); }
DirectionWeights HrirSet::weights(const Vec3& rigDirection) const { return impl_->weights(rigDirection); }

HrirPair HrirSet::nearestPair(const Vec3& rigDirection) const {
  const int m = nearest(rigDirection);
  HrirPair pair;
  for (int ear = 0; ear < kEarCount; ++ear) {
    const float* h = impl_->rawPtr(m, ear);
    pair.ears[ear].assign(h, h + impl_->length);
  }
  return pair;
}

std::array<double, kEarCount> HrirSet::interpolatedAligned(const Vec3& rigDirection,
                                                            std::array<std::vector<float>, kEarCount>& alignedOut) const {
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

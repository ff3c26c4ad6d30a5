#pragma once
// What the parts of HrirSet share (hrtf/src: hrir_set.cpp builds the set and interpolates,
// sofa_reader.cpp reads a SOFA file, direction_search.cpp finds the measured directions around a
// direction, hrir_resample.cpp resamples): the set's storage and search structure, and the error
// of bad input.
#include <array>
#include <string>
#include <utility>
#include <vector>

#include "bv/core/error.h"
#include "bv/hrtf/hrir_set.h"

namespace bv::hrtf {
namespace detail {

// A facet of the convex hull of the measured directions.
struct Face {
  std::array<int, 3> v;
  Vec3 normal;
  double offset;  // normal . x = offset on the face plane
};

[[noreturn]] inline void fail(const std::string& source, const std::string& field, const std::string& message,
                              const std::string& expected = "") {
  throw InputError(message, {source, field, expected});
}

// Reads a SOFA file's measurements and validates the file (load()'s errors, naming `path`).
SofaMeasurements readSofa(const std::string& path);

}  // namespace detail

struct HrirSet::Impl {
  std::string source;
  int sampleRateHz = 0;
  int length = 0;
  // [measurement], then the completed poles (completePoles): `measured` of them are measured.
  std::vector<Vec3> directions;
  int measured = 0;
  // [measurement][ear][sample], length `length`.
  std::vector<float> raw;
  std::vector<float> alignedSamples;  // [direction][ear][sample], the completed poles too
  std::vector<double> delays;         // [direction][ear], samples

  // Convex hull (mode Hull) or circle (mode Circle); Nearest when the directions span less.
  enum class Mode { Hull, Circle, Nearest } mode = Mode::Nearest;
  std::vector<detail::Face> faces;              // alive faces only, after build
  std::vector<std::vector<int>> facesOfVertex;  // [measurement] -> face indices
  Vec3 circleNormal = Vec3::UnitZ(), circleU = Vec3::UnitX(), circleV = Vec3::UnitY();
  std::vector<std::pair<double, int>> circleAngles;  // sorted (angle, measurement)

  const float* rawPtr(int m, int ear) const { return raw.data() + (std::size_t(m) * 2 + ear) * length; }
  const float* alignedPtr(int m, int ear) const { return alignedSamples.data() + (std::size_t(m) * 2 + ear) * length; }

  void buildSearch();
  void buildHull(const std::vector<int>& unique);
  void completePoles(std::vector<int>& unique);
  void buildCircle(const std::vector<int>& unique, int i0, int i1, int i2);
  int nearest(const Vec3& q) const;
  DirectionWeights weights(const Vec3& q) const;
};

}  // namespace bv::hrtf

// Reading a SOFA file (AES69, SimpleFreeFieldHRIR) through libmysofa into SofaMeasurements.
#include <mysofa.h>

#include <cmath>
#include <cstring>
#include <string>
#include <utility>

#include "bv/core/fs.h"

#include "hrir_set_detail.h"

namespace bv::hrtf::detail {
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
    case MYSOFA_INVALID_FORMAT:
      return "not a SOFA file (no valid HDF5/netCDF-4 structure; truncated or another format)";
    case MYSOFA_UNSUPPORTED_FORMAT:
      return "unsupported SOFA/HDF5 feature";
    case MYSOFA_NO_MEMORY:
      return "out of memory while reading";
    case MYSOFA_READ_ERROR:
      return "read error";
    default:
      return "libmysofa error " + std::to_string(err);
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
    case MYSOFA_INVALID_DIMENSION_LIST:
      return "ListenerView has a dimension list other than I,C or M,C";
    case MYSOFA_INVALID_FORMAT:
      return "ListenerView is not +x (the listener must face the x axis)";
    case MYSOFA_INVALID_COORDINATE_TYPE:
      return "ListenerView has an unknown coordinate type";
    case MYSOFA_ONLY_EMITTER_WITH_ECI_SUPPORTED:
      return "EmitterPosition must be one emitter at the origin (E,C,I)";
    case MYSOFA_ONLY_DELAYS_WITH_IR_OR_MR_SUPPORTED:
      return "Data.Delay must have dimensions I,R or M,R";
    case MYSOFA_ONLY_THE_SAME_SAMPLING_RATE_SUPPORTED:
      return "Data.SamplingRate must be one value (dimension I)";
    case MYSOFA_RECEIVERS_WITH_RCI_SUPPORTED:
      return "ReceiverPosition must have dimensions R,C,I";
    case MYSOFA_RECEIVERS_WITH_CARTESIAN_SUPPORTED:
      return "ReceiverPosition must be cartesian";
    case MYSOFA_INVALID_RECEIVER_POSITIONS:
      return "receivers must sit at (0, +-y, 0), left ear at +y";
    case MYSOFA_ONLY_SOURCES_WITH_MC_SUPPORTED:
      return "SourcePosition must have dimensions M,C";
    default:
      return "libmysofa check error " + std::to_string(err);
  }
}

}  // namespace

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
    fail(path, "Data.SamplingRate",
         "expected one sampling rate, found " + std::to_string(h->DataSamplingRate.elements));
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

}  // namespace bv::hrtf::detail

#pragma once
// Embree 3 behind a narrow, batch ray interface: the acoustic renderer and the camera trace rays
// through RayTracer only, so neither depends on how rays are traced.
//
// Ownership: EmbreeDevice and RayTracer are move-only owners of an RTCDevice / RTCScene. A
// RayTracer reads the vertex and index buffers of the bv::scenes::Scene it was built from in place
// (no copy; Scene::vertices has the 16-byte stride Embree's SSE loads need), so the caller promises
// that the Scene outlives the RayTracer and is not modified while it exists.
// Thread safety: closestHits() and occluded() are const and may run concurrently from any thread.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "bv/core/math.h"
#include "bv/scenes/scene.h"

namespace bv::sim {

// One Embree device with an error callback that records Embree's messages; a failure of an Embree
// call (out of memory, invalid argument) is turned into a bv::Error by the next check().
class EmbreeDevice {
 public:
  // `config`: Embree's device configuration string ("" for defaults, e.g. "threads=2").
  explicit EmbreeDevice(const std::string& config = "");
  ~EmbreeDevice();
  EmbreeDevice(EmbreeDevice&&) noexcept;
  EmbreeDevice& operator=(EmbreeDevice&&) noexcept;
  EmbreeDevice(const EmbreeDevice&) = delete;
  EmbreeDevice& operator=(const EmbreeDevice&) = delete;

  // Throws bv::Error with Embree's message if an error was reported since the last check.
  void check(const char* what) const;
  void* handle() const;  // the RTCDevice

  struct State;  // opaque (the error callback's target)

 private:
  std::unique_ptr<State> state_;
};

// A ray for the batch interface: world frame, metres. `direction` need not be normalised; t is
// measured in units of |direction|.
struct TraceRay {
  Vec3f origin = Vec3f::Zero();
  Vec3f direction = Vec3f::UnitX();
  float tNear = 0.0f;
  float tFar = std::numeric_limits<float>::infinity();
};

// The closest hit of a TraceRay. triangle == kNoHit when the ray hit nothing in [tNear, tFar].
struct TraceHit {
  static constexpr std::uint32_t kNoHit = 0xffffffffu;
  float t = std::numeric_limits<float>::infinity();
  std::uint32_t triangle = kNoHit;        // index into Scene::triangles
  Vec3f geometricNormal = Vec3f::Zero();  // unnormalised, right-hand rule over the vertex order
  float u = 0.0f, v = 0.0f;               // barycentric coordinates of the hit
  bool hit() const { return triangle != kNoHit; }
};

class RayTracer {
 public:
  // Builds the BVH over `scene` (robust, watertight traversal so rays do not leak through shared
  // edges of a closed room). `scene` must outlive this object (see the ownership note above).
  RayTracer(const EmbreeDevice& device, const scenes::Scene& scene);
  ~RayTracer();
  RayTracer(RayTracer&&) noexcept;
  RayTracer& operator=(RayTracer&&) noexcept;
  RayTracer(const RayTracer&) = delete;
  RayTracer& operator=(const RayTracer&) = delete;

  const scenes::Scene& scene() const { return *scene_; }

  // hits[i] = closest hit of rays[i], for i < count. coherent: the rays share an origin and run in
  // neighbouring directions (a camera row), and Embree may trace them as packets.
  void closestHits(const TraceRay* rays, TraceHit* hits, std::size_t count, bool coherent = false) const;
  // blocked[i] = 1 when anything lies on rays[i] within [tNear, tFar], else 0.
  void occluded(const TraceRay* rays, std::uint8_t* blocked, std::size_t count) const;

  // Single-ray conveniences (same semantics as a batch of one).
  TraceHit closestHit(const TraceRay& ray) const;
  bool occluded(const TraceRay& ray) const;
  // True when nothing blocks the open segment (from + eps, to - eps), eps in metres.
  bool segmentClear(const Vec3& from, const Vec3& to, double eps) const;
  // Distance from p to the nearest point of any triangle, or maxDistance when none lies closer
  // (an Embree point query within that radius; the distance itself is computed in double).
  double nearestSurfaceDistance(const Vec3& p, double maxDistance) const;

 private:
  const scenes::Scene* scene_ = nullptr;
  const EmbreeDevice* device_ = nullptr;
  void* rtcScene_ = nullptr;  // RTCScene
};

}  // namespace bv::sim

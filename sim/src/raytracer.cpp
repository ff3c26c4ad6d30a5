#include "bv/sim/raytracer.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <utility>

#include "bv/core/check.h"
#include "bv/core/error.h"

namespace bv::sim {

struct EmbreeDevice::State {
  RTCDevice device = nullptr;
  mutable std::mutex mutex;
  mutable std::string lastError;  // guarded by mutex; written by Embree's error callback
};

namespace {

// Embree's error codes (rtcore_device.h) in words.
std::string errorName(RTCError code) {
  switch (code) {
    case RTC_ERROR_NONE:
      return "no error";
    case RTC_ERROR_INVALID_ARGUMENT:
      return "invalid argument";
    case RTC_ERROR_INVALID_OPERATION:
      return "invalid operation";
    case RTC_ERROR_OUT_OF_MEMORY:
      return "out of memory";
    case RTC_ERROR_UNSUPPORTED_CPU:
      return "this CPU is not supported (Embree needs SSE2 at least)";
    case RTC_ERROR_CANCELLED:
      return "cancelled";
    default:
      return "unknown error (code " + std::to_string(static_cast<int>(code)) + ")";
  }
}

void embreeErrorCallback(void* userPtr, RTCError code, const char* message) {
  auto* state = static_cast<EmbreeDevice::State*>(userPtr);
  std::lock_guard<std::mutex> lock(state->mutex);
  if (!state->lastError.empty()) state->lastError += "; ";
  state->lastError += errorName(code) + ": " + (message ? message : "");
}

// Embree processes streams of rays in chunks; this size keeps the chunk on the stack.
constexpr std::size_t kChunk = 64;

void toEmbree(const TraceRay& in, RTCRay& out) {
  out.org_x = in.origin.x();
  out.org_y = in.origin.y();
  out.org_z = in.origin.z();
  out.dir_x = in.direction.x();
  out.dir_y = in.direction.y();
  out.dir_z = in.direction.z();
  out.tnear = in.tNear;
  out.tfar = in.tFar;
  out.time = 0.0f;
  out.mask = 0xffffffffu;
  out.id = 0;
  out.flags = 0;
}

// The point of triangle abc closest to p, by the Voronoi region of p (vertex, edge or face).
Vec3 closestPointOnTriangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + (d1 / (d1 - d3)) * ab;
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const double denom = va + vb + vc;
  if (!(denom > 0)) {  // degenerate (zero-area) triangle: the nearest of its three edges
    Vec3 best = a;
    for (const auto& [u, v] : {std::pair{a, b}, std::pair{b, c}, std::pair{c, a}}) {
      const Vec3 e = v - u;
      const double len2 = e.squaredNorm();
      const Vec3 q = len2 > 0 ? Vec3(u + std::clamp((p - u).dot(e) / len2, 0.0, 1.0) * e) : u;
      if ((q - p).squaredNorm() < (best - p).squaredNorm()) best = q;
    }
    return best;
  }
  return a + (vb / denom) * ab + (vc / denom) * ac;
}

struct NearestQuery {
  const scenes::Scene* scene;
  Vec3 point;
  double distance;
};

bool nearestCallback(RTCPointQueryFunctionArguments* args) {
  auto* q = static_cast<NearestQuery*>(args->userPtr);
  const scenes::Triangle& t = q->scene->triangles[args->primID];
  const Vec3 c =
      closestPointOnTriangle(q->point, q->scene->vertex(t[0]), q->scene->vertex(t[1]), q->scene->vertex(t[2]));
  const double d = (c - q->point).norm();
  if (!(d < q->distance)) return false;
  q->distance = d;
  // Shrink the query (rounded up, so the float radius never cuts off a closer triangle).
  args->query->radius = std::nextafter(static_cast<float>(d), std::numeric_limits<float>::infinity());
  return true;
}

}  // namespace

EmbreeDevice::EmbreeDevice(const std::string& config) : state_(std::make_unique<State>()) {
  state_->device = rtcNewDevice(config.empty() ? nullptr : config.c_str());
  if (!state_->device)
    throw Error("cannot create an Embree device" + (config.empty() ? std::string() : " (config '" + config + "')") +
                ": " + errorName(rtcGetDeviceError(nullptr)));
  rtcSetDeviceErrorFunction(state_->device, embreeErrorCallback, state_.get());
}

EmbreeDevice::~EmbreeDevice() {
  if (state_ && state_->device) rtcReleaseDevice(state_->device);
}
EmbreeDevice::EmbreeDevice(EmbreeDevice&&) noexcept = default;
EmbreeDevice& EmbreeDevice::operator=(EmbreeDevice&& other) noexcept {
  if (this != &other) {
    if (state_ && state_->device) rtcReleaseDevice(state_->device);
    state_ = std::move(other.state_);
  }
  return *this;
}

void EmbreeDevice::check(const char* what) const {
  std::lock_guard<std::mutex> lock(state_->mutex);
  if (state_->lastError.empty()) return;
  std::string message = "Embree error in " + std::string(what) + ": " + state_->lastError;
  state_->lastError.clear();
  throw Error(message);
}

void* EmbreeDevice::handle() const {
  return state_->device;
}

RayTracer::RayTracer(const EmbreeDevice& device, const scenes::Scene& scene) : scene_(&scene), device_(&device) {
  scene.checkConsistent();
  auto rtcDevice = static_cast<RTCDevice>(device.handle());
  RTCScene rtc = rtcNewScene(rtcDevice);
  rtcScene_ = rtc;
  rtcSetSceneFlags(rtc, RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(rtc, RTC_BUILD_QUALITY_HIGH);
  if (!scene.triangles.empty()) {
    RTCGeometry geometry = rtcNewGeometry(rtcDevice, RTC_GEOMETRY_TYPE_TRIANGLE);
    static_assert(sizeof(scenes::Vertex) == 16, "Embree reads vertices with 16-byte loads");
    static_assert(sizeof(scenes::Triangle) == 12, "index buffer is packed uint3");
    // Shared buffers: Embree reads the scene's arrays in place (lifetime promised by the caller).
    rtcSetSharedGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, scene.vertices.data(), 0,
                               sizeof(scenes::Vertex), scene.vertices.size());
    rtcSetSharedGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, scene.triangles.data(), 0,
                               sizeof(scenes::Triangle), scene.triangles.size());
    rtcCommitGeometry(geometry);
    rtcAttachGeometryByID(rtc, geometry, 0);
    rtcReleaseGeometry(geometry);  // the scene holds its own reference
  }
  rtcCommitScene(rtc);
  device.check("building the ray-tracing scene");
}

RayTracer::~RayTracer() {
  if (rtcScene_) rtcReleaseScene(static_cast<RTCScene>(rtcScene_));
}
RayTracer::RayTracer(RayTracer&& other) noexcept
    : scene_(other.scene_), device_(other.device_), rtcScene_(std::exchange(other.rtcScene_, nullptr)) {}
RayTracer& RayTracer::operator=(RayTracer&& other) noexcept {
  if (this != &other) {
    if (rtcScene_) rtcReleaseScene(static_cast<RTCScene>(rtcScene_));
    scene_ = other.scene_;
    device_ = other.device_;
    rtcScene_ = std::exchange(other.rtcScene_, nullptr);
  }
  return *this;
}

void RayTracer::closestHits(const TraceRay* rays, TraceHit* hits, std::size_t count, bool coherent) const {
  auto rtc = static_cast<RTCScene>(rtcScene_);
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
  RTCRayHit chunk[kChunk];
  for (std::size_t start = 0; start < count; start += kChunk) {
    const std::size_t n = std::min(kChunk, count - start);
    for (std::size_t i = 0; i < n; ++i) {
      toEmbree(rays[start + i], chunk[i].ray);
      chunk[i].hit.geomID = RTC_INVALID_GEOMETRY_ID;
      chunk[i].hit.primID = RTC_INVALID_GEOMETRY_ID;
      chunk[i].hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    }
    rtcIntersect1M(rtc, &context, chunk, static_cast<unsigned>(n), sizeof(RTCRayHit));
    for (std::size_t i = 0; i < n; ++i) {
      TraceHit& h = hits[start + i];
      const RTCRayHit& r = chunk[i];
      if (r.hit.geomID == RTC_INVALID_GEOMETRY_ID) {
        h = TraceHit{};
        continue;
      }
      h.t = r.ray.tfar;
      h.triangle = r.hit.primID;
      h.geometricNormal = Vec3f(r.hit.Ng_x, r.hit.Ng_y, r.hit.Ng_z);
      h.u = r.hit.u;
      h.v = r.hit.v;
    }
  }
}

void RayTracer::occluded(const TraceRay* rays, std::uint8_t* blocked, std::size_t count) const {
  auto rtc = static_cast<RTCScene>(rtcScene_);
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
  RTCRay chunk[kChunk];
  for (std::size_t start = 0; start < count; start += kChunk) {
    const std::size_t n = std::min(kChunk, count - start);
    for (std::size_t i = 0; i < n; ++i) toEmbree(rays[start + i], chunk[i]);
    rtcOccluded1M(rtc, &context, chunk, static_cast<unsigned>(n), sizeof(RTCRay));
    // Embree marks an occluded ray by setting tfar to -inf.
    for (std::size_t i = 0; i < n; ++i) blocked[start + i] = chunk[i].tfar < 0.0f ? 1 : 0;
  }
}

TraceHit RayTracer::closestHit(const TraceRay& ray) const {
  TraceHit hit;
  closestHits(&ray, &hit, 1);
  return hit;
}

bool RayTracer::occluded(const TraceRay& ray) const {
  std::uint8_t blocked = 0;
  occluded(&ray, &blocked, 1);
  return blocked != 0;
}

bool RayTracer::segmentClear(const Vec3& from, const Vec3& to, double eps) const {
  const Vec3 d = to - from;
  const double length = d.norm();
  if (length <= 2.0 * eps) return true;
  TraceRay ray;
  ray.origin = from.cast<float>();
  ray.direction = (d / length).cast<float>();
  ray.tNear = static_cast<float>(eps);
  ray.tFar = static_cast<float>(length - eps);
  return !occluded(ray);
}

double RayTracer::nearestSurfaceDistance(const Vec3& p, double maxDistance) const {
  BV_CHECK_GE(maxDistance, 0.0);
  NearestQuery q{scene_, p, maxDistance};
  RTCPointQuery query;
  query.x = static_cast<float>(p.x());
  query.y = static_cast<float>(p.y());
  query.z = static_cast<float>(p.z());
  query.time = 0.0f;
  // Rounded up, with a margin for the float position.
  query.radius = static_cast<float>(maxDistance * (1 + 1e-6) + 1e-6 * p.cwiseAbs().maxCoeff());
  RTCPointQueryContext context;
  rtcInitPointQueryContext(&context);
  rtcPointQuery(static_cast<RTCScene>(rtcScene_), &query, &context, nearestCallback, &q);
  return q.distance;
}

}  // namespace bv::sim

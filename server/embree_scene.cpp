#include "server/embree_scene.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

#include "shared/log.h"

namespace lw {
namespace {

const char* errorName(RTCError code) {
    switch (code) {
        case RTC_ERROR_NONE: return "RTC_ERROR_NONE";
        case RTC_ERROR_UNKNOWN: return "RTC_ERROR_UNKNOWN";
        case RTC_ERROR_INVALID_ARGUMENT: return "RTC_ERROR_INVALID_ARGUMENT";
        case RTC_ERROR_INVALID_OPERATION: return "RTC_ERROR_INVALID_OPERATION";
        case RTC_ERROR_OUT_OF_MEMORY: return "RTC_ERROR_OUT_OF_MEMORY";
        case RTC_ERROR_UNSUPPORTED_CPU: return "RTC_ERROR_UNSUPPORTED_CPU";
        case RTC_ERROR_CANCELLED: return "RTC_ERROR_CANCELLED";
    }
    return "RTC_ERROR_?";
}

// Registered once per device instead of checking after every call (CONVENTIONS.md, Embree/OIDN).
void onEmbreeError(void*, RTCError code, const char* message) { log::error("embree: {}: {}", errorName(code), message ? message : ""); }

void initRay(RTCRay& ray, const glm::vec3& o, const glm::vec3& d, float tMin, float tMax) {
    ray.org_x = o.x;
    ray.org_y = o.y;
    ray.org_z = o.z;
    ray.dir_x = d.x;
    ray.dir_y = d.y;
    ray.dir_z = d.z;
    ray.tnear = tMin;
    ray.tfar = tMax;
    ray.time = 0.0f;
    ray.mask = 0xFFFFFFFFu;  // PLATFORM-NOTES.md: mask, flags, time must be set on every ray
    ray.id = 0;
    ray.flags = 0;
}

}  // namespace

RtcDevice RtcDevice::create(const char* config) {
    RTCDevice d = rtcNewDevice(config);
    if (!d) throw std::runtime_error(fmt::format("embree: cannot create a device: {}", errorName(rtcGetDeviceError(nullptr))));
    rtcSetDeviceErrorFunction(d, onEmbreeError, nullptr);
    return RtcDevice(d);
}
RtcDevice& RtcDevice::operator=(RtcDevice&& o) noexcept {
    if (this != &o) {
        if (device_) rtcReleaseDevice(device_);
        device_ = o.device_;
        o.device_ = nullptr;
    }
    return *this;
}
RtcDevice::~RtcDevice() {
    if (device_) rtcReleaseDevice(device_);
}
RtcScene& RtcScene::operator=(RtcScene&& o) noexcept {
    if (this != &o) {
        if (scene_) rtcReleaseScene(scene_);
        scene_ = o.scene_;
        o.scene_ = nullptr;
    }
    return *this;
}
RtcScene::~RtcScene() {
    if (scene_) rtcReleaseScene(scene_);
}

EmbreeScene::EmbreeScene(const Scene& scene) : scene_(scene), device_(RtcDevice::create()) {
    const auto start = std::chrono::steady_clock::now();
    rtcScene_ = RtcScene(rtcNewScene(device_.handle()));
    rtcSetSceneBuildQuality(rtcScene_.handle(), RTC_BUILD_QUALITY_HIGH);
    for (size_t m = 0; m < scene.meshes.size(); ++m) {
        const Mesh& mesh = scene.meshes[m];
        RTCGeometry geom = rtcNewGeometry(device_.handle(), RTC_GEOMETRY_TYPE_TRIANGLE);
        // Shared buffers: Embree reads lw::Mesh's arrays in place. Embree may read 16 bytes past a
        // vertex, which is why the positions are copied into a padded buffer instead.
        auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                              3 * sizeof(float), mesh.positions.size()));
        for (size_t i = 0; i < mesh.positions.size(); ++i) {
            v[3 * i] = mesh.positions[i].x;
            v[3 * i + 1] = mesh.positions[i].y;
            v[3 * i + 2] = mesh.positions[i].z;
        }
        auto* idx = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                   3 * sizeof(uint32_t), mesh.triangleCount()));
        std::copy(mesh.indices.begin(), mesh.indices.end(), idx);
        rtcCommitGeometry(geom);
        const unsigned id = rtcAttachGeometry(rtcScene_.handle(), geom);
        rtcReleaseGeometry(geom);
        if (id != m) throw std::runtime_error("embree: geometry ids are not dense");
    }
    rtcCommitScene(rtcScene_.handle());
    if (const RTCError e = rtcGetDeviceError(device_.handle()); e != RTC_ERROR_NONE)
        throw std::runtime_error(fmt::format("embree: building the scene failed: {}", errorName(e)));
    buildMs_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    // Relative offset: 1e-5 of the scene's size, so 1e-3 m and 1e4 m scenes both avoid self-hits,
    // and at least ~8 float ulps of the largest coordinate, which a scene far from the origin needs.
    // No absolute floor: one (1e-6) was 30x the relative offset of a 1e-3 m scene.
    const glm::vec3 reach = glm::max(glm::abs(scene.bounds.min), glm::abs(scene.bounds.max));
    const float farthest = std::max({reach.x, reach.y, reach.z});
    const float ulps = 8.0f * std::numeric_limits<float>::epsilon() * (std::isfinite(farthest) ? farthest : 0.0f);
    epsilon_ = std::max({1e-5f * scene.bounds.diagonal(), ulps, std::numeric_limits<float>::min()});
    if (!std::isfinite(epsilon_)) epsilon_ = 1e-4f;
}

void EmbreeScene::fillHit(const glm::vec3& origin, const glm::vec3& direction, float t, uint32_t geomID, uint32_t primID, float u, float v,
                          glm::vec3 ng, SurfaceHit& hit) const {
    const Mesh& mesh = scene_.meshes[geomID];
    const uint32_t* tri = &mesh.indices[3 * primID];
    const float ngLen = glm::length(ng);
    ng = ngLen > 0.0f ? ng / ngLen : -direction;
    glm::vec3 ns = (1.0f - u - v) * mesh.normals[tri[0]] + u * mesh.normals[tri[1]] + v * mesh.normals[tri[2]];
    const float nsLen = glm::length(ns);
    ns = nsLen > 0.0f ? ns / nsLen : ng;
    // Both normals face the side the ray came from: surfaces are two-sided for light transport.
    if (glm::dot(ng, direction) > 0.0f) ng = -ng;
    if (glm::dot(ns, ng) < 0.0f) ns = -ns;
    hit.distance = t;
    hit.position = origin + direction * t;
    hit.normal = ns;
    hit.geometricNormal = ng;
    hit.mesh = geomID;
    hit.triangle = primID;
    hit.material = mesh.material;
}

bool EmbreeScene::intersect(const glm::vec3& origin, const glm::vec3& direction, float tMax, SurfaceHit& hit) const {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRayHit rh;
    initRay(rh.ray, origin, direction, 0.0f, tMax);
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(rtcScene_.handle(), &context, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
    fillHit(origin, direction, rh.ray.tfar, rh.hit.geomID, rh.hit.primID, rh.hit.u, rh.hit.v, glm::vec3(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z), hit);
    return true;
}

uint32_t EmbreeScene::intersect16(const glm::vec3* origins, const glm::vec3* directions, int count, float tMax, SurfaceHit* hits) const {
    static_assert(kPacketSize == 16, "RTCRayHit16 is the packet type used below");
    count = std::clamp(count, 0, kPacketSize);
    if (count == 0) return 0;
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    alignas(64) int valid[16];  // PLATFORM-NOTES.md: packet structs and masks must be 64-byte aligned
    alignas(64) RTCRayHit16 rh;
    for (int i = 0; i < 16; ++i) {
        const bool on = i < count;
        const glm::vec3 o = on ? origins[i] : glm::vec3(0.0f), d = on ? directions[i] : glm::vec3(0.0f, 0.0f, 1.0f);
        valid[i] = on ? -1 : 0;
        rh.ray.org_x[i] = o.x;
        rh.ray.org_y[i] = o.y;
        rh.ray.org_z[i] = o.z;
        rh.ray.dir_x[i] = d.x;
        rh.ray.dir_y[i] = d.y;
        rh.ray.dir_z[i] = d.z;
        rh.ray.tnear[i] = 0.0f;
        rh.ray.tfar[i] = on ? tMax : -std::numeric_limits<float>::infinity();
        rh.ray.time[i] = 0.0f;
        rh.ray.mask[i] = 0xFFFFFFFFu;
        rh.ray.id[i] = static_cast<unsigned>(i);
        rh.ray.flags[i] = 0;
        rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.primID[i] = RTC_INVALID_GEOMETRY_ID;
    }
    rtcIntersect16(valid, rtcScene_.handle(), &context, &rh);
    uint32_t hitMask = 0;
    for (int i = 0; i < count; ++i) {
        if (rh.hit.geomID[i] == RTC_INVALID_GEOMETRY_ID) continue;
        fillHit(origins[i], directions[i], rh.ray.tfar[i], rh.hit.geomID[i], rh.hit.primID[i], rh.hit.u[i], rh.hit.v[i],
                glm::vec3(rh.hit.Ng_x[i], rh.hit.Ng_y[i], rh.hit.Ng_z[i]), hits[i]);
        hitMask |= 1u << i;
    }
    return hitMask;
}

bool EmbreeScene::visible(const glm::vec3& origin, const glm::vec3& direction, float tMin, float tMax) const {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRay ray;
    initRay(ray, origin, direction, tMin, tMax);
    rtcOccluded1(rtcScene_.handle(), &context, &ray);
    return ray.tfar != -std::numeric_limits<float>::infinity();  // Embree sets tfar = -inf when occluded
}

}  // namespace lw

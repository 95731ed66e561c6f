#pragma once
// The scene as Embree sees it: one RTCDevice and one committed RTCScene built from lw::Scene, with
// the closest-hit and occlusion queries that instant radiosity and the reference renderer share.
#include <cstdint>
#include <string>

#include <embree3/rtcore.h>
#include <glm/glm.hpp>

#include "shared/scene.h"

namespace lw {

// Move-only owners of Embree's reference-counted handles (CONVENTIONS.md: one RAII class per handle).
class RtcDevice {
public:
    static RtcDevice create(const char* config = "");
    RtcDevice() = default;
    RtcDevice(RtcDevice&& o) noexcept : device_(o.device_) { o.device_ = nullptr; }
    RtcDevice& operator=(RtcDevice&& o) noexcept;
    ~RtcDevice();
    explicit operator bool() const { return device_ != nullptr; }
    RTCDevice handle() const { return device_; }

private:
    explicit RtcDevice(RTCDevice d) : device_(d) {}
    RTCDevice device_ = nullptr;
};

class RtcScene {
public:
    RtcScene() = default;
    explicit RtcScene(RTCScene s) : scene_(s) {}
    RtcScene(RtcScene&& o) noexcept : scene_(o.scene_) { o.scene_ = nullptr; }
    RtcScene& operator=(RtcScene&& o) noexcept;
    ~RtcScene();
    explicit operator bool() const { return scene_ != nullptr; }
    RTCScene handle() const { return scene_; }

private:
    RTCScene scene_ = nullptr;
};

struct SurfaceHit {
    float distance = 0.0f;
    glm::vec3 position{0.0f};
    glm::vec3 normal{0.0f};         // interpolated shading normal, flipped to face the incoming ray
    glm::vec3 geometricNormal{0.0f};  // of the triangle, flipped to face the incoming ray
    uint32_t mesh = 0;
    uint32_t triangle = 0;
    uint32_t material = 0;
};

class EmbreeScene {
public:
    // Builds the BVH of every mesh of `scene`; throws std::runtime_error with Embree's message.
    explicit EmbreeScene(const Scene& scene);

    bool intersect(const glm::vec3& origin, const glm::vec3& direction, float tMax, SurfaceHit& hit) const;
    // Up to kPacketSize rays at once (Embree's 16-wide packet kernel): hits[i] is valid where the
    // returned bit i is set. Pays off for coherent rays only, such as a light's first segments in
    // sample order (instant_radiosity.cpp); results equal intersect()'s ray for ray.
    static constexpr int kPacketSize = 16;
    uint32_t intersect16(const glm::vec3* origins, const glm::vec3* directions, int count, float tMax, SurfaceHit* hits) const;
    // True when nothing lies on the open segment (tMin, tMax) along `direction`.
    bool visible(const glm::vec3& origin, const glm::vec3& direction, float tMin, float tMax) const;
    // Offset for secondary rays, scaled to the scene so tiny and huge scenes both work.
    float rayEpsilon() const { return epsilon_; }
    double buildMilliseconds() const { return buildMs_; }

private:
    void fillHit(const glm::vec3& origin, const glm::vec3& direction, float t, uint32_t geomID, uint32_t primID, float u, float v,
                 glm::vec3 ng, SurfaceHit& hit) const;

    const Scene& scene_;
    RtcDevice device_;
    RtcScene rtcScene_;
    float epsilon_ = 1e-4f;
    double buildMs_ = 0.0;
};

}  // namespace lw

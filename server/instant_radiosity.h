#pragma once
// Instant radiosity (Keller 1997), the server's indirect light: paths traced from each primary light
// leave a virtual point light (VPL) at every diffuse bounce (DESIGN.md "Light model", thesis §4.2).
#include <cstdint>
#include <vector>

#include "server/embree_scene.h"
#include "shared/light.h"
#include "shared/scene.h"

namespace lw {

struct VplSettings {
    uint32_t vplCount = 1024;  // budget over all primary lights that cast indirect light
    uint32_t bounces = 1;      // VPLs per path: 1 = one-bounce indirect
    // A VPL's range ends where its irradiance falls to this fraction of its fair share of the mean
    // indirect irradiance (total reflected flux / surface area / VPL count).
    float rangeThreshold = 0.05f;
};

// VPL ids encode (light, path, bounce), so a VPL keeps its id while its light moves.
inline constexpr uint32_t kVplIdBase = 1u << 20;
inline constexpr uint32_t kMaxPrimaryLights = 4095;
inline constexpr uint32_t kMaxVplSlotsPerLight = 1u << 20;
inline uint32_t vplId(uint32_t lightIndex, uint32_t slot) { return kVplIdBase * (lightIndex + 1) + slot; }

struct VplStats {
    uint64_t raysTraced = 0;
    uint32_t pathsTraced = 0;
    double milliseconds = 0.0;
};

class InstantRadiosity {
public:
    InstantRadiosity(const Scene& scene, const EmbreeScene& embree, VplSettings settings);

    // VPLs of every light in `lights` (indices match scene.lights), in id order.
    std::vector<Light> solve(const std::vector<Light>& lights, VplStats* stats = nullptr) const;
    // VPLs of one primary light: the unit of work when a light changes.
    std::vector<Light> solveLight(uint32_t lightIndex, const Light& light, VplStats* stats = nullptr) const;

    uint32_t pathsFor(uint32_t lightIndex) const { return paths_[lightIndex]; }
    const VplSettings& settings() const { return settings_; }

private:
    const Scene& scene_;
    const EmbreeScene& embree_;
    VplSettings settings_;
    std::vector<uint32_t> paths_;  // per primary light, fixed at construction so ids stay stable
    float surfaceArea_ = 0.0f;
};

// Power a primary light emits [W], used to share the VPL budget among lights.
float emittedFlux(const Light& light, const Bounds& sceneBounds);

}  // namespace lw

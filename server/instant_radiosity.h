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
    // Where the approximation breaks down, counted rather than hidden (DESIGN.md "numerics"):
    // VPLs so dim against the range threshold that their range fell to the scene-relative floor
    // (most of their light is cut), and paths dropped because their flux stopped being finite.
    uint32_t rangesClamped = 0;
    uint32_t pathsLost = 0;
};

class InstantRadiosity {
public:
    InstantRadiosity(const Scene& scene, const EmbreeScene& embree, VplSettings settings);

    // VPLs of every light in `lights` (indices match scene.lights), in id order.
    std::vector<Light> solve(const std::vector<Light>& lights, VplStats* stats = nullptr) const;
    // VPLs of one primary light: the unit of work when a light changes.
    std::vector<Light> solveLight(uint32_t lightIndex, const Light& light, VplStats* stats = nullptr) const;

    // VPLs of the scene's emissive surfaces (sampled by area * emission), under the light index
    // emissiveLightIndex(). They never change: emission is not animated.
    std::vector<Light> solveEmissive(VplStats* stats = nullptr) const;
    // The VPLs of a light whose colour or brightness changed by `ratio` per channel and nothing
    // else: every path hits the same points, so the flux scales and no ray is traced.
    std::vector<Light> rescaled(const std::vector<Light>& vpls, const glm::vec3& ratio) const;

    uint32_t pathsFor(uint32_t lightIndex) const { return lightIndex < paths_.size() ? paths_[lightIndex] : 0; }
    uint32_t emissiveLightIndex() const { return static_cast<uint32_t>(paths_.size() - 1); }
    float emissiveFlux() const { return emissiveFlux_; }
    const VplSettings& settings() const { return settings_; }

private:
    struct Emitter {
        uint32_t mesh, triangle;
    };
    // The emission samples of one primary light and the order its paths are traced in.
    struct PathSamples {
        std::vector<glm::vec2> u;     // dimensions 0 and 1 of each path's sequence
        std::vector<uint32_t> order;  // paths sorted so that neighbours are coherent rays
    };
    // `order`: the paths' trace order, traced in packets; nullptr: 0, 1, ..., as single rays.
    template <class Emit>
    std::vector<Light> tracePaths(uint32_t lightIndex, uint32_t paths, const uint32_t* order, int firstBounceDimension, Emit&& emit,
                                  VplStats* stats) const;
    float vplRange(const glm::vec3& intensity, bool* clamped) const;

    const Scene& scene_;
    const EmbreeScene& embree_;
    VplSettings settings_;
    // Per primary light, then one entry for all emissive surfaces; fixed at construction so ids
    // stay stable.
    std::vector<uint32_t> paths_;
    std::vector<PathSamples> samples_;  // per primary light
    float surfaceArea_ = 0.0f;
    std::vector<Emitter> emitters_;
    std::vector<float> emitterCdf_;  // by emitted flux
    float emissiveFlux_ = 0.0f;      // [W], mean channel, both sides
    float rangeIrradiance_ = 0.0f;   // [W/m^2] where a VPL's range ends
    float maxRange_ = 1.0f, minRange_ = 0.0f;
};

// Power a primary light emits [W], used to share the VPL budget among lights. For a directional
// light: the power through the rectangle the scene bounds project onto, perpendicular to the light.
float emittedFlux(const Light& light, const Bounds& sceneBounds);

}  // namespace lw

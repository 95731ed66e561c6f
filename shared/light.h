#pragma once
// The light model shared by server, client and reference renderer (DESIGN.md, "Light model").
// Every light used for shading has a finite range; the falloff is windowed so it reaches 0 there.
#include <cstdint>

#include <glm/glm.hpp>

namespace lw {

enum class LightType : uint8_t {
    Point = 0,
    Spot = 1,
    Directional = 2,
    Vpl = 3,  // virtual point light: a cosine lobe around `direction` (the surface normal)
};

const char* toString(LightType type);

struct Light {
    uint32_t id = 0;
    LightType type = LightType::Point;
    glm::vec3 position{0.0f};  // world space; unused by directional lights
    // Point: unused. Spot: the axis the cone points along. Directional: the direction light travels.
    // VPL: the surface normal the lobe is centred on. Always unit length.
    glm::vec3 direction{0.0f, 0.0f, -1.0f};
    // Point/spot: radiant intensity per colour channel [W/sr]. VPL: intensity along the normal, so
    // I(theta) = intensity * cos(theta) and the VPL's flux is pi * intensity. Directional: irradiance
    // on a surface facing the light [W/m^2].
    glm::vec3 intensity{0.0f};
    float rangeMeters = 1.0f;  // finite for every local light; ignored for directional lights
    float cosInner = 1.0f;     // spot only: full intensity inside this cone
    float cosOuter = 0.0f;     // spot only: zero outside this cone

    bool isLocal() const { return type != LightType::Directional; }
};

// Windowed inverse-square falloff (the smooth window of Karis 2013): 1/d^2 * (1 - (d/r)^4)^2, so a
// light's influence ends exactly at its range. `minDistance` clamps the 1/d^2 singularity; the bias
// that clamp adds is measured against the reference, not assumed small (DESIGN.md).
inline float distanceFalloff(float distance, float rangeMeters, float minDistance) {
    const float x = distance / rangeMeters;
    const float x2 = x * x;
    const float window = glm::clamp(1.0f - x2 * x2, 0.0f, 1.0f);
    const float d = glm::max(distance, minDistance);
    return window * window / (d * d);
}

// The `minDistance` every renderer gives distanceFalloff, as a fraction of the scene's diagonal (scene-
// relative, so 1e-3 m and 1e4 m scenes alike): VPLs at 1 % (their bias is what the reference comparison
// measures), primary lights at 1e-4 (effectively exact everywhere but at a light).
inline constexpr float kVplMinDistanceFraction = 0.01f;
inline constexpr float kPrimaryMinDistanceFraction = 1e-4f;

// Smooth spot cone: 0 outside cosOuter, 1 inside cosInner (glTF KHR_lights_punctual's curve).
inline float spotFalloff(float cosAngle, float cosInner, float cosOuter) {
    const float t = glm::clamp((cosAngle - cosOuter) / glm::max(cosInner - cosOuter, 1e-4f), 0.0f, 1.0f);
    return t * t;
}

// Radiance-free irradiance a light delivers at point `p` with normal `n`, without visibility: the
// quantity every renderer multiplies by albedo/pi. Returns 0 beyond the range.
glm::vec3 irradianceAt(const Light& light, const glm::vec3& p, const glm::vec3& n, float minDistance);

// The distance at which a light's largest channel falls to `threshold` under plain 1/d^2: the range a
// light needs so that what the window cuts is below `threshold` [W/m^2].
float rangeForThreshold(const glm::vec3& intensity, float threshold);

}  // namespace lw

#include "shared/light.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace lw {

const char* toString(LightType type) {
    switch (type) {
        case LightType::Point: return "point";
        case LightType::Spot: return "spot";
        case LightType::Directional: return "directional";
        case LightType::Vpl: return "vpl";
    }
    return "unknown";
}

glm::vec3 irradianceAt(const Light& light, const glm::vec3& p, const glm::vec3& n, float minDistance) {
    if (light.type == LightType::Directional) {
        return light.intensity * std::max(0.0f, glm::dot(n, -light.direction));
    }
    const glm::vec3 toLight = light.position - p;
    const float distance = glm::length(toLight);
    if (distance >= light.rangeMeters || distance <= 0.0f) return glm::vec3(0.0f);
    const glm::vec3 l = toLight / distance;
    const float cosReceiver = std::max(0.0f, glm::dot(n, l));
    float lobe = 1.0f;
    if (light.type == LightType::Spot) {
        lobe = spotFalloff(glm::dot(-l, light.direction), light.cosInner, light.cosOuter);
    } else if (light.type == LightType::Vpl) {
        lobe = std::max(0.0f, glm::dot(-l, light.direction));
    }
    return light.intensity * (lobe * cosReceiver * distanceFalloff(distance, light.rangeMeters, minDistance));
}

float rangeForThreshold(const glm::vec3& intensity, float threshold) {
    const float peak = std::max({intensity.r, intensity.g, intensity.b, 0.0f});
    // No absolute floor under the threshold (scenes span 1e-3 ... 1e4 m, so their irradiance levels do
    // too): a zero threshold means an unbounded reach.
    if (!(threshold > 0.0f)) return std::numeric_limits<float>::infinity();
    return std::sqrt(peak / threshold);
}

}  // namespace lw

#pragma once
// Axis-aligned bounds in world space. Scene bounds also fix the quantisation grid of light positions
// on the wire (protocol/quantize.h), so server and client must derive them identically.
#include <limits>

#include <glm/glm.hpp>

namespace lw {

struct Bounds {
    glm::vec3 min{std::numeric_limits<float>::infinity()};
    glm::vec3 max{-std::numeric_limits<float>::infinity()};

    void extend(const glm::vec3& p) {
        min = glm::min(min, p);
        max = glm::max(max, p);
    }
    void extend(const Bounds& b) {
        min = glm::min(min, b.min);
        max = glm::max(max, b.max);
    }
    bool valid() const { return min.x <= max.x && min.y <= max.y && min.z <= max.z; }
    glm::vec3 extent() const { return valid() ? max - min : glm::vec3(0.0f); }
    glm::vec3 center() const { return 0.5f * (min + max); }
    float diagonal() const { return glm::length(extent()); }
};

}  // namespace lw

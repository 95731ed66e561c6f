#pragma once
// Synthetic many-light sets for the clustering benchmarks and harnesses: the atrium's volume and
// camera, VPL-heavy like a server's indirect-light solution (DESIGN.md: VPLs are spot-like cosine
// lobes with ranges from their flux), with a few point and spot lights.
#include <random>
#include <vector>

#include "shared/light.h"
#include "shared/scene.h"

namespace lw::bench {

// The atrium's default camera (scenes/generator/atrium.cpp's sidecar).
inline Camera atriumCamera() {
    Camera c;
    c.position = glm::vec3(-13.5f, 1.7f, 0.0f);
    c.target = glm::vec3(10.0f, 3.5f, 0.0f);
    c.yfovRadians = glm::radians(60.0f);
    c.nearMeters = 0.05f;
    c.farMeters = 100.0f;
    return c;
}

// `n` lights in `box` (default: the atrium hall, 30 x 12 x 16 m): 70 % VPLs, 20 % points, 10 % spots;
// ranges 0.5-3 m (VPLs), 1-5 m (others).
inline std::vector<Light> syntheticLights(size_t n, uint32_t seed = 1, glm::vec3 boxMin = {-15.0f, 0.0f, -8.0f},
                                          glm::vec3 boxMax = {15.0f, 12.0f, 8.0f}) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u01(0.0f, 1.0f), u(-1.0f, 1.0f);
    std::vector<Light> lights(n);
    for (size_t i = 0; i < n; ++i) {
        Light& l = lights[i];
        l.id = static_cast<uint32_t>(i);
        const float pick = u01(rng);
        l.type = pick < 0.7f ? LightType::Vpl : (pick < 0.9f ? LightType::Point : LightType::Spot);
        l.position = boxMin + (boxMax - boxMin) * glm::vec3(u01(rng), u01(rng), u01(rng));
        l.direction = glm::normalize(glm::vec3(u(rng), u(rng), u(rng)) + glm::vec3(1e-3f));
        l.intensity = glm::vec3(0.02f + 0.2f * u01(rng));
        l.rangeMeters = l.type == LightType::Vpl ? 0.5f + 2.5f * u01(rng) : 1.0f + 4.0f * u01(rng);
        l.cosOuter = 0.5f + 0.4f * u01(rng);
        l.cosInner = std::min(1.0f, l.cosOuter + 0.05f);
    }
    return lights;
}

}  // namespace lw::bench

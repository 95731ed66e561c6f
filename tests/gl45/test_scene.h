#pragma once
// The scene and lights the gl45 GPU tests render: a floor, a back wall and boxes at several depths,
// with random point, spot and VPL lights in and around it.
#include <random>
#include <vector>

#include "shared/scene.h"
#include "tests/support/test_geometry.h"

namespace lw::gl45::test {

using lw::test::addQuad;

inline void addBox(Scene& scene, glm::vec3 lo, glm::vec3 hi, uint32_t material) {
    const glm::vec3 d = hi - lo;
    const glm::vec3 x(d.x, 0, 0), y(0, d.y, 0), z(0, 0, d.z);
    addQuad(scene, lo, y, x, material);          // -z
    addQuad(scene, lo + z, x, y, material);      // +z
    addQuad(scene, lo, z, y, material);          // -x
    addQuad(scene, lo + x, y, z, material);      // +x
    addQuad(scene, lo + y, z, x, material);      // +y
    addQuad(scene, lo, x, z, material);          // -y
}

// A floor, a back wall and boxes at several depths, seen from above the floor: samples from 2 m to
// 20 m, so the test grid has many depth slices and tiles with long depth ranges (where tiled loses).
inline Scene testScene() {
    Scene s;
    s.name = "gl45-test";
    s.materials = {{"grey", glm::vec3(0.7f), glm::vec3(0.0f)}, {"red", glm::vec3(0.8f, 0.2f, 0.1f), glm::vec3(0.0f)},
                   {"blue", glm::vec3(0.1f, 0.3f, 0.9f), glm::vec3(0.0f)}};
    addQuad(s, {-8, 0, -16}, {0, 0, 20}, {16, 0, 0}, 0);  // floor, normal +y
    addQuad(s, {-8, 0, -16}, {16, 0, 0}, {0, 6, 0}, 0);   // back wall, normal +z
    addBox(s, {-2.5f, 0, -1}, {-1, 1.5f, 0.5f}, 1);
    addBox(s, {1, 0, -6}, {3, 3, -4}, 2);
    addBox(s, {-4, 0, -11}, {-2, 2, -9}, 1);
    s.camera.position = {0.5f, 2.0f, 5.0f};
    s.camera.target = {0.0f, 1.0f, -4.0f};
    s.camera.yfovRadians = 0.9f;
    s.camera.nearMeters = 0.1f;
    s.camera.farMeters = 40.0f;
    return s;
}

inline std::vector<Light> randomLights(const Scene& scene, size_t count, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    std::vector<Light> lights(count);
    const glm::vec3 lo = scene.bounds.min - glm::vec3(1.0f), hi = scene.bounds.max + glm::vec3(1.0f);
    for (size_t i = 0; i < count; ++i) {
        Light& l = lights[i];
        l.id = uint32_t(i);
        const float kind = u(rng);
        l.type = kind < 0.6f ? LightType::Point : kind < 0.85f ? LightType::Spot : LightType::Vpl;
        l.position = lo + (hi - lo) * glm::vec3(u(rng), u(rng), u(rng));
        l.direction = glm::normalize(glm::vec3(u(rng) - 0.5f, u(rng) - 0.5f, u(rng) - 0.5f) + glm::vec3(0, -0.3f, 0));
        l.intensity = glm::vec3(u(rng), u(rng), u(rng)) * 2.0f;
        l.rangeMeters = 0.3f + 1.7f * u(rng);
        l.cosOuter = 0.3f + 0.5f * u(rng);
        l.cosInner = l.cosOuter + 0.1f;
    }
    return lights;
}

}  // namespace lw::gl45::test

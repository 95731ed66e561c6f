#pragma once
// Small scenes built in code for the reference and instant radiosity tests: every quantity the
// tests check against is known in closed form for them.
#include <cmath>
#include <string>

#include <glm/glm.hpp>

#include "shared/scene.h"

namespace lw::test {

inline void finish(Scene& scene) {
    scene.bounds = Bounds{};
    for (const auto& m : scene.meshes)
        for (const auto& p : m.positions) scene.bounds.extend(p);
}

inline uint32_t addMaterial(Scene& scene, glm::vec3 albedo, glm::vec3 emission = glm::vec3(0.0f)) {
    scene.materials.push_back(Material{"m" + std::to_string(scene.materials.size()), albedo, emission});
    return static_cast<uint32_t>(scene.materials.size() - 1);
}

// A quad a, b, c, d split in n x n cells; the normal follows the winding, which does not matter to
// light transport because every surface is two-sided (server/embree_scene.h).
inline void addQuad(Scene& scene, uint32_t material, glm::vec3 a, glm::vec3 b, glm::vec3 c, glm::vec3 d, int n = 1) {
    Mesh mesh;
    mesh.name = "quad";
    mesh.material = material;
    const glm::vec3 normal = glm::normalize(glm::cross(b - a, d - a));
    for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) {
            const float u = static_cast<float>(i) / n, v = static_cast<float>(j) / n;
            mesh.positions.push_back((1 - u) * (1 - v) * a + u * (1 - v) * b + u * v * c + (1 - u) * v * d);
            mesh.normals.push_back(normal);
        }
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const uint32_t k = static_cast<uint32_t>(j * (n + 1) + i);
            const uint32_t k1 = k + 1, kn = k + static_cast<uint32_t>(n + 1), kn1 = kn + 1;
            mesh.indices.insert(mesh.indices.end(), {k, k1, kn1, k, kn1, kn});
        }
    scene.meshes.push_back(std::move(mesh));
}

// A closed axis-aligned box [-s, s]^3 of one material.
inline void addClosedBox(Scene& scene, uint32_t material, float s, int n = 2) {
    const glm::vec3 p000(-s, -s, -s), p100(s, -s, -s), p110(s, s, -s), p010(-s, s, -s);
    const glm::vec3 p001(-s, -s, s), p101(s, -s, s), p111(s, s, s), p011(-s, s, s);
    addQuad(scene, material, p000, p100, p101, p001, n);
    addQuad(scene, material, p011, p111, p110, p010, n);
    addQuad(scene, material, p000, p001, p011, p010, n);
    addQuad(scene, material, p101, p100, p110, p111, n);
    addQuad(scene, material, p100, p000, p010, p110, n);
    addQuad(scene, material, p001, p101, p111, p011, n);
}

inline SceneLight pointLight(glm::vec3 position, glm::vec3 intensity, float range, std::string name = "point") {
    SceneLight sl;
    sl.name = std::move(name);
    sl.light.type = LightType::Point;
    sl.light.position = position;
    sl.light.intensity = intensity;
    sl.light.rangeMeters = range;
    return sl;
}

inline void addLight(Scene& scene, SceneLight sl) {
    sl.light.id = static_cast<uint32_t>(scene.lights.size());
    scene.lights.push_back(std::move(sl));
}

// A closed box of size 2s with a point light at its centre, range well past the box.
inline Scene boxWithPointLight(float s, glm::vec3 albedo, glm::vec3 intensity) {
    Scene scene;
    scene.name = "box";
    const uint32_t m = addMaterial(scene, albedo);
    addClosedBox(scene, m, s, 4);
    addLight(scene, pointLight(glm::vec3(0.1f * s, 0.2f * s, -0.15f * s), intensity, 20.0f * s));
    scene.camera.position = glm::vec3(0.0f, 0.0f, 0.9f * s);
    scene.camera.target = glm::vec3(0.0f);
    scene.camera.yfovRadians = 1.2f;
    scene.camera.nearMeters = 1e-3f * s;
    scene.camera.farMeters = 10.0f * s;
    finish(scene);
    return scene;
}

}  // namespace lw::test

// Geometry the tests build scenes from by hand.
#pragma once

#include <cstdint>
#include <string>
#include <utility>

#include <glm/glm.hpp>

#include "shared/scene.h"

namespace lw::test {

// The parallelogram corner, corner + u, corner + u + v, corner + v as two triangles, facing
// normalize(u x v), with `material`; the scene's bounds grow to hold it.
inline void addQuad(Scene& scene, const glm::vec3& corner, const glm::vec3& u, const glm::vec3& v, uint32_t material = 0) {
    Mesh m;
    m.name = "quad" + std::to_string(scene.meshes.size());
    m.material = material;
    const glm::vec3 n = glm::normalize(glm::cross(u, v));
    m.positions = {corner, corner + u, corner + u + v, corner + v};
    m.normals.assign(4, n);
    m.indices = {0, 1, 2, 0, 2, 3};
    for (const glm::vec3& p : m.positions) scene.bounds.extend(p);
    scene.meshes.push_back(std::move(m));
}

}  // namespace lw::test

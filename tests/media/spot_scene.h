// The media reference tests' scene: a spot light 4 m above a 20 x 20 m floor, aiming straight down
// (cone half-angle 0.4 rad, range 8 m), in a homogeneous medium; tests add plates to it.
#pragma once

#include <cmath>

#include "shared/medium.h"
#include "shared/scene.h"
#include "tests/support/test_geometry.h"

namespace lw::reference::test {

inline Scene spotOverFloor(const char* name, const Medium& medium) {
    Scene s;
    s.name = name;
    s.materials.push_back(Material{});
    SceneLight sl;
    sl.name = "spot";
    sl.castsVolumetricShadows = true;
    sl.light.type = LightType::Spot;
    sl.light.position = {0.0f, 4.0f, 0.0f};
    sl.light.direction = {0.0f, -1.0f, 0.0f};
    sl.light.intensity = glm::vec3(50.0f, 40.0f, 30.0f);
    sl.light.rangeMeters = 8.0f;
    sl.light.cosOuter = std::cos(0.4f);
    sl.light.cosInner = std::cos(0.35f);
    s.lights.push_back(sl);
    s.medium = medium;
    lw::test::addQuad(s, {-10.0f, 0.0f, -10.0f}, {0.0f, 0.0f, 20.0f}, {20.0f, 0.0f, 0.0f});
    return s;
}

// A horizontal 6 x 6 m plate at height y with its corner at (x, z).
inline void addPlate(Scene& s, float x, float y, float z) {
    lw::test::addQuad(s, {x, y, z}, {6.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 6.0f});
}

}  // namespace lw::reference::test

// The fog hall: a scene for the participating-media passes (issue 7, thesis §3.1 Paper II), in the
// spirit of the thesis's Sibenik figure (Figure 7): a spot light outside a window shines into a hall
// filled with a homogeneous medium, and two rows of pillars cut the beam into separate lit intervals
// along each view ray (Figure 9). Small enough for llvmpipe (~3k triangles).
//
// Layout (metres, +Y up): interior x in [-6, 6], y in [0, 6], z in [-4, 4]. The window is a 2 x 2 m
// opening in the west wall (x = -6), z in [-1, 1], y in [3, 5], with a cross-shaped mullion. The spot
// "sun" sits outside, up and to the side, aimed at the window centre with a cone a little wider than
// the window, so the wall and mullion shape the shaft and the cone's edge is never visible in the hall.
// A dim point lamp inside does not cast volumetric shadows (only the spot gets a light volume).
#include <cmath>

#include "scenes/generator/scene_model.h"

namespace lightwire::scenegen {

namespace {

constexpr double kHalfX = 6.0, kHalfZ = 4.0, kHeight = 6.0;
constexpr double kWindowZ0 = -1.0, kWindowZ1 = 1.0, kWindowY0 = 3.0, kWindowY1 = 5.0;
constexpr double kPillarRadius = 0.22;

void addGrid(Scene& s, const char* name, int material, const glm::dvec3& corner, const glm::dvec3& u, const glm::dvec3& v,
             int cellsU, int cellsV) {
    addQuadGrid(s.addObject(name, material).mesh, corner, u, v, cellsU, cellsV);
}

}  // namespace

Scene buildFog() {
    Scene s;
    s.name = "fog";
    const int stone = s.addMaterial({"stone", {0.62, 0.58, 0.52}});
    const int floorMat = s.addMaterial({"floor", {0.45, 0.42, 0.38}});
    const int pillarMat = s.addMaterial({"pillar", {0.7, 0.68, 0.64}});

    // Inward-facing single-sided walls (normal = cross(u, v), see addQuadGrid).
    const glm::dvec3 X{2 * kHalfX, 0, 0}, Y{0, kHeight, 0}, Z{0, 0, 2 * kHalfZ};
    addGrid(s, "floor", floorMat, {-kHalfX, 0, -kHalfZ}, Z, X, 6, 8);             // +y
    addGrid(s, "ceiling", stone, {-kHalfX, kHeight, -kHalfZ}, X, Z, 8, 6);        // -y
    addGrid(s, "eastWall", stone, {kHalfX, 0, -kHalfZ}, Z, Y, 6, 4);              // -x
    addGrid(s, "northWall", stone, {-kHalfX, 0, -kHalfZ}, X, Y, 8, 4);            // +z
    addGrid(s, "southWall", stone, {-kHalfX, 0, kHalfZ}, Y, X, 4, 8);             // -z
    // West wall (+x) around the window opening: below, above, and the two sides.
    Object& west = s.addObject("westWall", stone);
    addQuadGrid(west.mesh, {-kHalfX, 0, -kHalfZ}, {0, kWindowY0, 0}, Z, 2, 6);
    addQuadGrid(west.mesh, {-kHalfX, kWindowY1, -kHalfZ}, {0, kHeight - kWindowY1, 0}, Z, 1, 6);
    addQuadGrid(west.mesh, {-kHalfX, kWindowY0, -kHalfZ}, {0, kWindowY1 - kWindowY0, 0}, {0, 0, kWindowZ0 + kHalfZ}, 2, 2);
    addQuadGrid(west.mesh, {-kHalfX, kWindowY0, kWindowZ1}, {0, kWindowY1 - kWindowY0, 0}, {0, 0, kHalfZ - kWindowZ1}, 2, 2);
    // Mullion: a vertical and a horizontal bar through the window, 0.16 m thick.
    Object& mullion = s.addObject("mullion", stone);
    addBox(mullion.mesh, Frame{}, {-kHalfX - 0.1, kWindowY0, -0.08}, {-kHalfX + 0.1, kWindowY1, 0.08}, 0.5);
    addBox(mullion.mesh, Frame{}, {-kHalfX - 0.1, 3.92, kWindowZ0}, {-kHalfX + 0.1, 4.08, kWindowZ1}, 0.5);

    // Two colonnades along z = +-1.5; the western pillars of the north row stand in the beam.
    Object& pillars = s.addObject("pillars", pillarMat);
    for (int row = 0; row < 2; ++row) {
        for (int i = 0; i < 7; ++i) {
            const double x = -4.5 + 1.5 * i;
            const double z = row == 0 ? -1.5 : 1.5;
            addFrustum(pillars.mesh, Frame::yawed({x, 0.0, z}, 0.0), 0.0, kHeight, kPillarRadius, kPillarRadius, 16, 4,
                       false, false);
        }
    }

    Light sun;
    sun.name = "sun";
    sun.type = LightType::Spot;
    sun.color = {1.0, 0.92, 0.8};
    sun.intensity = 300.0;
    sun.range = 30.0;
    sun.position = {-10.0, 8.5, 1.5};
    sun.direction = glm::normalize(glm::dvec3{-kHalfX, 0.5 * (kWindowY0 + kWindowY1), 0.0} - sun.position);
    sun.innerConeAngle = 0.25;
    sun.outerConeAngle = 0.28;
    sun.castsVolumetricShadows = true;
    s.lights.push_back(sun);

    Light lamp;
    lamp.name = "lamp";
    lamp.type = LightType::Point;
    lamp.color = {1.0, 0.7, 0.45};
    lamp.intensity = 4.0;
    lamp.range = 8.0;
    lamp.position = {3.5, 2.5, 2.8};
    s.lights.push_back(lamp);

    // Thin grey fog: extinction 0.1/m, optical thickness ~2 across the hall's diagonal.
    s.medium = Medium{{0.02, 0.02, 0.02}, {0.08, 0.08, 0.08}, 0.0};

    s.camera.position = {5.2, 1.6, 3.2};
    s.camera.target = {-3.0, 2.5, -1.0};
    s.camera.yfovDegrees = 60.0;
    s.camera.znear = 0.05;
    s.camera.zfar = 60.0;
    return s;
}

}  // namespace lightwire::scenegen

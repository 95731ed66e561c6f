// The Cornell box, in metres: interior x in [-1, 1], y in [0, 2], z in [-1, 1], open at +z where the
// camera looks in. Red left wall, green right wall, white floor/ceiling/back and two white blocks
// placed and turned (about +-17 degrees) like the original measured scene, scaled from its 555 units.
//
// The only light is a spot just under the ceiling pointing straight down with a cone narrower than a
// hemisphere, so the ceiling gets no direct light at all: whatever reaches it is indirect. That makes
// the ceiling a clean test of the VPL/indirect path.
#include <numbers>

#include "scenes/generator/scene_model.h"

namespace lightwire::scenegen {

namespace {

constexpr int kWallCells = 8;       // 8 x 8 quads per wall: enough vertices for per-vertex checks
constexpr double kBoxCell = 0.15;   // block faces are split into cells no larger than this

void addWall(Scene& scene, const char* name, int material, const glm::dvec3& corner, const glm::dvec3& u,
             const glm::dvec3& v) {
    addQuadGrid(scene.addObject(name, material).mesh, corner, u, v, kWallCells, kWallCells);
}

}  // namespace

Scene buildCornell() {
    Scene s;
    s.name = "cornell";
    const int white = s.addMaterial({"white", {0.73, 0.73, 0.73}});
    const int red = s.addMaterial({"red", {0.63, 0.065, 0.05}});
    const int green = s.addMaterial({"green", {0.14, 0.45, 0.091}});

    // Single-sided walls; the edge order makes every normal face into the box (see addQuadGrid).
    const glm::dvec3 x2{2.0, 0.0, 0.0}, y2{0.0, 2.0, 0.0}, z2{0.0, 0.0, 2.0};
    addWall(s, "floor", white, {-1.0, 0.0, -1.0}, z2, x2);      // normal +y
    addWall(s, "ceiling", white, {-1.0, 2.0, -1.0}, x2, z2);    // normal -y
    addWall(s, "backWall", white, {-1.0, 0.0, -1.0}, x2, y2);   // normal +z
    addWall(s, "leftWall", red, {-1.0, 0.0, -1.0}, y2, z2);     // normal +x
    addWall(s, "rightWall", green, {1.0, 0.0, -1.0}, z2, y2);   // normal -x

    // Blocks: 0.6 m square footprint; the short one front-right, the tall one back-left. They stand on
    // the floor, so the hidden bottom face is left out.
    const double deg17 = 17.0 * std::numbers::pi / 180.0;
    addBox(s.addObject("shortBox", white).mesh, Frame::yawed({0.33, 0.0, 0.37}, -deg17), {-0.3, 0.0, -0.3},
           {0.3, 0.6, 0.3}, kBoxCell, kBoxNoBottom);
    addBox(s.addObject("tallBox", white).mesh, Frame::yawed({-0.33, 0.0, -0.28}, deg17), {-0.3, 0.0, -0.3},
           {0.3, 1.2, 0.3}, kBoxCell, kBoxNoBottom);

    Light key;
    key.name = "key";
    key.type = LightType::Spot;
    key.color = {1.0, 1.0, 1.0};
    key.intensity = 3.0;
    key.range = 6.0;
    key.position = {0.0, 1.9, 0.0};
    key.direction = {0.0, -1.0, 0.0};
    key.innerConeAngle = 0.7;
    key.outerConeAngle = 0.85;
    s.lights.push_back(key);

    s.camera.position = {0.0, 1.0, 3.9};
    s.camera.target = {0.0, 1.0, 0.0};
    s.camera.yfovDegrees = 40.0;
    s.camera.znear = 0.05;
    s.camera.zfar = 100.0;
    return s;
}

}  // namespace lightwire::scenegen

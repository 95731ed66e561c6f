// Dynamic and emissive lights in instant radiosity: sidecar animation (paths, colour, blinking),
// VPLs of emissive surfaces, and what a tick re-solves for each kind of change.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

#include <gtest/gtest.h>

#include "server/embree_scene.h"
#include "server/instant_radiosity.h"
#include "server/lighting_solver.h"
#include "tests/reference/test_scenes.h"

namespace lw {
namespace {

constexpr float kPi = 3.14159265358979f;

float meanChannel(const glm::vec3& c) { return (c.r + c.g + c.b) / 3.0f; }

TEST(LightAnimation, PathColourAndBlinkAtTimes) {
    Scene scene = test::boxWithPointLight(1.0f, glm::vec3(0.5f), glm::vec3(2.0f));
    LightAnimation& a = scene.lights[0].animation;
    a.path = {{0.0f, {0, 0, 0}}, {2.0f, {1, 0, 0}}};
    a.pathLoop = true;
    a.color = {{0.0f, {1, 1, 1}}, {1.0f, {0, 0.5f, 1}}};
    a.blinkPeriodSeconds = 4.0f;
    a.blinkOnFraction = 0.75f;
    EXPECT_TRUE(a.animated());
    const Light at05 = scene.lightsAt(0.5)[0];
    EXPECT_NEAR(at05.position.x, 0.25f, 1e-6f);
    EXPECT_NEAR(at05.intensity.r, 2.0f * 0.5f, 1e-6f);
    EXPECT_NEAR(at05.intensity.b, 2.0f, 1e-6f);
    EXPECT_NEAR(scene.lightsAt(2.5)[0].position.x, 0.25f, 1e-6f) << "the path loops with the last key's time";
    EXPECT_EQ(scene.lightsAt(3.5)[0].intensity, glm::vec3(0.0f)) << "off for the last quarter of each period";
    EXPECT_GT(meanChannel(scene.lightsAt(4.5)[0].intensity), 0.0f);
}

TEST(LightAnimation, SidecarIsParsed) {
    const std::filesystem::path cornell = std::filesystem::path(LIGHTWIRE_SCENES_DIR) / "cornell";
    if (!std::filesystem::exists(cornell / "cornell.gltf")) GTEST_SKIP() << "no built Cornell box at " << cornell;
    const auto dir = std::filesystem::temp_directory_path() / "lightwire_animation_test";
    std::filesystem::create_directories(dir);
    for (const char* f : {"cornell.gltf", "cornell.bin"})
        std::filesystem::copy_file(cornell / f, dir / f, std::filesystem::copy_options::overwrite_existing);
    std::ofstream(dir / "cornell.lightwire.json") << R"({"lightwire": 1, "animation": {"key": {
        "path": {"loop": false, "keys": [{"time": 0, "position": [0, 1.5, 0]}, {"time": 1, "position": [0.5, 1.5, 0]}]},
        "color": {"keys": [{"time": 0, "color": [1, 1, 1]}, {"time": 1, "color": [1, 0, 0]}]},
        "blink": {"periodSeconds": 2, "onFraction": 0.5}}}})";
    const Scene scene = loadScene(dir / "cornell.gltf");
    ASSERT_EQ(scene.lights.size(), 1u);
    EXPECT_TRUE(scene.lights[0].animation.animated());
    const Light l = scene.lightsAt(0.5)[0];
    EXPECT_NEAR(l.position.x, 0.25f, 1e-5f);
    EXPECT_NEAR(l.intensity.g / scene.lights[0].light.intensity.g, 0.5f, 1e-5f);
    EXPECT_EQ(scene.lightsAt(1.5)[0].intensity, glm::vec3(0.0f));

    std::ofstream(dir / "cornell.lightwire.json") << R"({"lightwire": 1, "animation": {"key": {"blink": {"periodSeconds": 0}}}})";
    EXPECT_THROW(loadScene(dir / "cornell.gltf"), SceneError);
    std::filesystem::remove_all(dir);
}

TEST(LightingSolver, ColourChangeRescalesVplsWithoutRays) {
    Scene scene = test::boxWithPointLight(1.0f, glm::vec3(0.6f), glm::vec3(1.0f));
    scene.lights[0].animation.color = {{0.0f, {1, 1, 1}}, {1.0f, {2, 1, 0.5f}}};
    LightingSolver solver(scene, VplSettings{512, 1, 0.05f});
    TickStats first, second;
    const auto a = solver.update(0.0, first);
    const auto b = solver.update(1.0, second);
    EXPECT_EQ(second.lightsResolved, 0u);
    EXPECT_EQ(second.lightsRescaled, 1u);
    EXPECT_EQ(second.vpl.raysTraced, 0u);
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 1; i < a.size(); ++i) {
        EXPECT_EQ(a[i].id, b[i].id);
        EXPECT_EQ(a[i].position, b[i].position);
        EXPECT_NEAR(b[i].intensity.r, 2.0f * a[i].intensity.r, 1e-6f * a[i].intensity.r);
        EXPECT_NEAR(b[i].intensity.b, 0.5f * a[i].intensity.b, 1e-6f * a[i].intensity.b);
    }
    // The rescaled VPLs are those a fresh solve of the recoloured light gives.
    const EmbreeScene embree(scene);
    const InstantRadiosity ir(scene, embree, VplSettings{512, 1, 0.05f});
    const auto fresh = ir.solveLight(0, scene.lightsAt(1.0)[0]);
    ASSERT_EQ(fresh.size() + 1, b.size());
    for (size_t i = 0; i < fresh.size(); ++i) {
        EXPECT_NEAR(fresh[i].intensity.g, b[i + 1].intensity.g, 1e-5f * fresh[i].intensity.g);
        EXPECT_NEAR(fresh[i].rangeMeters, b[i + 1].rangeMeters, 1e-5f * fresh[i].rangeMeters);
    }
}

TEST(LightingSolver, BlinkingLightDropsAndRegainsItsVplsWithTheSameIds) {
    Scene scene = test::boxWithPointLight(1.0f, glm::vec3(0.6f), glm::vec3(1.0f));
    scene.lights[0].animation.blinkPeriodSeconds = 2.0f;
    scene.lights[0].animation.blinkOnFraction = 0.5f;
    LightingSolver solver(scene, VplSettings{256, 1, 0.05f});
    TickStats s0, s1, s2;
    const auto on = solver.update(0.0, s0);
    const auto off = solver.update(1.5, s1);
    const auto again = solver.update(2.1, s2);
    EXPECT_EQ(s1.vplCount, 0u) << "a light that is off holds no VPLs";
    ASSERT_EQ(on.size(), again.size());
    for (size_t i = 0; i < on.size(); ++i) {
        EXPECT_EQ(on[i].id, again[i].id);
        EXPECT_EQ(on[i].position, again[i].position);
    }
    EXPECT_EQ(off.size(), 1u);
}

TEST(InstantRadiosity, EmissiveSurfacesEmitVplsWithTheirFlux) {
    // A two-sided emissive square floating in a closed box: every path hits a wall, so the first
    // bounce carries albedo * 2 pi A Le, and each VPL takes the emitter's colour.
    const float a = 0.5f;
    Scene scene;
    const uint32_t walls = test::addMaterial(scene, glm::vec3(a));
    const glm::vec3 le(1.0f, 0.5f, 0.25f);
    const uint32_t lamp = test::addMaterial(scene, glm::vec3(0.0f), le);
    test::addClosedBox(scene, walls, 1.0f, 2);
    test::addQuad(scene, lamp, {-0.2f, 0.5f, -0.2f}, {0.2f, 0.5f, -0.2f}, {0.2f, 0.5f, 0.2f}, {-0.2f, 0.5f, 0.2f}, 2);
    test::finish(scene);
    const EmbreeScene embree(scene);
    const InstantRadiosity ir(scene, embree, VplSettings{4096, 2, 0.05f});
    const float expectedFlux = 2.0f * kPi * 0.16f * meanChannel(le);
    EXPECT_NEAR(ir.emissiveFlux(), expectedFlux, 1e-4f * expectedFlux);
    EXPECT_EQ(ir.pathsFor(ir.emissiveLightIndex()), 2048u) << "no primary lights: the whole budget";
    VplStats stats;
    const auto vpls = ir.solve(scene.lightsAt(0.0), &stats);
    ASSERT_FALSE(vpls.empty());
    double bounce1 = 0.0, bounce2 = 0.0;
    for (const auto& v : vpls) {
        EXPECT_EQ(v.id / kVplIdBase, ir.emissiveLightIndex() + 1);
        ASSERT_TRUE(std::isfinite(v.intensity.r) && std::isfinite(v.position.x));
        EXPECT_NEAR(v.intensity.g / v.intensity.r, 0.5f, 1e-4f) << "VPLs keep the emitter's colour";
        ((v.id % kVplIdBase) % 2 == 0 ? bounce1 : bounce2) += kPi * meanChannel(v.intensity);
    }
    EXPECT_NEAR(bounce1 / expectedFlux, a, 0.01 * a);
    // The second bounce may hit the black lamp and stop there: bounded by a^2, close to it.
    EXPECT_LE(bounce2 / expectedFlux, a * a * 1.001);
    EXPECT_GT(bounce2 / expectedFlux, 0.8 * a * a);
    // Emission does not move: the solver solves it at the first tick only.
    LightingSolver solver(scene, VplSettings{4096, 2, 0.05f});
    TickStats t0, t1;
    EXPECT_EQ(solver.update(0.0, t0).size(), vpls.size());
    solver.update(1.0, t1);
    EXPECT_EQ(t1.vpl.raysTraced, 0u);
}

}  // namespace
}  // namespace lw

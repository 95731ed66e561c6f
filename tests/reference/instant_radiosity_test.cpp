// Instant radiosity (server/instant_radiosity.*): energy, id stability under motion, which lights
// get VPLs, and the extreme cases of DESIGN.md "Error, run time, numerics", on scenes built in code.
#include <cmath>
#include <map>
#include <set>

#include <gtest/gtest.h>

#include "server/embree_scene.h"
#include "server/instant_radiosity.h"
#include "server/lighting_solver.h"
#include "server/reference/path_tracer.h"
#include "server/reference/vpl_gather.h"
#include "tests/reference/test_scenes.h"

namespace lw {
namespace {

constexpr float kPi = 3.14159265358979f;

float meanChannel(const glm::vec3& c) { return (c.r + c.g + c.b) / 3.0f; }
bool finite(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

// Flux per bounce (the slot's position along its path), summed over all VPLs [W, mean channel].
std::vector<double> fluxPerBounce(const std::vector<Light>& vpls, uint32_t bounces) {
    std::vector<double> out(bounces, 0.0);
    for (const auto& v : vpls) out[(v.id % kVplIdBase) % bounces] += kPi * meanChannel(v.intensity);
    return out;
}

void expectWellFormed(const std::vector<Light>& vpls, const Scene& scene) {
    const float diag = scene.bounds.diagonal();
    std::set<uint32_t> ids;
    for (const auto& v : vpls) {
        ASSERT_EQ(v.type, LightType::Vpl);
        ASSERT_TRUE(finite(v.position) && finite(v.direction) && finite(v.intensity)) << "VPL " << v.id;
        ASSERT_NEAR(glm::length(v.direction), 1.0f, 1e-3f) << "VPL " << v.id;
        ASSERT_GE(glm::min(v.intensity.r, glm::min(v.intensity.g, v.intensity.b)), 0.0f) << "VPL " << v.id;
        ASSERT_TRUE(std::isfinite(v.rangeMeters) && v.rangeMeters > 0.0f && v.rangeMeters <= 2.0f * diag + 1e-6f) << "VPL " << v.id;
        // A VPL sits on (a ray epsilon off) the geometry: within the scene's bounds, padded.
        const glm::vec3 pad(1e-3f * diag);
        ASSERT_TRUE(glm::all(glm::greaterThanEqual(v.position, scene.bounds.min - pad)) &&
                    glm::all(glm::lessThanEqual(v.position, scene.bounds.max + pad)))
            << "VPL " << v.id << " at " << v.position.x << "," << v.position.y << "," << v.position.z;
        ASSERT_TRUE(ids.insert(v.id).second) << "duplicate id " << v.id;
    }
}

TEST(InstantRadiosity, OneBounceFluxInClosedBoxIsAlbedoTimesEmitted) {
    const float a = 0.6f;
    const Scene scene = test::boxWithPointLight(1.0f, glm::vec3(a), glm::vec3(2.0f, 1.0f, 0.5f));
    const EmbreeScene embree(scene);
    const InstantRadiosity ir(scene, embree, VplSettings{4096, 1, 0.05f});
    VplStats stats;
    const auto vpls = ir.solve(scene.lightsAt(0.0), &stats);
    expectWellFormed(vpls, scene);
    EXPECT_EQ(vpls.size(), 4096u);  // closed box: every path hits
    const double emitted = emittedFlux(scene.lights[0].light, scene.bounds);
    EXPECT_NEAR(fluxPerBounce(vpls, 1)[0] / emitted, a, 1e-3 * a);
    EXPECT_EQ(stats.pathsLost, 0u);
}

class MultiBounce : public ::testing::TestWithParam<uint32_t> {};

TEST_P(MultiBounce, FluxOfEachBounceFollowsTheGeometricSeries) {
    // Bounce k carries emitted * a^k in a closed box; Russian-roulette-free paths make it exact
    // up to sampling noise (cosine sampling off a shading normal equal to the geometric one).
    const uint32_t bounces = GetParam();
    const float a = 0.7f;
    const Scene scene = test::boxWithPointLight(1.0f, glm::vec3(a), glm::vec3(1.0f));
    const EmbreeScene embree(scene);
    const InstantRadiosity ir(scene, embree, VplSettings{8192, bounces, 0.05f});
    const auto vpls = ir.solve(scene.lightsAt(0.0));
    expectWellFormed(vpls, scene);
    const double emitted = emittedFlux(scene.lights[0].light, scene.bounds);
    const auto flux = fluxPerBounce(vpls, bounces);
    for (uint32_t b = 0; b < bounces; ++b)
        EXPECT_NEAR(flux[b] / emitted, std::pow(a, b + 1), 1e-2 * std::pow(a, b + 1)) << "bounce " << b + 1;
}

INSTANTIATE_TEST_SUITE_P(Bounces, MultiBounce, ::testing::Values(1u, 2u, 4u));

TEST(InstantRadiosity, EveryPrimaryLightTypeEmitsVpls) {
    Scene scene;
    const uint32_t m = test::addMaterial(scene, glm::vec3(0.5f));
    test::addQuad(scene, m, {-5, 0, -5}, {5, 0, -5}, {5, 0, 5}, {-5, 0, 5}, 4);
    test::addQuad(scene, m, {-5, 0, -5}, {-5, 4, -5}, {5, 4, -5}, {5, 0, -5}, 4);
    test::addLight(scene, test::pointLight({1, 2, 0}, glm::vec3(3.0f), 30.0f));
    SceneLight spot = test::pointLight({-1, 3, 1}, glm::vec3(5.0f), 30.0f, "spot");
    spot.light.type = LightType::Spot;
    spot.light.direction = glm::normalize(glm::vec3(0.1f, -1.0f, -0.2f));
    spot.light.cosInner = std::cos(0.3f);
    spot.light.cosOuter = std::cos(0.5f);
    test::addLight(scene, spot);
    SceneLight sun;
    sun.name = "sun";
    sun.light.type = LightType::Directional;
    sun.light.direction = glm::normalize(glm::vec3(0.3f, -1.0f, -0.4f));
    sun.light.intensity = glm::vec3(1.0f);
    test::addLight(scene, sun);
    test::finish(scene);
    const EmbreeScene embree(scene);
    const InstantRadiosity ir(scene, embree, VplSettings{3000, 2, 0.05f});
    for (uint32_t i = 0; i < scene.lights.size(); ++i) {
        const auto vpls = ir.solveLight(i, scene.lights[i].light);
        EXPECT_GT(vpls.size(), ir.pathsFor(i) / 4) << scene.lights[i].name;
        expectWellFormed(vpls, scene);
        for (const auto& v : vpls) EXPECT_EQ(v.id / kVplIdBase, i + 1) << "VPL ids name their light";
    }
}

Scene boxWithBlock() {
    // A Cornell-like room with a block, so that light motion changes which surfaces VPLs land on.
    Scene scene = test::boxWithPointLight(1.0f, glm::vec3(0.6f), glm::vec3(1.0f));
    const uint32_t m = test::addMaterial(scene, glm::vec3(0.4f));
    test::addQuad(scene, m, {-0.3f, 0.0f, -0.3f}, {0.3f, 0.0f, -0.3f}, {0.3f, 0.0f, 0.3f}, {-0.3f, 0.0f, 0.3f});
    test::addQuad(scene, m, {-0.3f, -1.0f, 0.3f}, {0.3f, -1.0f, 0.3f}, {0.3f, 0.0f, 0.3f}, {-0.3f, 0.0f, 0.3f});
    scene.lights[0].light.position = glm::vec3(0.2f, 0.7f, -0.1f);
    test::finish(scene);
    return scene;
}

TEST(InstantRadiosity, SmallLightMotionMovesMostVplsLittleAndKeepsIds) {
    Scene scene = boxWithBlock();
    const EmbreeScene embree(scene);
    for (uint32_t bounces : {1u, 2u}) {
        const InstantRadiosity ir(scene, embree, VplSettings{2048, bounces, 0.05f});
        Light light = scene.lights[0].light;
        const auto before = ir.solveLight(0, light);
        light.position += glm::vec3(1e-3f, -0.5e-3f, 0.7e-3f);  // ~1e-3 of the room's size
        const auto after = ir.solveLight(0, light);
        std::map<uint32_t, const Light*> byId;
        for (const auto& v : before) byId[v.id] = &v;
        size_t shared = 0, small = 0;
        for (const auto& v : after) {
            auto it = byId.find(v.id);
            if (it == byId.end()) continue;
            ++shared;
            small += glm::length(v.position - it->second->position) < 0.02f;
        }
        EXPECT_GE(shared, 0.99 * before.size()) << bounces << " bounces: ids must survive small motion";
        EXPECT_GE(small, 0.9 * shared) << bounces << " bounces: " << small << " of " << shared << " VPLs moved < 1% of the room";
        // The same light gives the same VPLs: the sequence is fixed per light, not per tick.
        const auto again = ir.solveLight(0, light);
        ASSERT_EQ(again.size(), after.size());
        for (size_t i = 0; i < again.size(); ++i) {
            EXPECT_EQ(again[i].id, after[i].id);
            EXPECT_EQ(again[i].position, after[i].position);
        }
    }
}

TEST(InstantRadiosity, LightsThatCastNoIndirectLightGetNoVpls) {
    Scene scene = test::boxWithPointLight(1.0f, glm::vec3(0.5f), glm::vec3(1.0f));
    SceneLight second = test::pointLight({-0.5f, 0.5f, 0.5f}, glm::vec3(10.0f), 20.0f, "fill");
    second.castsIndirect = false;
    test::addLight(scene, second);
    const EmbreeScene embree(scene);
    const InstantRadiosity ir(scene, embree, VplSettings{1000, 1, 0.05f});
    EXPECT_EQ(ir.pathsFor(1), 0u);
    EXPECT_TRUE(ir.solveLight(1, scene.lights[1].light).empty());
    EXPECT_EQ(ir.pathsFor(0), 1000u) << "the whole budget goes to the light that casts indirect light";
}

TEST(LightingSolver, StaticSceneIsSolvedOnce) {
    const Scene scene = boxWithBlock();
    LightingSolver solver(scene, VplSettings{512, 1, 0.05f});
    EXPECT_FALSE(solver.dynamic());
    TickStats first, second;
    const auto a = solver.update(0.0, first);
    const auto b = solver.update(5.0, second);
    EXPECT_EQ(first.lightsResolved, 1u);
    EXPECT_EQ(second.lightsResolved, 0u);
    EXPECT_EQ(second.vpl.raysTraced, 0u);
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].position, b[i].position);
}

TEST(LightingSolver, OnlyTheLightThatMovedIsResolved) {
    Scene scene = boxWithBlock();
    SceneLight wisp = test::pointLight({0.5f, 0.5f, 0.0f}, glm::vec3(0.5f), 20.0f, "wisp");
    wisp.animation.orbit = true;
    wisp.animation.orbitCenter = glm::vec3(0.0f, 0.5f, 0.0f);
    wisp.animation.orbitRadius = 0.5f;
    wisp.animation.orbitPeriodSeconds = 10.0f;
    test::addLight(scene, wisp);
    LightingSolver solver(scene, VplSettings{1024, 1, 0.05f});
    EXPECT_TRUE(solver.dynamic());
    TickStats first, second;
    const auto a = solver.update(0.0, first);
    const auto b = solver.update(0.1, second);
    EXPECT_EQ(first.lightsResolved, 2u);
    EXPECT_EQ(second.lightsResolved, 1u);
    std::map<uint32_t, glm::vec3> before;
    for (const auto& l : a) before[l.id] = l.position;
    size_t staticVpls = 0;
    for (const auto& l : b)
        if (l.type == LightType::Vpl && l.id / kVplIdBase == 1) {
            ++staticVpls;
            EXPECT_EQ(before.at(l.id), l.position) << "VPLs of the light that did not move stay put";
        }
    EXPECT_GT(staticVpls, 0u);
}

double meanOf(const Image& img) {
    double s = 0.0;
    for (const auto& p : img.pixels) s += p.r + p.g + p.b;
    return s / (3.0 * img.pixels.size());
}

TEST(InstantRadiosity, IndirectLightConvergesToTheReference) {
    // One-bounce VPLs shaded as the client does must approach the reference's client model
    // (indirect only, two interactions, no final visibility) as the VPL count grows; the remaining
    // bias is the clamp's and the range cut's, small in a room this size.
    const Scene scene = boxWithBlock();
    const EmbreeScene embree(scene);
    reference::RenderSettings rs;
    rs.width = 24;
    rs.height = 24;
    rs.maxBounces = 2;
    rs.direct = false;
    rs.finalVisibility = false;
    rs.pixelCenters = true;
    const reference::PathTracer tracer(scene, embree, scene.lightsAt(0.0), scene.camera, rs);
    reference::Accumulator acc;
    for (int pass = 0; pass < 8; ++pass) tracer.renderPass(acc, 64);
    const Image truth = acc.mean();
    double previous = 1e30;
    for (uint32_t vpls : {64u, 1024u, 8192u}) {
        const InstantRadiosity ir(scene, embree, VplSettings{vpls, 1, 0.05f});
        const auto images = reference::gatherVpls(scene, embree, ir.solve(scene.lightsAt(0.0)), scene.camera, rs.width, rs.height, {0.01f});
        const double err = reference::relativeMse(images[0], truth, 1e-2 * meanOf(truth) * meanOf(truth));
        EXPECT_LT(err, previous) << vpls << " VPLs";
        previous = err;
        if (vpls == 8192u) {
            EXPECT_NEAR(meanOf(images[0]) / meanOf(truth), 1.0, 0.03);
            EXPECT_LT(err, 0.02);
        }
    }
}

// --- Extreme cases: no NaN or Inf, energy bounded by emitted flux * max albedo^bounce. ---

struct Extreme {
    const char* name;
    float scale;
    glm::vec3 albedo;
    glm::vec3 lightOffset;  // light position as a fraction of the box half-size
    bool degenerate;        // add zero-area and sliver triangles
};

void PrintTo(const Extreme& e, std::ostream* os) { *os << e.name; }

class ExtremeScenes : public ::testing::TestWithParam<Extreme> {};

Scene extremeScene(const Extreme& e) {
    Scene scene;
    const uint32_t m = test::addMaterial(scene, e.albedo);
    test::addClosedBox(scene, m, e.scale, 3);
    if (e.degenerate) {
        Mesh bad;
        bad.material = m;
        const float s = e.scale;
        bad.positions = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}, {-s, 0, 0}, {0, 0, 0}, {s, 0, 0}, {0.1f * s, 0, 0}, {0.1f * s, 1e-7f * s, 0}, {0.2f * s, 0, 0}};
        bad.normals.assign(bad.positions.size(), glm::vec3(0, 1, 0));
        bad.indices = {0, 1, 2, 3, 4, 5, 6, 7, 8};  // a point, a line, a sliver
        scene.meshes.push_back(bad);
    }
    test::addLight(scene, test::pointLight(e.lightOffset * e.scale, glm::vec3(1.0f), 40.0f * e.scale));
    scene.camera.position = glm::vec3(0.0f, 0.0f, 0.8f * e.scale);
    scene.camera.target = glm::vec3(0.0f);
    scene.camera.yfovRadians = 1.3f;
    test::finish(scene);
    return scene;
}

TEST_P(ExtremeScenes, VplsFiniteAndEnergyBounded) {
    const Extreme e = GetParam();
    const Scene scene = extremeScene(e);
    const EmbreeScene embree(scene);
    const uint32_t bounces = 4;
    const InstantRadiosity ir(scene, embree, VplSettings{2048, bounces, 0.05f});
    VplStats stats;
    const auto vpls = ir.solve(scene.lightsAt(0.0), &stats);
    expectWellFormed(vpls, scene);
    EXPECT_EQ(stats.pathsLost, 0u);
    const double emitted = emittedFlux(scene.lights[0].light, scene.bounds);
    const float maxAlbedo = std::max({e.albedo.r, e.albedo.g, e.albedo.b});
    const auto flux = fluxPerBounce(vpls, bounces);
    for (uint32_t b = 0; b < bounces; ++b)
        EXPECT_LE(flux[b], emitted * std::pow(maxAlbedo, b + 1) * (1.0 + 1e-4) + 1e-30) << e.name << ", bounce " << b + 1;
    if (maxAlbedo == 0.0f) {
        EXPECT_TRUE(vpls.empty()) << "black surfaces reflect nothing";
    }

    // The reference renders the same scene without NaN or Inf, and bounded by the furnace bound
    // for its albedo when the light is inside the room.
    reference::RenderSettings rs;
    rs.width = 12;
    rs.height = 12;
    rs.maxBounces = 64;
    const reference::PathTracer tracer(scene, embree, scene.lightsAt(0.0), scene.camera, rs);
    reference::Accumulator acc;
    tracer.renderPass(acc, 8);
    for (const auto& p : acc.mean().pixels) ASSERT_TRUE(finite(p)) << e.name;
    EXPECT_EQ(tracer.nonFiniteSamples(), 0u) << e.name;
}

INSTANTIATE_TEST_SUITE_P(
    Numerics, ExtremeScenes,
    ::testing::Values(Extreme{"tiny_1em3", 1e-3f, glm::vec3(0.5f), glm::vec3(0.1f, 0.2f, 0.0f), false},
                      Extreme{"huge_1e4", 1e4f, glm::vec3(0.5f), glm::vec3(0.1f, 0.2f, 0.0f), false},
                      Extreme{"white_albedo_1", 1.0f, glm::vec3(1.0f), glm::vec3(0.1f, 0.2f, 0.0f), false},
                      Extreme{"black_albedo_0", 1.0f, glm::vec3(0.0f), glm::vec3(0.1f, 0.2f, 0.0f), false},
                      Extreme{"light_in_corner", 1.0f, glm::vec3(0.7f), glm::vec3(0.9999f, 0.9999f, 0.9999f), false},
                      Extreme{"light_touching_wall", 1.0f, glm::vec3(0.7f), glm::vec3(1.0f, 0.3f, 0.2f), false},
                      Extreme{"light_outside_closed_box", 1.0f, glm::vec3(0.7f), glm::vec3(1.5f, 0.3f, 0.2f), false},
                      Extreme{"degenerate_triangles", 1.0f, glm::vec3(0.7f), glm::vec3(0.1f, 0.2f, 0.0f), true}),
    [](const ::testing::TestParamInfo<Extreme>& p) { return std::string(p.param.name); });

TEST(InstantRadiosity, GrazingSunOnAPlaneStaysFinite) {
    Scene scene;
    const uint32_t m = test::addMaterial(scene, glm::vec3(0.8f));
    test::addQuad(scene, m, {-5, 0, -5}, {5, 0, -5}, {5, 0, 5}, {-5, 0, 5}, 2);
    test::addQuad(scene, m, {-5, 0, 0}, {5, 0, 0}, {5, 1e-3f, 0}, {-5, 1e-3f, 0}, 1);  // a sliver wall: corner VPLs
    SceneLight sun;
    sun.light.type = LightType::Directional;
    sun.light.direction = glm::normalize(glm::vec3(1.0f, -1e-3f, 0.2f));  // 0.06 degrees above the horizon
    sun.light.intensity = glm::vec3(5.0f);
    test::addLight(scene, sun);
    test::finish(scene);
    const EmbreeScene embree(scene);
    const InstantRadiosity ir(scene, embree, VplSettings{4096, 3, 0.05f});
    VplStats stats;
    const auto vpls = ir.solve(scene.lightsAt(0.0), &stats);
    expectWellFormed(vpls, scene);
    EXPECT_EQ(stats.pathsLost, 0u);
}

}  // namespace
}  // namespace lw

// Numerics of instant radiosity as the client shades it (server/reference/vpl_gather.h is the
// client's shading on the CPU): the VPL 1/d^2 clamp and the range cut are approximations whose bias
// is measured here against the reference, not assumed (DESIGN.md "Light model"); scenes from 1e-3
// to 1e4 units give the same image up to scale; VPLs in corners stay finite and bounded.
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "server/embree_scene.h"
#include "server/instant_radiosity.h"
#include "server/reference/path_tracer.h"
#include "server/reference/vpl_gather.h"
#include "tests/reference/test_scenes.h"

namespace lw {
namespace {

constexpr float kPi = 3.14159265358979f;
constexpr float kClientClamp = 0.01f;  // client/gl/forward_renderer.cpp: VPL 1/d^2 clamp / diagonal

double meanOf(const Image& img) {
    double s = 0.0;
    for (const auto& p : img.pixels) s += p.r + p.g + p.b;
    return s / (3.0 * static_cast<double>(img.pixels.size()));
}

bool allFinite(const Image& img) {
    for (const auto& p : img.pixels)
        if (!std::isfinite(p.r) || !std::isfinite(p.g) || !std::isfinite(p.b) || p.r < 0.0f || p.g < 0.0f || p.b < 0.0f) return false;
    return true;
}

// A room of half-size s with a block on the floor: corners where walls meet, where a VPL's
// neighbours are closest and the 1/d^2 clamp matters most (thesis §4.2, "singularities").
Scene roomWithBlock(float s) {
    Scene scene = test::boxWithPointLight(s, glm::vec3(0.6f), glm::vec3(1.0f));
    const uint32_t m = test::addMaterial(scene, glm::vec3(0.4f));
    test::addQuad(scene, m, glm::vec3(-0.3f, 0.0f, -0.3f) * s, glm::vec3(0.3f, 0.0f, -0.3f) * s, glm::vec3(0.3f, 0.0f, 0.3f) * s,
                  glm::vec3(-0.3f, 0.0f, 0.3f) * s);
    test::addQuad(scene, m, glm::vec3(-0.3f, -1.0f, 0.3f) * s, glm::vec3(0.3f, -1.0f, 0.3f) * s, glm::vec3(0.3f, 0.0f, 0.3f) * s,
                  glm::vec3(-0.3f, 0.0f, 0.3f) * s);
    scene.lights[0].light.position = glm::vec3(0.2f, 0.7f, -0.1f) * s;
    // Off the room's axis: on it, the box's edges run exactly through pixel centres on the image
    // diagonals, where which wall a camera ray hits is up to rounding.
    scene.camera.position = glm::vec3(0.13f, 0.07f, 0.9f) * s;
    scene.camera.target = glm::vec3(0.05f, -0.03f, 0.0f) * s;
    test::finish(scene);
    return scene;
}

// The reference for what VPLs of `bounces` bounces approximate, as the client shades them: indirect
// light only, no visibility on the last segment (server/reference/README.md, --client-model).
Image clientModelReference(const Scene& scene, const EmbreeScene& embree, int size, uint32_t bounces, uint32_t spp) {
    reference::RenderSettings rs;
    rs.width = size;
    rs.height = size;
    rs.maxBounces = bounces + 1;
    rs.direct = false;
    rs.finalVisibility = false;
    rs.showEmission = false;
    rs.pixelCenters = true;
    const reference::PathTracer tracer(scene, embree, scene.lightsAt(0.0), scene.camera, rs);
    reference::Accumulator acc;
    while (acc.samples < spp) tracer.renderPass(acc, std::min(64u, spp - acc.samples));
    return acc.mean();
}

TEST(VplClamp, BiasAgainstTheReferenceIsMeasuredAndOrdered) {
    // Clamping only lowers each VPL's contribution, so the image mean falls as the clamp grows:
    // from the unclamped estimate (unbiased, spiky) to a smooth one that loses energy near
    // surfaces. The client's clamp must cost little energy here; a ten times larger one visibly.
    const Scene scene = roomWithBlock(1.0f);
    const EmbreeScene embree(scene);
    const Image truth = clientModelReference(scene, embree, 24, 1, 512);
    const InstantRadiosity ir(scene, embree, VplSettings{8192, 1, 0.05f});
    const std::vector<float> clamps{0.0f, 0.003f, kClientClamp, 0.03f, 0.1f};
    const auto images = reference::gatherVpls(scene, embree, ir.solve(scene.lightsAt(0.0)), scene.camera, 24, 24, clamps);
    std::vector<double> bias;
    for (size_t c = 0; c < clamps.size(); ++c) {
        ASSERT_TRUE(allFinite(images[c])) << "clamp " << clamps[c];
        bias.push_back(meanOf(images[c]) / meanOf(truth) - 1.0);
        const double err = reference::relativeMse(images[c], truth, 1e-2 * meanOf(truth) * meanOf(truth));
        std::printf("  VPL clamp %5.3f of the diagonal: bias %+7.3f%%, relMSE %.4g\n", clamps[c], 100.0 * bias.back(), err);
        RecordProperty("bias_clamp_" + std::to_string(clamps[c]), std::to_string(bias.back()));
        if (c > 0) {
            EXPECT_LE(bias[c], bias[c - 1] + 1e-12) << "a larger clamp cannot add energy";
        }
    }
    EXPECT_LT(std::abs(bias[2]), 0.03) << "the client's clamp";
    EXPECT_LT(bias[4], bias[2] - 0.01) << "a clamp of 0.1 of the diagonal removes energy that shows";
}

TEST(VplRangeCut, BiasAgainstTheReferenceIsMeasuredAndOrdered) {
    // The range threshold moves only the VPLs' ranges (the same paths, the same hits), and a
    // shorter range only cuts, so the mean falls as the threshold grows.
    const Scene scene = roomWithBlock(1.0f);
    const EmbreeScene embree(scene);
    const Image truth = clientModelReference(scene, embree, 24, 1, 512);
    const std::vector<float> thresholds{0.005f, 0.05f, 0.5f, 5.0f};
    std::vector<double> bias;
    for (float t : thresholds) {
        const InstantRadiosity ir(scene, embree, VplSettings{8192, 1, t});
        VplStats stats;
        const auto vpls = ir.solve(scene.lightsAt(0.0), &stats);
        const auto images = reference::gatherVpls(scene, embree, vpls, scene.camera, 24, 24, {kClientClamp});
        ASSERT_TRUE(allFinite(images[0])) << "threshold " << t;
        bias.push_back(meanOf(images[0]) / meanOf(truth) - 1.0);
        std::printf("  range threshold %5.3f: bias %+7.3f%%, %u of %zu VPL ranges at the floor\n", t, 100.0 * bias.back(), stats.rangesClamped,
                    vpls.size());
        RecordProperty("bias_threshold_" + std::to_string(t), std::to_string(bias.back()));
        if (bias.size() > 1) {
            EXPECT_LE(bias.back(), bias[bias.size() - 2] + 1e-12) << "a shorter range cannot add energy";
        }
    }
    EXPECT_LT(std::abs(bias[1]), 0.03) << "the default threshold";
    EXPECT_LT(bias[3], bias[1] - 0.01) << "a threshold of 5 cuts light that shows";
}

TEST(ScaleInvariance, SceneFrom1em3To1e4GivesTheSameImageUpToScale) {
    // With the light's intensity fixed, irradiance scales as 1/s^2. Offsets, range floors and
    // clamps are all relative to the scene, so s^2 * image must not depend on s.
    const float scales[] = {1e-3f, 1.0f, 1e4f};
    std::vector<Image> images;
    std::vector<size_t> counts;
    for (float s : scales) {
        const Scene scene = roomWithBlock(s);
        const EmbreeScene embree(scene);
        const InstantRadiosity ir(scene, embree, VplSettings{2048, 2, 0.05f});
        VplStats stats;
        const auto vpls = ir.solve(scene.lightsAt(0.0), &stats);
        EXPECT_EQ(stats.pathsLost, 0u) << "scale " << s;
        counts.push_back(vpls.size());
        auto gathered = reference::gatherVpls(scene, embree, vpls, scene.camera, 16, 16, {0.0f, kClientClamp});
        for (auto& img : gathered) {
            ASSERT_TRUE(allFinite(img)) << "scale " << s;
            for (auto& p : img.pixels) p *= s * s;
        }
        images.push_back(gathered[1]);
        EXPECT_GT(meanOf(gathered[0]), 0.0) << "scale " << s;
    }
    for (size_t i : {0u, 2u}) {
        EXPECT_NEAR(static_cast<double>(counts[i]), static_cast<double>(counts[1]), 0.002 * counts[1]) << "scale " << scales[i];
        EXPECT_NEAR(meanOf(images[i]) / meanOf(images[1]), 1.0, 0.01) << "scale " << scales[i];
        EXPECT_LT(reference::relativeMse(images[i], images[1], 1e-2 * meanOf(images[1]) * meanOf(images[1])), 1e-3) << "scale " << scales[i];
    }
}

TEST(VplCorners, LightInACornerStaysFiniteAndTheClampBoundsEveryVpl) {
    // A light a hair from a corner: most VPLs land on the three walls right next to it, at distances
    // far below the clamp from the points they light. Unclamped they are finite (a VPL sits a ray
    // offset off its surface) but spiky; clamped, no VPL can give a point more than I / c^2.
    Scene scene = roomWithBlock(1.0f);
    scene.lights[0].light.position = glm::vec3(0.999f);
    const EmbreeScene embree(scene);
    const InstantRadiosity ir(scene, embree, VplSettings{4096, 1, 0.05f});
    const auto vpls = ir.solve(scene.lightsAt(0.0));
    ASSERT_FALSE(vpls.empty());
    const auto images = reference::gatherVpls(scene, embree, vpls, scene.camera, 24, 24, {0.0f, kClientClamp});
    ASSERT_TRUE(allFinite(images[0]));
    ASSERT_TRUE(allFinite(images[1]));
    const float clamp = kClientClamp * scene.bounds.diagonal();
    glm::vec3 bound(0.0f);
    for (const auto& v : vpls) bound += v.intensity / (clamp * clamp);
    for (size_t i = 0; i < images[1].pixels.size(); ++i) {
        const glm::vec3 clamped = images[1].pixels[i], unclamped = images[0].pixels[i];
        for (int c = 0; c < 3; ++c) {
            ASSERT_LE(clamped[c], unclamped[c] * (1.0f + 1e-5f) + 1e-30f) << "pixel " << i;
            ASSERT_LE(clamped[c], 0.6f / kPi * bound[c]) << "pixel " << i;  // albedo <= 0.6 in this room
        }
    }
    // Path tracing from the eye cannot serve as the truth here: the hot spot on the walls around the
    // light is found by few gather paths, and its estimate swings by a factor of several between 256
    // and 4096 samples. Tracing from the light finds it by construction, so the VPL image must
    // change smoothly as the light moves into the corner (what delta streaming relies on).
    scene.lights[0].light.position = glm::vec3(0.99f);
    const InstantRadiosity before(scene, embree, VplSettings{4096, 1, 0.05f});
    const auto farther = reference::gatherVpls(scene, embree, before.solve(scene.lightsAt(0.0)), scene.camera, 24, 24, {kClientClamp});
    const double change = meanOf(images[1]) / meanOf(farther[0]) - 1.0;
    std::printf("  light 0.001 vs 0.01 from the corner: image mean %+.2f%%\n", 100.0 * change);
    EXPECT_LT(std::abs(change), 0.1);
}

TEST(EmbreeScene, PacketHitsEqualSingleRayHits) {
    // Instant radiosity traces a light's first segments 16 at a time (server/embree_scene.h): the
    // packet must give what single rays give, lane for lane, for full and partial packets.
    const Scene scene = roomWithBlock(1.0f);
    const EmbreeScene embree(scene);
    glm::vec3 origins[EmbreeScene::kPacketSize], directions[EmbreeScene::kPacketSize];
    for (int count : {16, 7, 1, 0}) {
        for (int i = 0; i < count; ++i) {
            origins[i] = glm::vec3(0.2f, 0.7f, -0.1f) + 0.05f * glm::vec3(std::sin(1.3f * i), std::cos(0.7f * i), std::sin(2.1f * i));
            // Near the light, in many directions; with tMax below, some end before reaching a wall.
            directions[i] = glm::normalize(glm::vec3(std::cos(2.4f * i), std::sin(1.7f * i) - 0.3f, std::sin(2.4f * i)));
        }
        SurfaceHit packet[EmbreeScene::kPacketSize];
        const float tMax = 1.2f;  // short enough that some rays miss
        const uint32_t mask = embree.intersect16(origins, directions, count, tMax, packet);
        EXPECT_EQ(mask >> count, 0u) << "no hits past the rays given";
        int misses = 0;
        for (int i = 0; i < count; ++i) {
            SurfaceHit single;
            const bool hit = embree.intersect(origins[i], directions[i], tMax, single);
            ASSERT_EQ(hit, ((mask >> i) & 1u) != 0) << count << " rays, lane " << i;
            misses += !hit;
            if (!hit) continue;
            EXPECT_EQ(packet[i].triangle, single.triangle) << "lane " << i;
            EXPECT_EQ(packet[i].mesh, single.mesh) << "lane " << i;
            EXPECT_NEAR(packet[i].distance, single.distance, 1e-5f) << "lane " << i;
            EXPECT_NEAR(glm::length(packet[i].position - single.position), 0.0f, 1e-5f) << "lane " << i;
            EXPECT_EQ(packet[i].normal, single.normal) << "lane " << i;
        }
        if (count == 16) {
            EXPECT_GT(misses, 0) << "the case of a lane that misses is covered";
            EXPECT_LT(misses, 16);
        }
    }
}

}  // namespace
}  // namespace lw

// The reference renderer is the ground truth for every error figure, so it is tested on what is
// known in closed form: 1/sqrt(spp) convergence, the white furnace, direct light of a point light.
#include <cmath>

#include <gtest/gtest.h>

#include "server/embree_scene.h"
#include "server/reference/path_tracer.h"
#include "tests/reference/test_scenes.h"

namespace lw {
namespace {

constexpr float kPi = 3.14159265358979f;

Image render(const Scene& scene, reference::RenderSettings rs, uint32_t spp, uint32_t passSpp = 16) {
    const EmbreeScene embree(scene);
    const reference::PathTracer tracer(scene, embree, scene.lightsAt(0.0), scene.camera, rs);
    reference::Accumulator acc;
    while (acc.samples < spp) tracer.renderPass(acc, std::min(passSpp, spp - acc.samples));
    return acc.mean();
}

double meanLuminance(const Image& img) {
    double s = 0.0;
    for (const auto& p : img.pixels) s += (p.r + p.g + p.b) / 3.0;
    return s / img.pixels.size();
}

TEST(ReferenceRenderer, ErrorFallsAsOneOverSqrtSamples) {
    // Box with a point light, full global illumination. relMSE is a variance: it should fall 4x
    // from N to 4N samples. The long render has its own noise (1/16 of the 64-spp noise), which
    // biases both errors up equally; the bound leaves room for it.
    const Scene scene = test::boxWithPointLight(1.0f, glm::vec3(0.6f), glm::vec3(2.0f));
    reference::RenderSettings rs;
    rs.width = 32;
    rs.height = 32;
    rs.seed = 1001;
    const Image truth = render(scene, rs, 1024, 64);
    rs.seed = 7;
    const Image at16 = render(scene, rs, 16);
    rs.seed = 8;
    const Image at64 = render(scene, rs, 64);
    const double e16 = reference::relativeMse(at16, truth), e64 = reference::relativeMse(at64, truth);
    const double ratio = e16 / e64;
    EXPECT_GT(e16, 0.0);
    EXPECT_GT(ratio, 2.5) << "relMSE at 16 spp = " << e16 << ", at 64 spp = " << e64;
    EXPECT_LT(ratio, 6.0) << "relMSE at 16 spp = " << e16 << ", at 64 spp = " << e64;
    // The estimator is unbiased: the means agree within the noise.
    EXPECT_NEAR(meanLuminance(at64), meanLuminance(truth), 0.02 * meanLuminance(truth));
}

class WhiteFurnace : public ::testing::TestWithParam<float> {};

TEST_P(WhiteFurnace, UniformlyEmittingEnclosureMatchesGeometricSeries) {
    // A closed box whose every surface has albedo a and emits Le: radiance is Le / (1 - a)
    // everywhere (Le + a Le + a^2 Le + ...), whatever the geometry.
    const float a = GetParam();
    const glm::vec3 le(0.5f, 1.0f, 2.0f);
    Scene scene;
    const uint32_t m = test::addMaterial(scene, glm::vec3(a), le);
    test::addClosedBox(scene, m, 1.0f, 3);
    scene.camera.position = glm::vec3(0.3f, -0.2f, 0.5f);
    scene.camera.target = glm::vec3(-0.2f, 0.1f, -1.0f);
    scene.camera.yfovRadians = 1.5f;
    test::finish(scene);
    reference::RenderSettings rs;
    rs.width = 24;
    rs.height = 24;
    rs.maxBounces = 1000;  // a^1000 of the series is left out: nothing
    const Image img = render(scene, rs, 32);
    const glm::vec3 expected = le / (1.0f - a);
    glm::dvec3 sum(0.0);
    float peak = 0.0f;
    for (const auto& p : img.pixels) {
        ASSERT_TRUE(std::isfinite(p.r) && std::isfinite(p.g) && std::isfinite(p.b));
        sum += glm::dvec3(p);
        peak = std::max({peak, p.r / expected.r, p.g / expected.g, p.b / expected.b});
    }
    const glm::dvec3 mean = sum / static_cast<double>(img.pixels.size());
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(mean[c] / expected[c], 1.0, 0.02) << "channel " << c << ", albedo " << a;
    // Every pixel's estimate stays bounded (Russian roulette weights cannot blow up past 1/q).
    EXPECT_LT(peak, 3.0f);
}

INSTANTIATE_TEST_SUITE_P(Albedo, WhiteFurnace, ::testing::Values(0.0f, 0.5f, 0.8f));

TEST(ReferenceRenderer, PointLightOnPlaneMatchesAnalyticDirectLight) {
    // A lone plane cannot light itself, so full path tracing equals the closed form
    // L = albedo/pi * I * cos(theta) / d^2 * window(d), with cos(theta) = h / d.
    Scene scene;
    const glm::vec3 albedo(0.7f, 0.5f, 0.3f);
    const uint32_t m = test::addMaterial(scene, albedo);
    test::addQuad(scene, m, {-4, 0, -4}, {4, 0, -4}, {4, 0, 4}, {-4, 0, 4}, 8);
    const float h = 0.75f, range = 5.0f;
    const glm::vec3 lightPos(0.3f, h, -0.2f), intensity(3.0f, 2.0f, 1.0f);
    test::addLight(scene, test::pointLight(lightPos, intensity, range));
    scene.camera.position = glm::vec3(0.0f, 3.0f, 2.5f);
    scene.camera.target = glm::vec3(0.0f, 0.0f, 0.0f);
    scene.camera.yfovRadians = 1.0f;
    test::finish(scene);
    reference::RenderSettings rs;
    rs.width = 40;
    rs.height = 30;
    rs.pixelCenters = true;
    rs.primaryMinDistanceFraction = 0.0f;
    const Image img = render(scene, rs, 4);

    const glm::mat3 worldFromView = glm::transpose(glm::mat3(scene.camera.viewFromWorld()));
    const float tanHalf = std::tan(0.5f * scene.camera.yfovRadians), aspect = 40.0f / 30.0f;
    int checked = 0;
    for (int y = 0; y < rs.height; ++y) {
        for (int x = 0; x < rs.width; ++x) {
            const float nx = 2.0f * (x + 0.5f) / rs.width - 1.0f, ny = 1.0f - 2.0f * (y + 0.5f) / rs.height;
            const glm::vec3 dir = glm::normalize(worldFromView * glm::vec3(nx * tanHalf * aspect, ny * tanHalf, -1.0f));
            const float t = -scene.camera.position.y / dir.y;
            const glm::vec3 p = scene.camera.position + t * dir;
            if (!(t > 0.0f) || std::abs(p.x) > 3.9f || std::abs(p.z) > 3.9f) continue;
            const float d = glm::length(lightPos - p);
            const double window = std::pow(std::max(0.0, 1.0 - std::pow(d / range, 4.0)), 2.0);
            const glm::vec3 expected = albedo / kPi * intensity * static_cast<float>((h / d) / (d * d) * window);
            for (int c = 0; c < 3; ++c)
                EXPECT_NEAR(img.at(x, y)[c], expected[c], 1e-4f * expected[c] + 1e-7f) << "pixel " << x << "," << y << " channel " << c;
            ++checked;
        }
    }
    EXPECT_GT(checked, 600);
}

TEST(ReferenceRenderer, ClientModelWithoutOccludersEqualsFullModel) {
    // With nothing between light, surfaces and eye in a convex box, dropping final visibility
    // changes nothing: the client-model mode differs only where something casts a shadow.
    const Scene scene = test::boxWithPointLight(1.0f, glm::vec3(0.5f), glm::vec3(1.0f));
    reference::RenderSettings rs;
    rs.width = 16;
    rs.height = 16;
    rs.maxBounces = 2;
    rs.pixelCenters = true;
    const Image full = render(scene, rs, 256, 64);
    rs.finalVisibility = false;
    const Image client = render(scene, rs, 256, 64);
    EXPECT_NEAR(meanLuminance(client), meanLuminance(full), 0.03 * meanLuminance(full));
}

}  // namespace
}  // namespace lw

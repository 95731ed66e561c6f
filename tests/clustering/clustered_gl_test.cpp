// GPU tests of the ES 3.0 clustered and tiled renderers on a headless context (llvmpipe in CI):
// their images must agree with brute force, and per pixel every light that contributes under brute
// force must also contribute under clustered and tiled shading (the assignment is conservative where
// it matters: at the fragments the GPU actually shades).
#include <gtest/gtest.h>

#include <random>

#include "client/gl/clustered_renderer.h"
#include "client/gl/egl_context.h"
#include "client/gl/render_target.h"
#include "shared/scene.h"
#include "shared/scene_path.h"

namespace lw::gl {
namespace {

constexpr int kWidth = 160;
constexpr int kHeight = 120;

struct Fixture {
    std::unique_ptr<EglContext> context;
    Scene scene;
    RenderTarget target;
    std::unique_ptr<ClusteredRenderer> renderer;
};

// A few hundred lights of every kind with small ranges (a tenth of the scene or less), so that
// clustering matters: most lights reach few pixels.
std::vector<Light> manyLights(const Scene& scene, int n, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u01(0.0f, 1.0f), u(-1.0f, 1.0f);
    const float diag = scene.bounds.diagonal();
    std::vector<Light> lights;
    for (int i = 0; i < n; ++i) {
        Light l;
        l.id = static_cast<uint32_t>(i);
        l.type = i % 3 == 0 ? LightType::Point : (i % 3 == 1 ? LightType::Spot : LightType::Vpl);
        l.position = scene.bounds.min + scene.bounds.extent() * glm::vec3(u01(rng), u01(rng), u01(rng));
        l.direction = glm::normalize(glm::vec3(u(rng), u(rng), u(rng)) + glm::vec3(1e-3f));
        l.intensity = glm::vec3(0.2f + u01(rng), 0.2f + u01(rng), 0.2f + u01(rng)) * 0.05f;
        l.rangeMeters = diag * (0.03f + 0.1f * u01(rng));
        l.cosOuter = 0.3f + 0.5f * u01(rng);
        l.cosInner = std::min(1.0f, l.cosOuter + 0.1f);
        lights.push_back(l);
    }
    Light sun;
    sun.type = LightType::Directional;
    sun.direction = glm::normalize(glm::vec3(0.3f, -1.0f, -0.2f));
    sun.intensity = glm::vec3(0.05f);
    lights.push_back(sun);
    return lights;
}

Fixture makeFixture() {
    Fixture f;
    std::string error;
    f.context = EglContext::createHeadless(Api::Gles3, error);
    EXPECT_TRUE(f.context) << error;
    if (!f.context) return f;
    f.scene = loadScene(resolveScenePath("cornell"));
    f.target = RenderTarget::create(kWidth, kHeight, true, error);
    EXPECT_TRUE(f.target) << error;
    f.renderer = ClusteredRenderer::create(f.scene, error);
    EXPECT_TRUE(f.renderer) << error;
    return f;
}

std::vector<float> renderRgba(Fixture& f, ShadingMode mode, OutputMode output) {
    f.target.bind();
    FrameParams p;
    p.camera = f.scene.camera;
    p.exposure = 1.0f;
    p.displayOutput = !f.target.isFloat();
    f.renderer->render(p, mode, output, kWidth, kHeight);
    return f.target.readRgba();
}

TEST(ClusteredRenderer, ImagesOfClusteredTiledAndBruteForceAgree) {
    Fixture f = makeFixture();
    ASSERT_TRUE(f.renderer);
    ASSERT_TRUE(f.target.isFloat()) << "llvmpipe renders to RGBA32F; the comparison needs linear values";
    f.renderer->setLights(manyLights(f.scene, 300, 1));
    const std::vector<float> brute = renderRgba(f, ShadingMode::Brute, OutputMode::Radiance);
    const std::vector<float> clustered = renderRgba(f, ShadingMode::Clustered, OutputMode::Radiance);
    EXPECT_GT(f.renderer->stats().pairs, 0u);
    const std::vector<float> tiled = renderRgba(f, ShadingMode::Tiled, OutputMode::Radiance);
    double peak = 0.0, sum = 0.0;
    for (size_t i = 0; i < brute.size(); i += 4) {
        peak = std::max(peak, static_cast<double>(std::max({brute[i], brute[i + 1], brute[i + 2]})));
        sum += brute[i];
    }
    ASSERT_GT(sum, 0.0) << "the brute-force image is black: nothing to compare";
    double worstClustered = 0.0, worstTiled = 0.0;
    for (size_t i = 0; i < brute.size(); ++i) {
        if (i % 4 == 3) continue;
        worstClustered = std::max(worstClustered, std::abs(static_cast<double>(clustered[i] - brute[i])));
        worstTiled = std::max(worstTiled, std::abs(static_cast<double>(tiled[i] - brute[i])));
    }
    // Identical light model and summation order for the lights that contribute: only float noise remains.
    EXPECT_LE(worstClustered, 1e-5 * peak) << "peak radiance " << peak;
    EXPECT_LE(worstTiled, 1e-5 * peak) << "peak radiance " << peak;
}

TEST(ClusteredRenderer, EveryContributingLightIsShadedAtEveryPixel) {
    Fixture f = makeFixture();
    ASSERT_TRUE(f.renderer);
    f.renderer->setLights(manyLights(f.scene, 400, 2));
    const std::vector<float> brute = renderRgba(f, ShadingMode::Brute, OutputMode::Counts);
    const std::vector<float> clustered = renderRgba(f, ShadingMode::Clustered, OutputMode::Counts);
    const std::vector<float> tiled = renderRgba(f, ShadingMode::Tiled, OutputMode::Counts);
    double evalBrute = 0, evalClustered = 0, evalTiled = 0, exact = 0;
    for (size_t i = 0; i < brute.size(); i += 4) {
        ASSERT_EQ(clustered[i + 1], brute[i + 1]) << "pixel " << i / 4 << ": clustered shading misses a contributing light";
        ASSERT_EQ(tiled[i + 1], brute[i + 1]) << "pixel " << i / 4 << ": tiled shading misses a contributing light";
        evalBrute += brute[i];
        evalClustered += clustered[i];
        evalTiled += tiled[i];
        exact += brute[i + 1];
    }
    std::printf("lighting computations at %dx%d: brute %.0f, tiled %.0f, clustered %.0f, exact %.0f\n", kWidth, kHeight, evalBrute,
                evalTiled, evalClustered, exact);
    EXPECT_GT(exact, 0.0);
    EXPECT_LT(evalClustered, 0.5 * evalBrute) << "clustering should cull most lights of this scene";
    EXPECT_GE(evalClustered, exact);
    EXPECT_GE(evalTiled, exact);
}

TEST(ClusteredRenderer, CameraInsideLightsAndLightsBehindTheCamera) {
    Fixture f = makeFixture();
    ASSERT_TRUE(f.renderer);
    std::vector<Light> lights = manyLights(f.scene, 60, 3);
    const Camera& cam = f.scene.camera;
    const glm::vec3 fwd = glm::normalize(cam.target - cam.position);
    Light inside;
    inside.position = cam.position + 0.01f * fwd;
    inside.intensity = glm::vec3(0.5f);
    inside.rangeMeters = 2.0f * f.scene.bounds.diagonal();  // covers everything: every cluster
    lights.push_back(inside);
    Light behind;
    behind.position = cam.position - 0.2f * f.scene.bounds.diagonal() * fwd;
    behind.intensity = glm::vec3(1.0f);
    behind.rangeMeters = 0.5f * f.scene.bounds.diagonal();  // reaches forward past the near plane
    lights.push_back(behind);
    f.renderer->setLights(lights);
    const std::vector<float> brute = renderRgba(f, ShadingMode::Brute, OutputMode::Counts);
    const std::vector<float> clustered = renderRgba(f, ShadingMode::Clustered, OutputMode::Counts);
    for (size_t i = 0; i < brute.size(); i += 4)
        ASSERT_EQ(clustered[i + 1], brute[i + 1]) << "pixel " << i / 4 << ": clustered shading misses a contributing light";
}

}  // namespace
}  // namespace lw::gl

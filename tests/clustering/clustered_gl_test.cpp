// GPU tests of the ES 3.0 clustered and tiled renderers on a headless context (llvmpipe in CI):
// their images must agree with brute force, and per pixel every light that contributes under brute
// force must also contribute under clustered and tiled shading (the assignment is conservative where
// it matters: at the fragments the GPU actually shades).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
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
    Light acrossNear;  // straddles the near plane, in front of the lens
    acrossNear.position = cam.position + 0.5f * cam.nearMeters * fwd;
    acrossNear.intensity = glm::vec3(0.3f);
    acrossNear.rangeMeters = 0.3f * f.scene.bounds.diagonal();
    lights.push_back(acrossNear);
    for (int i = 0; i < 20; ++i) {  // tiny: a few centimetres around points on the scene's surfaces
        Light tiny;
        tiny.position = glm::mix(f.scene.bounds.min, f.scene.bounds.max, glm::vec3(0.05f + 0.045f * i, 0.02f, 0.5f));
        tiny.intensity = glm::vec3(0.01f);
        tiny.rangeMeters = 0.002f * f.scene.bounds.diagonal() * (1 + i % 4);
        lights.push_back(tiny);
    }
    f.renderer->setLights(lights);
    const std::vector<float> brute = renderRgba(f, ShadingMode::Brute, OutputMode::Counts);
    const std::vector<float> clustered = renderRgba(f, ShadingMode::Clustered, OutputMode::Counts);
    for (size_t i = 0; i < brute.size(); i += 4)
        ASSERT_EQ(clustered[i + 1], brute[i + 1]) << "pixel " << i / 4 << ": clustered shading misses a contributing light";
}

// Small ranges (about a hundredth of the scene), so that 65,536 lights stay local and every cluster list
// is short; the kinds mixed as in manyLights().
std::vector<Light> denseLights(const Scene& scene, int n, uint32_t seed) {
    std::vector<Light> lights = manyLights(scene, n, seed);
    std::mt19937 rng(seed + 1);
    std::uniform_real_distribution<float> u01(0.0f, 1.0f);
    for (Light& l : lights)
        if (l.type != LightType::Directional) l.rangeMeters = scene.bounds.diagonal() * (0.005f + 0.02f * u01(rng));
    return lights;
}

// The "no fixed light cap": 65,536 lights (plus a sun) in one ES 3.0 frame, and every light that
// contributes under brute force at a pixel contributes under clustered shading there too.
TEST(ClusteredRenderer, SixtyFiveThousandLightsInOneFrame) {
    Fixture f = makeFixture();
    ASSERT_TRUE(f.renderer);
    constexpr int kW = 40, kH = 30;  // brute force over 65k lights is the slow part on llvmpipe
    std::string error;
    RenderTarget small = RenderTarget::create(kW, kH, true, error);
    ASSERT_TRUE(small) << error;
    const std::vector<Light> lights = denseLights(f.scene, 65536, 4);
    f.renderer->setLights(lights);
    ASSERT_EQ(f.renderer->lightCount(), static_cast<int>(lights.size())) << "every light is shaded";
    auto render = [&](ShadingMode mode, OutputMode output) {
        small.bind();
        FrameParams p;
        p.camera = f.scene.camera;
        p.displayOutput = !small.isFloat();
        f.renderer->render(p, mode, output, kW, kH);
        return small.readRgba();
    };
    const std::vector<float> clustered = render(ShadingMode::Clustered, OutputMode::Counts);
    const ShadingStats st = f.renderer->stats();
    EXPECT_EQ(st.droppedPairs, 0u);
    EXPECT_EQ(st.lightsDropped, 0u);
    EXPECT_GT(st.lightsInView, 10000u) << "most of the lights should be in view";
    const std::vector<float> image = render(ShadingMode::Clustered, OutputMode::Radiance);
    // The brute-force reference in two halves, summed: llvmpipe ends a fragment's loops after 65535
    // iterations in all (client/shaders/clustered.frag), so one pass cannot loop over 65,537 lights there.
    // Counts add up over disjoint light sets. (The images of the modes are compared at 300 lights above;
    // a brute-force image here would double the test's time on llvmpipe.)
    std::vector<float> brute(clustered.size(), 0.0f);
    const size_t half = lights.size() / 2;
    for (const auto& part : {std::vector<Light>(lights.begin(), lights.begin() + static_cast<ptrdiff_t>(half)),
                             std::vector<Light>(lights.begin() + static_cast<ptrdiff_t>(half), lights.end())}) {
        f.renderer->setLights(part);
        const std::vector<float> counts = render(ShadingMode::Brute, OutputMode::Counts);
        for (size_t i = 0; i < brute.size(); ++i) brute[i] += counts[i];
    }
    double evalClustered = 0, evalBrute = 0, exact = 0;
    for (size_t i = 0; i < brute.size(); i += 4) {
        if (brute[i] > 0.0f) {
            ASSERT_EQ(brute[i], 65537.0f) << "pixel " << i / 4 << ": brute force evaluated only " << brute[i] << " lights";
        }
        ASSERT_EQ(clustered[i + 1], brute[i + 1]) << "pixel " << i / 4 << ": clustered shading misses a contributing light";
        evalClustered += clustered[i];
        evalBrute += brute[i];
        exact += brute[i + 1];
    }
    std::printf("65537 lights at %dx%d: %llu light-cluster pairs in %u clusters; lighting computations clustered %.0f, brute %.0f, exact %.0f\n",
                kW, kH, static_cast<unsigned long long>(st.pairs), st.clusters, evalClustered, evalBrute, exact);
    EXPECT_GT(exact, 0.0);
    EXPECT_LT(evalClustered, 0.05 * evalBrute);
    double sum = 0.0;
    for (size_t i = 0; i < image.size(); ++i) {
        ASSERT_TRUE(std::isfinite(image[i])) << "pixel " << i / 4;
        if (i % 4 != 3) sum += image[i];
    }
    EXPECT_GT(sum, 0.0) << "the 65k-light image is black";
}

// Past what the textures hold (emulated with lower caps) the renderer keeps the brightest lights and the
// brightest pairs of each cluster, says so on stderr once, and the image stays a subset of the full
// lighting: no pixel brighter than brute force over the kept lights, most of the light still there.
TEST(ClusteredRenderer, DegradesGracefullyPastTextureCapacity) {
    Fixture f = makeFixture();
    ASSERT_TRUE(f.renderer);
    const std::vector<Light> lights = manyLights(f.scene, 1500, 5);
    f.renderer->setLights(lights);
    renderRgba(f, ShadingMode::Clustered, OutputMode::Radiance);
    const uint64_t fullPairs = f.renderer->stats().pairs + 1;  // + the sun in the global list
    f.renderer->limitCapacity(fullPairs / 3, 1000);
    testing::internal::CaptureStderr();
    f.renderer->setLights(lights);
    const std::vector<float> cut = renderRgba(f, ShadingMode::Clustered, OutputMode::Radiance);
    const std::string log = testing::internal::GetCapturedStderr();
    EXPECT_EQ(f.renderer->lightCount(), 1000);
    EXPECT_EQ(f.renderer->stats().lightsDropped, 501u);
    EXPECT_GT(f.renderer->stats().droppedPairs, 0u);
    EXPECT_NE(log.find("light texture holds 1000"), std::string::npos) << log;
    EXPECT_NE(log.find("dropping"), std::string::npos) << log;
    const std::vector<float> kept = renderRgba(f, ShadingMode::Brute, OutputMode::Radiance);
    double sumCut = 0.0, sumKept = 0.0, peak = 0.0;
    for (size_t i = 0; i < cut.size(); ++i) {
        if (i % 4 == 3) continue;
        ASSERT_TRUE(std::isfinite(cut[i])) << "pixel " << i / 4;
        peak = std::max(peak, static_cast<double>(kept[i]));
    }
    for (size_t i = 0; i < cut.size(); ++i) {
        if (i % 4 == 3) continue;
        EXPECT_LE(cut[i], kept[i] + 1e-5 * peak) << "pixel " << i / 4 << ": dropping lights cannot add light";
        if (cut[i] > kept[i] + 1e-5 * peak) break;
        sumCut += cut[i];
        sumKept += kept[i];
    }
    std::printf("over capacity: %.1f %% of the kept lights' radiance shaded with a third of the pairs\n", 100.0 * sumCut / sumKept);
    EXPECT_GT(sumCut, 0.4 * sumKept) << "the brightest pairs should carry most of the light";
}

}  // namespace
}  // namespace lw::gl

// GPU tests of the ES 3.0 client's volumetric single scattering (client/gl/es3_light_volumes.*; thesis
// §3.1, Paper II) on a headless ES 3.0 context (Mesa llvmpipe in CI), at 128 x 96 on the generated fog
// scene, as tests/media/volumetric_gpu_test.cpp does for the GL 4.5 renderer. Images are compared with
// tolerances on relative L1 error (sum |a - b| / sum |b|), never bytes. LW_MEDIA_TEST_OUT=dir writes
// every image as PNG + PFM.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

#include "client/gl/clustered_renderer.h"
#include "client/gl/egl_context.h"
#include "client/gl/es3_light_volumes.h"
#include "client/gl/render_target.h"
#include "server/embree_scene.h"
#include "server/reference/media_single_scattering.h"
#include "shared/image.h"
#include "shared/pixel_rays.h"
#include "shared/scene.h"
#include "tests/client/gl45_light_volume_image.h"
#include "tests/support/image_compare.h"
#include "tests/support/test_image_dump.h"

namespace lw::gl {
namespace {

using lw::test::relativeL1;
using lw::test::total;

constexpr int kWidth = 128;
constexpr int kHeight = 96;
// The GL 4.5 tests' shadow map for the fog scene: the light volume's error against exact visibility
// is then the GL 4.5 test's 0.029 (tests/media/volumetric_gpu_test.cpp).
constexpr int kShadowMapSize = 256;

EglContext* esContext() {
    static std::unique_ptr<EglContext> ctx = [] {
        std::string error;
        auto c = EglContext::createHeadless(Api::Gles3, error);
        if (!c) std::fprintf(stderr, "no ES 3.0 context: %s\n", error.c_str());
        return c;
    }();
    return ctx.get();
}

const Scene& fogScene() {
    static Scene scene = loadScene(std::filesystem::path(LW_SCENES_DIR) / "fog" / "fog.gltf");
    return scene;
}

using test::dump;

// The airlight target after render(), row 0 at the top (Image's convention; GL's row 0 is the bottom).
Image readAirlight(const Es3LightVolumes& lv, int width, int height) {
    glBindFramebuffer(GL_FRAMEBUFFER, lv.airlightFramebuffer());
    std::vector<float> rgba(size_t(width) * height * 4);
    glReadPixels(0, 0, width, height, GL_RGBA, GL_FLOAT, rgba.data());
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    Image image(width, height);
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
            const float* p = &rgba[(size_t(height - 1 - y) * width + x) * 4];
            image.at(x, y) = glm::vec3(p[0], p[1], p[2]);
        }
    return image;
}

// The ES 3.0 light volumes' airlight of the fog scene from its camera; `ms` (optional) gets the median
// wall time of five render() calls up to glFinish, after one that compiles the shaders (llvmpipe
// compiles on first draw), with `passes` the PassTimer's report of the last.
Image renderEs3(const Scene& scene, const Es3LightVolumeSettings& settings, const std::string& name, double* ms = nullptr,
                std::string* passes = nullptr) {
    std::string error;
    auto lv = Es3LightVolumes::create(scene, settings, error);
    EXPECT_NE(lv, nullptr) << error;
    if (!lv) return Image();
    const SceneMesh mesh = SceneMesh::upload(scene);
    PassTimer timer;
    std::vector<double> times;
    for (int i = 0; i < (ms ? 6 : 1); ++i) {
        glFinish();
        const auto t0 = std::chrono::steady_clock::now();
        lv->render(scene.camera, scene.lightsAt(0.0), mesh, kWidth, kHeight, &timer);
        glFinish();
        timer.endFrame();
        if (i > 0) times.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
    if (ms) {
        std::sort(times.begin(), times.end());
        *ms = times[times.size() / 2];
    }
    timer.flush();
    if (passes) *passes = timer.report();
    EXPECT_EQ(glGetError(), GLenum(GL_NO_ERROR));
    Image image = readAirlight(*lv, kWidth, kHeight);
    dump(image, name);
    return image;
}

Es3LightVolumeSettings fogSettings() {
    Es3LightVolumeSettings s;
    s.shadowMapSize = kShadowMapSize;
    return s;
}

// Puts the camera inside the fog scene's volumetric spot light (the sun, outside the hall), 0.1 of
// the cone's radius from its side, looking out through it with the near plane past that side: the
// central view rays leave lit space closer than the near plane, and most meet no surface.
bool lookOutOfTheSunbeam(Scene& scene) {
    const SceneLight* spot = nullptr;
    for (const SceneLight& l : scene.lights)
        if (l.castsVolumetricShadows && l.light.type == LightType::Spot) spot = &l;
    if (!spot) return false;
    const glm::vec3 axis = glm::normalize(spot->light.direction);
    const glm::vec3 across = glm::normalize(glm::cross(axis, std::abs(axis.y) < 0.9f ? glm::vec3(0, 1, 0) : glm::vec3(1, 0, 0)));
    const float along = 0.15f * spot->light.rangeMeters;
    const float coneRadius = along * std::tan(std::acos(spot->light.cosOuter));
    scene.camera.position = spot->light.position + along * axis + 0.9f * coneRadius * across;
    scene.camera.target = scene.camera.position + across;
    scene.camera.nearMeters = 1.5f * 0.1f * coneRadius;
    return true;
}

class Es3LightVolumesGpu : public ::testing::Test {
protected:
    void SetUp() override {
        if (!esContext() || !esContext()->makeCurrent()) GTEST_SKIP() << "no ES 3.0 context";
        if (!FloatTargetSupport::ofCurrentContext().any()) GTEST_SKIP() << "no float colour buffer on this context";
    }
};

TEST_F(Es3LightVolumesGpu, SceneDecidesWhatIsAllocated) {
    std::string error;
    // No GL object may exist after a null create(): Mesa hands out names in increasing order, so the
    // names generated around the calls are consecutive when nothing was created between them.
    auto nextNames = [] {
        GLuint texture = 0, buffer = 0, framebuffer = 0, vao = 0;
        glGenTextures(1, &texture);
        glGenBuffers(1, &buffer);
        glGenFramebuffers(1, &framebuffer);
        glGenVertexArrays(1, &vao);
        const GLuint program = glCreateProgram();
        glDeleteProgram(program);
        return std::vector<GLuint>{texture, buffer, framebuffer, vao, program};
    };
    const std::vector<GLuint> before = nextNames();
    Scene noMedium = fogScene();
    noMedium.medium.reset();
    EXPECT_EQ(Es3LightVolumes::create(noMedium, fogSettings(), error), nullptr);
    EXPECT_TRUE(error.empty()) << error;
    Scene noMarked = fogScene();
    for (auto& l : noMarked.lights) l.castsVolumetricShadows = false;
    EXPECT_EQ(Es3LightVolumes::create(noMarked, fogSettings(), error), nullptr);
    EXPECT_TRUE(error.empty()) << error;
    const std::vector<GLuint> after = nextNames();
    const char* kinds[] = {"texture", "buffer", "framebuffer", "vertex array", "program or shader"};
    for (size_t i = 0; i < before.size(); ++i) EXPECT_EQ(after[i], before[i] + 1) << kinds[i] << " names";

    // The clustered renderer runs no volumetric pass and holds nothing for it.
    auto plain = ClusteredRenderer::create(noMedium, error);
    ASSERT_NE(plain, nullptr) << error;
    EXPECT_EQ(plain->lightVolumes(), nullptr);

    auto withMedium = ClusteredRenderer::create(fogScene(), error, {}, fogSettings());
    ASSERT_NE(withMedium, nullptr) << error;
    ASSERT_NE(withMedium->lightVolumes(), nullptr);
    size_t marked = 0;
    for (const auto& l : fogScene().lights) marked += l.castsVolumetricShadows && l.light.type == LightType::Spot;
    EXPECT_EQ(withMedium->lightVolumes()->volumetricLightCount(), marked);
    EXPECT_GT(withMedium->gpuBytes(), plain->gpuBytes());
    std::printf("%s\n", withMedium->lightVolumes()->summary().c_str());
}

TEST_F(Es3LightVolumesGpu, NoFloatColourBufferSkipsThePassWithOneLine) {
    Es3LightVolumeSettings settings = fogSettings();
    settings.overrideFloatTargets = true;
    settings.floatTargets = FloatTargetSupport{};  // as on an ES 3.0 GPU with neither extension
    std::string error;
    testing::internal::CaptureStderr();
    auto lv = Es3LightVolumes::create(fogScene(), settings, error);
    auto renderer = ClusteredRenderer::create(fogScene(), error, {}, settings);
    const std::string log = testing::internal::GetCapturedStderr();
    EXPECT_EQ(lv, nullptr);
    EXPECT_TRUE(error.empty()) << error;
    EXPECT_NE(log.find("single scattering is off"), std::string::npos) << log;
    EXPECT_NE(log.find("GL_EXT_color_buffer_float"), std::string::npos) << log;
    ASSERT_NE(renderer, nullptr);
    EXPECT_EQ(renderer->lightVolumes(), nullptr);

    // The frame goes on without single scattering: the same image as a scene without a medium.
    Scene noMedium = fogScene();
    noMedium.medium.reset();
    auto plain = ClusteredRenderer::create(noMedium, error);
    ASSERT_NE(plain, nullptr) << error;
    RenderTarget target = RenderTarget::create(kWidth, kHeight, true, error);
    ASSERT_TRUE(target) << error;
    FrameParams params;
    params.camera = fogScene().camera;
    params.ambient = glm::vec3(0.2f);
    auto frame = [&](ClusteredRenderer& r) {
        target.bind();
        r.render(params, ShadingMode::Clustered, OutputMode::Radiance, kWidth, kHeight);
        return target.readLinear();
    };
    const Image skipped = frame(*renderer), reference = frame(*plain);
    EXPECT_EQ(glGetError(), GLenum(GL_NO_ERROR));
    ASSERT_GT(total(reference), 0.0);
    EXPECT_EQ(relativeL1(skipped, reference), 0.0);
}

TEST_F(Es3LightVolumesGpu, FogMatchesGl45LightVolumesAndRayTracedReference) {
    const Scene& fog = fogScene();
    double ms = 0.0;
    std::string passes;
    const Image es = renderEs3(fog, fogSettings(), "es3_fog_lightvolume", &ms, &passes);
    ASSERT_EQ(es.width, kWidth);

    std::string error;
    const Image gl45 = lw::test::gl45LightVolumeImage(fog, fog.camera, kWidth, kHeight, kShadowMapSize, error);
    ASSERT_TRUE(esContext()->makeCurrent());

    const EmbreeScene embree(fog);
    reference::SingleScatteringSettings rs;
    rs.width = kWidth;
    rs.height = kHeight;
    rs.strata = 256;
    const Image ref = reference::renderSingleScattering(fog, embree, fog.lightsAt(0.0), fog.camera, rs);
    ASSERT_GT(total(ref), 1.0);
    const double errRef = relativeL1(es, ref);
    std::printf("fog %dx%d, shadow map %d: ES 3.0 light volumes (RGBA32F) vs ray-traced reference %.4f\n", kWidth, kHeight, kShadowMapSize,
                errRef);
    std::printf("ES 3.0 light volumes: median %.1f ms per render() to glFinish (%s; %s)\n", ms, passes.c_str(),
                reinterpret_cast<const char*>(glGetString(GL_RENDERER)));
    // The GL 4.5 light volume measures 0.029 here (volumetric_gpu_test.cpp), with the same bound.
    EXPECT_LT(errRef, 0.04);

    if (gl45.width == 0) {
        std::printf("no GL 4.5 comparison: %s\n", error.c_str());
        return;
    }
    dump(gl45, "gl45_fog_lightvolume");
    const double errGl45 = relativeL1(es, gl45);
    std::printf("fog %dx%d, shadow map %d: ES 3.0 vs GL 4.5 light volumes %.2e\n", kWidth, kHeight, kShadowMapSize, errGl45);
    // The same volume, airlight code and scene-distance clamp; what differs is where distances are
    // stored (depth textures here, R32F there) and the near-plane handling (clip z = 0 here, depth
    // clamp there), both at float precision.
    EXPECT_LT(errGl45, 1e-3);
}

TEST_F(Es3LightVolumesGpu, EyeInsideTheLitVolumeMatchesGl45) {
    // ES 3.0 has no depth clamp: light_volume.vert sets clip z to 0 instead, so that the boundaries
    // closer than the near plane keep their fragments. Every view ray starts in lit space here, and
    // the central ones leave it through the fan closer than the near plane.
    Scene inside = fogScene();
    ASSERT_TRUE(lookOutOfTheSunbeam(inside));
    const Image es = renderEs3(inside, fogSettings(), "es3_fog_eye_inside");
    std::string error;
    const Image gl45 = lw::test::gl45LightVolumeImage(inside, inside.camera, kWidth, kHeight, kShadowMapSize, error);
    ASSERT_TRUE(esContext()->makeCurrent());
    if (gl45.width == 0) GTEST_SKIP() << "no GL 4.5 comparison: " << error;
    dump(gl45, "gl45_fog_eye_inside");
    ASSERT_GT(total(gl45), 0.0);
    const double err = relativeL1(es, gl45);
    std::printf("fog %dx%d, eye inside the lit volume: ES 3.0 vs GL 4.5 light volumes %.2e\n", kWidth, kHeight, err);
    EXPECT_LT(err, 1e-3);
}

TEST_F(Es3LightVolumesGpu, HalfFloatTargetWhere32BitBlendingIsMissing) {
    Es3LightVolumeSettings half = fogSettings();
    half.overrideFloatTargets = true;
    half.floatTargets.colorBufferHalfFloat = true;  // EXT_color_buffer_half_float only: RGBA16F
    std::string error;
    {
        auto lv = Es3LightVolumes::create(fogScene(), half, error);
        ASSERT_NE(lv, nullptr) << error;
        EXPECT_TRUE(lv->halfFloatTarget());
    }
    const Image h = renderEs3(fogScene(), half, "es3_fog_lightvolume_half");
    const Image f = renderEs3(fogScene(), fogSettings(), "es3_fog_lightvolume_full");
    const double err = relativeL1(h, f);
    std::printf("fog %dx%d: RGBA16F vs RGBA32F airlight target %.2e\n", kWidth, kHeight, err);
    // 11-bit mantissas, and every pixel sums signed boundary terms larger than its result: measured
    // 0.012 here, against 9e-5 between the RGBA32F target and the GL 4.5 renderer.
    EXPECT_LT(err, 0.02);
}

TEST_F(Es3LightVolumesGpu, ComposeAttenuatesSurfacesAndAddsAirlight) {
    // L = L_d exp(-beta t) + L_a (volumetric_renderer.h's contract): the clustered frame with the
    // medium minus its airlight, over the frame without the medium, is the transmittance to the
    // surface, checked against exp(-beta t) with t ray-traced through each pixel centre.
    const Scene& fog = fogScene();
    Scene noMedium = fog;
    noMedium.medium.reset();
    std::string error;
    auto withMedium = ClusteredRenderer::create(fog, error, {}, fogSettings());
    ASSERT_NE(withMedium, nullptr) << error;
    ASSERT_NE(withMedium->lightVolumes(), nullptr);
    auto plain = ClusteredRenderer::create(noMedium, error);
    ASSERT_NE(plain, nullptr) << error;
    const std::vector<Light> lights = fog.lightsAt(0.0);
    withMedium->setLights(lights);
    plain->setLights(lights);
    RenderTarget target = RenderTarget::create(kWidth, kHeight, true, error);
    ASSERT_TRUE(target && target.isFloat()) << error;
    FrameParams params;
    params.camera = fog.camera;
    auto frame = [&](ClusteredRenderer& r) {
        target.bind();
        r.render(params, ShadingMode::Clustered, OutputMode::Radiance, kWidth, kHeight);
        return target.readLinear();
    };
    const Image composed = frame(*withMedium);
    const Image airlight = readAirlight(*withMedium->lightVolumes(), kWidth, kHeight);
    const Image surface = frame(*plain);
    EXPECT_EQ(glGetError(), GLenum(GL_NO_ERROR));
    dump(composed, "es3_fog_composed");
    ASSERT_GT(total(airlight), 0.0);

    const EmbreeScene embree(fog);
    const PixelCentreRays rays(fog.camera, kWidth, kHeight);
    const glm::vec3 beta = fog.medium->extinction();
    Image expected(kWidth, kHeight);
    for (int y = 0; y < kHeight; ++y)
        for (int x = 0; x < kWidth; ++x) {
            SurfaceHit hit;
            const bool found = embree.intersect(glm::vec3(rays.origin()), glm::vec3(rays.direction(x, y)), 1e30f, hit);
            const glm::vec3 transmittance = found ? glm::exp(-beta * hit.distance) : glm::vec3(0.0f);
            expected.at(x, y) = surface.at(x, y) * transmittance + airlight.at(x, y);
        }
    const double err = relativeL1(composed, expected);
    std::printf("fog %dx%d: composed frame vs L_d exp(-beta t) + L_a %.2e\n", kWidth, kHeight, err);
    // Rasterised surfaces against ray-traced distances differ only at silhouettes.
    EXPECT_LT(err, 0.01);
    EXPECT_GT(relativeL1(composed, surface), 0.05);  // the medium shows

    // Brute force composes the same medium (forward.frag): every mode shows the same frame.
    target.bind();
    withMedium->render(params, ShadingMode::Brute, OutputMode::Radiance, kWidth, kHeight);
    const double bruteErr = relativeL1(target.readLinear(), composed);
    std::printf("fog %dx%d: brute force vs clustered, both with the medium %.2e\n", kWidth, kHeight, bruteErr);
    EXPECT_LT(bruteErr, 1e-4);

    // Nothing changed: the next frame reuses the airlight; a moved light renders it again.
    auto ranVolumetrics = [&] {
        target.bind();
        withMedium->render(params, ShadingMode::Clustered, OutputMode::Radiance, kWidth, kHeight);
        withMedium->timer().flush();
        const auto& passes = withMedium->timer().latest();
        return std::any_of(passes.begin(), passes.end(), [](const PassTiming& p) { return p.name == "LightVolume"; });
    };
    EXPECT_FALSE(ranVolumetrics());
    EXPECT_EQ(relativeL1(target.readLinear(), composed), 0.0);
    std::vector<Light> moved = fog.lightsAt(0.0);
    for (Light& l : moved) l.position.y -= 0.1f;
    withMedium->setVolumetricLights(moved);
    EXPECT_TRUE(ranVolumetrics());
}

TEST_F(Es3LightVolumesGpu, WhereNoSurfaceIsThePixelIsTheAirlight) {
    Scene outside = fogScene();
    ASSERT_TRUE(lookOutOfTheSunbeam(outside));
    std::string error;
    auto renderer = ClusteredRenderer::create(outside, error, {}, fogSettings());
    ASSERT_NE(renderer, nullptr) << error;
    ASSERT_NE(renderer->lightVolumes(), nullptr);
    renderer->setLights(outside.lightsAt(0.0));
    FrameParams params;
    params.camera = outside.camera;
    params.exposure = 4.0f;
    RenderTarget linear = RenderTarget::create(kWidth, kHeight, true, error);
    ASSERT_TRUE(linear && linear.isFloat()) << error;
    linear.bind();
    renderer->render(params, ShadingMode::Clustered, OutputMode::Radiance, kWidth, kHeight);
    const Image composed = linear.readLinear();
    const Image airlight = readAirlight(*renderer->lightVolumes(), kWidth, kHeight);
    // The 8-bit display path tone-maps the same airlight.
    RenderTarget display = RenderTarget::create(kWidth, kHeight, false, error);
    ASSERT_TRUE(display) << error;
    display.bind();
    params.displayOutput = true;
    renderer->render(params, ShadingMode::Clustered, OutputMode::Radiance, kWidth, kHeight);
    const Image shown = display.readLinear();
    EXPECT_EQ(glGetError(), GLenum(GL_NO_ERROR));

    const EmbreeScene embree(outside);
    const PixelCentreRays rays(outside.camera, kWidth, kHeight);
    int background = 0;
    double worstLinear = 0.0, worstDisplay = 0.0;
    for (int y = 2; y < kHeight - 2; ++y)
        for (int x = 2; x < kWidth - 2; ++x) {
            SurfaceHit hit;
            if (embree.intersect(glm::vec3(rays.origin()), glm::vec3(rays.direction(x, y)), 1e30f, hit)) continue;
            ++background;
            const glm::vec3 a = airlight.at(x, y);
            const glm::vec3 d = glm::abs(composed.at(x, y) - a);
            worstLinear = std::max(worstLinear, double(std::max({d.x, d.y, d.z}) / std::max(1e-6f, std::max({a.x, a.y, a.z}))));
            const glm::vec3 e = glm::abs(shown.at(x, y) - toneMap(a, params.exposure));
            worstDisplay = std::max(worstDisplay, double(std::max({e.x, e.y, e.z})));
        }
    std::printf("%d background pixels: composed vs airlight worst relative %.2e, display vs toneMap(airlight) worst %.4f\n", background,
                worstLinear, worstDisplay);
    ASSERT_GT(background, kWidth * kHeight / 4);
    EXPECT_LT(worstLinear, 1e-6);
    EXPECT_LE(worstDisplay, 1.5 / 255.0);  // 8-bit quantisation
}

}  // namespace
}  // namespace lw::gl

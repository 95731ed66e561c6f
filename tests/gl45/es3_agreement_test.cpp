// The gl45 clustered deferred/forward path and the ES 3.0 client's renderers (client/gl/forward_renderer,
// client/gl/clustered_renderer) shade the same scene with the same lights into the same image: one
// light model (shared/light.h), one 1/d^2 clamp rule, two pipelines. Each renders in its own headless
// context (ES 3.0 and desktop GL 4.5 core) in this process.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "client/gl/clustered_renderer.h"
#include "client/gl/egl_context.h"
#include "client/gl/forward_renderer.h"
#include "client/gl/render_target.h"
#include "client/gl45/clustered_deferred.h"
#include "tests/gl45/test_scene.h"

namespace lw::gl45 {
namespace {

constexpr int kWidth = 128;
constexpr int kHeight = 96;

// RGB, row 0 = top (RenderTarget::readLinear's layout).
struct Rgb {
    std::vector<float> values;
    float peak() const { return values.empty() ? 0.0f : *std::max_element(values.begin(), values.end()); }
};

Rgb fromImage(const Image& image) {
    Rgb out;
    for (const glm::vec3& p : image.pixels) out.values.insert(out.values.end(), {p.r, p.g, p.b});
    return out;
}

// ES 3.0: brute-force forward and the CPU-assigned cascaded clustered renderer.
bool renderEs(const Scene& scene, const std::vector<Light>& lights, const gl::FrameParams& params, Rgb& forward, Rgb& clustered,
              std::string& error) {
    auto context = gl::EglContext::createHeadless(gl::Api::Gles3, error);
    if (!context) return false;
    {
        gl::RenderTarget target = gl::RenderTarget::create(kWidth, kHeight, true, error);
        if (!target) return false;
        if (!target.isFloat()) {
            error = "no float render target on ES";
            return false;
        }
        auto brute = gl::ForwardRenderer::create(scene, error);
        if (!brute) return false;
        brute->setLights(lights);
        target.bind();
        brute->render(params, kWidth, kHeight);
        forward = fromImage(target.readLinear());
        auto cl = gl::ClusteredRenderer::create(scene, error);
        if (!cl) return false;
        cl->setLights(lights);
        target.bind();
        cl->render(params, gl::ShadingMode::Clustered, gl::OutputMode::Radiance, kWidth, kHeight);
        clustered = fromImage(target.readLinear());
    }
    gl::EglContext::releaseCurrent();
    return true;
}

// GL 4.5: clustered deferred and clustered forward, flipped to row 0 = top and RGB.
bool renderGl45(const Scene& scene, const std::vector<Light>& lights, const GpuFrameParams& params, Rgb& deferred, Rgb& forward,
                std::string& error) {
    auto context = gl::EglContext::createHeadless(gl::Api::Gl45Core, error);
    if (!context) return false;
    {
        GpuClusterConfig config;
        config.tilePx = 16;
        auto r = ClusteredDeferredRenderer::create(scene, error, config);
        if (!r) return false;
        r->setLights(lights);
        auto toRgb = [](const std::vector<float>& rgba) {
            Rgb out;
            out.values.resize(size_t(kWidth) * kHeight * 3);
            for (int y = 0; y < kHeight; ++y)
                for (int x = 0; x < kWidth; ++x)
                    for (int c = 0; c < 3; ++c)
                        out.values[(size_t(kHeight - 1 - y) * kWidth + size_t(x)) * 3 + size_t(c)] =
                            rgba[(size_t(y) * kWidth + size_t(x)) * 4 + size_t(c)];
            return out;
        };
        r->render(params, GpuShadingMode::Clustered, kWidth, kHeight);
        deferred = toRgb(r->readImage());
        r->render(params, GpuShadingMode::ClusteredForward, kWidth, kHeight);
        forward = toRgb(r->readImage());
    }
    gl::EglContext::releaseCurrent();
    return true;
}

// Per-value agreement within `relative`, except along silhouettes: the two pipelines rasterise the same
// triangles, but a pixel centre exactly on an edge may land on either side, so at most `edgeFraction`
// of the pixels may differ by more.
void expectAgree(const Rgb& got, const Rgb& want, float relative, double edgeFraction, const char* what) {
    ASSERT_EQ(got.values.size(), want.values.size()) << what;
    const float peak = want.peak();
    ASSERT_GT(peak, 0.0f) << what;
    size_t bad = 0, lit = 0;
    double worst = 0.0;
    for (size_t i = 0; i < got.values.size(); ++i) {
        ASSERT_TRUE(std::isfinite(got.values[i])) << what << ": value " << i;
        const double err = std::abs(double(got.values[i]) - double(want.values[i]));
        if (err > relative * std::abs(want.values[i]) + 1e-6 * peak) {
            ++bad;
            worst = std::max(worst, err / std::max(1e-6, double(std::abs(want.values[i]))));
        }
        if (i % 3 == 0 && want.values[i] > 0.05f) ++lit;
    }
    EXPECT_LE(double(bad), edgeFraction * double(got.values.size())) << what << ": " << bad << " values differ, worst relative " << worst;
    EXPECT_GT(lit, got.values.size() / 3 / 5) << what << ": too few lit pixels";
}

TEST(Gl45AgreesWithEs3, SameSceneSameImage) {
    const Scene scene = test::testScene();
    std::vector<Light> lights = test::randomLights(scene, 1500, 11);
    gl::FrameParams es;
    es.camera = scene.camera;
    es.ambient = glm::vec3(0.01f);
    GpuFrameParams gp;
    gp.camera = scene.camera;
    gp.ambient = es.ambient;

    std::string error;
    Rgb esForward, esClustered, glDeferred, glForward;
    if (!renderEs(scene, lights, es, esForward, esClustered, error)) GTEST_SKIP() << "ES 3.0 path unavailable: " << error;
    if (!renderGl45(scene, lights, gp, glDeferred, glForward, error)) GTEST_SKIP() << "GL 4.5 path unavailable: " << error;
    expectAgree(esClustered, esForward, 1e-4f, 0.0, "ES clustered vs ES brute force");
    expectAgree(glDeferred, esForward, 1e-5f, 0.002, "GL 4.5 clustered deferred vs ES brute force");
    expectAgree(glForward, esForward, 1e-5f, 0.002, "GL 4.5 clustered forward vs ES brute force");
}

}  // namespace
}  // namespace lw::gl45

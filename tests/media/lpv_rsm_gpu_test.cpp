// GPU tests of the LPV's surface bounce (thesis §3.2, Paper III; Kaplanyan and Dachsbacher 2010): the
// reflective shadow map's flux and its injection, light a lit floor throws onto a wall through the LPV,
// and the indirect light on surfaces against the surface path tracer (server/reference/path_tracer)
// on a headless GL 4.5 core context (Mesa llvmpipe in CI): 16^3 volumes, 96 x 72 images.
// LW_MEDIA_TEST_OUT=dir writes the images as PNG + PFM.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <numbers>
#include <string>

#include "client/gl/egl_context.h"
#include "client/gl/render_target.h"
#include "client/media/lpv.h"
#include "client/media/volumetric_renderer.h"
#include "server/embree_scene.h"
#include "server/reference/path_tracer.h"
#include "shared/image.h"
#include "shared/scene.h"
#include "tests/support/headless_gl45.h"
#include "tests/support/image_compare.h"
#include "tests/support/test_geometry.h"
#include "tests/support/test_image_dump.h"

namespace lw::media {
namespace {

using lw::test::allFinite;
using lw::test::total;
using lw::test::relativeL1;
using lw::test::blockMeans;

constexpr int kWidth = 96;
constexpr int kHeight = 72;
// 2 sqrt(pi): the energy of band-0 coefficient 1.
constexpr double kBand0Energy = 3.5449077018110318;

gl::EglContext* context() { return lw::test::headlessGl45(); }

using test::dump;

bool allFinite(const std::vector<glm::vec4>& v) {
    for (const glm::vec4& t : v)
        if (!std::isfinite(t.x) || !std::isfinite(t.y) || !std::isfinite(t.z) || !std::isfinite(t.w)) return false;
    return true;
}

using lw::test::addQuad;

// A spot light of intensity I [W/sr] with a hard cone (the media passes' light model, and with
// cosInner one step inside cosOuter the surface path tracer's smooth cone is hard too) and a range far
// beyond the scene (the path tracer's range window is then 1 to ~1e-8).
SceneLight spot(const glm::vec3& position, const glm::vec3& direction, float halfAngle, const glm::vec3& intensity) {
    SceneLight sl;
    sl.name = "spot";
    sl.castsVolumetricShadows = true;
    sl.light.type = LightType::Spot;
    sl.light.position = position;
    sl.light.direction = glm::normalize(direction);
    sl.light.intensity = intensity;
    sl.light.rangeMeters = 1000.0f;
    sl.light.cosOuter = std::cos(halfAngle);
    sl.light.cosInner = std::cos(halfAngle) + 1e-4f;
    return sl;
}

// A floor (albedo 0.7, 0.5, 0.3) and one grey wall at x = 3 beside it, a spot light 3.5 m up aiming
// straight down at the floor, its cone (half angle 0.5) ending on the floor 0.6 m short of the wall: the
// wall gets no direct light, only the floor's bounce. A nearly empty medium (optical thickness ~1e-3
// across) so that the LPV exists and the surface path tracer's vacuum is the same scene.
Scene floorAndWall() {
    Scene s;
    s.name = "floor-wall";
    s.materials.push_back(Material{"floor", glm::vec3(0.7f, 0.5f, 0.3f), glm::vec3(0.0f)});
    s.materials.push_back(Material{"wall", glm::vec3(0.6f), glm::vec3(0.0f)});
    addQuad(s, {-3, 0, -3}, {0, 0, 6}, {6, 0, 0}, 0);  // floor, normal +y
    addQuad(s, {3, 0, -3}, {0, 4, 0}, {0, 0, 6}, 1);   // wall at x = 3, normal -x
    s.lights.push_back(spot({0.5f, 3.5f, 0.0f}, {0, -1, 0}, 0.5f, glm::vec3(40.0f)));
    s.medium = Medium{glm::vec3(1e-4f), glm::vec3(1e-4f), 0.0f};
    s.camera.position = {-2.5f, 2.2f, -2.5f};
    s.camera.target = {3.0f, 1.2f, 0.5f};
    s.camera.yfovRadians = 1.1f;
    return s;
}

struct Gpu {
    std::unique_ptr<VolumetricRenderer> volumes;
    std::unique_ptr<LightPropagationVolume> lpv;
};

Gpu makeGpu(const Scene& scene, const LpvSettings& settings) {
    std::string error;
    VolumetricSettings vs;
    vs.shadowMapSize = 256;
    Gpu g;
    g.volumes = VolumetricRenderer::create(scene, vs, error);
    EXPECT_NE(g.volumes, nullptr) << error;
    g.lpv = LightPropagationVolume::create(scene, settings, error);
    EXPECT_NE(g.lpv, nullptr) << error;
    return g;
}

// The LPV's indirect light on the visible surfaces after update() (single scattering + RSM seed when
// settings.rsmSeed + propagation).
Image renderSurfaceIndirect(const Scene& scene, const LpvSettings& settings, const std::string& name, double* seconds = nullptr) {
    Gpu g = makeGpu(scene, settings);
    if (!g.volumes || !g.lpv) return Image(kWidth, kHeight);
    std::string error;
    gl::RenderTarget target = gl::RenderTarget::create(kWidth, kHeight, true, error);
    EXPECT_TRUE(target && target.isFloat()) << error;
    const float zero[4] = {0, 0, 0, 0};
    glClearNamedFramebufferfv(target.framebuffer(), GL_COLOR, 0, zero);
    const auto t0 = std::chrono::steady_clock::now();
    g.volumes->renderSceneDistance(scene.camera, kWidth, kHeight);
    g.volumes->renderShadowMaps(scene.lightsAt(0.0));
    g.lpv->update(*g.volumes);
    g.lpv->renderSurfaceIndirect(*g.volumes, scene.camera, target.framebuffer(), kWidth, kHeight);
    EXPECT_EQ(glGetError(), GLenum(GL_NO_ERROR));
    Image image = target.readLinear();
    if (seconds) *seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    dump(image, name);
    return image;
}

// Mean radiance (sum of channels) over the pixels whose view ray first hits the plane x = 3 (the
// wall), found on the CPU from the camera; `count` how many there are.
double wallMean(const Scene& scene, const Image& image, int* count) {
    const glm::mat4 worldFromClip = glm::inverse(scene.camera.clipFromView(float(kWidth) / float(kHeight)) * scene.camera.viewFromWorld());
    double sum = 0.0;
    int n = 0;
    for (int y = 0; y < kHeight; ++y)
        for (int x = 0; x < kWidth; ++x) {
            const glm::vec2 ndc((x + 0.5f) / kWidth * 2.0f - 1.0f, 1.0f - (y + 0.5f) / kHeight * 2.0f);
            const glm::vec4 far = worldFromClip * glm::vec4(ndc, 1.0f, 1.0f);
            const glm::vec3 dir = glm::normalize(glm::vec3(far) / far.w - scene.camera.position);
            if (!(dir.x > 0.0f)) continue;
            const float t = (3.0f - scene.camera.position.x) / dir.x;
            const glm::vec3 p = scene.camera.position + t * dir;
            // Away from the wall's edges (the floor's seam and the open sides): the wall for sure.
            if (p.y < 0.3f || p.y > 3.7f || std::abs(p.z) > 2.7f) continue;
            const glm::vec3 c = image.at(x, y);
            sum += double(c.x) + c.y + c.z;
            ++n;
        }
    *count = n;
    return n > 0 ? sum / n : 0.0;
}

// 1 on the pixels wallMean counts, 0 elsewhere.
Image wallMask(const Scene& scene) {
    Image mask(kWidth, kHeight);
    const glm::mat4 worldFromClip = glm::inverse(scene.camera.clipFromView(float(kWidth) / float(kHeight)) * scene.camera.viewFromWorld());
    for (int y = 0; y < kHeight; ++y)
        for (int x = 0; x < kWidth; ++x) {
            const glm::vec2 ndc((x + 0.5f) / kWidth * 2.0f - 1.0f, 1.0f - (y + 0.5f) / kHeight * 2.0f);
            const glm::vec4 far = worldFromClip * glm::vec4(ndc, 1.0f, 1.0f);
            const glm::vec3 dir = glm::normalize(glm::vec3(far) / far.w - scene.camera.position);
            if (!(dir.x > 0.0f)) continue;
            const glm::vec3 p = scene.camera.position + (3.0f - scene.camera.position.x) / dir.x * dir;
            if (p.y < 0.3f || p.y > 3.7f || std::abs(p.z) > 2.7f) continue;
            mask.at(x, y) = glm::vec3(1.0f);
        }
    return mask;
}

Image masked(Image image, const Image& mask) {
    for (size_t i = 0; i < image.pixels.size(); ++i) image.pixels[i] *= mask.pixels[i];
    return image;
}

class LpvRsmGpu : public ::testing::Test {
protected:
    void SetUp() override {
        if (!context()) GTEST_SKIP() << "no GL 4.5 core context";
    }
};

TEST_F(LpvRsmGpu, InjectionConservesTheReflectedFlux) {
    // The whole cone (half angle 0.5) falls on a wide floor 2 m below the light, so the RSM's reflected
    // flux is albedo * I * 2 pi (1 - cos 0.5) * exp(-beta d), d in 2 .. 2.28 m, up to the cone edge's
    // texel staircase; and the band-0 energy injected, 2 sqrt(pi) h^3 sum of band 0, is that flux again
    // (every texel lands in some cell: none is lost at the border, none counted twice).
    Scene s;
    s.name = "floor";
    s.materials.push_back(Material{"floor", glm::vec3(0.7f, 0.5f, 0.3f), glm::vec3(0.0f)});
    addQuad(s, {-6, 0, -6}, {0, 0, 12}, {12, 0, 0}, 0);
    s.lights.push_back(spot({0.3f, 2.0f, -0.2f}, {0, -1, 0}, 0.5f, glm::vec3(10.0f, 20.0f, 30.0f)));
    s.medium = Medium{glm::vec3(0.01f), glm::vec3(0.02f), 0.0f};
    LpvSettings settings;
    settings.resolution = 16;
    settings.rsmSize = 64;
    Gpu g = makeGpu(s, settings);
    ASSERT_TRUE(g.volumes && g.lpv);
    g.volumes->renderShadowMaps(s.lightsAt(0.0));
    g.lpv->clear();
    g.lpv->renderReflectiveShadowMaps(*g.volumes);
    g.lpv->seedSurfaceBounce();
    ASSERT_EQ(g.lpv->reflectiveShadowMapCount(), 1u);
    const std::vector<glm::vec4> flux = g.lpv->readReflectiveShadowMap(0, 2), state = g.lpv->readState();
    ASSERT_TRUE(allFinite(flux));
    ASSERT_TRUE(allFinite(state));
    const glm::ivec3 dims = g.lpv->dims();
    const double h3 = std::pow(double(g.lpv->cellSize()), 3.0);
    const double beta = 0.03, coneSolidAngle = 2.0 * std::numbers::pi * (1.0 - std::cos(0.5));
    const glm::dvec3 albedo(0.7, 0.5, 0.3), intensity(10.0, 20.0, 30.0);
    for (int c = 0; c < 3; ++c) {
        double rsm = 0.0, injected = 0.0, injectedBand1 = 0.0;
        for (const glm::vec4& t : flux) rsm += double(t[c]);
        for (size_t i = size_t(c) * dims.x * dims.y * dims.z; i < size_t(c + 1) * dims.x * dims.y * dims.z; ++i) {
            injected += double(state[i].x);
            injectedBand1 += double(state[i].z);  // along +y, the floor's normal
        }
        injected *= kBand0Energy * h3;
        const double upper = albedo[c] * intensity[c] * coneSolidAngle * std::exp(-beta * 2.0);
        const double lower = albedo[c] * intensity[c] * coneSolidAngle * std::exp(-beta * 2.0 / std::cos(0.5));
        std::printf("channel %d: RSM flux %.5f W (analytic %.5f .. %.5f), injected band-0 energy %.5f W\n", c, rsm, lower,
                    upper, injected);
        EXPECT_GT(rsm, lower * 0.99);
        EXPECT_LT(rsm, upper * 1.01);
        EXPECT_NEAR(injected, rsm, 1e-4 * rsm);
        // A cosine lobe about +y: band 1 along y is 2 / sqrt(3) of band 0 (0.32573501 / 0.28209479).
        EXPECT_NEAR(injectedBand1 * kBand0Energy * h3, rsm * 0.32573501 / 0.28209479, 1e-3 * rsm);
    }
}

TEST_F(LpvRsmGpu, LitFloorBrightensTheWallThroughTheLpv) {
    // The wall sees no direct light; with the RSM seed the floor's bounce reaches it through the LPV;
    // without, only the (nearly empty) medium's scattering does, orders of magnitude less.
    const Scene scene = floorAndWall();
    LpvSettings settings;
    settings.resolution = 16;
    settings.iterations = 16;
    settings.rsmSize = 64;
    const auto t0 = std::chrono::steady_clock::now();
    const Image with = renderSurfaceIndirect(scene, settings, "rsm_wall_with");
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    settings.rsmSeed = false;
    const Image without = renderSurfaceIndirect(scene, settings, "rsm_wall_without");
    ASSERT_TRUE(allFinite(with));
    ASSERT_TRUE(allFinite(without));
    int n = 0;
    const double a = wallMean(scene, with, &n), b = wallMean(scene, without, &n);
    std::printf("wall mean radiance over %d pixels: %.4g with the RSM seed, %.4g without (first frame %.2f s)\n", n, a, b, seconds);
    ASSERT_GT(n, 500);
    EXPECT_GT(a, 1e-3);
    EXPECT_GT(a, 100.0 * b);
}

TEST_F(LpvRsmGpu, SurfaceIndirectAgainstPathTracer) {
    // One diffuse bounce of the spot light (what the RSM seed carries) on every visible surface, from the
    // surface path tracer in the same scene without its medium (optical thickness ~1e-3 across: the
    // medium changes the reference by ~0.1 %, far below the tolerances).
    const Scene scene = floorAndWall();
    Scene vacuum = scene;
    vacuum.medium.reset();
    const EmbreeScene embree(vacuum);
    reference::RenderSettings rs;
    rs.width = kWidth;
    rs.height = kHeight;
    rs.maxBounces = 2;
    rs.direct = false;
    rs.indirect = true;
    rs.seed = 11;
    const auto t0 = std::chrono::steady_clock::now();
    const reference::PathTracer tracer(vacuum, embree, vacuum.lightsAt(0.0), vacuum.camera, rs);
    reference::Accumulator acc;
    tracer.renderPass(acc, 256);
    const Image ref = acc.mean();
    const double refSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_EQ(tracer.nonFiniteSamples(), 0u);
    dump(ref, "rsm_reference_indirect");
    ASSERT_GT(total(ref), 0.0);

    LpvSettings settings;
    settings.resolution = 16;
    settings.iterations = 16;
    settings.rsmSize = 64;
    double lpvSeconds = 0.0;
    const Image lpv = renderSurfaceIndirect(scene, settings, "rsm_lpv_indirect", &lpvSeconds);
    ASSERT_TRUE(allFinite(lpv));
    settings.rsmSeed = false;
    const Image noSeed = renderSurfaceIndirect(scene, settings, "rsm_lpv_indirect_noseed");
    const double err = relativeL1(blockMeans(lpv, 8), blockMeans(ref, 8)), ratio = total(lpv) / total(ref);
    const double errNoSeed = relativeL1(blockMeans(noSeed, 8), blockMeans(ref, 8));
    int n = 0;
    const double wallLpv = wallMean(scene, lpv, &n), wallRef = wallMean(scene, ref, &n);
    const Image mask = wallMask(scene);
    const double errWall = relativeL1(blockMeans(masked(lpv, mask), 8), blockMeans(masked(ref, mask), 8));
    for (int iterations : {8, 32}) {
        settings.rsmSeed = true;
        settings.iterations = iterations;
        const Image sweep = renderSurfaceIndirect(scene, settings, "rsm_lpv_sweep");
        std::printf("  %2d steps: rel. L1 (8x8 blocks) %.3f, wall %.3f, total ratio %.3f, wall mean ratio %.3f\n", iterations,
                    relativeL1(blockMeans(sweep, 8), blockMeans(ref, 8)), relativeL1(blockMeans(masked(sweep, mask), 8), blockMeans(masked(ref, mask), 8)),
                    total(sweep) / total(ref), wallMean(scene, sweep, &n) / wallRef);
    }
    std::printf("floor-wall 96x72, LPV 16^3 x 16 steps, RSM 64^2: surface indirect rel. L1 (8x8 blocks) %.3f, on the wall "
                "%.3f; total ratio %.3f, wall mean ratio %.3f; without the RSM seed %.3f (reference %.1f s, LPV %.2f s)\n",
                err, errWall, ratio, wallLpv / wallRef, errNoSeed, refSeconds, lpvSeconds);
    // Measured (llvmpipe, 16 steps): whole image 1.64 and total ratio 1.93, on the wall 0.40 and a mean
    // ratio of 0.75 (32 steps: wall 0.25, mean 0.96). The floor is the error: its reference one-bounce
    // light is 0 (the wall it would get it from is unlit), but 2-band SH cannot hold "only upwards", so
    // the floor's upward lobe spreads into sideways lobes one step later, and those light the floor
    // (self-illumination; the damping in lpv_surface.frag takes part of it off). With the original LPV's
    // clamped-cosine arrival (whole image 2.52, total 2.23, wall 0.63, wall mean 0.37) the step also
    // scattered the light sideways every cell, so the floor's light reached the wall 2-6 cells away
    // slower and more of it went back to the floor. Tolerances sit just above these.
    EXPECT_LT(err, 2.0);
    EXPECT_LT(ratio, 2.3);
    EXPECT_LT(errWall, 0.5);
    EXPECT_GT(wallLpv / wallRef, 0.5);
    EXPECT_LT(wallLpv / wallRef, 1.25);
    EXPECT_GT(errNoSeed, 0.95);  // without the seed there is next to no indirect light
}

}  // namespace
}  // namespace lw::media

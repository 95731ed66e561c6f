// GPU tests of client/media with a Henyey-Greenstein medium (issue 7; thesis §3.1, Paper II) on a
// headless GL 4.5 core context, at 96 x 72: the ray-marching baseline evaluates the phase per step and
// must agree with the phase-weighted references; Paper II's light volume is isotropic by construction,
// and its error for g != 0 is printed (measured, not assumed). Relative L1 error throughout
// (sum |a - b| / sum |b|). LW_MEDIA_TEST_OUT=dir writes every image as PNG + PFM.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <string>

#include "client/gl/egl_context.h"
#include "client/gl/render_target.h"
#include "client/media/volumetric_renderer.h"
#include "server/embree_scene.h"
#include "server/reference/media_single_scattering.h"
#include "shared/image.h"
#include "shared/medium.h"
#include "shared/pixel_rays.h"
#include "shared/scene.h"
#include "tests/support/headless_gl45.h"
#include "tests/support/image_compare.h"
#include "tests/media/volumetric_test_render.h"

namespace lw::media {
namespace {

using lw::test::allFinite;
using lw::test::relativeL1;
using lw::test::total;

constexpr int kWidth = 96;
constexpr int kHeight = 72;

using test::dump;

Image render(VolumetricRenderer& r, const Scene& scene, const Camera& camera, VolumetricMethod method, int steps,
             const std::string& name) {
    return test::renderVolumetric(r, scene, camera, method, steps, kWidth, kHeight, name);
}

// The unshadowed, phase-weighted airlight per pixel on the CPU in double, through pixel centres.
Image analyticImageWithPhase(const Scene& scene, const Camera& camera) {
    Image image(kWidth, kHeight);
    const PixelCentreRays rays(camera, kWidth, kHeight);
    for (int y = 0; y < kHeight; ++y)
        for (int x = 0; x < kWidth; ++x) {
            glm::dvec3 sum(0.0);
            for (const SceneLight& sl : scene.lights)
                if (sl.castsVolumetricShadows)
                    sum += airlightSpotUnshadowedWithPhase(*scene.medium, sl.light, rays.origin(), rays.direction(x, y), 0.0,
                                                           std::numeric_limits<double>::infinity());
            image.at(x, y) = glm::vec3(sum);
        }
    return image;
}


class PhaseGpu : public ::testing::Test {
protected:
    void SetUp() override {
        if (!lw::test::headlessGl45()) GTEST_SKIP() << "no GL 4.5 core context";
    }
};

TEST_F(PhaseGpu, RayMarchMatchesPhaseWeightedAirlight) {
    // g = 0.6 from the side of the beam (phase well below isotropic) and from below, looking up the
    // beam into the light (phase near its forward peak).
    const Scene scene = test::openSpotScene(glm::vec3(0.1f), 0.6f);
    Camera below = scene.camera;
    below.position = {1.5f, -1.0f, 1.2f};
    // Aimed beside the light, so that no pixel centre passes within millimetres of it (the clamped
    // 1/d^2 peak would make one pixel's float rounding the whole error).
    below.target = scene.lights[0].light.position + glm::vec3(0.5f, 0.3f, 0.0f);
    VolumetricSettings settings;
    settings.shadowMapSize = 64;
    std::string error;
    auto r = VolumetricRenderer::create(scene, settings, error);
    ASSERT_NE(r, nullptr) << error;
    for (const auto& [camera, name] : {std::pair{scene.camera, std::string("side")}, std::pair{below, std::string("below")}}) {
        const Image ref = analyticImageWithPhase(scene, camera);
        dump(ref, "hg_open_" + name + "_analytic");
        ASSERT_GT(total(ref), 1e-2) << name;
        const Image rm = render(*r, scene, camera, VolumetricMethod::RayMarch, 512, "hg_open_" + name + "_raymarch512");
        const Image lv = render(*r, scene, camera, VolumetricMethod::LightVolume, 0, "hg_open_" + name + "_lightvolume");
        ASSERT_TRUE(allFinite(rm));
        ASSERT_TRUE(allFinite(lv));
        const double errRm = relativeL1(rm, ref), errLv = relativeL1(lv, ref);
        std::printf("open spot g = 0.6, %s, %dx%d: 512-step ray march vs HG airlight %.4f, isotropic light volume %.4f\n",
                    name.c_str(), kWidth, kHeight, errRm, errLv);
        // 0.2 %: measured 1e-4 on llvmpipe (midpoint sampling along the cone's chord in float against
        // the double reference); the margin is for other GPUs' float exp and sqrt.
        EXPECT_LT(errRm, 0.002) << name;
        // The light volume stays isotropic: from either side its error is the anisotropy, far above
        // the march's.
        EXPECT_GT(errLv, 5.0 * errRm) << name;
    }
}

TEST_F(PhaseGpu, FogRayMarchMatchesHenyeyGreensteinReference) {
    // The fog hall with g = 0.6 against the ray-traced single-scattering reference with the same phase
    // (exact volumetric shadows), as FogLightVolumeMatchesRayTracedReference does for g = 0.
    Scene fog = loadScene(std::filesystem::path(LW_SCENES_DIR) / "fog" / "fog.gltf");
    ASSERT_TRUE(fog.medium);
    fog.medium->phaseG = 0.6f;
    VolumetricSettings settings;
    settings.shadowMapSize = 256;
    std::string error;
    auto r = VolumetricRenderer::create(fog, settings, error);
    ASSERT_NE(r, nullptr) << error;
    const EmbreeScene embree(fog);
    reference::SingleScatteringSettings rs;
    rs.width = kWidth;
    rs.height = kHeight;
    rs.strata = 128;
    const Image ref = reference::renderSingleScattering(fog, embree, fog.lightsAt(0.0), fog.camera, rs);
    dump(ref, "hg_fog_reference");
    ASSERT_GT(total(ref), 1e-2);
    const Image rm = render(*r, fog, fog.camera, VolumetricMethod::RayMarch, 1024, "hg_fog_raymarch1024");
    const Image lv = render(*r, fog, fog.camera, VolumetricMethod::LightVolume, 0, "hg_fog_lightvolume");
    ASSERT_TRUE(allFinite(rm));
    const double errRm = relativeL1(rm, ref), errLv = relativeL1(lv, ref);
    std::printf("fog g = 0.6, %dx%d, shadow map 256: 1024-step ray march vs HG reference %.4f, isotropic light volume %.4f\n",
                kWidth, kHeight, errRm, errLv);
    // 0.05: the shadow map's discretisation at every shadow edge, as for g = 0 (the light volume
    // measured 0.029 there at 128 x 96).
    EXPECT_LT(errRm, 0.05);
    EXPECT_GT(errLv, errRm);
}

}  // namespace
}  // namespace lw::media

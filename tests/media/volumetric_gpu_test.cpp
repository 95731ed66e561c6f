// GPU tests of client/media (Paper II light volumes and the ray-marching baseline) on a headless GL 4.5
// core context (Mesa llvmpipe in CI), at 128 x 96. Images are compared with tolerances on relative L1
// error (sum |a - b| / sum |b|), never bytes. LW_MEDIA_TEST_OUT=dir writes every image as PNG + PFM.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <map>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

#include <fmt/format.h>
#include <glm/gtc/matrix_transform.hpp>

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
using lw::test::total;
using lw::test::relativeL1;

constexpr int kWidth = 128;
constexpr int kHeight = 96;

gl::EglContext* context() { return lw::test::headlessGl45(); }

const Scene& fogScene() {
    static Scene scene = loadScene(std::filesystem::path(LW_SCENES_DIR) / "fog" / "fog.gltf");
    return scene;
}

using test::dump;

Image render(VolumetricRenderer& r, const Scene& scene, const Camera& camera, VolumetricMethod method, int steps,
             const std::string& name) {
    return test::renderVolumetric(r, scene, camera, method, steps, kWidth, kHeight, name);
}

// The unshadowed airlight of every volumetric spot light per pixel, on the CPU in double (shared/medium):
// rays through pixel centres, as the rasteriser and the ray marcher use.
Image analyticImage(const Scene& scene, const Camera& camera) {
    Image image(kWidth, kHeight);
    const PixelCentreRays rays(camera, kWidth, kHeight);
    for (int y = 0; y < kHeight; ++y) {
        for (int x = 0; x < kWidth; ++x) {
            const glm::dvec3 eye = rays.origin();
            const glm::dvec3 dir = rays.direction(x, y);
            glm::dvec3 sumL(0.0);
            for (const SceneLight& sl : scene.lights)
                if (sl.castsVolumetricShadows)
                    sumL += airlightSpotUnshadowed(*scene.medium, sl.light, eye, dir, 0.0, std::numeric_limits<double>::infinity());
            image.at(x, y) = glm::vec3(sumL);
        }
    }
    return image;
}


// Standing in the fog hall's sun shaft, behind the window, looking into the hall.
Camera fogCameraInBeam() {
    Camera inBeam = fogScene().camera;
    inBeam.position = {-5.2f, 3.7f, 0.3f};
    inBeam.target = {0.0f, 1.5f, -1.0f};
    return inBeam;
}

// The light volume of `scene` from `camera` with a renderer made for `settings` (empty on failure, with
// the failure recorded).
Image renderLightVolume(const Scene& scene, const Camera& camera, const VolumetricSettings& settings, const std::string& name) {
    std::string error;
    auto r = VolumetricRenderer::create(scene, settings, error);
    EXPECT_NE(r, nullptr) << error;
    if (!r) return Image();
    return render(*r, scene, camera, VolumetricMethod::LightVolume, 0, name);
}

// The triangles one renderLightVolumes draws (GL_PRIMITIVES_GENERATED; with the count in front of the
// surface, the eye's pixel's included), the shadow maps as the last render left them.
uint64_t trianglesDrawn(VolumetricRenderer& r, const Camera& camera) {
    std::string error;
    gl::RenderTarget target = gl::RenderTarget::create(kWidth, kHeight, true, error);
    EXPECT_TRUE(target) << error;
    if (!target) return 0;
    GLuint query = 0;
    glGenQueries(1, &query);
    glBeginQuery(GL_PRIMITIVES_GENERATED, query);
    r.renderLightVolumes(camera, target.framebuffer(), kWidth, kHeight);
    glEndQuery(GL_PRIMITIVES_GENERATED);
    GLuint64 n = 0;
    glGetQueryObjectui64v(query, GL_QUERY_RESULT, &n);
    glDeleteQueries(1, &query);
    return n;
}

class VolumetricGpu : public ::testing::Test {
protected:
    void SetUp() override {
        if (!context()) GTEST_SKIP() << "no GL 4.5 core context";
    }
};

TEST_F(VolumetricGpu, SceneDecidesWhatIsAllocated) {
    std::string error;
    Scene noMedium = fogScene();
    noMedium.medium.reset();
    EXPECT_EQ(VolumetricRenderer::create(noMedium, {}, error), nullptr);
    EXPECT_TRUE(error.empty()) << error;

    Scene noMarked = fogScene();
    for (auto& l : noMarked.lights) l.castsVolumetricShadows = false;
    EXPECT_EQ(VolumetricRenderer::create(noMarked, {}, error), nullptr);
    EXPECT_TRUE(error.empty()) << error;

    VolumetricSettings settings;
    settings.shadowMapSize = 64;
    settings.dynamicTessellation = false;
    auto r = VolumetricRenderer::create(fogScene(), settings, error);
    ASSERT_NE(r, nullptr) << error;
    EXPECT_EQ(r->volumetricLightCount(), 1u);  // the sun; the lamp is not marked
    EXPECT_EQ(r->lightVolumeGridSize(), 64);
    EXPECT_EQ(r->lightVolumeTriangles(), size_t(2 * 63 * 63 + 4 * 63));
    // Dynamic tessellation rounds the grid up to whole patches of 32 cells: 65 vertices a side.
    ASSERT_TRUE(r->setDynamicTessellation(true, error)) << error;
    EXPECT_EQ(r->lightVolumeGridSize(), 65);
    EXPECT_EQ(r->lightVolumeTriangles(), size_t(2 * 64 * 64 + 4 * 64));

    settings.lightVolumeGridSize = 32;  // the grid apart from the shadow map
    r = VolumetricRenderer::create(fogScene(), settings, error);
    ASSERT_NE(r, nullptr) << error;
    EXPECT_EQ(r->lightVolumeTriangles(), size_t(2 * 31 * 31 + 4 * 31));
    settings.dynamicTessellation = true;
    settings.tessellationPatchCells = 12;  // not a power of two
    EXPECT_EQ(VolumetricRenderer::create(fogScene(), settings, error), nullptr);
    EXPECT_NE(error.find("12 cells"), std::string::npos) << error;
    settings.tessellationPatchCells = 32;
    settings.lightVolumeGridSize = 1;
    EXPECT_EQ(VolumetricRenderer::create(fogScene(), settings, error), nullptr);
    EXPECT_FALSE(error.empty());
    settings.lightVolumeGridSize = 0;

    settings.shadowMapSize = 1;
    EXPECT_EQ(VolumetricRenderer::create(fogScene(), settings, error), nullptr);
    EXPECT_FALSE(error.empty());
}

TEST_F(VolumetricGpu, OnlyMarkedSpotLightsGetShadowMaps) {
    // The scene decides per light (DESIGN.md): an unmarked spot costs nothing here, a marked point light
    // gets no light volume (one shadow-map frustum cannot hold it; create() warns), and each marked spot
    // adds exactly its shadow map (R32F + 32-bit depth) to the GPU memory.
    Scene scene = test::openSpotScene();
    SceneLight unmarked = scene.lights[0];
    unmarked.name = "unmarked-spot";
    unmarked.castsVolumetricShadows = false;
    unmarked.light.position.x += 2.0f;
    SceneLight point = scene.lights[0];
    point.name = "marked-point";
    point.light.type = LightType::Point;
    scene.lights.push_back(unmarked);
    scene.lights.push_back(point);
    VolumetricSettings settings;
    settings.shadowMapSize = 32;
    std::string error;
    auto one = VolumetricRenderer::create(scene, settings, error);
    ASSERT_NE(one, nullptr) << error;
    EXPECT_EQ(one->volumetricLightCount(), 1u);
    EXPECT_EQ(one->shadowView(0).light->position, scene.lights[0].light.position);
    scene.lights[1].castsVolumetricShadows = true;
    auto two = VolumetricRenderer::create(scene, settings, error);
    ASSERT_NE(two, nullptr) << error;
    EXPECT_EQ(two->volumetricLightCount(), 2u);
    EXPECT_EQ(two->gpuBytes() - one->gpuBytes(), size_t(32 * 32 * 8));
    // Only the marked point light: nothing to do, nothing allocated, no error.
    scene.lights[0].castsVolumetricShadows = scene.lights[1].castsVolumetricShadows = false;
    EXPECT_EQ(VolumetricRenderer::create(scene, settings, error), nullptr);
    EXPECT_TRUE(error.empty()) << error;
}

TEST_F(VolumetricGpu, NoOccludersLightVolumeEqualsAnalyticAirlight) {
    const Scene scene = test::openSpotScene();
    VolumetricSettings settings;
    settings.shadowMapSize = 128;
    std::string error;
    auto r = VolumetricRenderer::create(scene, settings, error);
    ASSERT_NE(r, nullptr) << error;
    const Image lv = render(*r, scene, scene.camera, VolumetricMethod::LightVolume, 0, "open_lightvolume");
    const Image ref = analyticImage(scene, scene.camera);
    dump(ref, "open_analytic");
    ASSERT_TRUE(allFinite(lv));
    ASSERT_GT(total(ref), 1.0);
    // 1%: the cone's rim is a 4 x 127-sided polygon here and the grid's far cap is flat between vertices.
    EXPECT_LT(relativeL1(lv, ref), 0.01);
    const Image rm = render(*r, scene, scene.camera, VolumetricMethod::RayMarch, 512, "open_raymarch512");
    EXPECT_LT(relativeL1(rm, ref), 0.02);
}

TEST_F(VolumetricGpu, NoOccludersAcrossOpticalThickness) {
    // From a nearly clear medium to a dense one (optical thickness over the 8 m range 8e-6 ... 80).
    for (float beta : {1e-6f, 1e-2f, 1.0f, 10.0f}) {
        const Scene scene = test::openSpotScene(glm::vec3(beta));
        VolumetricSettings settings;
        settings.shadowMapSize = 64;
        std::string error;
        auto r = VolumetricRenderer::create(scene, settings, error);
        ASSERT_NE(r, nullptr) << error;
        const Image lv = render(*r, scene, scene.camera, VolumetricMethod::LightVolume, 0, "open_beta" + std::to_string(beta));
        const Image ref = analyticImage(scene, scene.camera);
        ASSERT_TRUE(allFinite(lv)) << beta;
        EXPECT_LT(relativeL1(lv, ref), 0.02) << "beta " << beta;
    }
}

TEST_F(VolumetricGpu, EyeInsideTheLitVolume) {
    Scene scene = test::openSpotScene();
    Camera camera = scene.camera;
    camera.position = scene.lights[0].light.position + 3.0f * scene.lights[0].light.direction;
    camera.target = camera.position + glm::vec3(1.0f, 0.3f, -0.5f);
    VolumetricSettings settings;
    settings.shadowMapSize = 128;
    std::string error;
    auto r = VolumetricRenderer::create(scene, settings, error);
    ASSERT_NE(r, nullptr) << error;
    const Image lv = render(*r, scene, camera, VolumetricMethod::LightVolume, 0, "inside_lightvolume");
    const Image ref = analyticImage(scene, camera);
    dump(ref, "inside_analytic");
    ASSERT_TRUE(allFinite(lv));
    ASSERT_GT(total(ref), 1.0);
    EXPECT_LT(relativeL1(lv, ref), 0.01);

    // And in the fog hall, standing in the sun's shaft behind the window.
    const Scene& fog = fogScene();
    const Camera inBeam = fogCameraInBeam();
    auto rf = VolumetricRenderer::create(fog, settings, error);
    ASSERT_NE(rf, nullptr) << error;
    const Image lvf = render(*rf, fog, inBeam, VolumetricMethod::LightVolume, 0, "fog_inside_lightvolume");
    const Image rmf = render(*rf, fog, inBeam, VolumetricMethod::RayMarch, 1024, "fog_inside_raymarch1024");
    ASSERT_TRUE(allFinite(lvf));
    ASSERT_GT(total(rmf), 1.0);
    EXPECT_LT(relativeL1(lvf, rmf), 0.05);
}

TEST_F(VolumetricGpu, FogLightVolumeMatchesHighStepRayMarch) {
    const Scene& fog = fogScene();
    VolumetricSettings settings;
    settings.shadowMapSize = 256;
    std::string error;
    auto r = VolumetricRenderer::create(fog, settings, error);
    ASSERT_NE(r, nullptr) << error;
    const Image lv = render(*r, fog, fog.camera, VolumetricMethod::LightVolume, 0, "fog_lightvolume");
    const Image rm = render(*r, fog, fog.camera, VolumetricMethod::RayMarch, 1024, "fog_raymarch1024");
    const Image rm16 = render(*r, fog, fog.camera, VolumetricMethod::RayMarch, 16, "fog_raymarch16");
    ASSERT_TRUE(allFinite(lv));
    ASSERT_TRUE(allFinite(rm));
    ASSERT_GT(total(rm), 1.0);
    const double errLv = relativeL1(lv, rm), err16 = relativeL1(rm16, rm);
    std::printf("fog 128x96, shadow map 256: light volume vs 1024-step ray march %.4f, 16-step ray march %.4f\n", errLv, err16);
    // Shadow edges differ by up to a texel (grid vertices vs per-sample lookups): a few percent of L1.
    EXPECT_LT(errLv, 0.04);
    // Volumetric shadows are there: the pillars' and the mullion's shadows remove a visible share of the
    // beam compared with the unshadowed airlight of the same cone.
    const Image open = analyticImage(fog, fog.camera);
    dump(open, "fog_unshadowed_analytic");
    EXPECT_LT(total(lv), 0.9 * total(open));
}

TEST_F(VolumetricGpu, FogLightVolumeMatchesRayTracedReference) {
    // Against exact visibility (server/reference/media_single_scattering: ray-traced volumetric shadows,
    // closed-form airlight between shadow boundaries) instead of another shadow-map method, so the
    // shadow map's own discretisation counts too.
    const Scene& fog = fogScene();
    VolumetricSettings settings;
    settings.shadowMapSize = 256;
    std::string error;
    auto r = VolumetricRenderer::create(fog, settings, error);
    ASSERT_NE(r, nullptr) << error;
    const Image lv = render(*r, fog, fog.camera, VolumetricMethod::LightVolume, 0, "fog_lightvolume_vs_reference");
    const EmbreeScene embree(fog);
    reference::SingleScatteringSettings rs;
    rs.width = kWidth;
    rs.height = kHeight;
    rs.strata = 256;
    const Image ref = reference::renderSingleScattering(fog, embree, fog.lightsAt(0.0), fog.camera, rs);
    dump(ref, "fog_reference");
    ASSERT_GT(total(ref), 1.0);
    const double errLv = relativeL1(lv, ref), errOpen = relativeL1(analyticImage(fog, fog.camera), ref);
    std::printf("fog 128x96, shadow map 256: light volume vs ray-traced reference %.4f, unshadowed %.4f\n", errLv, errOpen);
    // Measured 0.029 (lightwire-media-eval, same settings): about one shadow-map cell of slack at every
    // shadow edge of the pillars, the mullion and the window.
    EXPECT_LT(errLv, 0.04);
    EXPECT_GT(errOpen, 0.1);  // the reference's shadows are there

    // The grid, not the shadow map, limits the light volume at one vertex per texel: twice the
    // vertices on the same map resolve the shadow edges finer.
    settings.lightVolumeGridSize = 512;
    auto fine = VolumetricRenderer::create(fog, settings, error);
    ASSERT_NE(fine, nullptr) << error;
    const double errFine = relativeL1(render(*fine, fog, fog.camera, VolumetricMethod::LightVolume, 0, "fog_lightvolume_grid512"), ref);
    std::printf("fog 128x96, shadow map 256, grid 512: light volume vs ray-traced reference %.4f\n", errFine);
    EXPECT_LT(errFine, 0.75 * errLv);
}

// Directed edges of a triangle soup (vertices compared bit for bit) that no opposite edge matches: zero
// for a closed, consistently wound surface, which is what makes Paper II's signed sum the lit length.
size_t unmatchedEdges(const std::vector<glm::vec3>& triangles) {
    std::map<std::array<uint32_t, 3>, uint32_t> ids;
    auto id = [&](const glm::vec3& p) {
        std::array<uint32_t, 3> key{};
        std::memcpy(key.data(), &p, sizeof key);
        return ids.emplace(key, uint32_t(ids.size())).first->second;
    };
    std::map<std::pair<uint32_t, uint32_t>, int> balance;  // (lo, hi) -> edges lo->hi minus hi->lo
    for (size_t t = 0; t + 2 < triangles.size(); t += 3) {
        const uint32_t v[3] = {id(triangles[t]), id(triangles[t + 1]), id(triangles[t + 2])};
        for (int e = 0; e < 3; ++e) {
            const uint32_t a = v[e], b = v[(e + 1) % 3];
            if (a == b) continue;  // degenerate: no area, no crossing
            balance[{std::min(a, b), std::max(a, b)}] += a < b ? 1 : -1;
        }
    }
    size_t unmatched = 0;
    for (const auto& [edge, n] : balance) unmatched += size_t(std::abs(n));
    return unmatched;
}

TEST_F(VolumetricGpu, CountingHiddenBoundariesLeavesTheSameImage) {
    // The stencil count of the boundaries behind the surface plus one airlight per lit surface pixel
    // against shading every boundary: the same sum, up to boundaries the depth test puts on the other
    // side of a surface they touch (a view from the fog hall's camera and one from inside the beam).
    // Counted in front of the surface (with the eye's own count: outside the lit volume from the hall's
    // camera, inside it in the beam), for each mesh (its eye pass draws only what the eye's ray may
    // cross), or behind it.
    const Scene& fog = fogScene();
    struct Mesh {
        const char* name;
        bool dynamic, inCompute, behindToo;
    };
    for (const Camera& camera : {fog.camera, fogCameraInBeam()}) {
        for (const Mesh& mesh : {Mesh{"stages", true, false, true}, Mesh{"compute", true, true, false}, Mesh{"fixed grid", false, false, false}}) {
            VolumetricSettings shadeAll;
            shadeAll.shadowMapSize = 256;
            shadeAll.dynamicTessellation = mesh.dynamic;
            shadeAll.tessellateInCompute = mesh.inCompute;
            shadeAll.countHiddenBoundaries = false;
            const Image shaded = renderLightVolume(fog, camera, shadeAll, "fog_shaded");
            ASSERT_GT(total(shaded), 0.0);
            for (const bool inFront : {true, false}) {
                if (!inFront && !mesh.behindToo) continue;
                VolumetricSettings settings = shadeAll;
                settings.countHiddenBoundaries = true;
                settings.countInFrontOfSurface = inFront;
                const Image counted = renderLightVolume(fog, camera, settings, inFront ? "fog_counted_in_front" : "fog_counted_behind");
                const double d = relativeL1(counted, shaded);
                std::printf("%s: boundaries counted %s the surface vs all shaded: rel L1 %.5f\n", mesh.name,
                            inFront ? "in front of" : "behind", d);
                EXPECT_LT(d, 2e-3) << mesh.name << (inFront ? ", in front" : ", behind");
                EXPECT_TRUE(allFinite(counted));
            }
        }
    }
}

TEST_F(VolumetricGpu, AirlightTableLeavesTheSameImage) {
    // The tail read from shared/airlight_table.h's texture against the closed form per fragment, from a
    // nearly clear medium to a dense one (open spot light) and in the fog hall from its camera and from
    // inside the beam. What may differ: the table's 1.2e-5 of each boundary's tail, which the boundaries'
    // signed sum carries into pixels whose airlight is a small difference of large terms.
    struct View {
        Scene scene;
        Camera camera;
        std::string name;
    };
    std::vector<View> views;
    for (float beta : {1e-6f, 1e-2f, 1.0f, 10.0f}) {
        Scene open = test::openSpotScene(glm::vec3(beta));
        const Camera camera = open.camera;
        views.push_back({std::move(open), camera, fmt::format("open_beta{}", beta)});
    }
    views.push_back({fogScene(), fogScene().camera, "fog"});
    views.push_back({fogScene(), fogCameraInBeam(), "fog_inside"});
    for (const View& view : views) {
        Image images[2];
        for (const bool table : {true, false}) {
            VolumetricSettings settings;
            settings.shadowMapSize = 128;
            settings.airlightTable = table;
            images[table ? 0 : 1] = renderLightVolume(view.scene, view.camera, settings,
                                                      view.name + (table ? "_table" : "_closed_form"));
        }
        ASSERT_GT(total(images[1]), 0.0) << view.name;
        ASSERT_TRUE(allFinite(images[0])) << view.name;
        const double d = relativeL1(images[0], images[1]);
        std::printf("%s: airlight table vs closed form rel L1 %.2e\n", view.name.c_str(), d);
        EXPECT_LT(d, 2e-4) << view.name;  // measured 5e-7 ... 7e-5 on llvmpipe, the largest inside the beam
    }
}

TEST_F(VolumetricGpu, CullingOffScreenPatchesLeavesTheSameImage) {
    // From inside the fog hall's beam, the part of the light volume towards the light is behind the
    // camera: its patches are culled, fewer triangles are drawn, and every pixel stays as it was.
    // And with a narrow view of the lit floor beside the spot where the ray from the eye straight away
    // from the light leaves the beam: the patches there are off screen, but the eye's count
    // (countInFrontOfSurface) runs through them, so they must stay.
    const Scene& fog = fogScene();
    Camera beside = fogCameraInBeam();
    for (const SceneLight& l : fog.lights) {
        if (!l.castsVolumetricShadows) continue;
        const glm::vec3 d = glm::normalize(beside.position - l.light.position);
        const glm::vec3 floorSpot = beside.position + d * (-beside.position.y / d.y);
        beside.target = floorSpot + -3.0f * glm::normalize(glm::vec3(-d.z, 0.0f, d.x));
    }
    beside.yfovRadians = 0.15f;
    for (const Camera& camera : {fogCameraInBeam(), beside}) {
        Image images[2];
        uint64_t triangles[2] = {};
        for (const bool cull : {true, false}) {
            VolumetricSettings settings;
            settings.shadowMapSize = 256;
            settings.cullOffScreenPatches = cull;
            std::string error;
            auto r = VolumetricRenderer::create(fog, settings, error);
            ASSERT_NE(r, nullptr) << error;
            images[cull ? 0 : 1] = render(*r, fog, camera, VolumetricMethod::LightVolume, 0, cull ? "fog_inside_culled" : "fog_inside_unculled");
            triangles[cull ? 0 : 1] = trianglesDrawn(*r, camera);
        }
        std::printf("from inside the beam: %llu triangles culled, %llu not\n", static_cast<unsigned long long>(triangles[0]),
                    static_cast<unsigned long long>(triangles[1]));
        EXPECT_LT(triangles[0], triangles[1] * 9 / 10);
        ASSERT_GT(total(images[1]), 0.0);
        ASSERT_EQ(images[0].pixels.size(), images[1].pixels.size());
        size_t differing = 0;
        for (size_t i = 0; i < images[0].pixels.size(); ++i) differing += images[0].pixels[i] != images[1].pixels[i];
        EXPECT_EQ(differing, 0u);
    }
}

TEST_F(VolumetricGpu, LightVolumeSurfaceIsClosed) {
    // Both meshes of the fog hall's light volume, its pillars and window included: the fixed grid, and
    // the dynamic tessellation at the default tolerance and at 0 (every patch at full level, only the
    // unoccluded ones coarser), each by the tessellation stages and by the compute pass.
    const Scene& fog = fogScene();
    for (const bool inCompute : {false, true}) {
        for (const float tolerance : {-1.0f, media::VolumetricSettings{}.tessellationTolerance, 0.0f}) {
            if (inCompute && tolerance < 0.0f) continue;  // the fixed grid has no tessellation to move
            VolumetricSettings settings;
            settings.shadowMapSize = 256;
            settings.dynamicTessellation = tolerance >= 0.0f;
            settings.tessellateInCompute = inCompute;
            settings.tessellationTolerance = std::max(tolerance, 0.0f);
            std::string error;
            auto r = VolumetricRenderer::create(fog, settings, error);
            ASSERT_NE(r, nullptr) << error;
            render(*r, fog, fog.camera, VolumetricMethod::LightVolume, 0, "closure");
            const std::vector<glm::vec3> triangles = r->captureLightVolume(0);
            ASSERT_FALSE(triangles.empty());
            const std::string mesh = !settings.dynamicTessellation ? std::string("fixed grid")
                                                                    : fmt::format("tessellated {}, tolerance {}", inCompute ? "in compute" : "by the stages", tolerance);
            std::printf("light volume, %s: %zu triangles (fixed grid %zu)\n", mesh.c_str(), triangles.size() / 3, r->lightVolumeTriangles());
            EXPECT_EQ(unmatchedEdges(triangles), 0u) << mesh;
        }
    }
}

TEST_F(VolumetricGpu, TessellatingInComputeIsAsCloseToTheFixedGridAsTheStages) {
    // The compute pass's mesh (fans where levels meet) and the tessellation stages' (the tessellator's
    // rings) against the fixed grid they both coarsen: the same grid vertices and levels, so they differ
    // only inside transition blocks, each flat to the tolerance. From the fog hall's camera and from
    // inside the beam, where culling leaves part of the volume out.
    const Scene& fog = fogScene();
    for (const Camera& camera : {fog.camera, fogCameraInBeam()}) {
        VolumetricSettings fixed;
        fixed.shadowMapSize = 256;
        fixed.dynamicTessellation = false;
        const Image reference = renderLightVolume(fog, camera, fixed, "fog_mesh_fixed");
        ASSERT_GT(total(reference), 0.0);
        double distance[2] = {};
        uint64_t triangles[2] = {};
        for (const bool inCompute : {true, false}) {
            VolumetricSettings settings = fixed;
            settings.dynamicTessellation = true;
            settings.tessellateInCompute = inCompute;
            std::string error;
            auto r = VolumetricRenderer::create(fog, settings, error);
            ASSERT_NE(r, nullptr) << error;
            const Image image = render(*r, fog, camera, VolumetricMethod::LightVolume, 0, inCompute ? "fog_mesh_compute" : "fog_mesh_stages");
            ASSERT_TRUE(allFinite(image));
            distance[inCompute ? 0 : 1] = relativeL1(image, reference);
            triangles[inCompute ? 0 : 1] = trianglesDrawn(*r, camera);
        }
        std::printf("rel L1 against the fixed grid: in compute %.2e (%llu triangles), by the stages %.2e (%llu)\n", distance[0],
                    static_cast<unsigned long long>(triangles[0]), distance[1], static_cast<unsigned long long>(triangles[1]));
        EXPECT_LT(distance[0], 1.5 * distance[1] + 1e-3);
        EXPECT_GT(triangles[0], 0u);
        EXPECT_LT(triangles[0], triangles[1] * 3 / 2) << "fans where levels meet cost few triangles";
    }
}

}  // namespace
}  // namespace lw::media

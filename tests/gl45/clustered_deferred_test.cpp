// GPU tests of the gl45 clustered deferred path (client/gl45/clustered_deferred.*) on a headless GL 4.5
// core context, at CI size (128x96, 16-px tiles, a few thousand lights):
//   - cluster keys equal the CPU's formula, the active clusters are exactly the keys that occur, and each
//     explicit box (§5.1 bits) holds all its samples and stays inside its implicit cluster;
//   - every GPU light list equals a CPU reference assignment: the lights whose view sphere overlaps that
//     cluster's box (shared/cluster.h's sphereOverlapsBox), for clustered and tiled grids alike;
//   - the image (deferred and forward) equals GPU brute force and a CPU shading of the same G-buffer
//     with shared/light.h;
//   - lighting-computation counts: exact (CPU, every light) <= clustered < tiled <= brute.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "client/gl/egl_context.h"
#include "client/gl45/clustered_deferred.h"
#include "shared/cluster.h"
#include "tests/gl45/test_scene.h"
#include "tests/support/headless_gl45.h"

namespace lw::gl45 {
namespace {

constexpr int kWidth = 128;
constexpr int kHeight = 96;

gl::EglContext* context() { return lw::test::headlessGl45(); }

using test::randomLights;
using test::testScene;

class ClusteredDeferred : public testing::Test {
protected:
    void SetUp() override {
        if (!context()) GTEST_SKIP() << "no GL 4.5 core context";
        scene_ = testScene();
        std::string error;
        GpuClusterConfig config;
        config.tilePx = 16;
        renderer_ = ClusteredDeferredRenderer::create(scene_, error, config);
        ASSERT_TRUE(renderer_) << error;
        params_.camera = scene_.camera;
        params_.ambient = glm::vec3(0.01f);
    }
    Scene scene_;
    std::unique_ptr<ClusteredDeferredRenderer> renderer_;
    GpuFrameParams params_;
};

struct Readback {
    std::vector<float> positionDepth;
    std::vector<uint32_t> pixelClusters;
    std::vector<uint32_t> active;
    std::vector<GpuBox> bounds;
    std::vector<std::vector<uint32_t>> lists;
};

void checkAssignment(ClusteredDeferredRenderer& r, const Scene& scene, const std::vector<Light>& lights, bool tiled, bool busy = true) {
    const GpuClusterGrid& g = r.grid();
    ASSERT_EQ(g.tiled, tiled);
    Readback rb{r.readPositionDepth(), r.readPixelClusters(), r.readActiveClusters(), r.readBounds(), r.readLists()};
    const glm::mat4 viewFromWorld = scene.camera.viewFromWorld();
    const int kWidth = g.width, kHeight = g.height;

    // Keys: the CPU formula, except where a depth lies within float error of a slice boundary.
    std::set<uint32_t> used;
    int samples = 0;
    for (int y = 0; y < kHeight; ++y) {
        for (int x = 0; x < kWidth; ++x) {
            const size_t p = size_t(y) * kWidth + size_t(x);
            const float depth = rb.positionDepth[4 * p + 3];
            if (depth <= 0.0f) {
                ASSERT_EQ(rb.pixelClusters[p], 0xffffffffu) << "background pixel " << x << "," << y;
                continue;
            }
            ++samples;
            used.insert(rb.pixelClusters[p]);
            const uint32_t want = g.clusterOf(x, y, depth);
            if (rb.pixelClusters[p] != want) {
                const float s = std::log(depth / g.nearMeters) / g.logSliceRatio;
                ASSERT_LT(std::abs(s - std::round(s)), 1e-3f) << "pixel " << x << "," << y << " depth " << depth << ": gpu key "
                                                              << rb.pixelClusters[p] << ", cpu " << want;
            }
        }
    }
    ASSERT_GT(samples, kWidth * kHeight / 2);
    // Active clusters: exactly the keys that occur, in increasing order (stable compaction of the ids).
    ASSERT_EQ(rb.active, std::vector<uint32_t>(used.begin(), used.end()));
    ASSERT_EQ(rb.bounds.size(), rb.active.size());
    ASSERT_EQ(rb.lists.size(), rb.active.size());
    if (!tiled) {
        ASSERT_GT(g.slices, 5);
    }

    // Bounds hold their samples and lie inside their implicit cluster (tile frustum x slice).
    std::vector<size_t> activeOf(g.clusterCount(), SIZE_MAX);
    for (size_t i = 0; i < rb.active.size(); ++i) activeOf[rb.active[i]] = i;
    for (int y = 0; y < kHeight; ++y) {
        for (int x = 0; x < kWidth; ++x) {
            const size_t p = size_t(y) * kWidth + size_t(x);
            if (rb.positionDepth[4 * p + 3] <= 0.0f) continue;
            const glm::vec3 world(rb.positionDepth[4 * p], rb.positionDepth[4 * p + 1], rb.positionDepth[4 * p + 2]);
            const glm::vec3 v = glm::vec3(viewFromWorld * glm::vec4(world, 1.0f));
            const GpuBox& b = rb.bounds[activeOf[rb.pixelClusters[p]]];
            const float tol = 1e-4f * -v.z;
            for (int k = 0; k < 3; ++k) {
                ASSERT_GE(v[k], b.min[k] - tol) << "sample " << x << "," << y << " axis " << k << " below its cluster box";
                ASSERT_LE(v[k], b.max[k] + tol) << "sample " << x << "," << y << " axis " << k << " above its cluster box";
            }
        }
    }
    for (size_t i = 0; i < rb.active.size(); ++i) {
        const uint32_t c = rb.active[i];
        const int slice = int(c / uint32_t(g.tilesX * g.tilesY));
        const float d0 = tiled ? g.nearMeters : g.sliceDepth(slice), d1 = tiled ? g.farMeters : g.sliceDepth(slice + 1);
        EXPECT_GE(-rb.bounds[i].max.z, d0 * (1.0f - 1e-4f)) << "cluster " << c;
        EXPECT_LE(-rb.bounds[i].min.z, d1 * (1.0f + 1e-4f)) << "cluster " << c;
    }

    // View spheres: the CPU's transform of every local light.
    const std::vector<glm::vec4> spheres = r.readViewSpheres();
    const std::vector<uint32_t>& local = r.localLightIndices();
    ASSERT_EQ(spheres.size(), local.size());
    for (size_t j = 0; j < local.size(); ++j) {
        const Light& l = lights[local[j]];
        const glm::vec3 c = glm::vec3(viewFromWorld * glm::vec4(l.position, 1.0f));
        ASSERT_NEAR(glm::length(glm::vec3(spheres[j]) - c), 0.0f, 1e-4f) << "light " << local[j];
        ASSERT_EQ(spheres[j].w, l.rangeMeters);
    }

    // Lists: the CPU reference assignment into the same boxes. Lights whose sphere only grazes a box
    // (within float error of touching) may go either way.
    uint64_t pairs = 0;
    size_t maxList = 0;
    for (size_t i = 0; i < rb.active.size(); ++i) {
        const ViewBox box{glm::vec3(rb.bounds[i].min), glm::vec3(rb.bounds[i].max)};
        std::vector<uint32_t> got = rb.lists[i];
        std::sort(got.begin(), got.end());
        ASSERT_TRUE(std::adjacent_find(got.begin(), got.end()) == got.end()) << "cluster " << rb.active[i] << " lists a light twice";
        std::vector<uint32_t> want;
        std::vector<uint32_t> borderline;
        for (size_t j = 0; j < local.size(); ++j) {
            const glm::vec3 c(spheres[j]);
            const float radius = spheres[j].w;
            const glm::vec3 d = c - glm::clamp(c, box.min, box.max);
            if (std::abs(glm::dot(d, d) - radius * radius) <= 1e-4f * radius * radius) borderline.push_back(local[j]);
            if (sphereOverlapsBox(c, radius, box)) want.push_back(local[j]);
        }
        std::sort(want.begin(), want.end());
        std::vector<uint32_t> diff;
        std::set_symmetric_difference(got.begin(), got.end(), want.begin(), want.end(), std::back_inserter(diff));
        for (uint32_t light : diff)
            ASSERT_TRUE(std::find(borderline.begin(), borderline.end(), light) != borderline.end())
                << "cluster " << rb.active[i] << ": light " << light << (std::binary_search(got.begin(), got.end(), light) ? " listed by the GPU only" : " missing from the GPU list");
        pairs += got.size();
        maxList = std::max(maxList, got.size());
    }
    EXPECT_EQ(pairs, r.stats().pairs);
    // The scene must exercise the lists: many pairs, clusters with several lights.
    if (busy) {
        EXPECT_GT(pairs, rb.active.size());
        EXPECT_GE(maxList, 4u);
    } else {
        EXPECT_GT(pairs, 0u);
    }
}

TEST_F(ClusteredDeferred, ListsEqualCpuReferenceClustered) {
    const std::vector<Light> lights = randomLights(scene_, 3000, 1);
    renderer_->setLights(lights);
    renderer_->render(params_, GpuShadingMode::Clustered, kWidth, kHeight);
    EXPECT_EQ(renderer_->stats().bvhLevels, 3u);  // 3000 lights: 94 leaves-nodes, 3, 1
    checkAssignment(*renderer_, scene_, lights, false);
}

TEST_F(ClusteredDeferred, ListsEqualCpuReferenceTiled) {
    const std::vector<Light> lights = randomLights(scene_, 3000, 2);
    renderer_->setLights(lights);
    renderer_->render(params_, GpuShadingMode::Tiled, kWidth, kHeight);
    checkAssignment(*renderer_, scene_, lights, true);
}

// A BVH of one node level, and of exactly 32^2 lights (full nodes, no partial last child group).
TEST_F(ClusteredDeferred, ListsEqualCpuReferenceSmallAndFullTrees) {
    for (size_t count : {size_t(5), size_t(1024)}) {
        SCOPED_TRACE(count);
        const std::vector<Light> lights = randomLights(scene_, count, 3);
        renderer_->setLights(lights);
        renderer_->render(params_, GpuShadingMode::Clustered, kWidth, kHeight);
        const GpuClusterGrid& g = renderer_->grid();
        ASSERT_FALSE(g.tiled);
        checkAssignment(*renderer_, scene_, lights, false, count > 5);
    }
}

// A grid with far more clusters than samples (4-px tiles at 64x48: ~40k clusters, 3k samples): the
// compaction's input is then much longer than anything after it.
TEST_F(ClusteredDeferred, ListsEqualCpuReferenceFineGrid) {
    std::string error;
    GpuClusterConfig config;
    config.tilePx = 4;
    auto fine = ClusteredDeferredRenderer::create(scene_, error, config);
    ASSERT_TRUE(fine) << error;
    const std::vector<Light> lights = randomLights(scene_, 1000, 8);
    fine->setLights(lights);
    fine->render(params_, GpuShadingMode::Clustered, kWidth / 2, kHeight / 2);
    ASSERT_GT(fine->grid().clusterCount(), uint32_t(kWidth / 2 * kHeight / 2) * 4);
    checkAssignment(*fine, scene_, lights, false);
}

// With the slice cap in force the slices stretch so the last still ends at the far plane.
TEST_F(ClusteredDeferred, ListsEqualCpuReferenceCappedSlices) {
    std::string error;
    GpuClusterConfig config;
    config.tilePx = 16;
    config.maxSlices = 6;
    auto capped = ClusteredDeferredRenderer::create(scene_, error, config);
    ASSERT_TRUE(capped) << error;
    const std::vector<Light> lights = randomLights(scene_, 1000, 12);
    capped->setLights(lights);
    capped->render(params_, GpuShadingMode::Clustered, kWidth, kHeight);
    const GpuClusterGrid& g = capped->grid();
    ASSERT_EQ(g.slices, 6);
    EXPECT_NEAR(g.sliceDepth(6), g.farMeters, 1e-3f * g.farMeters);
    checkAssignment(*capped, scene_, lights, false);
}

// The two traversal layouts (a lane per child, a thread per cluster) write identical lists, and the
// thread layout also matches the CPU reference (the group layout is what every other test runs).
TEST_F(ClusteredDeferred, ThreadAndGroupTraversalWriteTheSameLists) {
    std::string error;
    GpuClusterConfig config;
    config.tilePx = 16;
    config.groupTraversal = false;
    auto thread = ClusteredDeferredRenderer::create(scene_, error, config);
    ASSERT_TRUE(thread) << error;
    for (GpuShadingMode mode : {GpuShadingMode::Clustered, GpuShadingMode::Tiled}) {
        SCOPED_TRACE(toString(mode));
        const std::vector<Light> lights = randomLights(scene_, 1500, 9);
        thread->setLights(lights);
        thread->render(params_, mode, kWidth, kHeight);
        renderer_->setLights(lights);
        renderer_->render(params_, mode, kWidth, kHeight);
        checkAssignment(*thread, scene_, lights, mode == GpuShadingMode::Tiled);
        ASSERT_EQ(thread->readActiveClusters(), renderer_->readActiveClusters());
        ASSERT_EQ(thread->readLists(), renderer_->readLists());
    }
}

std::vector<float> cpuShade(ClusteredDeferredRenderer& r, const std::vector<Light>& lights, glm::vec3 ambient) {
    const std::vector<float> pd = r.readPositionDepth(), nrm = r.readNormals(), alb = r.readAlbedo();
    std::vector<float> out(pd.size(), 0.0f);
    for (size_t p = 0; p < pd.size() / 4; ++p) {
        if (pd[4 * p + 3] <= 0.0f) continue;
        const glm::vec3 pos(pd[4 * p], pd[4 * p + 1], pd[4 * p + 2]), n(nrm[4 * p], nrm[4 * p + 1], nrm[4 * p + 2]);
        glm::vec3 e(0.0f);
        for (const Light& l : lights) e += irradianceAt(l, pos, n, r.minDistanceFor(l));
        const glm::vec3 c = glm::vec3(alb[4 * p], alb[4 * p + 1], alb[4 * p + 2]) * (e / 3.14159265358979f + ambient);
        for (int k = 0; k < 3; ++k) out[4 * p + size_t(k)] = c[k];
        out[4 * p + 3] = 1.0f;
    }
    return out;
}

// |got - want| <= relative * |want| + 1e-6 * peak at every value; at least `minLit` of the pixels must be
// lit well above the ambient term (0.01 * albedo) for the comparison to say something.
void expectImagesAgree(const std::vector<float>& got, const std::vector<float>& want, float relative, const char* what,
                       double minLit = 0.2) {
    ASSERT_EQ(got.size(), want.size());
    float peak = 0.0f;
    for (float v : want) peak = std::max(peak, v);
    ASSERT_GT(peak, 0.0f) << what << ": the reference image is black";
    size_t lit = 0;
    for (size_t i = 0; i < got.size(); ++i) {
        ASSERT_TRUE(std::isfinite(got[i])) << what << ": value " << i;
        ASSERT_NEAR(got[i], want[i], relative * std::abs(want[i]) + 1e-6f * peak) << what << ": pixel " << i / 4 << " channel " << i % 4;
        if (i % 4 == 0 && want[i] > 0.05f) ++lit;
    }
    EXPECT_GE(double(lit), minLit * double(got.size() / 4)) << what << ": too few lit pixels for the comparison to mean much";
}

TEST_F(ClusteredDeferred, ImageEqualsBruteForceAndCpuShading) {
    std::vector<Light> lights = randomLights(scene_, 2000, 4);
    Light sun;
    sun.type = LightType::Directional;
    sun.direction = glm::normalize(glm::vec3(0.3f, -1.0f, -0.2f));
    sun.intensity = glm::vec3(0.05f);
    lights.push_back(sun);
    renderer_->setLights(lights);
    renderer_->render(params_, GpuShadingMode::Brute, kWidth, kHeight);
    const std::vector<float> brute = renderer_->readImage();
    const std::vector<float> cpu = cpuShade(*renderer_, lights, params_.ambient);
    expectImagesAgree(brute, cpu, 2e-4f, "brute force vs CPU");
    renderer_->render(params_, GpuShadingMode::Clustered, kWidth, kHeight);
    EXPECT_EQ(renderer_->stats().globalLights, 1u);
    expectImagesAgree(renderer_->readImage(), brute, 1e-5f, "clustered vs brute force");
    renderer_->render(params_, GpuShadingMode::Tiled, kWidth, kHeight);
    expectImagesAgree(renderer_->readImage(), brute, 1e-5f, "tiled vs brute force");
    renderer_->render(params_, GpuShadingMode::ClusteredForward, kWidth, kHeight);
    expectImagesAgree(renderer_->readImage(), brute, 1e-5f, "clustered forward vs brute force");
}

TEST_F(ClusteredDeferred, LightingComputationsExactClusteredTiled) {
    const std::vector<Light> lights = randomLights(scene_, 2000, 5);
    renderer_->setLights(lights);
    // Exact count on the CPU over every light: the GPU's exact count only looks inside the lists, so
    // equality also says no light that reaches a sample was culled from its cluster.
    renderer_->render(params_, GpuShadingMode::Brute, kWidth, kHeight);
    const GpuLightingCounts brute = renderer_->countLighting();
    const std::vector<float> pd = renderer_->readPositionDepth();
    uint64_t exact = 0, samples = 0;
    for (size_t p = 0; p < pd.size() / 4; ++p) {
        if (pd[4 * p + 3] <= 0.0f) continue;
        ++samples;
        const glm::vec3 pos(pd[4 * p], pd[4 * p + 1], pd[4 * p + 2]);
        for (const Light& l : lights) exact += lightReaches(l, pos) ? 1 : 0;
    }
    EXPECT_EQ(brute.samples, samples);
    EXPECT_EQ(brute.evaluated, samples * lights.size());
    EXPECT_EQ(brute.exact, exact);
    ASSERT_GT(exact, samples);

    renderer_->render(params_, GpuShadingMode::Clustered, kWidth, kHeight);
    const GpuLightingCounts clustered = renderer_->countLighting();
    renderer_->render(params_, GpuShadingMode::Tiled, kWidth, kHeight);
    const GpuLightingCounts tiled = renderer_->countLighting();
    EXPECT_EQ(clustered.samples, samples);
    EXPECT_EQ(clustered.exact, exact);
    EXPECT_EQ(tiled.exact, exact);
    EXPECT_GE(clustered.evaluated, exact);
    EXPECT_LT(clustered.evaluated, tiled.evaluated);
    EXPECT_LT(tiled.evaluated, brute.evaluated);
    std::printf("lighting computations: exact %llu, clustered %llu, tiled %llu, brute %llu\n", (unsigned long long)exact,
                (unsigned long long)clustered.evaluated, (unsigned long long)tiled.evaluated, (unsigned long long)brute.evaluated);
}

// A frame is the fixed list of named, timed passes (CONVENTIONS.md), and the memory report covers what
// the frame holds.
TEST_F(ClusteredDeferred, FrameIsTheNamedPassesAndMemoryIsReported) {
    const std::vector<Light> lights = randomLights(scene_, 700, 10);
    renderer_->setLights(lights);
    const std::vector<std::pair<GpuShadingMode, std::vector<std::string>>> expected = {
        {GpuShadingMode::Clustered, {"GBuffer", "LightBvh", "Keys", "Compact", "Bounds", "AssignCount", "AssignFill", "Shade"}},
        {GpuShadingMode::ClusteredForward, {"GBuffer", "LightBvh", "Keys", "Compact", "Bounds", "AssignCount", "AssignFill", "Forward"}},
        {GpuShadingMode::Brute, {"GBuffer", "Shade"}},
    };
    for (const auto& [mode, names] : expected) {
        renderer_->render(params_, mode, kWidth, kHeight);
        renderer_->timer().flush();
        std::vector<std::string> got;
        for (const auto& t : renderer_->timer().latest()) got.push_back(t.name);
        EXPECT_EQ(got, names) << toString(mode);
    }
    renderer_->render(params_, GpuShadingMode::Clustered, kWidth, kHeight);
    const GpuMemory m = renderer_->memory();
    EXPECT_GE(m.lightBytes, lights.size() * 64);
    EXPECT_GE(m.bvhBytes, (lights.size() / 32 + 1) * sizeof(GpuBox));
    EXPECT_GE(m.listBytes, renderer_->stats().pairs * 4);
    EXPECT_GE(m.clusterBytes, size_t(renderer_->grid().clusterCount()) * 4);
    EXPECT_GT(m.primitivesTempBytes, 0u);
}

// No lights, only a directional light, lights all behind the camera, and a resize between frames.
TEST_F(ClusteredDeferred, EdgeCases) {
    renderer_->setLights({});
    renderer_->render(params_, GpuShadingMode::Clustered, kWidth, kHeight);
    EXPECT_EQ(renderer_->stats().pairs, 0u);
    const std::vector<float> ambientOnly = cpuShade(*renderer_, {}, params_.ambient);
    expectImagesAgree(renderer_->readImage(), ambientOnly, 1e-5f, "no lights", 0.0);

    Light sun;
    sun.type = LightType::Directional;
    sun.direction = glm::normalize(glm::vec3(0.2f, -1.0f, 0.1f));
    sun.intensity = glm::vec3(1.0f);
    renderer_->setLights({sun});
    renderer_->render(params_, GpuShadingMode::Clustered, kWidth, kHeight);
    expectImagesAgree(renderer_->readImage(), cpuShade(*renderer_, {sun}, params_.ambient), 2e-4f, "directional only");

    std::vector<Light> behind = randomLights(scene_, 200, 6);
    // Past the floor's end behind the camera, farther than any range: no sample receives them.
    for (Light& l : behind) l.position.z = scene_.camera.position.z + 3.0f + l.rangeMeters;
    renderer_->setLights(behind);
    renderer_->render(params_, GpuShadingMode::Clustered, kWidth / 2, kHeight / 2);
    EXPECT_EQ(renderer_->stats().pairs, 0u);
    EXPECT_EQ(renderer_->countLighting().evaluated, 0u);

    // Near plane at 1e-4 m (DESIGN.md's stiff cases) and the camera inside a light's range.
    GpuFrameParams nearParams = params_;
    nearParams.camera.nearMeters = 1e-4f;
    std::vector<Light> around = randomLights(scene_, 300, 13);
    around[0].type = LightType::Point;
    around[0].position = scene_.camera.position;
    around[0].rangeMeters = 6.0f;
    around[0].intensity = glm::vec3(10.0f);
    renderer_->setLights(around);
    renderer_->render(nearParams, GpuShadingMode::Clustered, kWidth, kHeight);
    EXPECT_GT(renderer_->grid().slices, 80);  // 87 slices from 1e-4 m to 40 m
    checkAssignment(*renderer_, scene_, around, false);
    expectImagesAgree(renderer_->readImage(), cpuShade(*renderer_, around, params_.ambient), 2e-4f, "near 1e-4, camera in a light", 0.05);

    const std::vector<Light> lights = randomLights(scene_, 500, 7);
    renderer_->setLights(lights);
    renderer_->render(params_, GpuShadingMode::Clustered, kWidth / 2, kHeight / 2);
    renderer_->render(params_, GpuShadingMode::Clustered, kWidth, kHeight);
    expectImagesAgree(renderer_->readImage(), cpuShade(*renderer_, lights, params_.ambient), 2e-4f, "after a resize", 0.05);
}

}  // namespace
}  // namespace lw::gl45

// GPU tests of the gl45 clustered deferred path (client/gl45/clustered_deferred.*) on a headless GL 4.5
// core context, at CI size (128x96, 16-px tiles, a few thousand lights):
//   - cluster keys equal the CPU's formula, the active clusters are exactly the keys that occur, and each
//     explicit box (§5.1 bits) holds all its samples and stays inside its implicit cluster;
//   - every GPU light list equals a CPU reference assignment: the lights whose view sphere overlaps that
//     cluster's box (shared/cluster.h's sphereOverlapsBox), for clustered and tiled grids alike;
//   - the image (deferred and forward) equals GPU brute force and a CPU shading of the same G-buffer
//     with shared/light.h;
//   - lighting-computation counts: exact (CPU, every light) <= clustered < tiled <= brute;
//   - 5D: keys and explicit normal cones hold every sample's normal, lists equal the CPU's overlap minus
//     its cone cull, images equal brute force, and 5D evaluates fewer pairs than 3D;
//   - lists sized without a read-back in the frame: an overflow clamps and flags, the next frame (or a
//     reader's rerender) is exact;
//   - the page-table flagging yields exactly the dense one's clusters, boxes and lists;
//   - a transparent quad flags its own clusters, their lists hold every light reaching it, and the
//     blended image equals brute force and a CPU shading.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "client/gl45/clustered_deferred.h"
#include "shared/cluster.h"
#include "tests/gl45/test_scene.h"
#include "tests/support/headless_gl45.h"

namespace lw::gl45 {
namespace {

constexpr int kWidth = 128;
constexpr int kHeight = 96;

lw::test::HeadlessGl45Context* context() { return lw::test::headlessGl45(); }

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
    std::vector<float> normals;
    std::vector<uint32_t> pixelClusters;
    std::vector<uint32_t> active;
    std::vector<GpuBox> bounds;
    std::vector<std::vector<uint32_t>> lists;
};

// 5D: the cone cull of light_assign.comp for sphere (c, radius), a cluster box, its normal cone and the
// smallest dot(axis, sample) of its samples, as a margin (metres): >= 0 culled (the sphere is behind
// every surface the cone allows at every sample).
float coneCullMargin(glm::vec3 c, float radius, const ViewBox& box, glm::vec4 cone, float support) {
    if (cone.w >= 1.5707963f) return -1.0f;
    const glm::vec3 a(cone);
    const glm::vec3 centre = 0.5f * (box.min + box.max);
    const float clusterRadius = 0.5f * glm::length(box.max - box.min);
    const float along = glm::dot(a, c) - support;
    const glm::vec3 d = c - centre;
    const float across = glm::length(d - a * glm::dot(a, d)) + clusterRadius;
    const float slack = 1e-5f * (std::abs(support) + glm::length(c) + radius + clusterRadius);
    return -(along * std::cos(cone.w) + across * std::sin(cone.w) + radius) - slack;
}

void checkAssignment(ClusteredDeferredRenderer& r, const Scene& scene, const std::vector<Light>& lights, bool tiled, bool busy = true) {
    const GpuClusterGrid& g = r.grid();
    ASSERT_EQ(g.tiled, tiled);
    Readback rb{r.readPositionDepth(), r.readNormals(), r.readPixelClusters(), r.readActiveClusters(), r.readBounds(), r.readLists()};
    const glm::mat4 viewFromWorld = scene.camera.viewFromWorld();
    const glm::mat3 viewRotation(viewFromWorld);
    const uint32_t cells = uint32_t(g.normalCells);
    const std::vector<glm::vec4> cones = cells > 1 ? r.readCones() : std::vector<glm::vec4>();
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
            const glm::vec3 viewNormal = viewRotation * glm::vec3(rb.normals[4 * p], rb.normals[4 * p + 1], rb.normals[4 * p + 2]);
            const uint32_t want = g.clusterOf(x, y, depth, viewNormal);
            if (cells > 1) {
                // 5D: the key's normal cell and the cluster's explicit cone hold the sample's normal,
                // whichever side of a cell border float error puts a normal there.
                const glm::vec4 cellCone = g.normalCone(rb.pixelClusters[p] % cells);
                const glm::vec3 unit = glm::normalize(viewNormal);
                ASSERT_LE(std::acos(std::clamp(glm::dot(glm::vec3(cellCone), unit), -1.0f, 1.0f)), cellCone.w)
                    << "pixel " << x << "," << y << ": normal outside its cell's cone";
                const auto at = std::lower_bound(rb.active.begin(), rb.active.end(), rb.pixelClusters[p]);
                ASSERT_TRUE(at != rb.active.end() && *at == rb.pixelClusters[p]);
                const glm::vec4 cone = cones[size_t(at - rb.active.begin())];
                ASSERT_LE(std::acos(std::clamp(glm::dot(glm::vec3(cone), unit), -1.0f, 1.0f)), cone.w)
                    << "pixel " << x << "," << y << ": normal outside its cluster's cone";
            }
            if (rb.pixelClusters[p] / cells != want / cells) {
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
    if (cells > 1) {
        ASSERT_EQ(cones.size(), rb.active.size());
        // Explicit cones: no wider than their cell's cone (they narrow it to the normals present).
        for (size_t i = 0; i < rb.active.size(); ++i)
            ASSERT_LE(cones[i].w, g.normalCone(rb.active[i] % cells).w + 1e-5f) << "cluster " << rb.active[i];
    }
    if (!tiled) {
        ASSERT_GT(g.slices, 5);
    }

    // Bounds hold their samples and lie inside their implicit cluster (tile frustum x slice).
    std::vector<size_t> activeOf(g.clusterCount(), SIZE_MAX);
    std::vector<float> support(rb.active.size(), 3.4e38f);  // 5D: min dot(cone axis, sample) per cluster
    for (size_t i = 0; i < rb.active.size(); ++i) activeOf[rb.active[i]] = i;
    for (int y = 0; y < kHeight; ++y) {
        for (int x = 0; x < kWidth; ++x) {
            const size_t p = size_t(y) * kWidth + size_t(x);
            if (rb.positionDepth[4 * p + 3] <= 0.0f) continue;
            const glm::vec3 world(rb.positionDepth[4 * p], rb.positionDepth[4 * p + 1], rb.positionDepth[4 * p + 2]);
            const glm::vec3 v = glm::vec3(viewFromWorld * glm::vec4(world, 1.0f));
            const size_t ai = activeOf[rb.pixelClusters[p]];
            if (cells > 1) support[ai] = std::min(support[ai], glm::dot(glm::vec3(cones[ai]), v));
            const GpuBox& b = rb.bounds[ai];
            const float tol = 1e-4f * -v.z;
            for (int k = 0; k < 3; ++k) {
                ASSERT_GE(v[k], b.min[k] - tol) << "sample " << x << "," << y << " axis " << k << " below its cluster box";
                ASSERT_LE(v[k], b.max[k] + tol) << "sample " << x << "," << y << " axis " << k << " above its cluster box";
            }
        }
    }
    for (size_t i = 0; i < rb.active.size(); ++i) {
        const uint32_t c = rb.active[i];
        const int slice = g.sliceOf(c);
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
    size_t coneCulled = 0;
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
            bool culled = false;
            if (cells > 1) {
                const float margin = coneCullMargin(c, radius, box, cones[i], support[i]);
                if (std::abs(margin) <= 1e-4f * (radius + glm::length(box.max - box.min) + glm::length(c))) borderline.push_back(local[j]);
                culled = margin >= 0.0f;
            }
            if (sphereOverlapsBox(c, radius, box) && culled) ++coneCulled;
            if (sphereOverlapsBox(c, radius, box) && !culled) want.push_back(local[j]);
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
    if (cells > 1) std::printf("5D: %zu light-cluster pairs culled by normal cones, %llu kept\n", coneCulled, (unsigned long long)pairs);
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

std::unique_ptr<ClusteredDeferredRenderer> makeRenderer(const Scene& scene, GpuClusterConfig config, const GpuTransparency& transparency = {}) {
    std::string error;
    auto r = ClusteredDeferredRenderer::create(scene, error, config, transparency);
    EXPECT_TRUE(r) << error;
    return r;
}

GpuClusterConfig testConfig() {
    GpuClusterConfig config;
    config.tilePx = 16;
    return config;
}

// 5D (Olsson et al. 2012): keys hold a normal cell whose cone contains the sample's normal, each list
// is the CPU's sphere-box overlap minus the lights its cone test culls, and the images (deferred and
// forward, both traversal layouts) equal brute force: the cull removes only lights that cannot shine.
TEST_F(ClusteredDeferred, FiveDListsEqualCpuReferenceAndImagesEqualBruteForce) {
    GpuClusterConfig config = testConfig();
    config.normalGrid = 3;
    auto five = makeRenderer(scene_, config);
    ASSERT_TRUE(five);
    const std::vector<Light> lights = randomLights(scene_, 2000, 21);
    five->setLights(lights);
    five->render(params_, GpuShadingMode::Clustered, kWidth, kHeight);
    ASSERT_EQ(five->grid().normalCells, 54);
    checkAssignment(*five, scene_, lights, false);
    const std::vector<float> clustered = five->readImage();
    five->render(params_, GpuShadingMode::Brute, kWidth, kHeight);
    const std::vector<float> brute = five->readImage();
    expectImagesAgree(clustered, brute, 1e-5f, "5D clustered vs brute force");
    five->render(params_, GpuShadingMode::ClusteredForward, kWidth, kHeight);
    expectImagesAgree(five->readImage(), brute, 1e-5f, "5D clustered forward vs brute force");
    // Tiled ignores the normal grid (2D tiles).
    five->render(params_, GpuShadingMode::Tiled, kWidth, kHeight);
    EXPECT_EQ(five->grid().normalCells, 1);
    checkAssignment(*five, scene_, lights, true);

    config.groupTraversal = false;
    auto thread = makeRenderer(scene_, config);
    ASSERT_TRUE(thread);
    thread->setLights(lights);
    thread->render(params_, GpuShadingMode::Clustered, kWidth, kHeight);
    five->render(params_, GpuShadingMode::Clustered, kWidth, kHeight);
    ASSERT_EQ(thread->readActiveClusters(), five->readActiveClusters());
    ASSERT_EQ(thread->readLists(), five->readLists());
}

// 5D boxes are parts of 3D boxes and the cone only removes lights, so 5D evaluates no more lights than
// 3D; every light that reaches a sample from in front of its surface is still in the sample's list.
TEST_F(ClusteredDeferred, FiveDEvaluatesNoMoreThan3DAndKeepsEveryFacingLight) {
    GpuClusterConfig config = testConfig();
    config.normalGrid = 3;
    auto five = makeRenderer(scene_, config);
    ASSERT_TRUE(five);
    const std::vector<Light> lights = randomLights(scene_, 2000, 22);
    five->setLights(lights);
    renderer_->setLights(lights);
    renderer_->render(params_, GpuShadingMode::Clustered, kWidth, kHeight);
    const GpuLightingCounts three = renderer_->countLighting();
    five->render(params_, GpuShadingMode::Clustered, kWidth, kHeight);
    const GpuLightingCounts fiveCounts = five->countLighting();
    const std::vector<float> pd = five->readPositionDepth(), nrm = five->readNormals();
    uint64_t facing = 0;
    for (size_t p = 0; p < pd.size() / 4; ++p) {
        if (pd[4 * p + 3] <= 0.0f) continue;
        const glm::vec3 pos(pd[4 * p], pd[4 * p + 1], pd[4 * p + 2]), n(nrm[4 * p], nrm[4 * p + 1], nrm[4 * p + 2]);
        for (const Light& l : lights)
            if (lightReaches(l, pos) && (l.type == LightType::Directional || glm::dot(n, l.position - pos) > 0.0f)) ++facing;
    }
    EXPECT_EQ(fiveCounts.samples, three.samples);
    EXPECT_LT(fiveCounts.evaluated, three.evaluated);
    EXPECT_GE(fiveCounts.exact, facing);
    EXPECT_LE(fiveCounts.exact, three.exact);
    std::printf("lighting computations: 3D %llu (%u active), 5D %llu (%u active), exact %llu, exact and facing %llu\n",
                (unsigned long long)three.evaluated, renderer_->stats().activeClusters, (unsigned long long)fiveCounts.evaluated,
                five->stats().activeClusters, (unsigned long long)three.exact, (unsigned long long)facing);
}

// A frame whose lists outgrow the buffer: AssignFill clamps each list, flags the overflow, and the list
// kept is a prefix of the full one; the next frame learns the need from the fenced copy (no read-back in
// the frame) and is exact.
TEST_F(ClusteredDeferred, ListOverflowIsFlaggedAndTheNextFrameGrows) {
    GpuClusterConfig config = testConfig();
    config.initialListPairs = 64;
    config.rerenderOnOverflow = false;
    auto small = makeRenderer(scene_, config);
    ASSERT_TRUE(small);
    const std::vector<Light> lights = randomLights(scene_, 1500, 23);
    small->setLights(lights);
    renderer_->setLights(lights);
    renderer_->render(params_, GpuShadingMode::Clustered, kWidth, kHeight);
    const std::vector<std::vector<uint32_t>> full = renderer_->readLists();
    small->render(params_, GpuShadingMode::Clustered, kWidth, kHeight);
    glFinish();  // the fence of this frame has passed by the next one, as a frame later it would anyway
    const GpuClusterStats first = small->stats();
    EXPECT_TRUE(first.listOverflow);
    EXPECT_EQ(first.listCapacity, 64u);
    EXPECT_GT(first.pairs, 64u);
    EXPECT_EQ(first.pairs, renderer_->stats().pairs);
    const std::vector<std::vector<uint32_t>> clamped = small->readLists();
    ASSERT_EQ(clamped.size(), full.size());
    size_t kept = 0;
    for (size_t i = 0; i < full.size(); ++i) {
        ASSERT_LE(clamped[i].size(), full[i].size());
        ASSERT_TRUE(std::equal(clamped[i].begin(), clamped[i].end(), full[i].begin())) << "cluster " << i;
        kept += clamped[i].size();
    }
    EXPECT_EQ(kept, 64u);

    small->render(params_, GpuShadingMode::Clustered, kWidth, kHeight);
    EXPECT_FALSE(small->stats().listOverflow);
    EXPECT_GE(small->stats().listCapacity, first.pairs);
    EXPECT_EQ(small->readLists(), full);
    checkAssignment(*small, scene_, lights, false);
}

// With rerenderOnOverflow (the default) a reader never sees a truncated frame.
TEST_F(ClusteredDeferred, ListOverflowRerendersOnceWhenRead) {
    GpuClusterConfig config = testConfig();
    config.initialListPairs = 16;
    auto small = makeRenderer(scene_, config);
    ASSERT_TRUE(small);
    const std::vector<Light> lights = randomLights(scene_, 1500, 24);
    small->setLights(lights);
    small->render(params_, GpuShadingMode::Clustered, kWidth, kHeight);
    EXPECT_TRUE(small->stats().listOverflow);
    EXPECT_EQ(small->stats().overflowRerenders, 1u);
    checkAssignment(*small, scene_, lights, false);
    renderer_->setLights(lights);
    renderer_->render(params_, GpuShadingMode::Brute, kWidth, kHeight);
    expectImagesAgree(small->readImage(), renderer_->readImage(), 1e-5f, "rerendered frame vs brute force");
    // Steady state: frames that do not outgrow the learnt capacity never overflow.
    for (int f = 0; f < 3; ++f) small->render(params_, GpuShadingMode::Clustered, kWidth, kHeight);
    EXPECT_FALSE(small->stats().listOverflow);
    EXPECT_EQ(small->stats().overflowRerenders, 0u);
}

// Paper IV's page table yields exactly the dense compaction's active clusters, boxes and lists, for
// page sizes below, at and above the 64 threads of a page workgroup, one that divides no grid, and in
// 3D, 5D and tiled grids.
// The depth-only pass before the G-buffer (GpuClusterConfig::depthPrepass) changes which fragments write
// the G-buffer, not which one is left: the same samples, lists and image as one pass (test scene: no
// coplanar overlaps, where the last drawn of equal depths would win instead of the first).
TEST_F(ClusteredDeferred, DepthPrepassLeavesTheSameFrame) {
    const std::vector<Light> lights = randomLights(scene_, 1000, 31);
    GpuClusterConfig onePass = testConfig();
    GpuClusterConfig prepass = onePass;
    prepass.depthPrepass = true;
    auto a = makeRenderer(scene_, onePass), b = makeRenderer(scene_, prepass);
    ASSERT_TRUE(a && b);
    a->setLights(lights);
    b->setLights(lights);
    for (GpuShadingMode mode : {GpuShadingMode::Clustered, GpuShadingMode::ClusteredForward, GpuShadingMode::Tiled}) {
        SCOPED_TRACE(toString(mode));
        a->render(params_, mode, kWidth, kHeight);
        b->render(params_, mode, kWidth, kHeight);
        ASSERT_EQ(a->readPositionDepth(), b->readPositionDepth());
        ASSERT_EQ(a->readLists(), b->readLists());
        ASSERT_EQ(a->readImage(), b->readImage());
    }
}

TEST_F(ClusteredDeferred, CompactGBufferShadesWithinItsQuantisation) {
    // RGB10_A2 normals and RGBA8 albedo against the 32-bit G-buffer: the same clusters and lists (3D keys
    // read only the depth), and an image that differs by what 8-bit albedo (1/510 absolute) and 10-bit
    // normals allow, nothing more.
    const std::vector<Light> lights = randomLights(scene_, 1000, 33);
    GpuClusterConfig full = testConfig();
    GpuClusterConfig compact = full;
    compact.compactGBuffer = true;
    auto a = makeRenderer(scene_, full), b = makeRenderer(scene_, compact);
    ASSERT_TRUE(a && b);
    a->setLights(lights);
    b->setLights(lights);
    for (GpuShadingMode mode : {GpuShadingMode::Clustered, GpuShadingMode::Tiled}) {
        SCOPED_TRACE(toString(mode));
        a->render(params_, mode, kWidth, kHeight);
        b->render(params_, mode, kWidth, kHeight);
        ASSERT_EQ(a->readPositionDepth(), b->readPositionDepth());
        ASSERT_EQ(a->readLists(), b->readLists());
        const std::vector<float> want = a->readImage(), got = b->readImage();
        double diff = 0.0, sum = 0.0;
        for (size_t i = 0; i < want.size(); ++i) {
            diff += std::abs(double(got[i]) - want[i]);
            sum += std::abs(double(want[i]));
        }
        std::printf("compact G-buffer against 32-bit: rel. L1 %.2e\n", diff / sum);
        EXPECT_LT(diff / sum, 3e-3);
        // per pixel: dark albedo channels quantise coarsest (0.02 stores as 5/255, 2 % off)
        expectImagesAgree(got, want, 0.1f, "compact vs 32-bit G-buffer", 0.0);
    }
}

TEST_F(ClusteredDeferred, PageTableEqualsDenseFlagging) {
    const std::vector<Light> lights = randomLights(scene_, 1000, 25);
    for (int normalGrid : {0, 2}) {
        GpuClusterConfig dense = testConfig();
        dense.normalGrid = normalGrid;
        auto reference = makeRenderer(scene_, dense);
        ASSERT_TRUE(reference);
        reference->setLights(lights);
        for (uint32_t page : {1u, 37u, 64u, 256u, 1000u}) {
            GpuClusterConfig paged = dense;
            paged.pageTable = true;
            paged.pageClusters = page;
            auto r = makeRenderer(scene_, paged);
            ASSERT_TRUE(r);
            r->setLights(lights);
            for (GpuShadingMode mode : {GpuShadingMode::Clustered, GpuShadingMode::Tiled}) {
                SCOPED_TRACE(testing::Message() << "normal grid " << normalGrid << ", page " << page << ", " << toString(mode));
                reference->render(params_, mode, kWidth, kHeight);
                r->render(params_, mode, kWidth, kHeight);
                ASSERT_EQ(r->stats().activeClusters, reference->stats().activeClusters);
                ASSERT_EQ(r->readActiveClusters(), reference->readActiveClusters());
                const std::vector<GpuBox> a = r->readBounds(), b = reference->readBounds();
                ASSERT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(GpuBox)));
                ASSERT_EQ(r->readLists(), reference->readLists());
                if (page == 37u) checkAssignment(*r, scene_, lights, mode == GpuShadingMode::Tiled);
            }
        }
    }
    // A fine grid (4-px tiles: ~40k clusters at 64x48) where most pages are empty.
    GpuClusterConfig fine = testConfig();
    fine.tilePx = 4;
    auto reference = makeRenderer(scene_, fine);
    fine.pageTable = true;
    auto r = makeRenderer(scene_, fine);
    ASSERT_TRUE(reference && r);
    reference->setLights(lights);
    r->setLights(lights);
    reference->render(params_, GpuShadingMode::Clustered, kWidth / 2, kHeight / 2);
    r->render(params_, GpuShadingMode::Clustered, kWidth / 2, kHeight / 2);
    ASSERT_EQ(r->readActiveClusters(), reference->readActiveClusters());
    ASSERT_EQ(r->readLists(), reference->readLists());
}

// Transparency: a quad in front of the opaque scene, left out of the G-buffer. Its fragments flag their
// clusters, so those are active and their lists hold every light that reaches the quad there; the
// blended image equals brute force (GPU) and a CPU shading of the quad over the opaque image.
TEST_F(ClusteredDeferred, TransparentQuadGetsListsAndAgreesWithBruteForce) {
    Scene scene = testScene();
    scene.materials.push_back({"glass", glm::vec3(0.9f, 0.85f, 0.8f), glm::vec3(0.0f)});
    const glm::vec3 corner(-1.53f, 0.81f, 1.5f), u(3.07f, 0.0f, 0.0f), v(0.0f, 1.83f, 0.0f);  // faces +z, the camera
    test::addQuad(scene, corner, u, v, uint32_t(scene.materials.size() - 1));
    GpuTransparency transparency;
    transparency.meshes = {uint32_t(scene.meshes.size() - 1)};
    transparency.opacity = 0.4f;
    std::vector<Light> lights = randomLights(scene, 2000, 26);
    for (int normalGrid : {0, 3}) {
        SCOPED_TRACE(normalGrid);
        GpuClusterConfig config = testConfig();
        config.normalGrid = normalGrid;
        auto r = makeRenderer(scene, config, transparency);
        ASSERT_TRUE(r);
        r->setLights(lights);
        r->render(params_, GpuShadingMode::Brute, kWidth, kHeight);
        const std::vector<float> brute = r->readImage();
        const std::vector<float> opaque = cpuShade(*r, lights, params_.ambient);
        r->render(params_, GpuShadingMode::Clustered, kWidth, kHeight);
        r->timer().flush();
        std::vector<std::string> passes;
        for (const auto& t : r->timer().latest()) passes.push_back(t.name);
        EXPECT_EQ(passes, (std::vector<std::string>{"GBuffer", "LightBvh", "Keys", "Compact", "Bounds", "AssignCount", "AssignFill", "Shade",
                                                    "Transparent"}));
        const std::vector<float> clustered = r->readImage();
        const std::vector<uint32_t> active = r->readActiveClusters();
        const std::vector<std::vector<uint32_t>> lists = r->readLists();
        const GpuClusterGrid& g = r->grid();
        const glm::mat4 viewFromWorld = scene.camera.viewFromWorld();
        const glm::mat4 worldFromView = glm::inverse(viewFromWorld);
        const glm::vec3 n = glm::normalize(glm::cross(u, v));
        const glm::vec3 viewNormal = glm::mat3(viewFromWorld) * n;
        const std::vector<float> opaqueDepth = r->readPositionDepth();
        const std::vector<uint32_t> pixelClusters = r->readPixelClusters();
        const std::set<uint32_t> opaqueClusters(pixelClusters.begin(), pixelClusters.end());

        // CPU: the quad point at each pixel centre, the cluster it falls in and the blended colour.
        std::vector<float> want = opaque;
        std::map<uint32_t, std::set<uint32_t>> reaching;  // cluster -> lights reaching its quad samples
        size_t covered = 0;
        for (int y = 0; y < kHeight; ++y) {
            for (int x = 0; x < kWidth; ++x) {
                const glm::vec2 ndc((float(x) + 0.5f) / kWidth * 2.0f - 1.0f, (float(y) + 0.5f) / kHeight * 2.0f - 1.0f);
                const glm::vec3 dir = glm::normalize(glm::mat3(worldFromView) * glm::vec3(ndc.x * g.tanHalfX, ndc.y * g.tanHalfY, -1.0f));
                const float t = glm::dot(corner - scene.camera.position, n) / glm::dot(dir, n);
                const glm::vec3 hit = scene.camera.position + t * dir;
                const float a = glm::dot(hit - corner, u) / glm::dot(u, u), b = glm::dot(hit - corner, v) / glm::dot(v, v);
                const size_t p = size_t(y) * kWidth + size_t(x);
                const bool inside = a > 0.0f && a < 1.0f && b > 0.0f && b < 1.0f;
                const bool edge = a > -0.01f && a < 1.01f && b > -0.01f && b < 1.01f && (a < 0.01f || a > 0.99f || b < 0.01f || b > 0.99f);
                if (edge) {
                    for (int k = 0; k < 4; ++k) want[4 * p + k] = std::nanf("");  // either side of the raster's edge rule
                    continue;
                }
                if (!inside) continue;
                ++covered;
                const float depth = -(viewFromWorld * glm::vec4(hit, 1.0f)).z;
                ASSERT_TRUE(opaque[4 * p + 3] == 0.0f || depth < opaqueDepth[4 * p + 3]) << "the quad must be in front";
                glm::vec3 e(0.0f);
                for (const Light& l : lights) e += irradianceAt(l, hit, n, r->minDistanceFor(l));
                const glm::vec3 c = scene.materials.back().albedo * (e / 3.14159265358979f + params_.ambient);
                for (int k = 0; k < 3; ++k) want[4 * p + size_t(k)] = 0.4f * c[k] + 0.6f * want[4 * p + size_t(k)];
                want[4 * p + 3] = 0.4f + 0.6f * want[4 * p + 3];
                const float s = std::log(depth / g.nearMeters) / g.logSliceRatio;
                if (std::abs(s - std::round(s)) < 1e-3f) continue;
                const uint32_t cluster = g.clusterOf(x, y, depth, viewNormal);
                // 5D may cull lights behind the quad's surface (they give it no light): check the facing ones.
                std::set<uint32_t>& into = reaching[cluster];
                for (size_t j = 0; j < lights.size(); ++j)
                    if (lightReaches(lights[j], hit) && (normalGrid == 0 || glm::dot(n, lights[j].position - hit) > 0.0f))
                        into.insert(uint32_t(j));
            }
        }
        ASSERT_GT(covered, size_t(kWidth * kHeight / 8));
        // The quad's clusters are not the opaque samples' ones (it is slices nearer): only its own
        // flagging can have made them active.
        size_t ownClusters = 0;
        for (const auto& entry : reaching) ownClusters += opaqueClusters.count(entry.first) ? 0 : 1;
        EXPECT_GT(ownClusters, reaching.size() / 2);
        for (const auto& [cluster, reach] : reaching) {
            const auto it = std::lower_bound(active.begin(), active.end(), cluster);
            ASSERT_TRUE(it != active.end() && *it == cluster) << "transparent cluster " << cluster << " not active; " << active.size() << " active";
            const std::vector<uint32_t>& list = lists[size_t(it - active.begin())];
            const std::set<uint32_t> listed(list.begin(), list.end());
            for (uint32_t light : reach) ASSERT_TRUE(listed.count(light)) << "cluster " << cluster << " misses light " << light;
        }
        auto agree = [&](const std::vector<float>& got, const std::vector<float>& ref, float rel, const char* what) {
            float peak = 0.0f;
            for (float x : ref)
                if (std::isfinite(x)) peak = std::max(peak, x);
            for (size_t i = 0; i < got.size(); ++i) {
                ASSERT_TRUE(std::isfinite(got[i])) << what;
                if (!std::isfinite(ref[i])) continue;
                ASSERT_NEAR(got[i], ref[i], rel * std::abs(ref[i]) + 1e-5f * peak) << what << ": pixel " << i / 4 << " channel " << i % 4;
            }
        };
        agree(clustered, brute, 1e-5f, "transparent: clustered vs brute force");
        agree(brute, want, 2e-3f, "transparent: brute force vs CPU");
        r->render(params_, GpuShadingMode::ClusteredForward, kWidth, kHeight);
        agree(r->readImage(), brute, 1e-5f, "transparent: clustered forward vs brute force");
        r->render(params_, GpuShadingMode::Tiled, kWidth, kHeight);
        agree(r->readImage(), brute, 1e-5f, "transparent: tiled vs brute force");
    }
}

}  // namespace
}  // namespace lw::gl45

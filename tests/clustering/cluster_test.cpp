// Cluster math on numbers (shared/cluster.h) and conservative light assignment (shared/cluster_assign.h):
// every light that reaches a sample point must be in the list of the cluster that point's fragment
// picks, checked against brute force on random cases including the awkward ones (lights across the
// near plane, behind the camera, enormous and tiny ranges, the camera inside a light).
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "shared/cluster.h"
#include "shared/cluster_assign.h"
#include "shared/scene.h"

namespace lw {
namespace {

ClusterView view1080() {
    ClusterView v;
    v.width = 1920;
    v.height = 1080;
    v.yfovRadians = glm::radians(60.0f);
    v.nearMeters = 0.05f;
    v.farMeters = 100.0f;
    return v;
}

Camera testCamera() {
    Camera c;
    c.position = glm::vec3(1.0f, 2.0f, 3.0f);
    c.target = glm::vec3(4.0f, 1.5f, -6.0f);
    c.yfovRadians = glm::radians(60.0f);
    c.nearMeters = 0.05f;
    c.farMeters = 100.0f;
    return c;
}

TEST(ClusterGrid, CascadesAreContiguousAndCoarsenWithDepth) {
    const ClusterGrid g = ClusterGrid::build(ClusterConfig{}, view1080());
    const auto& cs = g.cascades();
    ASSERT_GE(cs.size(), 2u);
    EXPECT_FLOAT_EQ(cs.front().depthBegin, 0.05f);
    EXPECT_FLOAT_EQ(cs.back().depthEnd, 100.0f);
    uint32_t total = 0;
    for (size_t i = 0; i < cs.size(); ++i) {
        if (i > 0) {
            EXPECT_FLOAT_EQ(cs[i].depthBegin, cs[i - 1].depthEnd) << "cascade " << i;
            EXPECT_GE(cs[i].tilePx, cs[i - 1].tilePx) << "farther cascades never use finer tiles";
        }
        EXPECT_EQ(cs[i].firstCluster, total);
        total += cs[i].clusterCount();
    }
    EXPECT_EQ(total, g.clusterCount());
    // Small: the point of cascading (a single fine exponential grid would need ~100k clusters here).
    EXPECT_LT(g.clusterCount(), 40000u) << "clusters = " << g.clusterCount();
    std::printf("1080p grid: %u clusters in %zu cascades\n", g.clusterCount(), cs.size());
}

// A slice is sliceDepthScale times as deep (relative to its depth) as a tile is wide there: cube-shaped
// clusters at 1 (Paper IV's exponential slicing), the default's deeper ones, a coarse grid's few slices.
TEST(ClusterGrid, SlicesAreAsDeepAsTheConfigSays) {
    ClusterConfig cube;
    cube.sliceDepthScale = 1.0f;
    ClusterConfig coarse;
    coarse.tilesY = 4;
    coarse.cascadeCount = 3;
    coarse.sliceDepthScale = 3.0f;
    for (const ClusterConfig& config : {ClusterConfig{}, cube, coarse}) {
        const ClusterGrid g = ClusterGrid::build(config, view1080());
        for (int c = 0; c < static_cast<int>(g.cascades().size()); ++c) {
            const Cascade& k = g.cascades()[static_cast<size_t>(c)];
            if (k.slices == 1) continue;  // the near slab
            const float tileWidthPerDepth = 2.0f * g.tanHalfY() * static_cast<float>(k.tilePx) / 1080.0f;
            for (int s = 0; s < k.slices; ++s) {
                const float d0 = g.sliceBegin(c, s), d1 = g.sliceBegin(c, s + 1);
                // Whole slices fill the cascade, so they come out a little thinner (0.94 at worst here), never deeper.
                const float ratio = (d1 - d0) / (d0 * tileWidthPerDepth) / config.sliceDepthScale;
                EXPECT_GT(ratio, 0.85f) << "scale " << config.sliceDepthScale << " cascade " << c << " slice " << s;
                EXPECT_LT(ratio, 1.001f) << "scale " << config.sliceDepthScale << " cascade " << c << " slice " << s;
            }
        }
    }
}

TEST(ClusterGrid, ClusterOfPointAndBoundsAgree) {
    const ClusterGrid g = ClusterGrid::build(ClusterConfig{}, view1080());
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> ux(0.0f, 1920.0f), uy(0.0f, 1080.0f), ulog(std::log(0.05f), std::log(100.0f));
    for (int i = 0; i < 20000; ++i) {
        const float px = std::floor(ux(rng)) + 0.5f, py = std::floor(uy(rng)) + 0.5f, depth = std::exp(ulog(rng));
        const uint32_t cl = g.clusterOf(px, py, depth);
        ASSERT_LT(cl, g.clusterCount());
        const ClusterCoord cc = g.coordOf(cl);
        EXPECT_EQ(g.clusterIndex(cc), cl);
        const float d0 = g.sliceBegin(cc.cascade, cc.slice), d1 = g.sliceBegin(cc.cascade, cc.slice + 1);
        EXPECT_LE(d0, depth * 1.0001f) << "depth " << depth;
        EXPECT_GE(d1, depth * 0.9999f) << "depth " << depth;
        const glm::vec3 p = g.viewPosition(px, py, depth);
        const ViewBox& b = g.boxes()[cl];
        const glm::vec3 tol = 1e-4f * glm::vec3(depth);
        EXPECT_TRUE(glm::all(glm::greaterThanEqual(p + tol, b.min)) && glm::all(glm::lessThanEqual(p - tol, b.max)))
            << "point (" << p.x << ", " << p.y << ", " << p.z << ") outside its cluster " << cl;
    }
    // Known values: the first pixel at the near plane is cluster 0; past far clamps into the last cascade.
    EXPECT_EQ(g.clusterOf(0.5f, 0.5f, 0.05f), 0u);
    EXPECT_EQ(g.coordOf(g.clusterOf(1919.5f, 1079.5f, 1e6f)).cascade, static_cast<int>(g.cascades().size()) - 1);
}

TEST(ClusterGrid, SameAnglesAtEveryResolution) {
    ClusterView small = view1080();
    small.width = 320;
    small.height = 180;
    const ClusterGrid a = ClusterGrid::build(ClusterConfig{}, view1080());
    const ClusterGrid b = ClusterGrid::build(ClusterConfig{}, small);
    ASSERT_EQ(a.cascades().size(), b.cascades().size());
    // Tile px round to whole pixels, so slice counts may differ a little.
    for (size_t i = 0; i < a.cascades().size(); ++i)
        EXPECT_NEAR(a.cascades()[i].slices, b.cascades()[i].slices, 1 + a.cascades()[i].slices / 10) << "cascade " << i;
    EXPECT_NEAR(static_cast<double>(a.clusterCount()), static_cast<double>(b.clusterCount()), 0.25 * a.clusterCount());
}

// A config whose grid would not fit (1-pixel tiles, slices a twentieth of a tile deep: billions of clusters
// at 1080p) is built with coarser tiles, within kMaxClusters and still a valid grid; sane configs are not.
TEST(ClusterGrid, AbsurdConfigIsCoarsenedToTheLimit) {
    ClusterConfig absurd;
    absurd.tilesY = 4096;
    absurd.sliceDepthScale = 0.05f;
    absurd.cascadeCount = 7;
    const ClusterGrid g = ClusterGrid::build(absurd, view1080());
    EXPECT_TRUE(g.coarsened());
    EXPECT_LE(g.clusterCount(), ClusterGrid::kMaxClusters);
    EXPECT_GT(g.clusterCount(), ClusterGrid::kMaxClusters / 16) << "coarsened far more than it had to";
    EXPECT_GT(g.cascades().front().tilePx, 1);
    const ClusterCoord far = g.coordOf(g.clusterOf(1919.5f, 1079.5f, 1e6f));
    EXPECT_EQ(far.cascade, static_cast<int>(g.cascades().size()) - 1);
    EXPECT_EQ(g.clusterIndex(far), g.clusterOf(1919.5f, 1079.5f, 1e6f));
    EXPECT_FALSE(ClusterGrid::build(ClusterConfig{}, view1080()).coarsened());
    ClusterConfig fine;
    fine.tilesY = 32;
    EXPECT_FALSE(ClusterGrid::build(fine, view1080()).coarsened());
    EXPECT_FALSE(ClusterGrid::buildTiles(1, view1080()).coarsened());
}

// Property tests of the overlap tests: they may say "overlap" wrongly, never "no overlap" wrongly.
TEST(ClusterVolumes, SphereConeHalfSpaceAreConservative) {
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f), u01(0.0f, 1.0f);
    int checked = 0, exactSphereHits = 0;
    for (int i = 0; i < 3000; ++i) {
        ViewBox box;
        const glm::vec3 c(u(rng) * 3, u(rng) * 3, u(rng) * 3), e(0.05f + u01(rng), 0.05f + u01(rng), 0.05f + u01(rng));
        box.min = c - e;
        box.max = c + e;
        Light l;
        l.type = static_cast<LightType>(i % 4 == 2 ? 0 : i % 4);
        l.position = glm::vec3(u(rng) * 4, u(rng) * 4, u(rng) * 4);
        l.direction = glm::normalize(glm::vec3(u(rng), u(rng), u(rng)) + glm::vec3(1e-3f));
        l.rangeMeters = 0.1f + 3.0f * u01(rng);
        l.cosOuter = u(rng);
        l.cosInner = std::min(1.0f, l.cosOuter + 0.1f);
        const ViewLight v = toViewLight(l, glm::mat4(1.0f));
        const bool says = lightOverlapsBox(v, box);
        bool anyReached = false;
        for (int s = 0; s < 400 && !anyReached; ++s) {
            const glm::vec3 p = box.min + (box.max - box.min) * glm::vec3(u01(rng), u01(rng), u01(rng));
            anyReached = lightReaches(l, p);
        }
        if (anyReached) {
            ++checked;
            EXPECT_TRUE(says) << "light " << toString(l.type) << " reaches the box but was culled (case " << i << ")";
        }
        exactSphereHits += sphereOverlapsBox(l.position, l.rangeMeters, box);
    }
    EXPECT_GT(checked, 200);
    EXPECT_GT(exactSphereHits, checked);
}

TEST(ClusterVolumes, SpotBoundingSphereContainsTheCone) {
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f), u01(0.0f, 1.0f);
    for (int i = 0; i < 500; ++i) {
        Light l;
        l.type = LightType::Spot;
        l.position = glm::vec3(u(rng), u(rng), u(rng));
        l.direction = glm::normalize(glm::vec3(u(rng), u(rng), u(rng)) + glm::vec3(1e-3f));
        l.rangeMeters = 0.1f + 5.0f * u01(rng);
        l.cosOuter = 0.01f + 0.98f * u01(rng);
        const ViewLight v = toViewLight(l, glm::mat4(1.0f));
        EXPECT_LE(v.sphereRadius, l.rangeMeters * 1.0001f);
        for (int s = 0; s < 200; ++s) {
            const glm::vec3 p = l.position + l.rangeMeters * glm::vec3(u(rng), u(rng), u(rng));
            if (lightReaches(l, p)) {
                EXPECT_LE(glm::length(p - v.sphereCenter), v.sphereRadius * 1.0001f + 1e-6f);
            }
        }
    }
}

// Lights of every kind and every awkward placement around `camera`.
std::vector<Light> awkwardLights(const Camera& camera, int n, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f), u01(0.0f, 1.0f);
    const glm::vec3 fwd = glm::normalize(camera.target - camera.position);
    std::vector<Light> lights;
    for (int i = 0; i < n; ++i) {
        Light l;
        l.id = static_cast<uint32_t>(i);
        l.type = static_cast<LightType>(i % 7 == 6 ? 2 : (i % 3 == 0 ? 0 : (i % 3 == 1 ? 1 : 3)));
        l.direction = glm::normalize(glm::vec3(u(rng), u(rng), u(rng)) + glm::vec3(1e-3f));
        l.intensity = glm::vec3(u01(rng) * 10.0f);
        l.cosOuter = u(rng);
        l.cosInner = std::min(1.0f, l.cosOuter + 0.05f);
        const int kind = i % 10;
        if (kind == 0) {  // camera inside the light
            l.position = camera.position + 0.3f * glm::vec3(u(rng), u(rng), u(rng));
            l.rangeMeters = 1.0f + 2.0f * u01(rng);
        } else if (kind == 1) {  // crossing the near plane
            l.position = camera.position + fwd * (0.05f + 0.1f * u(rng)) + 0.2f * glm::vec3(u(rng), u(rng), u(rng));
            l.rangeMeters = 0.05f + 0.3f * u01(rng);
        } else if (kind == 2) {  // behind the camera, reaching forward or not
            l.position = camera.position - fwd * (0.5f + 3.0f * u01(rng)) + glm::vec3(u(rng), u(rng), u(rng));
            l.rangeMeters = 0.2f + 4.0f * u01(rng);
        } else if (kind == 3) {  // enormous
            l.position = camera.position + 30.0f * glm::vec3(u(rng), u(rng), u(rng));
            l.rangeMeters = 1e4f * (0.1f + u01(rng));
        } else if (kind == 4) {  // tiny
            l.position = camera.position + fwd * (0.1f + 20.0f * u01(rng)) + 5.0f * glm::vec3(u(rng), u(rng), u(rng));
            l.rangeMeters = 1e-3f * (0.01f + u01(rng));
        } else {  // ordinary, anywhere near the frustum
            l.position = camera.position + fwd * (40.0f * u01(rng)) + 12.0f * glm::vec3(u(rng), u(rng), u(rng));
            l.rangeMeters = 0.1f + 4.0f * u01(rng);
        }
        lights.push_back(l);
    }
    return lights;
}

void expectConservative(const ClusterGrid& g, const Camera& cam, const std::vector<Light>& lights, const ClusterLists& lists, uint32_t seed,
                        int samples) {
    const glm::mat4 worldFromView = glm::inverse(cam.viewFromWorld());
    std::mt19937 rng(seed);
    const ClusterView& v = g.view();
    std::uniform_real_distribution<float> ux(0.0f, static_cast<float>(v.width)), uy(0.0f, static_cast<float>(v.height)),
        ulog(std::log(v.nearMeters), std::log(v.farMeters)), u01(0.0f, 1.0f);
    // Samples also placed right next to the lights (where tiny ones are found at all).
    std::vector<glm::vec3> world;
    for (int i = 0; i < samples; ++i) {
        const float px = std::floor(ux(rng)) + 0.5f, py = std::floor(uy(rng)) + 0.5f;
        world.push_back(glm::vec3(worldFromView * glm::vec4(g.viewPosition(px, py, std::exp(ulog(rng))), 1.0f)));
    }
    for (const Light& l : lights)
        for (int k = 0; k < 8; ++k)
            world.push_back(l.position + l.rangeMeters * 0.99f * u01(rng) *
                                             glm::normalize(glm::vec3(u01(rng) - 0.5f, u01(rng) - 0.5f, u01(rng) - 0.5f) + glm::vec3(1e-4f)));
    const glm::mat4 viewFromWorld = cam.viewFromWorld();
    int reachedPairs = 0;
    for (const glm::vec3& p : world) {
        const glm::vec3 pv = glm::vec3(viewFromWorld * glm::vec4(p, 1.0f));
        const float depth = -pv.z;
        if (depth < v.nearMeters || depth > v.farMeters) continue;
        const float px = (pv.x / (depth * g.tanHalfX()) + 1.0f) * 0.5f * static_cast<float>(v.width);
        const float py = (pv.y / (depth * g.tanHalfY()) + 1.0f) * 0.5f * static_cast<float>(v.height);
        if (px < 0.0f || py < 0.0f || px >= static_cast<float>(v.width) || py >= static_cast<float>(v.height)) continue;
        const uint32_t cl = g.clusterOf(px, py, depth);
        const ClusterRange r = lists.ranges[cl];
        const auto first = lists.indices.begin() + r.offset, last = first + r.count;
        const auto gFirst = lists.indices.begin(), gLast = gFirst + lists.globalCount;
        for (uint32_t i = 0; i < lights.size(); ++i) {
            if (!lightReaches(lights[i], p)) continue;
            ++reachedPairs;
            const bool found = std::binary_search(first, last, i) || std::find(gFirst, gLast, i) != gLast;
            EXPECT_TRUE(found) << "light " << i << " (" << toString(lights[i].type) << ", range " << lights[i].rangeMeters
                               << ") reaches a sample at depth " << depth << " but is missing from cluster " << cl;
            if (!found) return;
        }
    }
    EXPECT_GT(reachedPairs, 100);
}

TEST(ClusterAssign, ConservativeAgainstBruteForce) {
    const Camera cam = testCamera();
    ClusterView v = view1080();
    v.width = 320;
    v.height = 180;
    const ClusterGrid g = ClusterGrid::build(ClusterConfig{}, v);
    const std::vector<Light> lights = awkwardLights(cam, 700, 3);
    ClusterAssigner assigner(1);
    ClusterLists lists;
    assigner.assign(g, cam.viewFromWorld(), lights, lists);
    EXPECT_GT(assigner.stats().pairs, 0u);
    expectConservative(g, cam, lights, lists, 9, 4000);
}

TEST(ClusterAssign, ConservativeWithExtremeNearPlane) {
    Camera cam = testCamera();
    cam.nearMeters = 1e-4f;
    ClusterView v = view1080();
    v.width = 160;
    v.height = 120;
    v.nearMeters = 1e-4f;
    const ClusterGrid g = ClusterGrid::build(ClusterConfig{}, v);
    const std::vector<Light> lights = awkwardLights(cam, 300, 4);
    ClusterAssigner assigner(1);
    ClusterLists lists;
    assigner.assign(g, cam.viewFromWorld(), lights, lists);
    expectConservative(g, cam, lights, lists, 10, 3000);
}

// The row traversal's closed forms (tangent slopes of a row's sphere, a VPL's threshold slope behind its
// surface) against brute force, on the cases where they are ill-conditioned or switch to plane stepping:
// VPL normals along and nearly along the view axes (|n.x| below and above the switch), spheres reaching
// the eye's depth, and spheres just grazing tile edges at every scale of depth.
TEST(ClusterAssign, ConservativeForVplsOfEveryOrientationAndSpheresAtTheEye) {
    const Camera cam = testCamera();
    ClusterView v = view1080();
    v.width = 320;
    v.height = 180;
    const ClusterGrid g = ClusterGrid::build(ClusterConfig{}, v);
    const glm::mat4 worldFromView = glm::inverse(cam.viewFromWorld());
    std::mt19937 rng(21);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f), u01(0.0f, 1.0f);
    const glm::vec3 viewAxes[] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    std::vector<Light> lights;
    for (int i = 0; i < 600; ++i) {
        Light l;
        l.id = static_cast<uint32_t>(i);
        l.type = i % 5 == 4 ? LightType::Point : LightType::Vpl;
        l.intensity = glm::vec3(1.0f);
        // A view-space normal: an axis, an axis tipped by less or more than the 1e-4 switch in x, or random.
        glm::vec3 nView = viewAxes[i % 3] * (i % 2 ? 1.0f : -1.0f);
        const int tilt = (i / 6) % 4;
        if (tilt == 1) nView.x += 5e-5f * u(rng);
        if (tilt == 2) nView.x += 2e-3f * u(rng);
        if (tilt == 3) nView = glm::vec3(u(rng), u(rng), u(rng)) + glm::vec3(1e-3f);
        l.direction = glm::normalize(glm::mat3(worldFromView) * glm::normalize(nView));
        const float depth = std::exp(std::log(0.06f) + (std::log(60.0f) - std::log(0.06f)) * u01(rng));
        const glm::vec3 pView = g.viewPosition(u01(rng) * 320.0f, u01(rng) * 180.0f, depth);
        l.position = glm::vec3(worldFromView * glm::vec4(pView, 1.0f));
        // Ranges from well inside to past the eye's distance (the sphere reaching depth 0).
        l.rangeMeters = depth * (i % 4 == 0 ? 1.0f + 0.5f * u01(rng) : 0.02f + 0.6f * u01(rng));
        lights.push_back(l);
    }
    ClusterAssigner assigner(1);
    ClusterLists lists;
    assigner.assign(g, cam.viewFromWorld(), lights, lists);
    expectConservative(g, cam, lights, lists, 22, 6000);
}

// Threads split pass 1 by lights and pass 2 by buckets of clusters (each thread writes the lists of its
// own buckets, from every worker's runs, and steps a run cluster by cluster where its eight-cursor step
// would reach the next thread's cursors): the lists must be the one-thread lists, in light order, for
// every thread count, on both traversals, on a grid of many buckets, and frame after frame on the same
// assigner (its helper threads are kept between calls).
TEST(ClusterAssign, ThreadCountDoesNotChangeTheLists) {
    const Camera cam = testCamera();
    const bool simdBefore = clusterSimdEnabled();
    for (int tilesY : {6, 8, 24}) {  // 6: the default, one bucket on one thread (kOneBucketClusters)
        ClusterConfig config;
        config.tilesY = tilesY;
        const ClusterGrid g = ClusterGrid::build(config, view1080());
        for (size_t n : {size_t(3000), size_t(17000)}) {
            const std::vector<Light> lights = awkwardLights(cam, n, 5);
            for (bool simd : {false, true}) {
                if (simd && !clusterSimdSupported()) continue;
                setClusterSimd(simd);
                ClusterLists one;
                ClusterAssigner a1(1);
                a1.assign(g, cam.viewFromWorld(), lights, one);
                for (unsigned threads : {2u, 3u, 16u}) {
                    ClusterAssigner an(threads);
                    an.setParallelThreshold(1);
                    for (int frame = 0; frame < 2; ++frame) {
                        SCOPED_TRACE(testing::Message() << "tilesY " << tilesY << ", " << n << " lights, simd " << simd << ", " << threads
                                                        << " threads, frame " << frame);
                        ClusterLists many;
                        an.assign(g, cam.viewFromWorld(), lights, many);
                        EXPECT_EQ(an.stats().threads, std::min<size_t>(threads, n / 1024));  // a thread per 1024 lights at most
                        ASSERT_EQ(one.indices, many.indices);
                        ASSERT_EQ(one.ranges.size(), many.ranges.size());
                        for (size_t i = 0; i < one.ranges.size(); ++i) {
                            EXPECT_EQ(one.ranges[i].offset, many.ranges[i].offset);
                            EXPECT_EQ(one.ranges[i].count, many.ranges[i].count);
                        }
                    }
                }
            }
        }
    }
    setClusterSimd(simdBefore);
}

// The batched AVX2 traversal (shared/cluster_assign_avx2.h) mirrors the scalar one operation for
// operation: the lists must be identical, on awkward lights and on grids that take several eight-lane
// passes per slice (more than 8 rows) and per cascade (more than 8 slices), with the camera inside lights
// and near planes from 1e-4 m; also rows of more than 64 tiles (80 columns), which the batched path hands
// to finishRow, and VPLs whose view-space normal lies along an axis (finishRow's box stepping).
TEST(ClusterAssign, BatchedAvx2EqualsScalar) {
    if (!clusterSimdSupported()) GTEST_SKIP() << "this CPU has no AVX2";
    struct Case {
        int width, height, tilesY, cascades;
        float nearMeters;
    };
    const Case cases[] = {{1920, 1080, 8, 3, 0.05f}, {320, 180, 16, 4, 0.05f}, {640, 480, 4, 2, 1e-4f},
                          {1280, 720, 12, 7, 0.01f}, {97, 61, 3, 1, 0.3f},   {1920, 1080, 45, 3, 0.05f}};
    int seed = 40;
    for (const Case& c : cases) {
        Camera cam = testCamera();
        cam.nearMeters = c.nearMeters;
        ClusterView v = view1080();
        v.width = c.width;
        v.height = c.height;
        v.nearMeters = c.nearMeters;
        ClusterConfig config;
        config.tilesY = c.tilesY;
        config.cascadeCount = c.cascades;
        const ClusterGrid g = ClusterGrid::build(config, v);
        std::vector<Light> lights = awkwardLights(cam, 3000, static_cast<uint32_t>(++seed));
        const glm::mat4 worldFromView = glm::inverse(cam.viewFromWorld());
        std::mt19937 rng(static_cast<uint32_t>(seed));
        std::uniform_real_distribution<float> u(-1.0f, 1.0f), u01(0.0f, 1.0f);
        const glm::vec3 viewAxes[] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
        for (int i = 0; i < 300; ++i) {
            Light l;
            l.id = static_cast<uint32_t>(lights.size());
            l.type = LightType::Vpl;
            l.intensity = glm::vec3(1.0f);
            glm::vec3 nView = viewAxes[i % 3] * (i % 2 ? 1.0f : -1.0f);
            if (i % 4 == 1) nView.x += 5e-5f * u(rng);
            l.direction = glm::normalize(glm::mat3(worldFromView) * glm::normalize(nView));
            const float depth = 0.2f + 20.0f * u01(rng);
            const glm::vec3 pView = g.viewPosition(u01(rng) * static_cast<float>(c.width), u01(rng) * static_cast<float>(c.height), depth);
            l.position = glm::vec3(worldFromView * glm::vec4(pView, 1.0f));
            l.rangeMeters = depth * (0.05f + 0.5f * u01(rng));
            lights.push_back(l);
        }
        ClusterAssigner assigner(1);
        ClusterLists scalar, batched;
        ASSERT_FALSE(setClusterSimd(false));
        assigner.assign(g, cam.viewFromWorld(), lights, scalar);
        EXPECT_FALSE(assigner.stats().simd);
        ASSERT_TRUE(setClusterSimd(true));
        assigner.assign(g, cam.viewFromWorld(), lights, batched);
        EXPECT_TRUE(assigner.stats().simd);
        EXPECT_GT(scalar.indices.size(), 1000u);
        ASSERT_EQ(scalar.indices, batched.indices) << c.width << "x" << c.height << " tilesY " << c.tilesY;
        ASSERT_EQ(scalar.ranges.size(), batched.ranges.size());
        for (size_t i = 0; i < scalar.ranges.size(); ++i) {
            ASSERT_EQ(scalar.ranges[i].offset, batched.ranges[i].offset);
            ASSERT_EQ(scalar.ranges[i].count, batched.ranges[i].count);
        }
    }
}

TEST(ClusterAssign, DirectionalLightsAreGlobal) {
    const Camera cam = testCamera();
    const ClusterGrid g = ClusterGrid::build(ClusterConfig{}, view1080());
    std::vector<Light> lights(3);
    lights[1].type = LightType::Directional;
    lights[0].position = lights[2].position = cam.target;
    ClusterAssigner a(1);
    ClusterLists lists;
    a.assign(g, cam.viewFromWorld(), lights, lists);
    ASSERT_EQ(lists.globalCount, 1u);
    EXPECT_EQ(lists.indices[0], 1u);
    for (size_t i = lists.globalCount; i < lists.indices.size(); ++i) EXPECT_NE(lists.indices[i], 1u);
}

TEST(ClusterAssign, NoLightCapAndGracefulDropPastCapacity) {
    const Camera cam = testCamera();
    const ClusterGrid g = ClusterGrid::build(ClusterConfig{}, view1080());
    std::vector<Light> lights = awkwardLights(cam, 70000, 6);
    const glm::vec3 fwd = glm::normalize(cam.target - cam.position);
    for (size_t i = 0; i < lights.size(); ++i) {  // 70k ordinary lights in front of the camera
        Light& l = lights[i];
        const float f = static_cast<float>(i % 997) / 997.0f, gy = static_cast<float>(i % 89) / 89.0f - 0.5f, h = static_cast<float>(i % 61) / 61.0f - 0.5f;
        l.position = cam.position + fwd * (1.0f + 40.0f * f) + glm::vec3(20.0f * gy, 8.0f * h, 20.0f * h * gy);
        l.rangeMeters = std::min(l.rangeMeters, 1.0f);
    }
    ClusterAssigner a(2);
    ClusterLists full;
    a.assign(g, cam.viewFromWorld(), lights, full);
    EXPECT_EQ(a.stats().droppedPairs, 0u);
    EXPECT_GT(a.stats().lightsInView, 10000u);
    for (const ClusterRange& r : full.ranges) ASSERT_LE(static_cast<uint64_t>(r.offset) + r.count, full.indices.size());

    const uint64_t cap = full.indices.size() / 2;
    a.setIndexCapacity(cap);
    ClusterLists cut;
    a.assign(g, cam.viewFromWorld(), lights, cut);
    EXPECT_LE(cut.indices.size(), cap);
    EXPECT_GT(a.stats().droppedPairs, 0u);
    // A cluster keeps its brightest lights: nothing dropped is brighter than anything kept.
    for (size_t c = 0; c < cut.ranges.size(); c += 97) {
        const ClusterRange fr = full.ranges[c], cr = cut.ranges[c];
        if (fr.count == cr.count || cr.count == 0) continue;
        float minKept = 1e30f;
        for (uint32_t k = 0; k < cr.count; ++k) minKept = std::min(minKept, lights[cut.indices[cr.offset + k]].intensity.r);
        for (uint32_t k = 0; k < fr.count; ++k) {
            const uint32_t li = full.indices[fr.offset + k];
            const bool kept = std::binary_search(cut.indices.begin() + cr.offset, cut.indices.begin() + cr.offset + cr.count, li);
            if (!kept) {
                EXPECT_LE(lights[li].intensity.r, minKept);
            }
        }
    }
}

TEST(TiledAssign, ConservativeForSamplesWithinTheTileDepthBounds) {
    const Camera cam = testCamera();
    ClusterView v = view1080();
    v.width = 160;
    v.height = 120;
    const ClusterGrid tiles = ClusterGrid::buildTiles(16, v);
    const std::vector<Light> lights = awkwardLights(cam, 400, 8);
    // A synthetic depth buffer: two depth layers per tile, so tiles stretch in depth as in Figure 11a.
    std::mt19937 rng(12);
    std::uniform_real_distribution<float> u01(0.0f, 1.0f);
    std::vector<float> depth(static_cast<size_t>(v.width) * v.height);
    for (int y = 0; y < v.height; ++y)
        for (int x = 0; x < v.width; ++x) depth[static_cast<size_t>(y) * v.width + x] = (x + y) % 5 == 0 ? 30.0f * u01(rng) + 0.06f : 2.0f + u01(rng);
    const Cascade& k = tiles.cascades()[0];
    std::vector<float> tmin(tiles.clusterCount(), 1e30f), tmax(tiles.clusterCount(), -1e30f);
    for (int y = 0; y < v.height; ++y)
        for (int x = 0; x < v.width; ++x) {
            const uint32_t t = static_cast<uint32_t>((y / k.tilePx) * k.tilesX + x / k.tilePx);
            tmin[t] = std::min(tmin[t], depth[static_cast<size_t>(y) * v.width + x]);
            tmax[t] = std::max(tmax[t], depth[static_cast<size_t>(y) * v.width + x]);
        }
    ClusterAssigner a(1);
    ClusterLists lists;
    a.assignTiles(tiles, tmin, tmax, cam.viewFromWorld(), lights, lists);
    const glm::mat4 worldFromView = glm::inverse(cam.viewFromWorld());
    int reached = 0;
    for (int y = 0; y < v.height; ++y)
        for (int x = 0; x < v.width; ++x) {
            const float d = depth[static_cast<size_t>(y) * v.width + x];
            const glm::vec3 p = glm::vec3(worldFromView * glm::vec4(tiles.viewPosition(x + 0.5f, y + 0.5f, d), 1.0f));
            const uint32_t t = tiles.clusterOf(x + 0.5f, y + 0.5f, d);
            const ClusterRange r = lists.ranges[t];
            for (uint32_t i = 0; i < lights.size(); ++i) {
                if (!lightReaches(lights[i], p)) continue;
                ++reached;
                const bool found = std::binary_search(lists.indices.begin() + r.offset, lists.indices.begin() + r.offset + r.count, i) ||
                                   std::find(lists.indices.begin(), lists.indices.begin() + lists.globalCount, i) !=
                                       lists.indices.begin() + lists.globalCount;
                ASSERT_TRUE(found) << "light " << i << " missing from tile " << t;
            }
        }
    EXPECT_GT(reached, 100);
}

}  // namespace
}  // namespace lw

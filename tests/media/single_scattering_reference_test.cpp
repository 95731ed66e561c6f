// CPU tests of the participating-media reference (server/reference/media_single_scattering.*): the
// converged single scattering with exact, ray-traced volumetric shadows that lightwire-media-eval
// measures the GPU passes against (issue 7, thesis §3.1). Where the shadowed part of a ray is known in
// closed form, the reference must match shared/medium's analytic airlight to rounding.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "server/embree_scene.h"
#include "server/reference/media_path_tracer.h"
#include "server/reference/media_single_scattering.h"
#include "shared/medium.h"
#include "shared/scene.h"
#include "tests/media/path_estimate.h"
#include "tests/media/spot_scene.h"
#include "tests/support/test_geometry.h"

namespace lw::reference {
namespace {

using lw::test::addQuad;

// test::spotOverFloor's spot and floor (the floor ends rays, it shadows nothing above it); `plateY` > 0
// adds a 6 x 6 m plate at that height that covers the whole cone below it.
Scene spotScene(float plateY) {
    Scene s = test::spotOverFloor("reference-spot", Medium{glm::vec3(0.05f, 0.1f, 0.2f), glm::vec3(0.15f, 0.3f, 0.6f), 0.0f});
    if (plateY > 0.0f) test::addPlate(s, -3.0f, plateY, -3.0f);
    return s;
}

double relDiff(const glm::dvec3& a, const glm::dvec3& b) {
    const double den = b.x + b.y + b.z;
    return (std::abs(a.x - b.x) + std::abs(a.y - b.y) + std::abs(a.z - b.z)) / (den > 0.0 ? den : 1.0);
}

constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(MediaReference, UnoccludedEqualsAnalyticAirlight) {
    const Scene scene = spotScene(0.0f);
    const EmbreeScene embree(scene);
    const auto lights = scene.lightsAt(0.0);
    const glm::dvec3 eye(5.0, 1.5, 6.0);
    for (const glm::dvec3 target : {glm::dvec3(0.0, 2.0, 0.0), glm::dvec3(0.3, 0.0, -0.2), glm::dvec3(0.02, 3.7, 0.0)}) {  // the last passes near the apex
        const glm::dvec3 dir = glm::normalize(target - eye);
        SurfaceHit hit;
        const double tMax = embree.intersect(glm::vec3(eye), glm::vec3(dir), 1e30f, hit) ? double(hit.distance) : kInf;
        const glm::dvec3 ref = singleScatteringAlongRay(scene, embree, lights, eye, dir, tMax, 64, 1);
        const glm::dvec3 analytic = airlightSpotUnshadowed(*scene.medium, lights[0], eye, dir, 0.0, tMax);
        ASSERT_GT(analytic.x, 0.0);
        EXPECT_LT(relDiff(ref, analytic), 1e-9) << target.x << " " << target.y << " " << target.z;
    }
}

TEST(MediaReference, PlateShadowsEverythingBelowIt) {
    const float plateY = 3.0f;
    const Scene scene = spotScene(plateY);
    const EmbreeScene embree(scene);
    const auto lights = scene.lightsAt(0.0);
    // Horizontal rays: above the plate fully lit, below it fully shadowed.
    const glm::dvec3 dirX(-1.0, 0.0, 0.0);
    const glm::dvec3 above(5.0, 3.6, 0.05), below(5.0, 2.0, 0.05);
    const glm::dvec3 lit = singleScatteringAlongRay(scene, embree, lights, above, dirX, kInf, 64, 1);
    const glm::dvec3 litAnalytic = airlightSpotUnshadowed(*scene.medium, lights[0], above, dirX, 0.0, kInf);
    ASSERT_GT(litAnalytic.x, 0.0);
    EXPECT_LT(relDiff(lit, litAnalytic), 1e-9);
    ASSERT_GT(airlightSpotUnshadowed(*scene.medium, lights[0], below, dirX, 0.0, kInf).x, 0.0);  // in the cone
    EXPECT_EQ(singleScatteringAlongRay(scene, embree, lights, below, dirX, kInf, 64, 1), glm::dvec3(0.0));

    // A slanted ray through the plate's height inside the cone: lit exactly on the part above the plate.
    // The boundary falls inside a stratum, so this checks the bisection to the shadow's edge.
    const glm::dvec3 eye(1.0, 3.8, 0.05);
    const glm::dvec3 dir = glm::normalize(glm::dvec3(-1.2, -1.2, 0.0));
    const double tPlate = (eye.y - plateY) / -dir.y;
    const glm::dvec3 analytic = airlightSpotUnshadowed(*scene.medium, lights[0], eye, dir, 0.0, tPlate);
    ASSERT_GT(analytic.x, 0.0);
    ASSERT_GT(airlightSpotUnshadowed(*scene.medium, lights[0], eye, dir, tPlate, kInf).x, 0.01 * analytic.x);
    for (int strata : {4, 64, 1024}) {
        // The plate ends the ray too; the reference is given an unbounded ray so that only the shadow
        // test can remove what lies below it.
        // 2e-5: visibility is traced in float and stops 1e-6 d short of the point, which moves the
        // shadow's edge by ~1e-6 m here (5e-6 of this ray's lit stretch); a stratum's wrong half would
        // be off by tens of percent at 4 strata.
        const glm::dvec3 ref = singleScatteringAlongRay(scene, embree, lights, eye, dir, kInf, strata, 7);
        EXPECT_LT(relDiff(ref, analytic), 2e-5) << strata << " strata";
    }
}

TEST(MediaReference, ThinBlockerConvergesWithStrata) {
    // A 2 cm bar across the cone: its shadow sheet is thin compared with coarse strata, so a coarse run
    // may miss it (up to half a stratum); fine runs must agree with each other.
    Scene scene = spotScene(0.0f);
    addQuad(scene, {-3.0f, 3.0f, -0.01f}, {6.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.02f});
    const EmbreeScene embree(scene);
    const auto lights = scene.lightsAt(0.0);
    const glm::dvec3 eye(0.0, 1.0, 5.0);
    const glm::dvec3 dir = glm::normalize(glm::dvec3(0.0, 0.3, -1.0));
    const glm::dvec3 unshadowed = airlightSpotUnshadowed(*scene.medium, lights[0], eye, dir, 0.0, kInf);
    const glm::dvec3 fine = singleScatteringAlongRay(scene, embree, lights, eye, dir, kInf, 4096, 3);
    const glm::dvec3 fine2 = singleScatteringAlongRay(scene, embree, lights, eye, dir, kInf, 2048, 5);
    EXPECT_LT(fine.x, (1.0 - 1e-3) * unshadowed.x);  // the bar's shadow is there
    EXPECT_LT(relDiff(fine2, fine), 1e-6);
}

using test::Estimate;
using test::estimate;

TEST(MediaPathTracer, OneScatterEventIsTheClosedFormSingleScattering) {
    // The path tracer's single scattering, a Monte Carlo estimate, against the closed form with the
    // plate's shadow: every channel within 4 standard errors (the three extinctions differ, which
    // exercises the channel-averaged distance sampling), and the estimate tight enough to mean something.
    const Scene scene = spotScene(3.0f);
    const EmbreeScene embree(scene);
    const glm::dvec3 eye(1.0, 3.8, 0.05);
    const glm::dvec3 dir = glm::normalize(glm::dvec3(-1.2, -1.2, 0.0));
    MediaPathSettings settings;
    settings.maxScatterEvents = 1;
    const Estimate e = estimate(scene, embree, eye, dir, settings, 40000);
    const glm::dvec3 exact = singleScatteringAlongRay(scene, embree, scene.lightsAt(0.0), eye, dir, kInf, 256, 1);
    for (int c = 0; c < 3; ++c) {
        ASSERT_GT(exact[c], 0.0);
        EXPECT_LT(e.standardError[c], 0.03 * exact[c]) << c;
        EXPECT_LT(std::abs(e.mean[c] - exact[c]), 4.0 * e.standardError[c]) << "channel " << c << ": " << e.mean[c] << " vs " << exact[c];
    }
}

TEST(MediaPathTracer, MultipleScatteringAddsLight) {
    const Scene scene = spotScene(3.0f);
    const EmbreeScene embree(scene);
    // A ray below the plate: no single scattering at all, only light that scattered around the plate's
    // rim into the shadow (and, with surface bounces, off the floor and the plate).
    const glm::dvec3 eye(5.0, 2.0, 0.05), dir(-1.0, 0.0, 0.0);
    MediaPathSettings single;
    single.maxScatterEvents = 1;
    EXPECT_EQ(estimate(scene, embree, eye, dir, single, 2000).mean, glm::dvec3(0.0));
    // The same sample keys with and without surface bounces share every path up to its first surface,
    // where the medium-only path stops: the bounces can only add. (Means, not error bars: next-event
    // estimation towards a point light has a heavy 1/d^2 tail wherever a path passes near it.)
    MediaPathSettings mediumOnly;
    mediumOnly.surfaces = reference::SurfacePaths::None;
    const Estimate m = estimate(scene, embree, eye, dir, mediumOnly, 20000);
    const Estimate a = estimate(scene, embree, eye, dir, MediaPathSettings{}, 20000);
    for (int c = 0; c < 3; ++c) {
        EXPECT_GT(m.mean[c], 0.0) << c;
        EXPECT_GT(a.mean[c], m.mean[c]) << c;
    }
    // A purely absorbing medium scatters nothing.
    Scene absorbing = scene;
    absorbing.medium->scattering = glm::vec3(0.0f);
    const EmbreeScene embreeAbsorbing(absorbing);
    EXPECT_EQ(estimate(absorbing, embreeAbsorbing, glm::dvec3(1.0, 3.8, 0.05), glm::normalize(glm::dvec3(-1.2, -1.2, 0.0)),
                       MediaPathSettings{}, 1000)
                  .mean,
              glm::dvec3(0.0));
}

TEST(MediaReference, NoMediumRendersNothing) {
    Scene scene = spotScene(0.0f);
    scene.medium.reset();
    const EmbreeScene embree(scene);
    SingleScatteringSettings settings;
    settings.width = 8;
    settings.height = 6;
    EXPECT_EQ(renderSingleScattering(scene, embree, scene.lightsAt(0.0), scene.camera, settings).width, 0);
}

}  // namespace
}  // namespace lw::reference

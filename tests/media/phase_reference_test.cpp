// The media references with a Henyey-Greenstein medium (server/reference/media_single_scattering.*,
// media_path_tracer.*; thesis §3.1, §3.2): the converged single scattering must keep its exact shadow
// boundaries while weighting by the phase, and the path tracer, which samples the phase and weights
// next-event estimation by it, must agree with it when it scatters once.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>

#include "server/embree_scene.h"
#include "server/reference/media_path_tracer.h"
#include "server/reference/media_single_scattering.h"
#include "shared/medium.h"
#include "shared/scene.h"
#include "tests/media/path_estimate.h"
#include "tests/media/spot_scene.h"

namespace lw::reference {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The scene of single_scattering_reference_test.cpp (a plate at y = 3 over the whole cone unless
// `plate` is false), here with phase g.
Scene hgSpotScene(float g, bool plate = true) {
    Scene s = test::spotOverFloor("reference-spot-hg", Medium{glm::vec3(0.05f, 0.1f, 0.2f), glm::vec3(0.15f, 0.3f, 0.6f), g});
    if (plate) test::addPlate(s, -3.0f, 3.0f, -3.0f);
    return s;
}

double relDiff(const glm::dvec3& a, const glm::dvec3& b) {
    const double den = b.x + b.y + b.z;
    return (std::abs(a.x - b.x) + std::abs(a.y - b.y) + std::abs(a.z - b.z)) / (den > 0.0 ? den : 1.0);
}

// A slanted ray through the plate's height inside the cone, lit exactly on its part above the plate;
// it passes the light, so its phase angles run from forward (cosTheta ~ 0.55) to backward (~ -0.5).
const glm::dvec3 kEye(1.0, 3.8, 0.05);
const glm::dvec3 kDir = glm::normalize(glm::dvec3(-1.2, -1.2, 0.0));

TEST(MediaReferencePhase, ShadowBoundaryKeptWithPhase) {
    for (const float g : {0.6f, -0.6f}) {
        const Scene scene = hgSpotScene(g);
        const EmbreeScene embree(scene);
        const auto lights = scene.lightsAt(0.0);
        const double tPlate = (kEye.y - 3.0) / -kDir.y;
        const glm::dvec3 analytic = airlightSpotUnshadowedWithPhase(*scene.medium, lights[0], kEye, kDir, 0.0, tPlate);
        ASSERT_GT(analytic.x, 0.0);
        for (int strata : {4, 64, 1024}) {
            const glm::dvec3 ref = singleScatteringAlongRay(scene, embree, lights, kEye, kDir, kInf, strata, 7);
            // 1e-4: the phase's midpoint rule (shared/medium.h) on pieces cut differently here (at the
            // strata and the shadow edge) than in the analytic integral; the isotropic test's 2e-5 is
            // the shadow edge's float position.
            EXPECT_LT(relDiff(ref, analytic), 1e-4) << "g " << g << ", " << strata << " strata";
        }
        // The phase is there: a few percent off the isotropic value either way.
        const glm::dvec3 iso = airlightSpotUnshadowed(*scene.medium, lights[0], kEye, kDir, 0.0, tPlate);
        EXPECT_GT(relDiff(analytic, iso), 0.02) << "g " << g;
    }
}

TEST(MediaReferencePhase, IsotropicReferenceUnchanged) {
    // g = 0 takes the closed form as before: the reference equals the isotropic analytic airlight to
    // rounding (single_scattering_reference_test.cpp's bound).
    const Scene scene = hgSpotScene(0.0f);
    const EmbreeScene embree(scene);
    const auto lights = scene.lightsAt(0.0);
    const double tPlate = (kEye.y - 3.0) / -kDir.y;
    const glm::dvec3 ref = singleScatteringAlongRay(scene, embree, lights, kEye, kDir, kInf, 64, 7);
    EXPECT_LT(relDiff(ref, airlightSpotUnshadowed(*scene.medium, lights[0], kEye, kDir, 0.0, tPlate)), 2e-5);
}

using test::Estimate;
using test::estimate;

TEST(MediaPathTracerPhase, OneScatterEventIsTheSingleScatteringReference) {
    // g = 0.6 (forward) on two rays: the slanted one through the plate's shadow edge (phase on both
    // sides of 90 degrees), and, without the plate, one from inside the beam looking up past the light
    // (phase near its forward peak; 0.3 m beside the light, so that next-event estimation's 1/d^2 stays
    // of finite variance). Each channel within 4 standard errors of the converged reference, the
    // estimate tight enough to mean something.
    const Scene plate = hgSpotScene(0.6f), open = hgSpotScene(0.6f, false);
    const EmbreeScene embreePlate(plate), embreeOpen(open);
    MediaPathSettings settings;
    settings.maxScatterEvents = 1;
    const glm::dvec3 lookUpEye(0.5, 0.5, 0.05);
    struct Case {
        const Scene& scene;
        const EmbreeScene& embree;
        glm::dvec3 eye, dir;
    };
    const Case cases[] = {{plate, embreePlate, kEye, kDir},
                          {open, embreeOpen, lookUpEye, glm::normalize(glm::dvec3(0.3, 4.0, 0.0) - lookUpEye)}};
    for (const auto& [scene, embree, eye, dir] : cases) {
        const Estimate e = estimate(scene, embree, eye, dir, settings, 40000);
        const glm::dvec3 exact = singleScatteringAlongRay(scene, embree, scene.lightsAt(0.0), eye, dir, kInf, 256, 1);
        Medium isotropic = *scene.medium;
        isotropic.phaseG = 0.0f;
        std::printf("g = 0.6, one scattering event: path tracer %.5g +- %.2g, reference %.5g (isotropic unshadowed %.5g)\n",
                    e.mean.x, e.standardError.x, exact.x,
                    airlightSpotUnshadowed(isotropic, scene.lightsAt(0.0)[0], eye, dir, 0.0, kInf).x);
        for (int c = 0; c < 3; ++c) {
            ASSERT_GT(exact[c], 0.0);
            EXPECT_LT(e.standardError[c], 0.03 * exact[c]) << c;
            EXPECT_LT(std::abs(e.mean[c] - exact[c]), 4.0 * e.standardError[c])
                << "channel " << c << ": " << e.mean[c] << " vs " << exact[c];
        }
    }
}

TEST(MediaPathTracerPhase, HenyeyGreensteinSamplingIsUnbiasedForMultipleScattering) {
    // The sampled directions only matter from the second scattering event on. A tiny g (5e-4) takes
    // sampleHenyeyGreenstein's uniform fallback with the phase / pdf correction, g = 0 takes the
    // isotropic branch: all orders of the medium's light must agree within noise, a check that the
    // HG branch (sampling, pdf, weight) is wired as the isotropic one is. The slanted ray, no plate.
    MediaPathSettings settings;
    settings.surfaces = reference::SurfacePaths::None;
    const glm::dvec3 eye = kEye, dir = kDir;
    const Scene iso = hgSpotScene(0.0f, false), tiny = hgSpotScene(5e-4f, false);
    const EmbreeScene embreeIso(iso), embreeTiny(tiny);
    const Estimate a = estimate(iso, embreeIso, eye, dir, settings, 20000);
    const Estimate b = estimate(tiny, embreeTiny, eye, dir, settings, 20000);
    for (int c = 0; c < 3; ++c) {
        ASSERT_GT(a.mean[c], 0.0);
        const double se = std::sqrt(a.standardError[c] * a.standardError[c] + b.standardError[c] * b.standardError[c]);
        EXPECT_LT(std::abs(a.mean[c] - b.mean[c]), 4.0 * se) << c;
    }
}

}  // namespace
}  // namespace lw::reference

// The volumetric path tracer's surface settings (server/reference/media_path_tracer.h, SurfacePaths):
// the LPV's RSM seed carries one diffuse bounce of the spot's direct light (thesis §3.2, Paper III), and
// SurfacePaths::DirectOnly is the reference for exactly that. Checked two ways: the three settings nest
// sample by sample (they share every random number up to the first surface), and DirectOnly's surface term
// equals an independent quadrature of light -> floor -> one medium event -> eye.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "server/embree_scene.h"
#include "server/reference/media_path_tracer.h"
#include "shared/medium.h"
#include "shared/scene.h"
#include "tests/media/spot_scene.h"

namespace lw::reference {
namespace {

// test::spotOverFloor in a thinner medium; with `plate`, a second surface (a 6 x 6 m plate at y = 3, off the
// cone) for bounces between surfaces.
Scene floorSpotScene(bool plate) {
    Scene s = test::spotOverFloor("surface-paths", Medium{glm::vec3(0.02f, 0.04f, 0.06f), glm::vec3(0.10f, 0.15f, 0.20f), 0.0f});
    if (plate) test::addPlate(s, 2.5f, 3.0f, -3.0f);
    return s;
}

const glm::dvec3 kEye(-4.0, 1.0, 0.3);
const glm::dvec3 kDir(1.0, 0.0, 0.0);

TEST(MediaSurfacePaths, SettingsNestSampleBySample) {
    const Scene scene = floorSpotScene(true);
    const EmbreeScene embree(scene);
    const auto lights = scene.lightsAt(0.0);
    MediaPathSettings none, direct, all;
    none.surfaces = SurfacePaths::None;
    direct.surfaces = SurfacePaths::DirectOnly;
    all.surfaces = SurfacePaths::All;
    glm::dvec3 sumNone(0.0), sumDirect(0.0), sumAll(0.0);
    for (uint64_t key = 1; key <= 20000; ++key) {
        const glm::dvec3 a = mediaPathSample(scene, embree, lights, kEye, kDir, none, key);
        const glm::dvec3 b = mediaPathSample(scene, embree, lights, kEye, kDir, direct, key);
        const glm::dvec3 c = mediaPathSample(scene, embree, lights, kEye, kDir, all, key);
        for (int ch = 0; ch < 3; ++ch) {
            ASSERT_LE(a[ch], b[ch] * (1.0 + 1e-12)) << "sample " << key << " channel " << ch;
            ASSERT_LE(b[ch], c[ch] * (1.0 + 1e-12)) << "sample " << key << " channel " << ch;
        }
        sumNone += a;
        sumDirect += b;
        sumAll += c;
    }
    // Each setting adds light: the floor's direct bounce, then what reaches surfaces after scattering
    // and the bounces between floor and plate.
    for (int ch = 0; ch < 3; ++ch) {
        EXPECT_GT(sumDirect[ch], 1.05 * sumNone[ch]) << ch;
        EXPECT_GT(sumAll[ch], 1.01 * sumDirect[ch]) << ch;
    }
}

// Light -> floor (its direct light, diffuse) -> a medium event on the eye ray -> eye, by quadrature over
// the ray and the lit disc of the floor, from the light model the header states (hard cone, I / d^2,
// exp(-beta d) on every segment, isotropic phase 1 / 4 pi).
glm::dvec3 directBounceQuadrature(const Scene& scene) {
    const Light& l = scene.lights.front().light;
    const Medium& m = *scene.medium;
    const glm::dvec3 beta(m.extinction()), sigmaS(m.scattering), albedo(scene.materials.front().albedo);
    const glm::dvec3 lp(l.position);
    const double discRadius = 4.0 * std::tan(std::acos(double(l.cosOuter)));
    constexpr int kCells = 160, kSteps = 600;
    constexpr double kRayLength = 30.0;
    const double h = 2.0 * discRadius / kCells, dt = kRayLength / kSteps;
    glm::dvec3 sum(0.0);
    for (int j = 0; j < kCells; ++j) {
        for (int i = 0; i < kCells; ++i) {
            // 2 x 2 points per cell: the cone's edge cuts cells.
            for (int sj = 0; sj < 2; ++sj) {
                for (int si = 0; si < 2; ++si) {
                    const glm::dvec3 y(-discRadius + (i + 0.25 + 0.5 * si) * h, 0.0, -discRadius + (j + 0.25 + 0.5 * sj) * h);
                    const glm::dvec3 v = y - lp;
                    const double d = glm::length(v);
                    if (d >= l.rangeMeters || glm::dot(glm::dvec3(l.direction), v) < double(l.cosOuter) * d) continue;
                    const double cosLight = -v.y / d;  // floor normal +y
                    const glm::dvec3 outgoing = albedo / std::numbers::pi * glm::dvec3(l.intensity) * cosLight * glm::exp(-beta * d) / (d * d);
                    const double dA = 0.25 * h * h;
                    for (int k = 0; k < kSteps; ++k) {
                        const double t = (k + 0.5) * dt;
                        const glm::dvec3 x = kEye + t * kDir;
                        const glm::dvec3 w = x - y;
                        const double r = glm::length(w);
                        const double cosFloor = w.y / r;
                        sum += sigmaS * glm::exp(-beta * (t + r)) / (4.0 * std::numbers::pi) * outgoing * cosFloor / (r * r) * dA * dt;
                    }
                }
            }
        }
    }
    return sum;
}

TEST(MediaSurfacePaths, DirectBounceEqualsQuadrature) {
    // Two medium events at most: DirectOnly minus None (same sample keys) is then exactly the surface's
    // next-event term after the eye ray's event, light -> floor -> x -> eye.
    const Scene scene = floorSpotScene(false);
    const EmbreeScene embree(scene);
    const auto lights = scene.lightsAt(0.0);
    MediaPathSettings none, direct;
    none.maxScatterEvents = direct.maxScatterEvents = 2;
    none.surfaces = SurfacePaths::None;
    direct.surfaces = SurfacePaths::DirectOnly;
    constexpr int kSamples = 500000;
    glm::dvec3 s(0.0), s2(0.0);
    for (int i = 0; i < kSamples; ++i) {
        const uint64_t key = uint64_t(i) + 1;
        const glm::dvec3 v = mediaPathSample(scene, embree, lights, kEye, kDir, direct, key) -
                             mediaPathSample(scene, embree, lights, kEye, kDir, none, key);
        s += v;
        s2 += v * v;
    }
    const glm::dvec3 mean = s / double(kSamples);
    const glm::dvec3 se = glm::sqrt(glm::max(s2 / double(kSamples) - mean * mean, glm::dvec3(0.0)) / double(kSamples));
    const glm::dvec3 exact = directBounceQuadrature(scene);
    std::printf("direct bounce: path tracer %.5g %.5g %.5g (se %.2g %.2g %.2g), quadrature %.5g %.5g %.5g\n", mean.x, mean.y, mean.z,
                se.x, se.y, se.z, exact.x, exact.y, exact.z);
    for (int c = 0; c < 3; ++c) {
        ASSERT_GT(exact[c], 0.0);
        EXPECT_LT(se[c], 0.03 * exact[c]) << c;
        EXPECT_LT(std::abs(mean[c] - exact[c]), 4.0 * se[c] + 0.01 * exact[c])
            << "channel " << c << ": path tracer " << mean[c] << " vs quadrature " << exact[c];
    }
}

}  // namespace
}  // namespace lw::reference

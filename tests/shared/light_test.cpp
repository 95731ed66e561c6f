#include "shared/light.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace lw {
namespace {

TEST(LightModel, FalloffIsInverseSquareNearAndZeroAtRange) {
    // Far inside the range the window is ~1, so the falloff is plain 1/d^2.
    EXPECT_NEAR(distanceFalloff(0.1f, 100.0f, 0.0f), 100.0f, 1e-3f);
    EXPECT_EQ(distanceFalloff(5.0f, 5.0f, 0.0f), 0.0f);
    EXPECT_EQ(distanceFalloff(6.0f, 5.0f, 0.0f), 0.0f);
    // The clamp bounds the singularity: never more than 1/minDistance^2.
    EXPECT_FLOAT_EQ(distanceFalloff(0.0f, 5.0f, 0.5f), 4.0f);
}

TEST(LightModel, FalloffDecreasesMonotonically) {
    float previous = distanceFalloff(0.01f, 3.0f, 0.0f);
    for (float d = 0.02f; d < 3.0f; d += 0.01f) {
        const float f = distanceFalloff(d, 3.0f, 0.0f);
        EXPECT_LE(f, previous) << "d = " << d;
        previous = f;
    }
}

TEST(LightModel, SpotConeIsSmoothBetweenOuterAndInner) {
    EXPECT_EQ(spotFalloff(0.5f, 0.9f, 0.7f), 0.0f);
    EXPECT_EQ(spotFalloff(0.95f, 0.9f, 0.7f), 1.0f);
    const float mid = spotFalloff(0.8f, 0.9f, 0.7f);
    EXPECT_GT(mid, 0.0f);
    EXPECT_LT(mid, 1.0f);
}

TEST(LightModel, PointLightMatchesAnalyticIrradiance) {
    Light l;
    l.type = LightType::Point;
    l.position = {0, 2, 0};
    l.intensity = glm::vec3(10.0f);
    l.rangeMeters = 1000.0f;
    // On the plane y = 0 at horizontal offset x: E = I cos(theta) / r^2 = I * 2 / r^3.
    for (float x : {0.0f, 0.5f, 1.0f, 3.0f}) {
        const float r = std::sqrt(x * x + 4.0f);
        const glm::vec3 e = irradianceAt(l, {x, 0, 0}, {0, 1, 0}, 0.0f);
        EXPECT_NEAR(e.r, 10.0f * 2.0f / (r * r * r), 1e-3f) << "x = " << x;
    }
}

TEST(LightModel, VplIsACosineLobeAroundItsNormal) {
    Light v;
    v.type = LightType::Vpl;
    v.position = {0, 0, 0};
    v.direction = {0, 1, 0};
    v.intensity = glm::vec3(1.0f);
    v.rangeMeters = 100.0f;
    // A receiver below the VPL's surface gets nothing; one straight above gets I/d^2.
    EXPECT_EQ(irradianceAt(v, {0, -1, 0}, {0, 1, 0}, 0.0f).r, 0.0f);
    EXPECT_NEAR(irradianceAt(v, {0, 1, 0}, {0, -1, 0}, 0.0f).r, 1.0f, 1e-3f);
    // At 60 degrees off the normal the lobe halves the intensity.
    const glm::vec3 p = glm::vec3(std::sin(1.0471976f), std::cos(1.0471976f), 0.0f);
    EXPECT_NEAR(irradianceAt(v, p, -p, 0.0f).r, 0.5f, 1e-3f);
}

TEST(LightModel, NeverNaNOrInfOnRandomInput) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(-10.0f, 10.0f);
    for (int i = 0; i < 20000; ++i) {
        Light l;
        l.type = static_cast<LightType>(i % 4);
        l.position = {u(rng), u(rng), u(rng)};
        l.direction = glm::normalize(glm::vec3(u(rng), u(rng), u(rng)) + glm::vec3(1e-3f));
        l.intensity = glm::vec3(std::abs(u(rng)) * 1e3f);
        l.rangeMeters = std::abs(u(rng)) + 1e-3f;
        l.cosInner = 0.9f;
        l.cosOuter = 0.8f;
        // The receiver may sit exactly on the light: the clamp keeps the result finite.
        const glm::vec3 p = (i % 10 == 0) ? l.position : glm::vec3(u(rng), u(rng), u(rng));
        const glm::vec3 e = irradianceAt(l, p, {0, 1, 0}, 1e-3f);
        ASSERT_TRUE(std::isfinite(e.r) && std::isfinite(e.g) && std::isfinite(e.b)) << i;
        ASSERT_GE(e.r, 0.0f);
    }
}

}  // namespace
}  // namespace lw

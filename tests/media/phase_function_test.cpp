// CPU tests of the Henyey-Greenstein phase function in shared/medium.* (issue 7: "isotropic phase,
// optionally Henyey-Greenstein"; thesis §3): its normalisation, its sampling against its density, and
// the phase-weighted single-scattering integral (airlightPointWithPhase) that the references and the
// ray-marching baseline are measured by, against brute-force quadrature. At g = 0 everything must be
// the isotropic closed form, bit for bit.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <numbers>
#include <vector>

#include "shared/medium.h"

namespace lw {
namespace {

constexpr double kPi = std::numbers::pi;

// A small deterministic generator (splitmix64), so that the statistical thresholds below hold for
// fixed draws instead of holding with some probability.
struct TestRng {
    uint64_t state;
    explicit TestRng(uint64_t seed) : state(seed) {}
    double uniform() {
        uint64_t z = (state += 0x9e3779b97f4a7c15ull);
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
        return double((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
    }
};

// The CDF of cosTheta under HG, in closed form: 2 pi Int_{-1}^{c} p.
double henyeyGreensteinCdf(double c, double g) {
    if (g == 0.0) return 0.5 * (c + 1.0);
    return (1.0 - g * g) / (2.0 * g) * (1.0 / std::sqrt(1.0 + g * g - 2.0 * g * c) - 1.0 / (1.0 + g));
}

TEST(PhaseFunction, IntegratesToOneOverTheSphere) {
    // Int p dOmega = 2 pi Int_0^pi p(cos theta) sin theta d theta, composite Simpson in theta: the lobe
    // is (1 - |g|) wide in theta, 5e-4 rad per interval resolves it at g = 0.95.
    for (const double g : {-0.95, -0.6, -0.2, 0.0, 0.3, 0.6, 0.9, 0.95}) {
        const int n = 20000;
        const double h = kPi / n;
        double sum = 0.0;
        for (int i = 0; i <= n; ++i) {
            const double theta = i * h;
            const double f = henyeyGreenstein(std::cos(theta), g) * std::sin(theta);
            sum += f * (i == 0 || i == n ? 1.0 : (i % 2 ? 4.0 : 2.0));
        }
        EXPECT_NEAR(2.0 * kPi * sum * h / 3.0, 1.0, 1e-6) << "g = " << g;
    }
    EXPECT_DOUBLE_EQ(henyeyGreenstein(0.3, 0.0), 1.0 / (4.0 * kPi));
    // Forward scattering is brightest along the light's travel direction (cosTheta = 1).
    EXPECT_GT(henyeyGreenstein(1.0, 0.6), henyeyGreenstein(-1.0, 0.6));
    EXPECT_GT(henyeyGreenstein(-1.0, -0.6), henyeyGreenstein(1.0, -0.6));
}

TEST(PhaseFunction, SampledCosinesFollowTheDensity) {
    // Pearson's chi-square over 40 equal-width bins of cosTheta, expected counts from the closed-form
    // CDF: 39 degrees of freedom, mean 39, standard deviation 8.8; 80 is p ~ 1e-4.
    const int bins = 40, n = 200000;
    for (const double g : {-0.7, 0.0, 0.3, 0.6, 0.9}) {
        std::vector<int> count(bins, 0);
        TestRng rng(uint64_t(1000.0 * (g + 2.0)));
        for (int i = 0; i < n; ++i) {
            const double c = sampleHenyeyGreensteinCos(g, rng.uniform());
            ASSERT_GE(c, -1.0);
            ASSERT_LE(c, 1.0);
            ++count[std::min(bins - 1, int((c + 1.0) * 0.5 * bins))];
        }
        double chi2 = 0.0;
        for (int b = 0; b < bins; ++b) {
            const double lo = -1.0 + 2.0 * b / bins, hi = -1.0 + 2.0 * (b + 1) / bins;
            const double expected = n * (henyeyGreensteinCdf(hi, g) - henyeyGreensteinCdf(lo, g));
            ASSERT_GT(expected, 5.0) << "bin " << b << " too sparse for chi-square at g = " << g;
            chi2 += (count[b] - expected) * (count[b] - expected) / expected;
        }
        EXPECT_LT(chi2, 80.0) << "g = " << g;
    }
    // The ends of the inverse CDF.
    EXPECT_NEAR(sampleHenyeyGreensteinCos(0.6, 0.0), -1.0, 1e-12);
    EXPECT_NEAR(sampleHenyeyGreensteinCos(0.6, 1.0 - 1e-16), 1.0, 1e-9);
}

TEST(PhaseFunction, SampledDirectionsHaveMeanCosineG) {
    // HG's first moment: E[cos theta] = g. And the azimuth is uniform: the components across `forward`
    // average to 0. Four standard errors (the variance of cos theta is at most 1).
    const glm::dvec3 forward = glm::normalize(glm::dvec3(0.3, -0.8, 0.5));
    const glm::dvec3 across = glm::normalize(glm::cross(forward, glm::dvec3(0, 0, 1)));
    const int n = 100000;
    for (const double g : {-0.5, 0.0, 0.6, 0.9}) {
        TestRng rng(7);
        double sumCos = 0.0, sumCos2 = 0.0, sumAcross = 0.0;
        for (int i = 0; i < n; ++i) {
            const glm::dvec3 w = sampleHenyeyGreenstein(forward, g, rng.uniform(), rng.uniform());
            ASSERT_NEAR(glm::length(w), 1.0, 1e-12);
            const double c = glm::dot(w, forward);
            sumCos += c;
            sumCos2 += c * c;
            sumAcross += glm::dot(w, across);
        }
        const double mean = sumCos / n;
        const double se = std::sqrt(std::max(sumCos2 / n - mean * mean, 1e-12) / n);
        EXPECT_NEAR(mean, g, 4.0 * se) << "g = " << g;
        EXPECT_NEAR(sumAcross / n, 0.0, 4.0 / std::sqrt(double(n))) << "g = " << g;
        EXPECT_DOUBLE_EQ(sampleHenyeyGreensteinPdf(0.2, g), std::abs(g) < 1e-3 ? 1.0 / (4.0 * kPi) : henyeyGreenstein(0.2, g));
    }
}

// Brute force of the phase-weighted airlight of one channel along [t0, t1]: composite Simpson in t,
// split at the closest approach, with the angle taken from the geometry (shared/medium.h's convention)
// rather than from the equiangular substitution the code uses.
double bruteForcePhaseAirlight(double beta, double sigmaS, double intensity, double g, const AirlightRay& ray, double t0,
                               double t1) {
    auto f = [&](double t) {
        const double s = t - ray.tc, d = std::sqrt(ray.h * ray.h + s * s);
        return intensity * sigmaS * henyeyGreenstein(-s / d, g) * std::exp(-beta * (t + d)) / (d * d);
    };
    auto simpson = [&](double a, double b) {
        if (!(b > a)) return 0.0;
        const int n = 200000;
        const double h = (b - a) / n;
        double sum = f(a) + f(b);
        for (int i = 1; i < n; ++i) sum += f(a + i * h) * (i % 2 ? 4.0 : 2.0);
        return sum * h / 3.0;
    };
    const double mid = std::clamp(ray.tc, t0, t1);
    return simpson(t0, mid) + simpson(mid, t1);
}

TEST(PhaseFunction, PhaseWeightedAirlightMatchesBruteForce) {
    const glm::dvec3 origin(0.0), direction(0.0, 0.0, -1.0);
    const glm::dvec3 lightPos(0.4, 0.3, -5.0);
    const double range = 9.0;
    const AirlightRay ray = airlightRay(origin, direction, lightPos, range);
    const glm::dvec3 intensity(30.0, 20.0, 10.0);
    for (const float g : {0.6f, -0.6f, 0.9f, 0.2f}) {
        const Medium medium{glm::vec3(0.05f, 0.1f, 0.2f), glm::vec3(0.15f, 0.3f, 0.5f), g};
        for (const auto& [t0, t1] : {std::pair{0.0, 1e30}, std::pair{2.0, 5.5}, std::pair{5.2, 8.0}}) {
            const glm::dvec3 got = airlightPointWithPhase(medium, intensity, ray, t0, t1);
            const double a = std::max({t0, ray.tEnter, 0.0}), b = std::min(t1, ray.tExit);
            for (int c = 0; c < 3; ++c) {
                const double want = bruteForcePhaseAirlight(medium.extinction()[c], medium.scattering[c], intensity[c], g, ray, a, b);
                ASSERT_GT(want, 0.0);
                // 1e-4: the equiangular midpoint rule's bound (shared/medium.h), the brute force is ~1e-9.
                EXPECT_NEAR(got[c] / want, 1.0, 1e-4) << "g = " << g << " [" << t0 << ", " << t1 << "] channel " << c;
            }
        }
    }
}

TEST(PhaseFunction, IsotropicIsTheClosedFormBitForBit) {
    const glm::dvec3 origin(1.0, 0.5, 2.0), direction = glm::normalize(glm::dvec3(-0.3, 0.2, -1.0));
    const Medium medium{glm::vec3(0.05f, 0.1f, 0.2f), glm::vec3(0.15f, 0.3f, 0.6f), 0.0f};
    const AirlightRay ray = airlightRay(origin, direction, glm::dvec3(0.0, 2.0, -4.0), 8.0);
    const glm::dvec3 intensity(50.0, 40.0, 30.0);
    EXPECT_EQ(airlightPointWithPhase(medium, intensity, ray, 0.0, 1e30), airlightPoint(medium, intensity, ray, 0.0, 1e30));
    EXPECT_EQ(airlightPointWithPhase(medium, intensity, ray, 1.0, 3.0), airlightPoint(medium, intensity, ray, 1.0, 3.0));
    Light spot;
    spot.type = LightType::Spot;
    spot.position = {0.0f, 4.0f, 0.0f};
    spot.direction = {0.0f, -1.0f, 0.0f};
    spot.intensity = glm::vec3(50.0f, 40.0f, 30.0f);
    spot.rangeMeters = 8.0f;
    spot.cosOuter = std::cos(0.4f);
    spot.cosInner = std::cos(0.35f);
    const glm::dvec3 eye(5.0, 1.5, 6.0), dir = glm::normalize(glm::dvec3(0.0, 2.0, 0.0) - eye);
    EXPECT_EQ(airlightSpotUnshadowedWithPhase(medium, spot, eye, dir, 0.0, 1e30),
              airlightSpotUnshadowed(medium, spot, eye, dir, 0.0, 1e30));
    // And anisotropy changes it: a ray crossing the beam sideways sees less with forward scattering.
    Medium forward = medium;
    forward.phaseG = 0.6f;
    EXPECT_LT(airlightSpotUnshadowedWithPhase(forward, spot, eye, dir, 0.0, 1e30).x,
              0.9 * airlightSpotUnshadowed(medium, spot, eye, dir, 0.0, 1e30).x);
}

}  // namespace
}  // namespace lw

#include "protocol/quantize.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace lw::protocol {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

bool isFinite(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

float angleBetween(const glm::vec3& a, const glm::vec3& b) {
    // atan2 form stays accurate for tiny angles, where acos(dot) loses all precision.
    const glm::dvec3 da(a), db(b);
    return static_cast<float>(std::atan2(glm::length(glm::cross(da, db)), glm::dot(da, db)));
}

glm::vec3 randomUnit(std::mt19937& rng) {
    std::normal_distribution<float> n(0.0f, 1.0f);
    for (;;) {
        const glm::vec3 v(n(rng), n(rng), n(rng));
        const float l = glm::length(v);
        if (l > 1e-3f) return v / l;
    }
}

TEST(Octahedral, RandomUnitVectorsWithinStatedAngularBound) {
    std::mt19937 rng(42);
    for (int bits : {8, 10, 12, 16}) {
        const float bound = octMaxAngularErrorRadians(bits);
        float worst = 0.0f;
        for (int i = 0; i < 200000; ++i) {
            const glm::vec3 n = randomUnit(rng);
            const glm::vec3 d = decodeOctahedral(encodeOctahedral(n, bits), bits);
            ASSERT_NEAR(glm::length(d), 1.0f, 1e-6f);
            worst = std::max(worst, angleBetween(n, d));
        }
        EXPECT_LE(worst, bound) << bits << " bits";
        EXPECT_GT(worst, bound * 0.2f) << "the bound should not be wildly loose";
        std::printf("octahedral %2d bits/axis: worst %.3g rad, bound %.3g rad\n", bits, worst, bound);
    }
}

TEST(Octahedral, AxisVectorsAreExactAndDegenerateInputsFinite) {
    for (const glm::vec3 axis : {glm::vec3(1, 0, 0), glm::vec3(-1, 0, 0), glm::vec3(0, 1, 0), glm::vec3(0, -1, 0),
                                 glm::vec3(0, 0, 1), glm::vec3(0, 0, -1)}) {
        EXPECT_EQ(decodeOctahedral(encodeOctahedral(axis, 12), 12), axis);
    }
    for (const glm::vec3 bad : {glm::vec3(0), glm::vec3(kNaN, 0, 1), glm::vec3(kInf, 1, 0), glm::vec3(-kInf),
                                glm::vec3(1e-40f, 0, 0)}) {
        const glm::vec3 d = decodeOctahedral(encodeOctahedral(bad, 12), 12);
        EXPECT_TRUE(isFinite(d));
        EXPECT_NEAR(glm::length(d), 1.0f, 1e-6f);
    }
    EXPECT_EQ(decodeOctahedral(encodeOctahedral(glm::vec3(0), 12), 12), glm::vec3(0, 0, -1));
    // Non-unit input is normalised; out-of-range codes are clamped.
    EXPECT_EQ(decodeOctahedral(encodeOctahedral(glm::vec3(0, 5, 0), 12), 12), glm::vec3(0, 1, 0));
    EXPECT_TRUE(isFinite(decodeOctahedral(OctCode{UINT32_MAX, UINT32_MAX}, 12)));
}

TEST(Octahedral, ReencodingADecodedVectorGivesTheSameCode) {
    // So a receiver that stores decoded vectors and a sender that compares codes agree.
    std::mt19937 rng(3);
    int mismatches = 0;
    for (int i = 0; i < 100000; ++i) {
        const OctCode c = encodeOctahedral(randomUnit(rng), 12);
        if (!(encodeOctahedral(decodeOctahedral(c, 12), 12) == c)) ++mismatches;
    }
    EXPECT_EQ(mismatches, 0);
    // Exhaustively at 10 bits, edges and the square's folded corners included.
    const uint32_t maxCode = octMaxCode(10);
    for (uint32_t u = 0; u <= maxCode; ++u) {
        for (uint32_t v = 0; v <= maxCode; ++v) {
            const OctCode c{u, v};
            ASSERT_EQ(encodeOctahedral(decodeOctahedral(c, 10), 10), c) << u << ", " << v;
        }
    }
}

TEST(Rgb9e5, RandomColoursWithinStatedBound) {
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> logMag(-30.0f, 17.0f);
    std::uniform_real_distribution<float> unit(0.0f, 1.0f);
    float worstRelative = 0.0f;
    for (int i = 0; i < 300000; ++i) {
        const float peak = std::exp2(logMag(rng));
        glm::vec3 c(peak * unit(rng), peak * unit(rng), peak * unit(rng));
        if (i % 7 == 0) c[i % 3] = peak;
        const glm::vec3 clamped = clampRgb9e5Input(c);
        const glm::vec3 d = decodeRgb9e5(encodeRgb9e5(c));
        const float bound = rgb9e5MaxAbsError(clamped);
        const float cmax = std::max({clamped.r, clamped.g, clamped.b});
        for (int ch = 0; ch < 3; ++ch) {
            ASSERT_LE(std::abs(d[ch] - clamped[ch]), bound) << "input " << c[ch] << " decoded " << d[ch];
            ASSERT_LE(d[ch], kRgb9e5Max);
        }
        if (cmax >= std::exp2(-15.0f)) {
            worstRelative = std::max(worstRelative, std::abs(std::max({d.r, d.g, d.b}) - cmax) / cmax);
        }
    }
    EXPECT_LE(worstRelative, 1.0f / 511.0f);
    std::printf("rgb9e5 worst relative error of the brightest channel: %.3g (bound %.3g)\n", worstRelative,
                1.0f / 511.0f);
}

TEST(Rgb9e5, EdgeInputsClampAndNeverGiveNaN) {
    EXPECT_EQ(encodeRgb9e5(glm::vec3(0)), 0u);
    EXPECT_EQ(decodeRgb9e5(0), glm::vec3(0));
    EXPECT_EQ(decodeRgb9e5(encodeRgb9e5(glm::vec3(1.0f, 0.5f, 0.25f))), glm::vec3(1.0f, 0.5f, 0.25f));
    EXPECT_EQ(decodeRgb9e5(encodeRgb9e5(glm::vec3(kRgb9e5Max))), glm::vec3(kRgb9e5Max));
    EXPECT_EQ(decodeRgb9e5(encodeRgb9e5(glm::vec3(kInf, 1e30f, 1e9f))), glm::vec3(kRgb9e5Max));
    EXPECT_EQ(decodeRgb9e5(encodeRgb9e5(glm::vec3(kNaN, -1.0f, -kInf))), glm::vec3(0));
    EXPECT_EQ(decodeRgb9e5(encodeRgb9e5(glm::vec3(1e-30f))), glm::vec3(0));
    const glm::vec3 mixed = decodeRgb9e5(encodeRgb9e5(glm::vec3(kNaN, 2.0f, kInf)));
    EXPECT_TRUE(isFinite(mixed));
    EXPECT_EQ(mixed.r, 0.0f);
    EXPECT_EQ(mixed.b, kRgb9e5Max);
    // Rounding up to the next exponent (511.5 * 2^-8 would need mantissa 512).
    const float justBelow2 = std::nextafter(2.0f, 0.0f);
    EXPECT_EQ(decodeRgb9e5(encodeRgb9e5(glm::vec3(justBelow2))), glm::vec3(2.0f));
    // Every code decodes to a finite value.
    std::mt19937 rng(9);
    for (int i = 0; i < 100000; ++i) ASSERT_TRUE(isFinite(decodeRgb9e5(static_cast<uint32_t>(rng()))));
}

TEST(Position, RandomPositionsWithinStatedBound) {
    std::mt19937 rng(11);
    const Bounds boxes[] = {
        {glm::vec3(-10.0f), glm::vec3(10.0f)},
        {glm::vec3(-1000.0f, 0.0f, 5.0f), glm::vec3(2000.0f, 0.001f, 5.5f)},
        {glm::vec3(1e5f), glm::vec3(1e5f + 100.0f)},
        {glm::vec3(-3e4f), glm::vec3(3e4f)},
    };
    for (const Bounds& b : boxes) {
        ASSERT_TRUE(isValid(b));
        const glm::vec3 bound = positionMaxError(b);
        std::uniform_real_distribution<float> t(0.0f, 1.0f);
        for (int i = 0; i < 100000; ++i) {
            glm::vec3 p;
            for (int a = 0; a < 3; ++a) p[a] = glm::mix(b.min[a], b.max[a], t(rng));
            p = glm::clamp(p, b.min, b.max);
            const glm::vec3 d = decodePosition(encodePosition(p, b), b);
            for (int a = 0; a < 3; ++a) ASSERT_LE(std::abs(d[a] - p[a]), bound[a]) << "axis " << a;
        }
        // Corners are exact codes 0 and 65535.
        EXPECT_EQ(encodePosition(b.min, b), (PositionCode{0, 0, 0}));
        EXPECT_EQ(encodePosition(b.max, b), (PositionCode{65535, 65535, 65535}));
    }
    const Bounds b{glm::vec3(-10.0f), glm::vec3(10.0f)};
    EXPECT_NEAR(positionMaxError(b).x, 20.0f / 65535.0f / 2.0f, 1e-5f);
}

TEST(Position, OutsideNaNAndDegenerateBoundsGiveFiniteClampedOutput) {
    const Bounds b{glm::vec3(-1.0f), glm::vec3(1.0f)};
    EXPECT_EQ(decodePosition(encodePosition(glm::vec3(kInf, -kInf, 5.0f), b), b), glm::vec3(1, -1, 1));
    EXPECT_EQ(decodePosition(encodePosition(glm::vec3(kNaN), b), b), glm::vec3(-1));
    const Bounds flat{glm::vec3(2.0f, 0.0f, 0.0f), glm::vec3(2.0f, 1.0f, 1.0f)};
    EXPECT_TRUE(isValid(flat));
    EXPECT_EQ(decodePosition(encodePosition(glm::vec3(7.0f, 0.0f, 1.0f), flat), flat), glm::vec3(2, 0, 1));
    const Bounds broken{glm::vec3(kNaN), glm::vec3(kInf)};
    EXPECT_FALSE(isValid(broken));
    EXPECT_TRUE(isFinite(decodePosition(encodePosition(glm::vec3(1.0f), broken), broken)));
    EXPECT_FALSE(isValid(Bounds{glm::vec3(1.0f), glm::vec3(0.0f)}));
    EXPECT_FALSE(isValid(Bounds{glm::vec3(-3e38f), glm::vec3(3e38f)})) << "extent overflows";
}

TEST(Range, RandomRangesWithinStatedRelativeError) {
    std::mt19937 rng(13);
    std::uniform_real_distribution<double> logR(std::log(1e-4), std::log(1e6));
    float worst = 0.0f;
    for (int i = 0; i < 300000; ++i) {
        const float r = std::clamp(static_cast<float>(std::exp(logR(rng))), kRangeMinMeters, kRangeMaxMeters);
        const float d = decodeRange(encodeRange(r));
        worst = std::max(worst, std::abs(d - r) / r);
    }
    EXPECT_LE(worst, kRangeMaxRelativeError);
    EXPECT_GT(worst, kRangeMaxRelativeError * 0.9f);
    std::printf("range worst relative error %.4g (bound %.4g)\n", worst, kRangeMaxRelativeError);
}

TEST(Range, EdgesClampAndAreFinite) {
    EXPECT_EQ(encodeRange(kRangeMinMeters), 0u);
    EXPECT_EQ(encodeRange(kRangeMaxMeters), 65535u);
    EXPECT_EQ(encodeRange(0.0f), 0u);
    EXPECT_EQ(encodeRange(-5.0f), 0u);
    EXPECT_EQ(encodeRange(kNaN), 0u);
    EXPECT_EQ(encodeRange(kInf), 65535u);
    EXPECT_EQ(encodeRange(1e30f), 65535u);
    EXPECT_NEAR(decodeRange(0), kRangeMinMeters, kRangeMinMeters * 1e-6f);
    EXPECT_NEAR(decodeRange(65535), kRangeMaxMeters, kRangeMaxMeters * 1e-6f);
    for (uint32_t c = 0; c <= 65535; ++c) {
        const float r = decodeRange(static_cast<uint16_t>(c));
        ASSERT_TRUE(std::isfinite(r) && r >= kRangeMinMeters && r <= kRangeMaxMeters);
        ASSERT_EQ(encodeRange(r), c) << "decode then encode is the identity";
    }
}

TEST(Cone, BoundAndEdges) {
    for (int i = -4096; i <= 4096; ++i) EXPECT_EQ(decodeCone(encodeCone(i / 4096.0f)), i / 4096.0f);
    std::mt19937 rng(17);
    std::uniform_real_distribution<float> c(-1.0f, 1.0f);
    for (int i = 0; i < 100000; ++i) {
        const float v = c(rng);
        ASSERT_LE(std::abs(decodeCone(encodeCone(v)) - v), 1.0f / 8192.0f + 1e-7f);
    }
    EXPECT_EQ(decodeCone(encodeCone(kNaN)), -1.0f);
    EXPECT_EQ(decodeCone(encodeCone(kInf)), 1.0f);
    EXPECT_EQ(decodeCone(encodeCone(-5.0f)), -1.0f);
    EXPECT_EQ(decodeCone(UINT32_MAX), 1.0f);
}

}  // namespace
}  // namespace lw::protocol

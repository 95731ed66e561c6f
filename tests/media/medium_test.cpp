// shared/medium.*: the closed-form airlight against brute-force quadrature of the original integral
// (adaptive Simpson in double on the ray parameter t, not on any substituted variable), over the
// stiff cases DESIGN.md asks for: optical thickness 1e-6 ... 1e3, the light on and near the view ray,
// the eye inside and outside the lit volume, very long and infinite rays. Also: the float instantiation
// (what the GPU twin computes), sidecar parsing of "medium", and the range-window bias being reported.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "shared/airlight_table.h"
#include "shared/medium.h"
#include "shared/scene.h"

namespace lw {
namespace {

double simpson(const std::function<double(double)>& f, double a, double b, double fa, double fm, double fb, double whole,
               double tol, int depth) {
    const double m = 0.5 * (a + b), lm = 0.5 * (a + m), rm = 0.5 * (m + b);
    const double flm = f(lm), frm = f(rm);
    const double left = (m - a) / 6.0 * (fa + 4.0 * flm + fm), right = (b - m) / 6.0 * (fm + 4.0 * frm + fb);
    if (depth <= 0 || std::abs(left + right - whole) <= 15.0 * tol) return left + right + (left + right - whole) / 15.0;
    return simpson(f, a, m, fa, flm, fm, left, 0.5 * tol, depth - 1) + simpson(f, m, b, fm, frm, fb, right, 0.5 * tol, depth - 1);
}

// Int_{t0}^{t1} exp(-beta (t + d)) / d^2 dt by adaptive Simpson on pieces split where the integrand
// changes scale (closest approach +- multiples of h, multiples of 1/beta), so that no narrow peak falls
// between the first samples. Infinite t1 is cut where exp(-beta t) and 1/t are both below 1e-18 of the
// peak, with the tail of the unattenuated 1/t^2 bound added (it is below the tolerance).
double bruteForce(double beta, double tc, double h, double t0, double t1) {
    auto f = [&](double t) {
        const double s = t - tc, d2 = h * h + s * s;
        return std::exp(-beta * (t + std::sqrt(d2))) / d2;
    };
    if (std::isinf(t1)) {
        double end = std::max(t0, tc) + 1e9;
        if (beta > 0.0) end = std::min(end, std::max(t0, tc) + 50.0 / beta + 1.0);
        t1 = std::max(end, t0 + 1.0);
    }
    std::vector<double> cuts{t0, t1};
    for (double k : {0.0, 1.0, -1.0, 10.0, -10.0, 100.0, -100.0, 1e3, -1e3, 1e4, -1e4}) cuts.push_back(tc + k * h);
    if (beta > 0.0)
        for (double k : {0.01, 0.1, 1.0, 10.0, 100.0}) cuts.push_back(t0 + k / beta);
    for (double k : {1.0, 10.0, 100.0, 1e3, 1e4, 1e5, 1e6}) cuts.push_back(t0 + k);
    std::sort(cuts.begin(), cuts.end());
    double sum = 0.0;
    for (size_t i = 0; i + 1 < cuts.size(); ++i) {
        const double a = std::max(cuts[i], t0), b = std::min(cuts[i + 1], t1);
        if (!(b > a)) continue;
        const double fa = f(a), fb = f(b), fm = f(0.5 * (a + b));
        // Tolerance relative to the piece's own scale so that tiny and huge results are both resolved.
        const double scale = std::max({fa, fb, fm}) * (b - a);
        sum += simpson(f, a, b, fa, fm, fb, (b - a) / 6.0 * (fa + 4.0 * fm + fb), 1e-13 * scale + 1e-300, 48);
    }
    return sum;
}

struct Case {
    const char* what;
    double beta, tc, h, t0, t1;
};

std::vector<Case> stiffCases() {
    const double inf = std::numeric_limits<double>::infinity();
    std::vector<Case> cases;
    // Optical thickness over the ~5 m the cases span, from 1e-6 to 1e3.
    for (double beta : {2e-7, 1e-5, 1e-3, 0.05, 0.3, 1.0, 4.0, 20.0, 200.0}) {
        cases.push_back({"light beside the ray, ahead", beta, 3.0, 1.0, 0.0, 6.0});
        cases.push_back({"light near the ray", beta, 2.0, 0.01, 0.0, 5.0});
        cases.push_back({"light on the ray (h clamped)", beta, 2.0, kAirlightMinDistanceMeters, 0.0, 5.0});
        cases.push_back({"light on the ray, segment ends before it", beta, 2.0, kAirlightMinDistanceMeters, 0.0, 1.9});
        cases.push_back({"light on the ray, segment starts past it", beta, 2.0, kAirlightMinDistanceMeters, 2.1, 5.0});
        cases.push_back({"light behind the eye", beta, -3.0, 0.5, 0.0, 5.0});
        cases.push_back({"light behind the eye on the axis", beta, -3.0, 0.002, 0.0, 5.0});
        cases.push_back({"eye inside (light close)", beta, 0.1, 0.2, 0.0, 4.0});
        cases.push_back({"segment far from the eye", beta, 1.0, 0.5, 3.0, 3.5});
        cases.push_back({"short segment", beta, 1.0, 0.5, 0.7, 0.7001});
        cases.push_back({"infinite ray", beta, 2.0, 0.7, 0.0, inf});
        cases.push_back({"infinite ray, light on it", beta, 2.0, kAirlightMinDistanceMeters, 0.0, inf});
    }
    // Very long rays (kilometres) in thin media.
    for (double beta : {1e-9, 1e-6, 1e-4}) {
        cases.push_back({"very long ray", beta, 5.0, 1.0, 0.0, 1e5});
        cases.push_back({"very long ray, light far", beta, 4e4, 10.0, 0.0, 1e5});
    }
    return cases;
}

TEST(Airlight, ClosedFormMatchesBruteForceDouble) {
    for (const Case& c : stiffCases()) {
        const double ref = bruteForce(c.beta, c.tc, c.h, c.t0, c.t1);
        const double got = airlightIntegral<double>(c.beta, c.tc, c.h, c.t0, c.t1);
        ASSERT_TRUE(std::isfinite(got)) << c.what;
        // Results under 1e-280 are zero to both (exp underflow at optical thickness 1e3 of a far segment).
        if (ref < 1e-280) {
            EXPECT_LT(got, 1e-270) << c.what << " beta=" << c.beta;
            continue;
        }
        EXPECT_NEAR(got / ref, 1.0, 1e-7) << c.what << ": beta=" << c.beta << " tc=" << c.tc << " h=" << c.h << " ["
                                         << c.t0 << ", " << c.t1 << "] ref=" << ref << " got=" << got;
    }
}

// The float instantiation is what client/media/shaders/airlight.glsl computes on the GPU.
TEST(Airlight, FloatInstantiationStaysAccurate) {
    for (const Case& c : stiffCases()) {
        if (c.t1 > 1e4 && !std::isinf(c.t1)) continue;  // kilometre rays: float t resolution, not the formula
        const double ref = bruteForce(c.beta, c.tc, c.h, c.t0, c.t1);
        const float got = airlightIntegral<float>(float(c.beta), float(c.tc), float(c.h), float(c.t0), float(c.t1));
        ASSERT_TRUE(std::isfinite(got)) << c.what;
        if (ref < 1e-30) {
            EXPECT_LT(got, 1e-28f) << c.what;
            continue;
        }
        // 1e-3: float inputs alone (t, h rounded to 2^-24 relative) move a short segment's value by that.
        EXPECT_NEAR(got / ref, 1.0, 2e-3) << c.what << ": beta=" << c.beta << " tc=" << c.tc << " h=" << c.h << " ["
                                          << c.t0 << ", " << c.t1 << "] ref=" << ref << " got=" << got;
    }
}

// The sum of boundary terms is the integral over the lit intervals (Paper II's identity), and A(0, t)
// is monotone in t: what the light-volume pass relies on when it adds signed A(eye, boundary) terms.
TEST(Airlight, BoundaryTermsAddUpAndAreMonotone) {
    const double beta = 0.4, tc = 2.0, h = 0.3;
    const double whole = airlightIntegral<double>(beta, tc, h, 0.0, 6.0);
    const double parts = airlightIntegral<double>(beta, tc, h, 0.0, 1.0) + airlightIntegral<double>(beta, tc, h, 1.0, 2.5) +
                         airlightIntegral<double>(beta, tc, h, 2.5, 6.0);
    EXPECT_NEAR(parts / whole, 1.0, 1e-12);
    double prev = 0.0;
    for (double t = 0.0; t < 8.0; t += 0.01) {
        const double a = airlightIntegral<double>(beta, tc, h, 0.0, t);
        EXPECT_GE(a, prev - 1e-15 * whole) << "t=" << t;
        prev = a;
    }
}

TEST(Airlight, ContinuedFractionMeetsSeriesAtTheSwitch) {
    for (double angle = -1.5; angle <= 0.0; angle += 0.1) {
        for (double r : {1.999999, 2.000001}) {
            const std::complex<double> z = std::polar(r, angle);
            const auto a = detail::expE1(z);
            const auto b = detail::expE1(z * (r < 2.0 ? 1.000002 : 0.999998));  // other branch, |z| moved by 2e-6
            EXPECT_NEAR(std::abs(a - b) / std::abs(a), 0.0, 1e-5) << "angle " << angle;
        }
    }
}

TEST(Airlight, ExtremeInputsGiveFiniteNonNegative) {
    const double inf = std::numeric_limits<double>::infinity();
    for (double beta : {0.0, 1e-300, 1e-12, 1.0, 1e3, 1e6})
        for (double h : {1e-3, 1e-1, 1e3, 1e7})
            for (double tc : {-1e7, -1.0, 0.0, 1.0, 1e7})
                for (double t1 : {1e-9, 1.0, 1e7, inf}) {
                    const double v = airlightIntegral<double>(beta, tc, h, 0.0, t1);
                    const float vf = airlightIntegral<float>(float(beta), float(tc), float(h), 0.0f, float(t1));
                    EXPECT_TRUE(std::isfinite(v) && v >= 0.0) << beta << " " << h << " " << tc << " " << t1 << " -> " << v;
                    EXPECT_TRUE(std::isfinite(vf) && vf >= 0.0f) << beta << " " << h << " " << tc << " " << t1 << " -> " << vf;
                }
}

// shared/airlight_table.h: the table follows the tail it samples over the whole (T, a) quadrant that
// the passes reach (T = beta h from 1e-9 to 1e5, a from 0 to 1e7), the limits included.
TEST(AirlightTable, FollowsTheTailEverywhere) {
    const AirlightTable table = buildAirlightTable();
    double worst = 0.0;
    std::string where;
    auto check = [&](double T, double a) {
        const double ref = T > 0.0 ? airlightTail<double>(T, a) : std::atan2(1.0, a);
        const double got = table.lookup(float(T), float(a));
        ASSERT_TRUE(std::isfinite(got) && got > 0.0) << "T=" << T << " a=" << a;
        // float inputs: a rounded to 2^-24 moves the tail by up to that, relative.
        const double e = std::abs(got - ref) / ref;
        if (e > worst) worst = e, where = fmt::format("T={} a={}", T, a);
    };
    for (int i = 0; i <= 160; ++i)
        for (int k = 0; k <= 120; ++k) {
            const double T = std::pow(10.0, -9.0 + 14.0 * i / 160.0);
            check(T, std::pow(10.0, -6.0 + 13.0 * k / 120.0));
            check(T, 3.0 * k / 120.0);  // a ~ 1, linearly: where a0 sits for segments near the light
        }
    for (double a : {0.0, 1e-7, 1.0, 1e7}) check(0.0, a);
    EXPECT_LT(worst, 3e-5) << "worst at " << where;
}

// The integral through the table, in float as on the GPU, against the double closed form. Where the
// difference of two tails cancels, the table's error is relative to the unoccluded airlight of the ray
// from t0 on (what the light volume's boundary terms add up to), not to the segment's own value.
TEST(AirlightTable, IntegralThroughTheTableStaysAccurate) {
    const AirlightTable table = buildAirlightTable();
    auto tail = [&](float T, float a) { return table.lookup(T, a); };
    const double inf = std::numeric_limits<double>::infinity();
    for (const Case& c : stiffCases()) {
        if (c.t1 > 1e4 && !std::isinf(c.t1)) continue;  // kilometre rays: float t resolution, not the formula
        const double ref = airlightIntegral<double>(c.beta, c.tc, c.h, c.t0, c.t1);
        const double rayFromT0 = airlightIntegral<double>(c.beta, c.tc, c.h, c.t0, inf);
        const float got = airlightIntegralWith<float>(float(c.beta), float(c.tc), float(c.h), float(c.t0), float(c.t1), tail);
        ASSERT_TRUE(std::isfinite(got) && got >= 0.0f) << c.what;
        if (ref < 1e-30) {
            EXPECT_LT(got, 1e-28f) << c.what;
            continue;
        }
        // 2e-3 of the value as FloatInstantiationStaysAccurate allows float inputs, 3e-5 of the ray's.
        EXPECT_NEAR(got, ref, 2e-3 * ref + 3e-5 * rayFromT0)
            << c.what << ": beta=" << c.beta << " tc=" << c.tc << " h=" << c.h << " [" << c.t0 << ", " << c.t1 << "]";
    }
}

TEST(Airlight, SpotIntervalsMatchDenseSampling) {
    Light spot;
    spot.type = LightType::Spot;
    spot.position = {0.0f, 3.0f, 0.0f};
    spot.direction = glm::normalize(glm::vec3(0.3f, -1.0f, 0.1f));
    spot.cosOuter = std::cos(0.5f);
    spot.cosInner = std::cos(0.45f);
    spot.rangeMeters = 6.0f;
    const glm::dvec3 origin(-4.0, 1.0, 0.5);
    for (int i = 0; i < 20; ++i) {
        const glm::dvec3 dir = glm::normalize(glm::dvec3(1.0, 0.5 - 0.07 * i, -0.1 + 0.01 * i));
        const auto iv = spotIntervals(spot, origin, dir, 0.0, 20.0);
        for (double t = 0.0005; t < 20.0; t += 0.001) {
            const glm::dvec3 v = origin + t * dir - glm::dvec3(spot.position);
            const bool in = glm::length(v) < spot.rangeMeters && glm::dot(glm::dvec3(spot.direction), v) >= spot.cosOuter * glm::length(v);
            bool inIv = false;
            for (auto [a, b] : iv) inIv |= (t >= a && t <= b);
            ASSERT_EQ(in, inIv) << "ray " << i << " t=" << t;
        }
    }
}

TEST(Airlight, RangeWindowBiasIsReported) {
    // A ray passing 1 m from a light of range 10 m: the window removes a few percent; the report says how much.
    const AirlightRay ray = airlightRay({0, 0, 0}, {0, 0, -1}, {1, 0, -3}, 10.0);
    const double bias = airlightWindowBias(0.1, ray, 10.0, 0.0, 100.0);
    EXPECT_GT(bias, 0.0);
    EXPECT_LT(bias, 0.2);
}

// ---- sidecar ---------------------------------------------------------------------------------------

namespace fs = std::filesystem;

fs::path writeSceneWithMedium(const std::string& mediumJson, const std::string& tag) {
    const fs::path dir = fs::temp_directory_path() / ("lw_medium_test_" + tag);
    fs::create_directories(dir);
    std::ofstream(dir / "tri.gltf") << R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],
      "nodes":[{"mesh":0}],
      "meshes":[{"name":"tri","primitives":[{"attributes":{"POSITION":0},"indices":1,"mode":4}]}],
      "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},
                   {"bufferView":1,"componentType":5123,"count":3,"type":"SCALAR"}],
      "bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":36},{"buffer":0,"byteOffset":36,"byteLength":6}],
      "buffers":[{"byteLength":44,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAAAAABAAIAAAA="}]})";
    std::ofstream(dir / "tri.lightwire.json") << R"({"lightwire": 1, "medium": )" + mediumJson + "}";
    return dir / "tri.gltf";
}

TEST(MediumSidecar, ParsesHomogeneousMedium) {
    const Scene s = loadScene(writeSceneWithMedium(
        R"({"absorption": [0.01, 0.02, 0.03], "scattering": [0.1, 0.2, 0.3], "phase": {"g": 0.4}})", "ok"));
    ASSERT_TRUE(s.medium.has_value());
    EXPECT_FLOAT_EQ(s.medium->absorption.y, 0.02f);
    EXPECT_FLOAT_EQ(s.medium->scattering.z, 0.3f);
    EXPECT_FLOAT_EQ(s.medium->phaseG, 0.4f);
    EXPECT_FLOAT_EQ(s.medium->extinction().x, 0.11f);
    const Scene none = loadScene(writeSceneWithMedium("null", "null"));
    EXPECT_FALSE(none.medium.has_value());
    const Scene iso = loadScene(writeSceneWithMedium(R"({"absorption": [0,0,0], "scattering": [1,1,1]})", "iso"));
    ASSERT_TRUE(iso.medium.has_value());
    EXPECT_TRUE(iso.medium->isotropic());
}

TEST(MediumSidecar, BadValuesNameTheSidecar) {
    struct Bad {
        const char* json;
        const char* fragment;
    };
    const Bad bad[] = {
        {R"({"absorption": [0, -1, 0], "scattering": [1, 1, 1]})", "absorption[1]"},
        {R"({"absorption": [0, 0, 0], "scattering": [1, 1, -0.5]})", "scattering[2]"},
        {R"({"absorption": [0, 0, 0], "scattering": [1, 1, 1], "phase": {"g": 1.0}})", "|g| < 1"},
        {R"({"absorption": [0, 0, 0], "scattering": [1, 1, 1], "phase": {"g": -1.5}})", "|g| < 1"},
        {R"({"absorption": [0, 0], "scattering": [1, 1, 1]})", "medium.absorption"},
        {R"({"scattering": [1, 1, 1]})", "needs both"},
        {R"(3)", "must be null or an object"},
        {R"({"absorption": [0, 0, 0], "scattering": [1, 1, 1], "phase": {"g": "x"}})", "medium.phase"},
    };
    int i = 0;
    for (const Bad& b : bad) {
        const fs::path gltf = writeSceneWithMedium(b.json, "bad" + std::to_string(i++));
        try {
            loadScene(gltf);
            ADD_FAILURE() << "accepted " << b.json;
        } catch (const SceneError& e) {
            const std::string what = e.what();
            EXPECT_NE(what.find("tri.lightwire.json"), std::string::npos) << what;
            EXPECT_NE(what.find(b.fragment), std::string::npos) << "expected '" << b.fragment << "' in: " << what;
        }
    }
}

}  // namespace
}  // namespace lw

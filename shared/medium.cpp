#include "shared/medium.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>

#include <fmt/format.h>

namespace lw {
namespace {

double simpsonStep(const std::function<double(double)>& f, double a, double b, double fa, double fm, double fb,
                   double whole, double tol, int depth) {
    const double m = 0.5 * (a + b);
    const double lm = 0.5 * (a + m), rm = 0.5 * (m + b);
    const double flm = f(lm), frm = f(rm);
    const double left = (m - a) / 6.0 * (fa + 4.0 * flm + fm);
    const double right = (b - m) / 6.0 * (fm + 4.0 * frm + fb);
    const double delta = left + right - whole;
    if (depth <= 0 || std::abs(delta) <= 15.0 * tol) return left + right + delta / 15.0;
    return simpsonStep(f, a, m, fa, flm, fm, left, 0.5 * tol, depth - 1) +
           simpsonStep(f, m, b, fm, frm, fb, right, 0.5 * tol, depth - 1);
}

double adaptiveSimpson(const std::function<double(double)>& f, double a, double b, double tol) {
    if (!(b > a)) return 0.0;
    const double fa = f(a), fb = f(b), fm = f(0.5 * (a + b));
    const double whole = (b - a) / 6.0 * (fa + 4.0 * fm + fb);
    return simpsonStep(f, a, b, fa, fm, fb, whole, tol, 40);
}

std::string badVec(const char* key, const glm::vec3& v) {
    for (int c = 0; c < 3; ++c) {
        if (!std::isfinite(v[c]) || v[c] < 0.0f)
            return fmt::format("{}[{}] is {}; coefficients must be finite and >= 0 [1/m]", key, c, v[c]);
    }
    return {};
}

}  // namespace

std::string validateMedium(const Medium& medium) {
    if (auto e = badVec("absorption", medium.absorption); !e.empty()) return e;
    if (auto e = badVec("scattering", medium.scattering); !e.empty()) return e;
    if (!std::isfinite(medium.phaseG) || !(std::abs(medium.phaseG) < 1.0f))
        return fmt::format("phase.g is {}; Henyey-Greenstein needs |g| < 1", medium.phaseG);
    return {};
}

double henyeyGreenstein(double cosTheta, double g) {
    const double denom = 1.0 + g * g - 2.0 * g * cosTheta;
    return (1.0 - g * g) / (4.0 * std::numbers::pi * denom * std::sqrt(denom));
}

double sampleHenyeyGreensteinCos(double g, double u) {
    if (std::abs(g) < 1e-3) return 1.0 - 2.0 * u;
    // Inverse of the CDF 2 pi Int_{-1}^{cos} p(c) dc = (1 - g^2) / (2 g) (1 / sqrt(1 + g^2 - 2 g cos) - 1 / (1 + g)).
    const double s = (1.0 - g * g) / (1.0 - g + 2.0 * g * u);
    return std::clamp((1.0 + g * g - s * s) / (2.0 * g), -1.0, 1.0);
}

glm::dvec3 sampleHenyeyGreenstein(const glm::dvec3& forward, double g, double u1, double u2) {
    const double cosTheta = sampleHenyeyGreensteinCos(g, u1);
    const double sinTheta = std::sqrt(std::max(0.0, 1.0 - cosTheta * cosTheta));
    const double phi = 2.0 * std::numbers::pi * u2;
    // Any orthonormal frame around `forward` will do: the density is symmetric about it.
    const glm::dvec3 helper = std::abs(forward.x) < 0.9 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0);
    const glm::dvec3 a = glm::normalize(glm::cross(forward, helper));
    const glm::dvec3 b = glm::cross(forward, a);
    return sinTheta * std::cos(phi) * a + sinTheta * std::sin(phi) * b + cosTheta * forward;
}

double sampleHenyeyGreensteinPdf(double cosTheta, double g) {
    return std::abs(g) < 1e-3 ? 1.0 / (4.0 * std::numbers::pi) : henyeyGreenstein(cosTheta, g);
}

AirlightRay airlightRay(const glm::dvec3& origin, const glm::dvec3& direction, const glm::dvec3& lightPosition,
                        double rangeMeters) {
    AirlightRay r;
    const glm::dvec3 toLight = lightPosition - origin;
    r.tc = glm::dot(toLight, direction);
    const double hTrue = glm::length(toLight - r.tc * direction);
    r.h = std::max(hTrue, kAirlightMinDistanceMeters);
    if (hTrue < rangeMeters) {
        const double half = std::sqrt((rangeMeters - hTrue) * (rangeMeters + hTrue));
        r.tEnter = r.tc - half;
        r.tExit = r.tc + half;
    }
    return r;
}

glm::dvec3 airlightPoint(const Medium& medium, const glm::dvec3& intensity, const AirlightRay& ray, double t0,
                         double t1) {
    const double a = std::max({t0, ray.tEnter, 0.0});
    const double b = std::min(t1, ray.tExit);
    if (!(b > a)) return glm::dvec3(0.0);
    glm::dvec3 out(0.0);
    const glm::vec3 beta = medium.extinction();
    for (int c = 0; c < 3; ++c) {
        if (medium.scattering[c] == 0.0f || intensity[c] == 0.0) continue;
        out[c] = intensity[c] * double(medium.scattering[c]) / (4.0 * std::numbers::pi) *
                 airlightIntegral<double>(beta[c], ray.tc, ray.h, a, b);
    }
    return out;
}

glm::dvec3 airlightPointWithPhase(const Medium& medium, const glm::dvec3& intensity, const AirlightRay& ray, double t0,
                                  double t1) {
    if (medium.isotropic()) return airlightPoint(medium, intensity, ray, t0, t1);
    const double a = std::max({t0, ray.tEnter, 0.0});
    const double b = std::min(t1, ray.tExit);
    if (!(b > a)) return glm::dvec3(0.0);
    const double g = medium.phaseG;
    const double gammaA = std::atan((a - ray.tc) / ray.h);
    const double gammaB = std::isinf(b) ? 0.5 * std::numbers::pi : std::atan((b - ray.tc) / ray.h);
    const int pieces = std::max(1, int(std::ceil((gammaB - gammaA) / (kPhaseStepRadians * (1.0 - std::abs(g))))));
    const glm::vec3 beta = medium.extinction();
    glm::dvec3 out(0.0);
    double lo = a;
    for (int k = 0; k < pieces; ++k) {
        // The last piece ends at b exactly (also when b = +inf, where tan(pi/2) is finite but huge).
        const double hi = k + 1 == pieces ? b : std::clamp(ray.tc + ray.h * std::tan(gammaA + (gammaB - gammaA) * (k + 1) / pieces), lo, b);
        if (!(hi > lo)) continue;
        const double gammaMid = gammaA + (gammaB - gammaA) * (k + 0.5) / pieces;
        const double phase = henyeyGreenstein(-std::sin(gammaMid), g);
        for (int c = 0; c < 3; ++c) {
            if (medium.scattering[c] == 0.0f || intensity[c] == 0.0) continue;
            out[c] += intensity[c] * double(medium.scattering[c]) * phase * airlightIntegral<double>(beta[c], ray.tc, ray.h, lo, hi);
        }
        lo = hi;
    }
    return out;
}

std::vector<std::pair<double, double>> spotIntervals(const Light& light, const glm::dvec3& origin,
                                                     const glm::dvec3& direction, double t0, double t1) {
    const glm::dvec3 axis = glm::normalize(glm::dvec3(light.direction));
    const glm::dvec3 m = origin - glm::dvec3(light.position);
    const double c = light.cosOuter;
    auto inside = [&](double t) {
        const glm::dvec3 v = m + t * direction;
        const double len = glm::length(v);
        return len < light.rangeMeters && glm::dot(axis, v) >= c * len;
    };
    // Breakpoints: the roots of (D.v)^2 = c^2 |v|^2, the plane D.v = 0 (separates the nappes), the range
    // sphere; between consecutive ones membership is constant, so test each piece at its midpoint.
    std::vector<double> cuts{t0};
    const double dw = glm::dot(axis, direction), dm = glm::dot(axis, m);
    const double qa = dw * dw - c * c, qb = 2.0 * (dw * dm - c * c * glm::dot(direction, m)),
                 qc = dm * dm - c * c * glm::dot(m, m);
    auto addCut = [&](double t) {
        if (std::isfinite(t) && t > t0 && t < t1) cuts.push_back(t);
    };
    if (std::abs(qa) > 1e-14) {
        const double disc = qb * qb - 4.0 * qa * qc;
        if (disc >= 0.0) {
            const double q = -0.5 * (qb + std::copysign(std::sqrt(disc), qb));
            addCut(q / qa);
            if (q != 0.0) addCut(qc / q);
        }
    } else if (qb != 0.0) {
        addCut(-qc / qb);
    }
    if (dw != 0.0) addCut(-dm / dw);
    const AirlightRay sphere = airlightRay(origin, direction, light.position, light.rangeMeters);
    if (sphere.tExit > sphere.tEnter) {
        addCut(sphere.tEnter);
        addCut(sphere.tExit);
    }
    std::sort(cuts.begin(), cuts.end());
    cuts.push_back(t1);
    std::vector<std::pair<double, double>> out;
    for (size_t i = 0; i + 1 < cuts.size(); ++i) {
        const double a = cuts[i], b = cuts[i + 1];
        if (!(b > a)) continue;
        const double mid = std::isinf(b) ? a + 1.0 + std::abs(a) : 0.5 * (a + b);
        if (!inside(mid)) continue;
        if (!out.empty() && out.back().second == a) out.back().second = b;
        else out.emplace_back(a, b);
    }
    return out;
}

glm::dvec3 airlightSpotUnshadowed(const Medium& medium, const Light& light, const glm::dvec3& origin,
                                  const glm::dvec3& direction, double t0, double t1) {
    const AirlightRay ray = airlightRay(origin, direction, light.position, light.rangeMeters);
    glm::dvec3 sum(0.0);
    for (const auto& [a, b] : spotIntervals(light, origin, direction, t0, t1))
        sum += airlightPoint(medium, glm::dvec3(light.intensity), ray, a, b);
    return sum;
}

glm::dvec3 airlightSpotUnshadowedWithPhase(const Medium& medium, const Light& light, const glm::dvec3& origin,
                                           const glm::dvec3& direction, double t0, double t1) {
    const AirlightRay ray = airlightRay(origin, direction, light.position, light.rangeMeters);
    glm::dvec3 sum(0.0);
    for (const auto& [a, b] : spotIntervals(light, origin, direction, t0, t1))
        sum += airlightPointWithPhase(medium, glm::dvec3(light.intensity), ray, a, b);
    return sum;
}

double airlightWindowBias(double beta, const AirlightRay& ray, double rangeMeters, double t0, double t1) {
    const double a = std::max({t0, ray.tEnter, 0.0});
    const double b = std::min(t1, ray.tExit);
    if (!(b > a)) return 0.0;
    auto plain = [&](double t) {
        const double s = t - ray.tc, d2 = ray.h * ray.h + s * s;
        return std::exp(-beta * (t + std::sqrt(d2))) / d2;
    };
    auto windowed = [&](double t) {
        const double s = t - ray.tc, d2 = ray.h * ray.h + s * s;
        const double x2 = d2 / (rangeMeters * rangeMeters);
        const double win = std::clamp(1.0 - x2 * x2, 0.0, 1.0);
        return plain(t) * win * win;
    };
    // Split at the closest approach where the integrand peaks, so the quadrature cannot step over it.
    double pu = 0.0, pw = 0.0;
    for (const auto& [lo, hi] : {std::pair{a, std::clamp(ray.tc, a, b)}, std::pair{std::clamp(ray.tc, a, b), b}}) {
        pu += adaptiveSimpson(plain, lo, hi, 1e-12);
        pw += adaptiveSimpson(windowed, lo, hi, 1e-12);
    }
    return pw > 0.0 ? (pu - pw) / pw : 0.0;
}

}  // namespace lw

#pragma once
// Participating media (DESIGN.md, "Scenes decide the work"; thesis §3): a homogeneous medium and the
// single-scattering airlight integral of a point or spot light in it (thesis §3, Nishita et al. 1987):
//
//   L_a(t0, t1) = I * sigma_s * k * Int_{t0}^{t1} exp(-beta (t + d(t))) / d(t)^2 dt,   k = 1 / (4 pi)
//
// along a view ray x(t) = o + t w (|w| = 1), d(t) = |x(t) - light|, beta the extinction coefficient.
// Plain CPU code; client/media/shaders/airlight.glsl is a line-by-line transliteration of
// airlightIntegral() below, so the GPU passes and the tests evaluate the same function.
//
// How it is evaluated (closed form; shared/airlight_table.h tabulates its one transcendental, G below,
// for the light-volume passes). With t_c the ray parameter of the closest approach to
// the light and h that distance, Sun et al. (2005) substitute t - t_c = h tan(gamma); with
// xi = pi/4 + gamma/2 (so tan(xi) = tan(gamma) + sec(gamma) = (t - t_c + d) / h) the integral becomes
//   (2/h) Int exp(-beta (t_c + h tan xi)) d xi,
// whose antiderivative Sun et al. tabulate as F(u, v). We substitute once more, w = tan(xi) - a0
// (a0 = tan(xi0)), which gives a Laplace transform of a Lorentzian:
//   (2/h) exp(-beta E0) Int_0^W exp(-T w) / (1 + (a0 + w)^2) dw,    T = beta h, E0 = t0 + d(t0),
// and since 1/(1 + x^2) = Im 1/(x - i), it is exactly
//   (2/h) exp(-beta E0) Im[ G(z0) - exp(-T W) G(z1) ],  z = T (a - i),  G(z) = exp(z) E1(z)
// with E1 the exponential integral. Every factor is bounded (a > 0 puts z in the right half plane,
// exp(-beta E0) <= 1 because t + d(t) >= 0 and grows with t), so nothing overflows at optical thickness
// 1e3, and T -> 0 (optical thickness 1e-6) tends smoothly to the unattenuated angle form. G comes from
// its power series for |z| < 2 and a fixed-depth continued fraction beyond; short segments (the integrand
// nearly constant, where the difference of two G would cancel) use 8-point Gauss-Legendre instead.
//
// What is left out, on purpose, and measured rather than assumed small (tests/media, bench/media):
// - the light model's range window (1 - (d/r)^4)^2: the airlight uses plain 1/d^2 cut at the range
//   sphere (the window has no closed form with attenuation); airlightWindowBias() reports the error.
// - the spot cone's smooth edge: the volumetric passes use a hard cone at cosOuter (Paper II's light
//   volume is the shadow-map frustum); the analytic reference here does the same.
// - anisotropy: the closed form is for isotropic scattering (Sun et al.; Paper II), so airlightPoint and
//   airlightSpotUnshadowed ignore Medium::phaseG and Paper II's light volumes are isotropic by
//   construction; a medium with g != 0 says so once. The references and the ray-marching baseline
//   evaluate the Henyey-Greenstein phase (airlightPointWithPhase below), so the light volume's error
//   for g != 0 is measured against them (lightwire-media-eval --phase-g).
// - the 1/d^2 singularity of a ray through the light: h is clamped to kAirlightMinDistanceMeters,
//   as if the light sat that far off the ray; the reference integrals use the same clamp.
//
// Phase-angle convention, the one every pass and reference uses: theta is the angle between the
// light's travel direction at the scattering point x, (x - light) / |x - light|, and the direction the
// scattered light leaves towards its receiver, which for a view ray x = o + t w is -w. So
//   cosTheta = dot(x - light, -w) / |x - light|,
// and g > 0 (forward scattering) is brightest looking into the light. For a path tracer extending a
// path from x along w' (light arrives travelling along -w'), cosTheta = dot(w', w).
#include <cmath>
#include <complex>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "shared/light.h"

namespace lw {

struct Medium {
    glm::vec3 absorption{0.0f};  // sigma_a [1/m], per colour channel
    glm::vec3 scattering{0.0f};  // sigma_s [1/m]
    float phaseG = 0.0f;         // Henyey-Greenstein asymmetry, |g| < 1; 0 is isotropic

    glm::vec3 extinction() const { return absorption + scattering; }  // beta = sigma_a + sigma_s
    bool isotropic() const { return phaseG == 0.0f; }
};

// Empty when valid; else what is wrong ("scattering[1] is -0.5; coefficients must be >= 0 and finite").
std::string validateMedium(const Medium& medium);

// Henyey-Greenstein phase function [1/sr], cosTheta as in the convention above; normalised over the
// sphere for every |g| < 1. g = 0 gives 1/(4 pi).
double henyeyGreenstein(double cosTheta, double g);

// cosTheta drawn with density 2 pi henyeyGreenstein(cosTheta, g) on [-1, 1] from u in [0, 1) by the
// inverse of its CDF (monotone in u; u = 0 gives -1). Below |g| = 1e-3 the inverse loses digits to
// cancellation and HG is within 0.3 % of isotropic there, so it draws 1 - 2u (uniform) instead.
double sampleHenyeyGreensteinCos(double g, double u);

// A unit direction around `forward` (unit) whose cosine to it is sampleHenyeyGreensteinCos(g, u1) and
// whose azimuth is 2 pi u2: density henyeyGreenstein(dot(result, forward), g) per steradian (the
// uniform fallback below |g| = 1e-3 has density 1/(4 pi) instead: sampleHenyeyGreensteinPdf).
glm::dvec3 sampleHenyeyGreenstein(const glm::dvec3& forward, double g, double u1, double u2);
// The density [1/sr] with which sampleHenyeyGreenstein draws a direction at cosTheta to `forward`.
double sampleHenyeyGreensteinPdf(double cosTheta, double g);

// The closest approach of a light at distance-parameter form: the ray parameter tc and distance h.
// Rays through the light (h below this) are treated as passing this far from it (see above).
inline constexpr double kAirlightMinDistanceMeters = 1e-3;

namespace detail {

// exp(z) E1(z) for Re z >= 0 (z != 0). Series below |z| = 2, continued fraction (Numerical Recipes
// 6.3.5, even form, evaluated backward to a fixed depth so the GPU twin has no data-dependent loop
// length beyond a choice of depth) above. Both branches are accurate to a few ulps of |G| in the
// right half plane; tests/media/medium_test.cpp checks them against each other and the integrals.
template <class R>
std::complex<R> expE1(std::complex<R> z) {
    using C = std::complex<R>;
    const R r = std::abs(z);
    if (r < R(2)) {
        // E1(z) = -gamma - ln z - sum_{k>=1} (-z)^k / (k k!); 30 terms reach 1e-17 at |z| = 2.
        C term(R(1)), sum(R(0));
        const int terms = sizeof(R) <= 4 ? 20 : 30;  // 20 reach 2e-14 at |z| = 2: plenty for float
        for (int k = 1; k <= terms; ++k) {
            term *= -z / R(k);
            sum += term / R(k);
        }
        const C logz(std::log(r), std::arg(z));
        return std::exp(z) * (C(R(-0.57721566490153286061)) - logz - sum);
    }
    // Depth from the convergence rate near the imaginary axis, where it is slowest (measured, relative
    // error of G): double 48 terms give 1e-11 at |z| = 2, 24 at 4 and 12 at 10 give 1e-11; float (the
    // GPU twin) needs 1e-7: 24 at 2, 16 at 3, 12 at 6, 8 at 10 give 3e-8.
    int depth;
    if constexpr (sizeof(R) <= 4) depth = r < R(3) ? 24 : (r < R(6) ? 16 : (r < R(10) ? 12 : 8));
    else depth = r < R(4) ? 48 : (r < R(10) ? 24 : 12);
    C f(R(0));
    for (int k = depth; k >= 1; --k) f = R(k) * R(k) / (z + R(2 * k + 1) - f);
    return R(1) / (z + R(1) - f);
}

}  // namespace detail

// The integral from a to infinity, Int_0^inf exp(-T u) / (1 + (a + u)^2) du = Im[exp(z) E1(z)] at
// z = T (a - i), for T > 0 and a > 0: airlightIntegral's j is tail(a0) - exp(-T W) tail(a0 + W).
template <class R>
R airlightTail(R T, R a) {
    return std::imag(detail::expE1(std::complex<R>(T * a, -T)));
}

// Int_{t0}^{t1} exp(-beta (t + d(t))) / d(t)^2 dt for d(t) = sqrt(h^2 + (t - tc)^2), t1 may be +inf.
// beta >= 0, h > 0 (clamp it first), 0 <= t0. Never NaN or Inf for finite inputs with h > 0.
// `tail(T, a)` evaluates airlightTail (above; airlightIntegral) or a table of it (shared/airlight_table.h).
template <class R, class Tail>
R airlightIntegralWith(R beta, R tc, R h, R t0, R t1, const Tail& tail) {
    if (!(t1 > t0) || !(h > R(0))) return R(0);
    const R s0 = t0 - tc;
    const R d0 = std::sqrt(h * h + s0 * s0);
    // a0 = (s0 + d0) / h, rewritten where s0 < 0 so that s0 + d0 does not cancel.
    const R a0 = s0 < R(0) ? h / (d0 - s0) : (s0 + d0) / h;
    const R e0 = t0 + d0;
    const bool infinite = std::isinf(t1);
    R w = std::numeric_limits<R>::infinity();
    if (!infinite) {
        const R s1 = t1 - tc;
        const R d1 = std::sqrt(h * h + s1 * s1);
        // (t1 + d1) - (t0 + d0) without cancellation: d1 - d0 = (s1^2 - s0^2) / (d1 + d0).
        w = (t1 - t0) * (R(1) + (s1 + s0) / (d1 + d0)) / h;
    }
    const R scale = R(2) / h * std::exp(-beta * e0);
    const R T = beta * h;
    R j;
    if (!infinite && w <= R(0.5) && T * w <= R(1)) {
        // Short segment: the integrand is within a factor e of constant and its poles (w = -a0 +- i)
        // are at least 1 away, so 8-point Gauss-Legendre is exact to ~1e-12 where the closed form
        // would lose digits to cancellation.
        static constexpr R x[4] = {R(0.1834346424956498), R(0.5255324099163290), R(0.7966664774136267), R(0.9602898564975363)};
        static constexpr R wt[4] = {R(0.3626837833783620), R(0.3137066458778873), R(0.2223810344533745), R(0.1012285362903763)};
        j = R(0);
        const R half = R(0.5) * w;
        for (int i = 0; i < 4; ++i) {
            for (const R sgn : {R(-1), R(1)}) {
                const R u = half * (R(1) + sgn * x[i]);
                const R au = a0 + u;
                j += wt[i] * std::exp(-T * u) / (R(1) + au * au);
            }
        }
        j *= half;
    } else if (T < R(1e-30)) {
        // No extinction (or h so small it does not matter): the angle subtended, atan(a0 + W) - atan(a0).
        j = infinite ? std::atan2(R(1), a0) : std::atan2(w, R(1) + a0 * (a0 + w));
    } else {
        j = tail(T, a0);
        if (!infinite) {
            const R decay = std::exp(-T * w);
            if (decay > R(0)) j -= decay * tail(T, a0 + w);
        }
        j = std::max(j, R(0));  // the integrand is positive; rounding must not make it negative
    }
    return scale * j;
}

template <class R>
R airlightIntegral(R beta, R tc, R h, R t0, R t1) {
    return airlightIntegralWith(beta, tc, h, t0, t1, [](R T, R a) { return airlightTail(T, a); });
}

// One view ray against one light, precomputed once: ray parameter of the closest approach (tc), the
// distance there clamped to kAirlightMinDistanceMeters (h), and the ray interval inside the light's
// range sphere [tEnter, tExit] (empty when tExit <= tEnter).
struct AirlightRay {
    double tc = 0.0;
    double h = 0.0;
    double tEnter = 0.0;
    double tExit = 0.0;
};
AirlightRay airlightRay(const glm::dvec3& origin, const glm::dvec3& direction, const glm::dvec3& lightPosition,
                        double rangeMeters);

// Unshadowed single-scattered radiance [W/(m^2 sr)] reaching `origin` from the ray segment [t0, t1]
// (t1 may be +inf) lit by a point light of `intensity` [W/sr], isotropic phase (whatever phaseG says:
// Paper II's closed form), no range window, cut at the range sphere. For a spot light this ignores the
// cone (the light volume supplies it).
glm::dvec3 airlightPoint(const Medium& medium, const glm::dvec3& intensity, const AirlightRay& ray, double t0,
                         double t1);

// The same for a spot light with its cone (hard edge at cosOuter) and range: the exact ray intervals
// inside the cone and range sphere, each integrated in closed form. The analytic unshadowed reference
// the light-volume pass must reproduce when nothing occludes the light.
glm::dvec3 airlightSpotUnshadowed(const Medium& medium, const Light& light, const glm::dvec3& origin,
                                  const glm::dvec3& direction, double t0, double t1);

// airlightPoint with the medium's Henyey-Greenstein phase; bit for bit airlightPoint when isotropic().
// Along the ray, with t - tc = h tan(gamma), the phase angle obeys cosTheta = -sin(gamma) (the
// convention above; h clamped as everywhere) and dt / d^2 = d gamma / h, so in gamma the integrand is
// exp(-beta (t + d)) p(-sin gamma) / h. The segment is cut into pieces of at most
// kPhaseStepRadians (1 - |g|) in gamma, each the closed-form integral times p at its gamma midpoint.
// Relative midpoint error p'' / p dgamma^2 / 24 <= 3 |g| / (1 - |g|)^2 dgamma^2 / 24 (at the lobe's
// peak), so at most 5e-5 |g| for every |g| < 1.
glm::dvec3 airlightPointWithPhase(const Medium& medium, const glm::dvec3& intensity, const AirlightRay& ray, double t0,
                                  double t1);
inline constexpr double kPhaseStepRadians = 0.02;

// airlightSpotUnshadowed with the medium's phase (airlightPointWithPhase): what the ray-marching
// baseline must reproduce when nothing occludes the light, for any g.
glm::dvec3 airlightSpotUnshadowedWithPhase(const Medium& medium, const Light& light, const glm::dvec3& origin,
                                           const glm::dvec3& direction, double t0, double t1);

// Ray intervals inside a spot light's cone (cos angle >= cosOuter, forward nappe) and range sphere,
// clipped to [t0, t1]; at most two.
std::vector<std::pair<double, double>> spotIntervals(const Light& light, const glm::dvec3& origin,
                                                     const glm::dvec3& direction, double t0, double t1);

// Relative bias of leaving the range window out, for one ray: (unwindowed - windowed) / windowed,
// from adaptive quadrature of both integrands (for the error tables, not per frame).
double airlightWindowBias(double beta, const AirlightRay& ray, double rangeMeters, double t0, double t1);

}  // namespace lw

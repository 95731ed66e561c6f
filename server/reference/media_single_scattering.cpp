#include "server/reference/media_single_scattering.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "shared/medium.h"
#include "shared/pixel_rays.h"

namespace lw::reference {
namespace {

uint64_t splitmix(uint64_t x) {
    x += 0x9e3779b97f4a7c15ull;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
    return x ^ (x >> 31);
}

double uniform01(uint64_t key) { return double(splitmix(key) >> 11) * 0x1.0p-53; }

}  // namespace

glm::dvec3 singleScatteringAlongRay(const Scene& scene, const EmbreeScene& embree, const std::vector<Light>& lights,
                                    const glm::dvec3& origin, const glm::dvec3& direction, double tMax, int strata,
                                    uint64_t seed) {
    if (!scene.medium) return glm::dvec3(0.0);
    const Medium& medium = *scene.medium;
    const glm::dvec3 beta(medium.extinction());
    glm::dvec3 sum(0.0);
    for (size_t li = 0; li < scene.lights.size() && li < lights.size(); ++li) {
        if (!scene.lights[li].castsVolumetricShadows || lights[li].type != LightType::Spot) continue;
        const Light& light = lights[li];
        const glm::dvec3 lightPos(light.position);
        const glm::dvec3 coefficient = glm::dvec3(light.intensity) * glm::dvec3(medium.scattering) / (4.0 * std::numbers::pi);
        const AirlightRay ray = airlightRay(origin, direction, lightPos, light.rangeMeters);
        auto lit = [&](double t) {
            const glm::dvec3 toPoint = origin + t * direction - lightPos;
            const double d = glm::length(toPoint);
            return d <= 0.0 || embree.visible(glm::vec3(lightPos), glm::vec3(toPoint / d), embree.rayEpsilon(), float(d) * (1.0f - 1e-6f));
        };
        auto add = [&](double a, double b) {
            if (!(b > a)) return;
            if (!medium.isotropic()) {
                sum += airlightPointWithPhase(medium, glm::dvec3(light.intensity), ray, a, b);
                return;
            }
            for (int c = 0; c < 3; ++c) sum[c] += coefficient[c] * airlightIntegral<double>(beta[c], ray.tc, ray.h, a, b);
        };
        uint64_t piece = 0;
        for (const auto& [a, b] : spotIntervals(light, origin, direction, 0.0, tMax)) {
            const double g0 = std::atan((a - ray.tc) / ray.h), g1 = std::atan((b - ray.tc) / ray.h);
            double tPrev = a;
            bool litPrev = lit(a);
            for (int k = 0; k < strata; ++k, ++piece) {
                const double gHi = g0 + (g1 - g0) * double(k + 1) / strata;
                const double tNext = k + 1 == strata ? b : std::clamp(ray.tc + ray.h * std::tan(gHi), tPrev, b);
                if (!(tNext > tPrev)) continue;
                // One jittered probe inside the piece as well as its ends: a blocker thinner than the
                // piece is still found where it lies between two lit ends (unbiased in expectation).
                const double u = uniform01(seed ^ splitmix(piece * 0x100000001b3ull + li));
                const double tMid = tPrev + u * (tNext - tPrev);
                const bool litMid = lit(tMid), litNext = lit(tNext);
                // Each half whose ends agree counts as constant; where they differ, bisect to the shadow
                // boundary (to ~1e-9 of the half) and integrate both sides in closed form.
                auto half = [&](double lo, bool litLo, double hi, bool litHi) {
                    if (litLo == litHi) {
                        if (litLo) add(lo, hi);
                        return;
                    }
                    double l = lo, r = hi;
                    for (int i = 0; i < 30 && r - l > 1e-9 * (hi - lo); ++i) {
                        const double m = 0.5 * (l + r);
                        (lit(m) == litLo ? l : r) = m;
                    }
                    const double edge = 0.5 * (l + r);
                    if (litLo) add(lo, edge);
                    else add(edge, hi);
                };
                half(tPrev, litPrev, tMid, litMid);
                half(tMid, litMid, tNext, litNext);
                tPrev = tNext;
                litPrev = litNext;
            }
        }
    }
    return sum;
}

Image renderSingleScattering(const Scene& scene, const EmbreeScene& embree, const std::vector<Light>& lights,
                             const Camera& camera, const SingleScatteringSettings& settings) {
    if (!scene.medium) return Image();
    const int w = settings.width, h = settings.height;
    Image image(w, h);
    const PixelCentreRays rays(camera, w, h);
    const glm::dvec3 eye = rays.origin();
    tbb::parallel_for(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& rows) {
        for (int y = rows.begin(); y < rows.end(); ++y) {
            for (int x = 0; x < w; ++x) {
                const glm::dvec3 dir = rays.direction(x, y);
                SurfaceHit hit;
                const double tMax = embree.intersect(glm::vec3(eye), glm::vec3(dir), std::numeric_limits<float>::infinity(), hit)
                                        ? double(hit.distance)
                                        : std::numeric_limits<double>::infinity();
                const uint64_t pixelSeed = splitmix(settings.seed * 0x9e3779b97f4a7c15ull + uint64_t(y) * uint64_t(w) + uint64_t(x));
                image.at(x, y) = glm::vec3(singleScatteringAlongRay(scene, embree, lights, eye, dir, tMax, settings.strata, pixelSeed));
            }
        }
    });
    return image;
}

}  // namespace lw::reference

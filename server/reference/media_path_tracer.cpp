#include "server/reference/media_path_tracer.h"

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

struct Rng {
    uint64_t state;
    explicit Rng(uint64_t seed) : state(seed * 0x9e3779b97f4a7c15ull + 0x632be59bd9b4e019ull) {}
    uint64_t next() {
        uint64_t z = (state += 0x9e3779b97f4a7c15ull);
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
        return z ^ (z >> 31);
    }
    double uniform() { return double(next() >> 11) * 0x1.0p-53; }
};

glm::dvec3 uniformSphere(Rng& rng) {
    const double z = 1.0 - 2.0 * rng.uniform();
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double phi = 2.0 * std::numbers::pi * rng.uniform();
    return {r * std::cos(phi), r * std::sin(phi), z};
}

glm::dvec3 cosineHemisphere(const glm::dvec3& n, Rng& rng) {
    const double r = std::sqrt(rng.uniform());
    const double phi = 2.0 * std::numbers::pi * rng.uniform();
    const glm::dvec3 helper = std::abs(n.x) < 0.9 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0);
    const glm::dvec3 u = glm::normalize(glm::cross(n, helper));
    const glm::dvec3 v = glm::cross(n, u);
    return r * std::cos(phi) * u + r * std::sin(phi) * v + std::sqrt(std::max(0.0, 1.0 - r * r)) * n;
}

// The medium's light model (header): radiance-carrying factor I / d^2 exp(-beta d) of a volumetric
// spot light arriving at x, with the light visible from x; 0 outside its hard cone or range.
glm::dvec3 lightArriving(const Light& light, const glm::dvec3& beta, const EmbreeScene& embree, const glm::dvec3& x,
                         glm::dvec3& toLightDir) {
    const glm::dvec3 lightPos(light.position);
    const glm::dvec3 v = x - lightPos;
    const double d = glm::length(v);
    if (!(d > 0.0) || d >= light.rangeMeters) return glm::dvec3(0.0);
    if (glm::dot(glm::normalize(glm::dvec3(light.direction)), v) < double(light.cosOuter) * d) return glm::dvec3(0.0);
    if (!embree.visible(glm::vec3(lightPos), glm::vec3(v / d), embree.rayEpsilon(), float(d) * (1.0f - 1e-6f)))
        return glm::dvec3(0.0);
    toLightDir = -v / d;
    const double dc = std::max(d, kAirlightMinDistanceMeters);
    return glm::dvec3(light.intensity) * glm::exp(-beta * d) / (dc * dc);
}

}  // namespace

glm::dvec3 mediaPathSample(const Scene& scene, const EmbreeScene& embree, const std::vector<Light>& lights,
                           const glm::dvec3& origin, const glm::dvec3& direction, const MediaPathSettings& settings,
                           uint64_t sampleKey) {
    if (!scene.medium) return glm::dvec3(0.0);
    const Medium& medium = *scene.medium;
    const glm::dvec3 beta(medium.extinction()), sigmaS(medium.scattering);
    const double isotropicPhase = 1.0 / (4.0 * std::numbers::pi);
    const double g = medium.phaseG;
    // Phase of light arriving at a vertex travelling along `lightTravel` and leaving back along the
    // path (towards the previous vertex, -w): shared/medium.h's convention.
    auto phaseAt = [&](const glm::dvec3& lightTravel, const glm::dvec3& pathDirection) {
        return medium.isotropic() ? isotropicPhase : henyeyGreenstein(glm::dot(lightTravel, -pathDirection), g);
    };
    Rng rng(sampleKey);
    glm::dvec3 sum(0.0), throughput(1.0);
    glm::dvec3 o = origin, w = direction;
    uint32_t scatterEvents = 0;
    bool inMediumOnly = true;  // the camera vertex must be a medium event: the surface's own radiance is not L_a
    for (int vertex = 0; vertex < 1024; ++vertex) {
        SurfaceHit hit;
        const bool hitSurface = embree.intersect(glm::vec3(o), glm::vec3(w), std::numeric_limits<float>::infinity(), hit);
        const double tSurf = hitSurface ? double(hit.distance) : std::numeric_limits<double>::infinity();
        // Free flight from the channel-averaged exponential (one-sample MIS over channels).
        const int channel = std::min(2, int(rng.uniform() * 3.0));
        const double t = beta[channel] > 0.0 ? -std::log(1.0 - rng.uniform()) / beta[channel] : std::numeric_limits<double>::infinity();
        if (t < tSurf) {
            const glm::dvec3 transmittance = glm::exp(-beta * t);
            const double pdf = (beta.x * transmittance.x + beta.y * transmittance.y + beta.z * transmittance.z) / 3.0;
            throughput *= transmittance * sigmaS / pdf;
            const glm::dvec3 x = o + t * w;
            ++scatterEvents;
            for (size_t li = 0; li < scene.lights.size() && li < lights.size(); ++li) {
                if (!scene.lights[li].castsVolumetricShadows || lights[li].type != LightType::Spot) continue;
                glm::dvec3 toLight(0.0);
                const glm::dvec3 e = lightArriving(lights[li], beta, embree, x, toLight);
                if (e != glm::dvec3(0.0)) sum += throughput * phaseAt(-toLight, w) * e;
            }
            if (scatterEvents >= settings.maxScatterEvents) break;
            if (scatterEvents > 3) {
                const double q = std::min(0.95, std::max({throughput.x, throughput.y, throughput.z}));
                if (rng.uniform() >= q) break;
                throughput /= q;
            }
            o = x;
            // Phase sampling: uniform for isotropic media (phase / pdf = 1; the random sequence of
            // g = 0 stays what it was), else HG around the path's direction, the continuation w' with
            // cosTheta = dot(w', w) (shared/medium.h); phase / pdf is 1 there too except in the uniform
            // fallback of |g| < 1e-3, which the ratio corrects.
            if (medium.isotropic()) {
                w = uniformSphere(rng);
            } else {
                const glm::dvec3 next = sampleHenyeyGreenstein(w, g, rng.uniform(), rng.uniform());
                const double cosTheta = glm::dot(next, w);
                throughput *= henyeyGreenstein(cosTheta, g) / sampleHenyeyGreensteinPdf(cosTheta, g);
                w = next;
            }
            inMediumOnly = false;
            continue;
        }
        if (!hitSurface) break;
        // Reaching the surface: probability sum_c T_c(tSurf) / 3 of flying past it.
        const glm::dvec3 transmittance = glm::exp(-beta * tSurf);
        const double pPast = (transmittance.x + transmittance.y + transmittance.z) / 3.0;
        if (inMediumOnly || settings.surfaces == SurfacePaths::None || !(pPast > 0.0)) break;
        throughput *= transmittance / pPast;
        const glm::dvec3 albedo(scene.materials.empty() ? glm::vec3(0.0f) : scene.materials[std::min<size_t>(hit.material, scene.materials.size() - 1)].albedo);
        const glm::dvec3 n(hit.normal);
        const glm::dvec3 p = glm::dvec3(hit.position) + n * double(embree.rayEpsilon());
        for (size_t li = 0; li < scene.lights.size() && li < lights.size(); ++li) {
            if (!scene.lights[li].castsVolumetricShadows || lights[li].type != LightType::Spot) continue;
            glm::dvec3 toLight(0.0);
            const glm::dvec3 e = lightArriving(lights[li], beta, embree, p, toLight);
            const double cosTheta = glm::dot(n, toLight);
            if (cosTheta > 0.0) sum += throughput * albedo / std::numbers::pi * cosTheta * e;
        }
        // The prefix up to here is the same random sequence for every setting, so per sample
        // None <= DirectOnly <= All (tests/media/media_surface_paths_test.cpp).
        if (settings.surfaces == SurfacePaths::DirectOnly) break;
        throughput *= albedo;  // cosine sampling: (albedo / pi) cos / (cos / pi)
        const double q = std::min(0.95, std::max({throughput.x, throughput.y, throughput.z}));
        if (!(q > 0.0) || rng.uniform() >= q) break;
        throughput /= q;
        o = p;
        w = cosineHemisphere(n, rng);
    }
    return sum;
}

Image renderMediaPaths(const Scene& scene, const EmbreeScene& embree, const std::vector<Light>& lights, const Camera& camera,
                       const MediaPathSettings& settings) {
    if (!scene.medium) return Image();
    const int w = settings.width, h = settings.height;
    Image image(w, h);
    const PixelCentreRays rays(camera, w, h);
    const glm::dvec3 eye = rays.origin();
    tbb::parallel_for(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& rows) {
        for (int y = rows.begin(); y < rows.end(); ++y) {
            for (int x = 0; x < w; ++x) {
                const glm::dvec3 dir = rays.direction(x, y);
                glm::dvec3 acc(0.0);
                const uint64_t pixel = uint64_t(y) * uint64_t(w) + uint64_t(x);
                for (uint32_t s = 0; s < settings.samplesPerPixel; ++s)
                    acc += mediaPathSample(scene, embree, lights, eye, dir, settings,
                                           (settings.seed << 40) ^ (pixel * settings.samplesPerPixel + s));
                image.at(x, y) = glm::vec3(acc / double(std::max(1u, settings.samplesPerPixel)));
            }
        }
    });
    return image;
}

}  // namespace lw::reference

#include "server/instant_radiosity.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <numeric>
#include <optional>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "server/low_discrepancy.h"

namespace lw {
namespace {

constexpr float kPi = 3.14159265358979f;

float meanChannel(const glm::vec3& c) { return (c.r + c.g + c.b) / 3.0f; }

// Any orthonormal basis around unit `n` (Duff et al. 2017, branchless).
void basis(const glm::vec3& n, glm::vec3& t, glm::vec3& b) {
    const float sign = std::copysign(1.0f, n.z);
    const float a = -1.0f / (sign + n.z);
    const float bb = n.x * n.y * a;
    t = glm::vec3(1.0f + sign * n.x * n.x * a, sign * bb, -sign * n.x);
    b = glm::vec3(bb, sign + n.y * n.y * a, -n.y);
}

glm::vec3 aroundAxis(const glm::vec3& axis, float cosTheta, float phi) {
    glm::vec3 t, b;
    basis(axis, t, b);
    const float sinTheta = std::sqrt(std::max(0.0f, 1.0f - cosTheta * cosTheta));
    return glm::normalize(t * (sinTheta * std::cos(phi)) + b * (sinTheta * std::sin(phi)) + axis * cosTheta);
}

// Integral of the spot curve over the sphere, 2*pi * int_{cosOuter}^{1} spot(c) dc (midpoint rule).
float spotSolidAngle(const Light& light) {
    constexpr int kSteps = 256;
    double sum = 0.0;
    const double width = 1.0 - light.cosOuter;
    for (int i = 0; i < kSteps; ++i) {
        const double c = light.cosOuter + (i + 0.5) * width / kSteps;
        sum += spotFalloff(static_cast<float>(c), light.cosInner, light.cosOuter);
    }
    return static_cast<float>(2.0 * M_PI * sum * width / kSteps);
}

struct LightRay {
    glm::vec3 origin;
    glm::vec3 direction;
    glm::vec3 flux;  // [W] this path carries before its first hit
};

// One path start distributed as the light emits, given two sample coordinates in [0, 1)^2.
std::optional<LightRay> sampleLight(const Light& light, uint32_t paths, float u1, float u2, const Bounds& bounds) {
    const float phi = 2.0f * kPi * u2;
    if (light.type == LightType::Point) {
        const float z = 1.0f - 2.0f * u1;
        const float r = std::sqrt(std::max(0.0f, 1.0f - z * z));
        return LightRay{light.position, glm::vec3(r * std::cos(phi), r * std::sin(phi), z), light.intensity * (4.0f * kPi / paths)};
    }
    if (light.type == LightType::Spot) {
        const float cosTheta = 1.0f - u1 * (1.0f - light.cosOuter);
        const float weight = spotFalloff(cosTheta, light.cosInner, light.cosOuter) * 2.0f * kPi * (1.0f - light.cosOuter) / paths;
        if (weight <= 0.0f) return std::nullopt;
        return LightRay{light.position, aroundAxis(light.direction, cosTheta, phi), light.intensity * weight};
    }
    if (light.type == LightType::Directional) {
        const float radius = 0.5f * bounds.diagonal() + 1e-3f;
        glm::vec3 t, b;
        basis(light.direction, t, b);
        const float r = radius * std::sqrt(u1);
        const glm::vec3 origin = bounds.center() - light.direction * (2.0f * radius) + t * (r * std::cos(phi)) + b * (r * std::sin(phi));
        return LightRay{origin, light.direction, light.intensity * (kPi * radius * radius / paths)};
    }
    return std::nullopt;
}

}  // namespace

float emittedFlux(const Light& light, const Bounds& sceneBounds) {
    switch (light.type) {
        case LightType::Point: return 4.0f * kPi * meanChannel(light.intensity);
        case LightType::Spot: return spotSolidAngle(light) * meanChannel(light.intensity);
        case LightType::Directional: {
            const float radius = 0.5f * sceneBounds.diagonal();
            return kPi * radius * radius * meanChannel(light.intensity);
        }
        case LightType::Vpl: return kPi * meanChannel(light.intensity);
    }
    return 0.0f;
}

InstantRadiosity::InstantRadiosity(const Scene& scene, const EmbreeScene& embree, VplSettings settings)
    : scene_(scene), embree_(embree), settings_(settings) {
    settings_.bounces = std::clamp(settings_.bounces, 1u, 8u);
    for (const auto& mesh : scene.meshes) {
        for (size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
            const glm::vec3 a = mesh.positions[mesh.indices[t]], b = mesh.positions[mesh.indices[t + 1]],
                            c = mesh.positions[mesh.indices[t + 2]];
            surfaceArea_ += 0.5f * glm::length(glm::cross(b - a, c - a));
        }
    }
    // Share the path budget by emitted flux, at least one path for every light that casts indirect
    // light. Fixed here, not per tick, so a VPL's slot (and id) means the same sample forever.
    const uint32_t totalPaths = settings_.vplCount / settings_.bounces;
    std::vector<float> flux(scene.lights.size(), 0.0f);
    for (size_t i = 0; i < scene.lights.size() && i < kMaxPrimaryLights; ++i)
        if (scene.lights[i].castsIndirect) flux[i] = emittedFlux(scene.lights[i].light, scene.bounds);
    const float total = std::accumulate(flux.begin(), flux.end(), 0.0f);
    paths_.assign(scene.lights.size(), 0);
    if (totalPaths > 0 && total > 0.0f) {
        for (size_t i = 0; i < flux.size(); ++i) {
            if (flux[i] <= 0.0f) continue;
            const uint32_t share = static_cast<uint32_t>(std::floor(totalPaths * flux[i] / total));
            paths_[i] = std::clamp(share, 1u, kMaxVplSlotsPerLight / settings_.bounces);
        }
    }
}

std::vector<Light> InstantRadiosity::solveLight(uint32_t lightIndex, const Light& light, VplStats* stats) const {
    const uint32_t paths = lightIndex < paths_.size() ? paths_[lightIndex] : 0;
    if (paths == 0) return {};
    const auto start = std::chrono::steady_clock::now();
    const uint32_t bounces = settings_.bounces;
    // The irradiance at which a VPL's range ends: fixed from the emitted flux, so ranges do not jump
    // from tick to tick. Mean albedo 0.5 is a stand-in for the unknown reflected fraction.
    float totalFlux = 0.0f;
    for (const auto& sl : scene_.lights)
        if (sl.castsIndirect) totalFlux += emittedFlux(sl.light, scene_.bounds);
    const float fairIrradiance = 0.5f * totalFlux / std::max(surfaceArea_, 1e-12f) / std::max(1u, settings_.vplCount);
    const float threshold = settings_.rangeThreshold * fairIrradiance;
    const float maxRange = 2.0f * scene_.bounds.diagonal();
    const float eps = embree_.rayEpsilon();
    const float tMax = 4.0f * scene_.bounds.diagonal() + 1.0f;

    std::vector<std::optional<Light>> slots(static_cast<size_t>(paths) * bounces);
    std::atomic<uint64_t> rays{0};
    tbb::parallel_for(tbb::blocked_range<uint32_t>(0, paths, 64), [&](const tbb::blocked_range<uint32_t>& range) {
        uint64_t localRays = 0;
        for (uint32_t p = range.begin(); p != range.end(); ++p) {
            const uint64_t seed = lightIndex;
            const auto emitted = sampleLight(light, paths, static_cast<float>(rotatedHalton(0, p, seed)),
                                           static_cast<float>(rotatedHalton(1, p, seed)), scene_.bounds);
            if (!emitted) continue;
            glm::vec3 origin = emitted->origin, dir = emitted->direction, flux = emitted->flux;
            for (uint32_t b = 0; b < bounces; ++b) {
                SurfaceHit hit;
                ++localRays;
                if (!embree_.intersect(origin, dir, tMax, hit)) break;
                if (b == 0 && light.isLocal()) {
                    // The range window the client applies to direct light applies to what reaches the
                    // first bounce too; 1/d^2 is already in the solid-angle sampling.
                    const float x = hit.distance / light.rangeMeters;
                    const float window = glm::clamp(1.0f - x * x * x * x, 0.0f, 1.0f);
                    flux *= window * window;
                }
                const glm::vec3 albedo = scene_.materials[hit.material].albedo;
                flux *= albedo;  // flux reflected at this hit, radiated as a cosine lobe
                if (glm::all(glm::lessThanEqual(flux, glm::vec3(0.0f)))) break;
                Light vpl;
                vpl.id = vplId(lightIndex, p * bounces + b);
                vpl.type = LightType::Vpl;
                vpl.position = hit.position + hit.geometricNormal * eps;
                vpl.direction = hit.normal;
                vpl.intensity = flux / kPi;
                vpl.rangeMeters = std::clamp(rangeForThreshold(vpl.intensity, threshold), 1e-3f, maxRange);
                slots[static_cast<size_t>(p) * bounces + b] = vpl;
                if (b + 1 == bounces) break;
                // Cosine-weighted continuation: the diffuse BRDF's cosine cancels the pdf, so the
                // path weight is just the albedo, already applied above.
                const float u1 = static_cast<float>(rotatedHalton(2 + 2 * static_cast<int>(b), p, seed));
                const float u2 = static_cast<float>(rotatedHalton(3 + 2 * static_cast<int>(b), p, seed));
                dir = aroundAxis(hit.normal, std::sqrt(1.0f - u1), 2.0f * kPi * u2);
                if (glm::dot(dir, hit.geometricNormal) <= 0.0f) break;
                origin = hit.position + hit.geometricNormal * eps;
            }
        }
        rays += localRays;
    });

    std::vector<Light> out;
    out.reserve(slots.size());
    for (auto& s : slots)
        if (s) out.push_back(*s);
    if (stats) {
        stats->raysTraced += rays.load();
        stats->pathsTraced += paths;
        stats->milliseconds += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    }
    return out;
}

std::vector<Light> InstantRadiosity::solve(const std::vector<Light>& lights, VplStats* stats) const {
    std::vector<Light> all;
    for (uint32_t i = 0; i < lights.size(); ++i) {
        auto vpls = solveLight(i, lights[i], stats);
        all.insert(all.end(), vpls.begin(), vpls.end());
    }
    return all;
}

}  // namespace lw

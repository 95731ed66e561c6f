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
#include "server/orthonormal_basis.h"

namespace lw {
namespace {

constexpr float kPi = 3.14159265358979f;
constexpr uint32_t kMinPathsForPackets = 1024;
constexpr uint32_t kMinPathsForParallel = 2048;

float meanChannel(const glm::vec3& c) { return (c.r + c.g + c.b) / 3.0f; }

glm::vec3 aroundAxis(const glm::vec3& axis, float cosTheta, float phi) {
    glm::vec3 t, b;
    orthonormalBasis(axis, t, b);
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

// Where a directional light's parallel rays start: the rectangle, perpendicular to the light, that
// the scene bounds' eight corners project onto, pushed back out of the bounds. Rays from outside it
// miss the scene, so none is spent there (a bounding disc wastes about half of them on the atrium).
struct Footprint {
    glm::vec3 corner, t, b;
    float extentT, extentB;
};

Footprint footprint(const Light& light, const Bounds& bounds) {
    Footprint f;
    orthonormalBasis(light.direction, f.t, f.b);
    const glm::vec3 c = bounds.center();
    float minT = 0.0f, maxT = 0.0f, minB = 0.0f, maxB = 0.0f;
    for (int i = 0; i < 8; ++i) {
        const glm::vec3 p((i & 1) ? bounds.max.x : bounds.min.x, (i & 2) ? bounds.max.y : bounds.min.y, (i & 4) ? bounds.max.z : bounds.min.z);
        const float pt = glm::dot(p - c, f.t), pb = glm::dot(p - c, f.b);
        minT = std::min(minT, pt), maxT = std::max(maxT, pt), minB = std::min(minB, pb), maxB = std::max(maxB, pb);
    }
    // A small margin so geometry on the bounds' faces is inside, and a floor for flat scenes.
    const float margin = 1e-4f * bounds.diagonal() + 1e-6f;
    f.extentT = maxT - minT + 2.0f * margin;
    f.extentB = maxB - minB + 2.0f * margin;
    f.corner = c - light.direction * bounds.diagonal() + f.t * (minT - margin) + f.b * (minB - margin);
    return f;
}

struct LightRay {
    glm::vec3 origin;
    glm::vec3 direction;
    glm::vec3 flux;      // [W] this path carries before its first hit
    float range = 0.0f;  // the emitting light's range window on the first segment; 0: none
};

// One path start distributed as the light emits, given two sample coordinates in [0, 1)^2.
// `f`: the light's footprint() when it is directional, computed once per solve rather than per path.
std::optional<LightRay> sampleLight(const Light& light, uint32_t paths, float u1, float u2, const Footprint& f) {
    const float phi = 2.0f * kPi * u2;
    if (light.type == LightType::Point) {
        const float z = 1.0f - 2.0f * u1;
        const float r = std::sqrt(std::max(0.0f, 1.0f - z * z));
        return LightRay{light.position, glm::vec3(r * std::cos(phi), r * std::sin(phi), z), light.intensity * (4.0f * kPi / paths), 0.0f};
    }
    if (light.type == LightType::Spot) {
        const float cosTheta = 1.0f - u1 * (1.0f - light.cosOuter);
        const float weight = spotFalloff(cosTheta, light.cosInner, light.cosOuter) * 2.0f * kPi * (1.0f - light.cosOuter) / paths;
        if (weight <= 0.0f) return std::nullopt;
        return LightRay{light.position, aroundAxis(light.direction, cosTheta, phi), light.intensity * weight, 0.0f};
    }
    if (light.type == LightType::Directional) {
        const glm::vec3 origin = f.corner + f.t * (u1 * f.extentT) + f.b * (u2 * f.extentB);
        return LightRay{origin, light.direction, light.intensity * (f.extentT * f.extentB / paths), 0.0f};
    }
    return std::nullopt;
}

// Interleaves the low 16 bits of x and y (x in the even bits).
uint32_t morton2(uint32_t x, uint32_t y) {
    const auto spread = [](uint32_t v) {
        v &= 0xFFFFu;
        v = (v | (v << 8)) & 0x00FF00FFu;
        v = (v | (v << 4)) & 0x0F0F0F0Fu;
        v = (v | (v << 2)) & 0x33333333u;
        v = (v | (v << 1)) & 0x55555555u;
        return v;
    };
    return spread(x) | (spread(y) << 1);
}

}  // namespace

float emittedFlux(const Light& light, const Bounds& sceneBounds) {
    switch (light.type) {
        case LightType::Point: return 4.0f * kPi * meanChannel(light.intensity);
        case LightType::Spot: return spotSolidAngle(light) * meanChannel(light.intensity);
        case LightType::Directional: {
            const Footprint f = footprint(light, sceneBounds);
            return f.extentT * f.extentB * meanChannel(light.intensity);
        }
        case LightType::Vpl: return kPi * meanChannel(light.intensity);
    }
    return 0.0f;
}

InstantRadiosity::InstantRadiosity(const Scene& scene, const EmbreeScene& embree, VplSettings settings)
    : scene_(scene), embree_(embree), settings_(settings) {
    settings_.bounces = std::clamp(settings_.bounces, 1u, 8u);
    for (uint32_t m = 0; m < scene.meshes.size(); ++m) {
        const Mesh& mesh = scene.meshes[m];
        const float le = meanChannel(scene.materials[mesh.material].emission);
        for (uint32_t t = 0; t < mesh.triangleCount(); ++t) {
            const glm::vec3 a = mesh.positions[mesh.indices[3 * t]], b = mesh.positions[mesh.indices[3 * t + 1]],
                            c = mesh.positions[mesh.indices[3 * t + 2]];
            const float area = 0.5f * glm::length(glm::cross(b - a, c - a));
            if (!std::isfinite(area)) continue;
            surfaceArea_ += area;
            if (le > 0.0f && area > 0.0f) {
                // Emissive surfaces emit from both sides (every surface is two-sided), 2*pi*A*Le.
                emitters_.push_back({m, t});
                emissiveFlux_ += 2.0f * kPi * area * le;
                emitterCdf_.push_back(emissiveFlux_);
            }
        }
    }
    for (float& c : emitterCdf_) c /= emissiveFlux_;
    // Share the path budget by emitted flux, at least one path for every light that casts indirect
    // light. Fixed here, not per tick, so a VPL's slot (and id) means the same sample forever. The
    // emissive surfaces count as one more light, after the primary lights.
    const uint32_t totalPaths = settings_.vplCount / settings_.bounces;
    const size_t primaries = std::min<size_t>(scene.lights.size(), kMaxPrimaryLights - 1);
    std::vector<float> flux(primaries + 1, 0.0f);
    for (size_t i = 0; i < primaries; ++i)
        if (scene.lights[i].castsIndirect) flux[i] = emittedFlux(scene.lights[i].light, scene.bounds);
    flux[primaries] = emissiveFlux_;
    const float total = std::accumulate(flux.begin(), flux.end(), 0.0f);
    paths_.assign(flux.size(), 0);
    if (totalPaths > 0 && total > 0.0f) {
        for (size_t i = 0; i < flux.size(); ++i) {
            if (!(flux[i] > 0.0f)) continue;
            const uint32_t share = static_cast<uint32_t>(std::floor(totalPaths * flux[i] / total));
            paths_[i] = std::clamp(share, 1u, kMaxVplSlotsPerLight / settings_.bounces);
        }
    }
    // Each light's emission samples never change (ids and small-motion coherence depend on it), so
    // they are drawn once here, with the order that traces them in coherent packets: paths sorted
    // along a Morton curve over the two emission coordinates. Those map continuously to where a
    // directional light's ray starts and where a point or spot light's ray points, so 16 neighbours
    // in this order leave close together in nearly the same direction (Wald et al. 2001 on packet
    // coherence; what Embree's 16-wide kernel needs to beat 16 single rays).
    samples_.resize(primaries);
    for (size_t i = 0; i < primaries; ++i) {
        const uint32_t paths = paths_[i];
        if (paths == 0) continue;
        PathSamples& ps = samples_[i];
        ps.u.resize(paths);
        std::vector<std::pair<uint32_t, uint32_t>> keyed(paths);
        for (uint32_t p = 0; p < paths; ++p) {
            ps.u[p] = glm::vec2(static_cast<float>(rotatedHalton(0, p, i)), static_cast<float>(rotatedHalton(1, p, i)));
            keyed[p] = {morton2(static_cast<uint32_t>(ps.u[p].x * 65536.0f), static_cast<uint32_t>(ps.u[p].y * 65536.0f)), p};
        }
        std::sort(keyed.begin(), keyed.end());
        ps.order.resize(paths);
        for (uint32_t k = 0; k < paths; ++k) ps.order[k] = keyed[k].second;
    }
    // The irradiance at which a VPL's range ends: fixed from the flux the scene emits as loaded, so
    // ranges do not jump from tick to tick. Mean albedo 0.5 stands in for the unknown reflected
    // fraction; the bias of the cut is measured against the reference (tools/eval).
    const float fairIrradiance = 0.5f * total / std::max(surfaceArea_, 1e-12f) / std::max(1u, settings_.vplCount);
    rangeIrradiance_ = settings_.rangeThreshold * fairIrradiance;
    maxRange_ = 2.0f * scene.bounds.diagonal();
    minRange_ = 1e-4f * scene.bounds.diagonal() + 1e-12f;  // scene-relative: 1e-3 m and 1e4 m scenes alike
}

float InstantRadiosity::vplRange(const glm::vec3& intensity, bool* clamped) const {
    // rangeForThreshold() against the solve's irradiance level, clamped to scene-relative limits (a
    // 1e4 m scene's threshold is tiny in absolute terms; its ranges must not come out short).
    const float peak = std::max({intensity.r, intensity.g, intensity.b, 0.0f});
    const float reach = rangeIrradiance_ > 0.0f ? std::sqrt(peak / rangeIrradiance_) : maxRange_;
    if (clamped) *clamped = !(reach > minRange_);  // the ceiling cuts nothing: it spans the scene
    return std::clamp(std::isfinite(reach) ? reach : maxRange_, minRange_, maxRange_);
}

template <class Emit>
std::vector<Light> InstantRadiosity::tracePaths(uint32_t lightIndex, uint32_t paths, const uint32_t* order, int firstBounceDimension, Emit&& emit,
                                                VplStats* stats) const {
    const auto start = std::chrono::steady_clock::now();
    const uint32_t bounces = settings_.bounces;
    const float eps = embree_.rayEpsilon();
    const float tMax = 4.0f * scene_.bounds.diagonal() + 1.0f;
    const uint64_t seed = lightIndex;
    constexpr uint32_t kPacket = EmbreeScene::kPacketSize;

    std::vector<Light> slots(static_cast<size_t>(paths) * bounces);
    std::vector<uint8_t> used(slots.size(), 0);
    std::atomic<uint64_t> rays{0};
    std::atomic<uint32_t> clamped{0}, lost{0};
    const uint32_t packets = (paths + kPacket - 1) / kPacket;
    const auto tracePackets = [&](const tbb::blocked_range<uint32_t>& range) {
        uint64_t localRays = 0;
        uint32_t localClamped = 0, localLost = 0;
        uint32_t pathOf[kPacket];
        LightRay emitted[kPacket];
        glm::vec3 origins[kPacket], directions[kPacket];
        SurfaceHit hits[kPacket];
        for (uint32_t packet = range.begin(); packet != range.end(); ++packet) {
            int n = 0;
            for (uint32_t k = packet * kPacket; k < std::min(paths, (packet + 1) * kPacket); ++k) {
                const uint32_t p = order ? order[k] : k;
                const std::optional<LightRay> ray = emit(p);
                if (!ray) continue;
                pathOf[n] = p;
                emitted[n] = *ray;
                origins[n] = ray->origin;
                directions[n] = ray->direction;
                ++n;
            }
            // First segments: one packet when they are coherent (sorted samples), single rays when not.
            uint32_t hitMask = 0;
            if (order) {
                hitMask = embree_.intersect16(origins, directions, n, tMax, hits);
            } else {
                for (int i = 0; i < n; ++i) hitMask |= embree_.intersect(origins[i], directions[i], tMax, hits[i]) ? 1u << i : 0u;
            }
            localRays += static_cast<uint64_t>(n);
            for (int i = 0; i < n; ++i) {
                if (!((hitMask >> i) & 1u)) continue;
                const uint32_t p = pathOf[i];
                const LightRay& ray = emitted[i];
                SurfaceHit& hit = hits[i];
                glm::vec3 flux = ray.flux;
                for (uint32_t b = 0;; ++b) {
                    if (b == 0 && ray.range > 0.0f) {
                        // The range window the client applies to direct light applies to what reaches the
                        // first bounce too; 1/d^2 is already in the solid-angle sampling.
                        const float x = hit.distance / ray.range;
                        const float window = glm::clamp(1.0f - x * x * x * x, 0.0f, 1.0f);
                        flux *= window * window;
                    }
                    const glm::vec3 albedo = scene_.materials[hit.material].albedo;
                    flux *= albedo;  // flux reflected at this hit, radiated as a cosine lobe
                    if (!std::isfinite(flux.r + flux.g + flux.b)) {
                        ++localLost;
                        break;
                    }
                    if (glm::all(glm::lessThanEqual(flux, glm::vec3(0.0f)))) break;
                    const size_t slot = static_cast<size_t>(p) * bounces + b;
                    Light& vpl = slots[slot];
                    vpl.id = vplId(lightIndex, static_cast<uint32_t>(slot));
                    vpl.type = LightType::Vpl;
                    vpl.position = hit.position + hit.geometricNormal * eps;
                    vpl.direction = hit.normal;
                    vpl.intensity = flux / kPi;
                    bool rangeClamped = false;
                    vpl.rangeMeters = vplRange(vpl.intensity, &rangeClamped);
                    localClamped += rangeClamped;
                    used[slot] = 1;
                    if (b + 1 == bounces) break;
                    // Cosine-weighted continuation: the diffuse BRDF's cosine cancels the pdf, so the
                    // path weight is just the albedo, already applied above.
                    const int dim = firstBounceDimension + 2 * static_cast<int>(b);
                    const float u1 = static_cast<float>(rotatedHalton(dim, p, seed));
                    const float u2 = static_cast<float>(rotatedHalton(dim + 1, p, seed));
                    const glm::vec3 dir = aroundAxis(hit.normal, std::sqrt(1.0f - u1), 2.0f * kPi * u2);
                    if (glm::dot(dir, hit.geometricNormal) <= 0.0f) break;
                    const glm::vec3 origin = hit.position + hit.geometricNormal * eps;
                    ++localRays;
                    if (!embree_.intersect(origin, dir, tMax, hit)) break;
                }
            }
        }
        rays += localRays;
        clamped += localClamped;
        lost += localLost;
    };
    // A small light (the atrium's wisp: 182 paths, 0.1 ms) runs on the calling thread. Split over
    // TBB's workers it waits for the slowest of them, and on a shared machine one that has just been
    // woken or preempted costs a scheduler quantum: lightwire-server's ticks took 3-13 ms for it.
    if (paths < kMinPathsForParallel) {
        tracePackets(tbb::blocked_range<uint32_t>(0, packets));
    } else {
        tbb::parallel_for(tbb::blocked_range<uint32_t>(0, packets, 4), tracePackets);
    }

    std::vector<Light> out;
    out.reserve(slots.size());
    for (size_t i = 0; i < slots.size(); ++i)
        if (used[i]) out.push_back(slots[i]);
    if (stats) {
        stats->raysTraced += rays.load();
        stats->pathsTraced += paths;
        stats->rangesClamped += clamped.load();
        stats->pathsLost += lost.load();
        stats->milliseconds += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    }
    return out;
}

std::vector<Light> InstantRadiosity::solveLight(uint32_t lightIndex, const Light& light, VplStats* stats) const {
    const uint32_t paths = lightIndex + 1 < paths_.size() ? paths_[lightIndex] : 0;
    if (paths == 0) return {};
    const float range = light.isLocal() ? light.rangeMeters : 0.0f;
    const Footprint f = light.type == LightType::Directional ? footprint(light, scene_.bounds) : Footprint{};
    const PathSamples& ps = samples_[lightIndex];
    // A packet of 16 spans 16/paths of the light's emission: with few paths its rays diverge and the
    // packet kernel costs more than single rays (the atrium's 118-path wisp: radiosity_bench).
    const uint32_t* order = paths >= kMinPathsForPackets ? ps.order.data() : nullptr;
    return tracePaths(lightIndex, paths, order, 2, [&](uint32_t p) -> std::optional<LightRay> {
        auto ray = sampleLight(light, paths, ps.u[p].x, ps.u[p].y, f);
        if (ray) ray->range = range;
        return ray;
    }, stats);
}

std::vector<Light> InstantRadiosity::solveEmissive(VplStats* stats) const {
    const uint32_t paths = paths_.empty() ? 0 : paths_.back();
    if (paths == 0 || emitters_.empty()) return {};
    const uint32_t lightIndex = emissiveLightIndex();
    const float eps = embree_.rayEpsilon();
    // Sample triangles by area * emission (one dimension, its remainder picks the side), a uniform
    // point on the triangle and a cosine direction: each path then carries the same flux.
    const uint64_t seed = lightIndex;
    // Sampled triangles are scattered over the scene: no coherent order, single rays.
    return tracePaths(lightIndex, paths, nullptr, 5, [&](uint32_t p) -> std::optional<LightRay> {
        const float u = static_cast<float>(rotatedHalton(0, p, seed));
        const size_t k = std::min<size_t>(std::lower_bound(emitterCdf_.begin(), emitterCdf_.end(), u) - emitterCdf_.begin(), emitters_.size() - 1);
        const float lo = k ? emitterCdf_[k - 1] : 0.0f;
        const float within = (u - lo) / std::max(emitterCdf_[k] - lo, 1e-30f);
        const float side = within < 0.5f ? 1.0f : -1.0f;
        const Mesh& mesh = scene_.meshes[emitters_[k].mesh];
        const uint32_t t = emitters_[k].triangle;
        const glm::vec3 a = mesh.positions[mesh.indices[3 * t]], b = mesh.positions[mesh.indices[3 * t + 1]],
                        c = mesh.positions[mesh.indices[3 * t + 2]];
        float s = static_cast<float>(rotatedHalton(1, p, seed)), r = static_cast<float>(rotatedHalton(2, p, seed));
        if (s + r > 1.0f) s = 1.0f - s, r = 1.0f - r;
        const glm::vec3 n = side * glm::normalize(glm::cross(b - a, c - a));
        const glm::vec3 point = a + s * (b - a) + r * (c - a);
        const glm::vec3 dir = aroundAxis(n, std::sqrt(1.0f - static_cast<float>(rotatedHalton(3, p, seed))),
                                         2.0f * kPi * static_cast<float>(rotatedHalton(4, p, seed)));
        // Per-channel flux: the chosen triangle's emission scaled to the sampling weight.
        const glm::vec3 le = scene_.materials[mesh.material].emission;
        const glm::vec3 flux = le * (emissiveFlux_ / std::max(meanChannel(le), 1e-30f) / static_cast<float>(paths));
        return LightRay{point + n * eps, dir, flux, 0.0f};
    }, stats);
}

std::vector<Light> InstantRadiosity::rescaled(const std::vector<Light>& vpls, const glm::vec3& ratio) const {
    std::vector<Light> out = vpls;
    for (Light& v : out) {
        v.intensity *= ratio;
        v.rangeMeters = vplRange(v.intensity, nullptr);
    }
    return out;
}

std::vector<Light> InstantRadiosity::solve(const std::vector<Light>& lights, VplStats* stats) const {
    std::vector<std::vector<Light>> perLight;
    perLight.reserve(lights.size() + 1);
    size_t total = 0;
    for (uint32_t i = 0; i < lights.size(); ++i) total += perLight.emplace_back(solveLight(i, lights[i], stats)).size();
    total += perLight.emplace_back(solveEmissive(stats)).size();
    std::vector<Light> all;
    all.reserve(total);
    for (const auto& v : perLight) all.insert(all.end(), v.begin(), v.end());
    return all;
}

}  // namespace lw

#include "server/reference/path_tracer.h"

#include <algorithm>
#include <atomic>
#include <cmath>

#include <tbb/blocked_range2d.h>
#include <tbb/parallel_for.h>

#include "server/low_discrepancy.h"
#include "server/orthonormal_basis.h"

namespace lw::reference {

constexpr float kPi = 3.14159265358979f;
constexpr int kTile = 16;
// Gather rays of the client-model mode step through at most this many surfaces; the atrium's
// deepest line of sight crosses ~20.
constexpr int kMaxLayers = 64;

namespace {

float maxChannel(const glm::vec3& c) { return std::max({c.r, c.g, c.b}); }
float meanChannel(const glm::vec3& c) { return (c.r + c.g + c.b) / 3.0f; }
bool finite(const glm::vec3& c) { return std::isfinite(c.r) && std::isfinite(c.g) && std::isfinite(c.b); }

// Cosine-weighted direction around unit `n` (Malley's method): pdf = cos(theta) / pi, which the
// diffuse BRDF albedo/pi times cos(theta) cancels to a path weight of `albedo`.
glm::vec3 cosineSample(const glm::vec3& n, float u1, float u2) {
    glm::vec3 t, b;
    orthonormalBasis(n, t, b);
    const float r = std::sqrt(u1);
    const float phi = 2.0f * kPi * u2;
    const float z = std::sqrt(std::max(0.0f, 1.0f - u1));
    return glm::normalize(t * (r * std::cos(phi)) + b * (r * std::sin(phi)) + n * z);
}

}  // namespace

// PCG32 (O'Neill 2014): small state, one stream per (pixel, sample), so images do not depend on
// how TBB schedules tiles.
struct PathTracer::Rng {
    uint64_t state;
    uint64_t rays = 0;
    uint64_t nonFinite = 0;
    explicit Rng(uint64_t seed) : state(mix64(seed)) {}
    uint32_t next() {
        const uint64_t old = state;
        state = old * 6364136223846793005ull + 1442695040888963407ull;
        const uint32_t xorshifted = static_cast<uint32_t>(((old >> 18u) ^ old) >> 27u);
        const uint32_t rot = static_cast<uint32_t>(old >> 59u);
        return (xorshifted >> rot) | (xorshifted << ((32u - rot) & 31u));
    }
    float uniform() { return static_cast<float>(next() >> 8) * 0x1.0p-24f; }  // [0, 1)
};

Image Accumulator::mean() const {
    Image img(width, height);
    const double inv = samples ? 1.0 / samples : 0.0;
    for (size_t i = 0; i < sum.size(); ++i) img.pixels[i] = glm::vec3(sum[i] * inv);
    return img;
}

PathTracer::PathTracer(const Scene& scene, const EmbreeScene& embree, std::vector<Light> lights, const Camera& camera,
                       RenderSettings settings)
    : scene_(scene), embree_(embree), lights_(std::move(lights)), settings_(settings) {
    settings_.width = std::max(1, settings_.width);
    settings_.height = std::max(1, settings_.height);
    settings_.maxBounces = std::max(1u, settings_.maxBounces);
    cameraPosition_ = camera.position;
    worldFromView_ = glm::transpose(glm::mat3(camera.viewFromWorld()));  // rotation part: inverse = transpose
    tanHalfFov_ = std::tan(0.5f * camera.yfovRadians);
    aspect_ = static_cast<float>(settings_.width) / static_cast<float>(settings_.height);
    const float diagonal = std::max(scene.bounds.diagonal(), 1e-12f);
    primaryMinDistance_ = settings_.primaryMinDistanceFraction * diagonal;
    tMax_ = 4.0f * diagonal + 1.0f;
    eps_ = embree.rayEpsilon();

    // Emissive triangles, chosen for next-event estimation by area * mean emitted radiance.
    float total = 0.0f;
    for (uint32_t m = 0; m < scene.meshes.size(); ++m) {
        const Mesh& mesh = scene.meshes[m];
        const glm::vec3 le = scene.materials[mesh.material].emission;
        if (meanChannel(le) <= 0.0f) continue;
        for (uint32_t t = 0; t < mesh.triangleCount(); ++t) {
            const glm::vec3 a = mesh.positions[mesh.indices[3 * t]], b = mesh.positions[mesh.indices[3 * t + 1]],
                            c = mesh.positions[mesh.indices[3 * t + 2]];
            const float area = 0.5f * glm::length(glm::cross(b - a, c - a));
            if (!(area > 0.0f) || !std::isfinite(area)) continue;  // zero-area triangles emit nothing
            emitters_.push_back({m, t, area});
            total += area * meanChannel(le);
            emitterCdf_.push_back(total);
            // Emissive surfaces emit from both sides, as every surface is two-sided (embree_scene.h).
            emissiveFlux_ += 2.0f * kPi * area * meanChannel(le);
        }
    }
    for (float& c : emitterCdf_) c /= total;
}

glm::vec3 PathTracer::directLight(const SurfaceHit& hit, bool shadows, Rng& rng) const {
    const glm::vec3 origin = hit.position + hit.geometricNormal * eps_;
    glm::vec3 e(0.0f);
    for (const Light& light : lights_) {
        const glm::vec3 irr = irradianceAt(light, hit.position, hit.normal, primaryMinDistance_);
        if (maxChannel(irr) <= 0.0f) continue;
        if (shadows) {
            ++rng.rays;
            if (light.type == LightType::Directional) {
                if (!embree_.visible(origin, -light.direction, 0.0f, tMax_)) continue;
            } else {
                const glm::vec3 toLight = light.position - origin;
                const float d = glm::length(toLight);
                if (d > eps_ && !embree_.visible(origin, toLight / d, 0.0f, d - eps_)) continue;
            }
        }
        e += irr;
    }
    if (!emitters_.empty()) {
        // One area sample over all emissive triangles.
        const float u = rng.uniform();
        const size_t k = std::min<size_t>(std::lower_bound(emitterCdf_.begin(), emitterCdf_.end(), u) - emitterCdf_.begin(),
                                          emitters_.size() - 1);
        const EmissiveTriangle& tri = emitters_[k];
        const Mesh& mesh = scene_.meshes[tri.mesh];
        const glm::vec3 a = mesh.positions[mesh.indices[3 * tri.triangle]], b = mesh.positions[mesh.indices[3 * tri.triangle + 1]],
                        c = mesh.positions[mesh.indices[3 * tri.triangle + 2]];
        float s = rng.uniform(), t = rng.uniform();
        if (s + t > 1.0f) s = 1.0f - s, t = 1.0f - t;
        const glm::vec3 y = a + s * (b - a) + t * (c - a);
        const glm::vec3 ny = glm::normalize(glm::cross(b - a, c - a));
        const glm::vec3 toY = y - hit.position;
        const float d = glm::length(toY);
        if (d > 0.0f) {
            const glm::vec3 l = toY / d;
            const float cosX = glm::dot(hit.normal, l);
            const float cosY = std::abs(glm::dot(ny, l));
            const float pA = (emitterCdf_[k] - (k ? emitterCdf_[k - 1] : 0.0f)) / tri.area;
            const float dc = std::max(d, primaryMinDistance_);
            if (cosX > 0.0f && cosY > 0.0f && pA > 0.0f) {
                bool seen = true;
                if (shadows) {
                    ++rng.rays;
                    seen = embree_.visible(origin, glm::normalize(y - origin), 0.0f, std::max(0.0f, glm::length(y - origin) * (1.0f - 1e-4f) - eps_));
                }
                if (seen) e += scene_.materials[mesh.material].emission * (cosX * cosY / (dc * dc * pA));
            }
        }
    }
    return e;
}

glm::vec3 PathTracer::reflected(const SurfaceHit& first, uint32_t vertex, Rng& rng) const {
    glm::vec3 radiance(0.0f), throughput(1.0f);
    SurfaceHit hit = first;
    for (uint32_t v = vertex;; ++v) {
        const glm::vec3 albedo = scene_.materials[hit.material].albedo;
        if (maxChannel(albedo) <= 0.0f) break;
        if (v > 1 || settings_.direct)
            radiance += throughput * albedo / kPi * directLight(hit, v > 1 || settings_.finalVisibility, rng);
        if (v >= settings_.maxBounces || (v == 1 && !settings_.indirect)) break;
        throughput *= albedo;
        if (v >= settings_.rouletteAfter) {
            const float q = std::min(1.0f, maxChannel(throughput));
            if (rng.uniform() >= q) break;
            throughput /= q;
        }
        const float u1 = rng.uniform(), u2 = rng.uniform();
        const glm::vec3 dir = cosineSample(hit.normal, u1, u2);
        if (glm::dot(dir, hit.geometricNormal) <= 0.0f) break;  // below the true surface: no light
        glm::vec3 origin = hit.position + hit.geometricNormal * eps_;
        if (v == 1 && !settings_.finalVisibility) {
            // Client model: every surface along the gather ray sends its reflected light to the
            // visible point, as an unshadowed VPL at each of them would (forward.frag). The light
            // that reaches those surfaces is traced with full visibility, as the server does.
            glm::vec3 sum(0.0f);
            for (int layer = 0; layer < kMaxLayers; ++layer) {
                SurfaceHit y;
                ++rng.rays;
                if (!embree_.intersect(origin, dir, tMax_, y)) break;
                sum += reflected(y, 2, rng);
                origin = y.position - y.geometricNormal * eps_ + dir * eps_;
            }
            radiance += throughput * sum;
            break;
        }
        SurfaceHit next;
        ++rng.rays;
        if (!embree_.intersect(origin, dir, tMax_, next)) break;
        hit = next;
    }
    return radiance;
}

glm::vec3 PathTracer::trace(float x, float y, Rng& rng) const {
    const float ndcX = 2.0f * x / settings_.width - 1.0f;
    const float ndcY = 1.0f - 2.0f * y / settings_.height;
    const glm::vec3 dir = glm::normalize(worldFromView_ * glm::vec3(ndcX * tanHalfFov_ * aspect_, ndcY * tanHalfFov_, -1.0f));
    SurfaceHit hit;
    ++rng.rays;
    if (!embree_.intersect(cameraPosition_, dir, tMax_, hit)) return glm::vec3(0.0f);
    glm::vec3 l = reflected(hit, 1, rng);
    if (settings_.showEmission && settings_.direct) l += scene_.materials[hit.material].emission;
    // A non-finite sample would poison the pixel forever: it counts as black, and is counted.
    if (finite(l)) return l;
    ++rng.nonFinite;
    return glm::vec3(0.0f);
}

glm::vec3 PathTracer::samplePixel(float x, float y, uint64_t sampleIndex) const {
    Rng rng(mix64(settings_.seed) ^ mix64(static_cast<uint64_t>(x * 4096.0f) * 65537ull + static_cast<uint64_t>(y * 4096.0f)) ^ mix64(sampleIndex + 1));
    return trace(x, y, rng);
}

void PathTracer::renderPass(Accumulator& acc, uint32_t spp) const {
    if (acc.width != settings_.width || acc.height != settings_.height) {
        acc.width = settings_.width;
        acc.height = settings_.height;
        acc.samples = 0;
        acc.sum.assign(static_cast<size_t>(acc.width) * acc.height, glm::dvec3(0.0));
    }
    std::atomic<uint64_t> rays{0}, nonFinite{0};
    tbb::parallel_for(tbb::blocked_range2d<int>(0, acc.height, kTile, 0, acc.width, kTile), [&](const tbb::blocked_range2d<int>& r) {
        uint64_t localRays = 0, localNonFinite = 0;
        for (int py = r.rows().begin(); py != r.rows().end(); ++py) {
            for (int px = r.cols().begin(); px != r.cols().end(); ++px) {
                glm::dvec3 sum(0.0);
                for (uint32_t s = 0; s < spp; ++s) {
                    const uint64_t index = acc.samples + s;
                    float jx = 0.5f, jy = 0.5f;
                    if (!settings_.pixelCenters) {
                        Rng j(mix64(settings_.seed + 0x51ED27ull) ^ mix64((static_cast<uint64_t>(py) << 32 | static_cast<uint32_t>(px)) + index * 0x1000193ull));
                        jx = j.uniform();
                        jy = j.uniform();
                    }
                    Rng rng(mix64(settings_.seed) ^ mix64((static_cast<uint64_t>(py) << 32 | static_cast<uint32_t>(px)) ^ mix64(index + 1)));
                    sum += glm::dvec3(trace(px + jx, py + jy, rng));
                    localRays += rng.rays;
                    localNonFinite += rng.nonFinite;
                }
                acc.sum[static_cast<size_t>(py) * acc.width + px] += sum;
            }
        }
        rays += localRays;
        nonFinite += localNonFinite;
    });
    acc.samples += spp;
    rays_ += rays.load();
    nonFinite_ += nonFinite.load();
    paths_ += static_cast<uint64_t>(acc.width) * acc.height * spp;
}

double relativeMse(const Image& image, const Image& reference, double epsilon) {
    if (image.width != reference.width || image.height != reference.height || image.pixels.empty()) return INFINITY;
    double sum = 0.0;
    for (size_t i = 0; i < image.pixels.size(); ++i) {
        for (int c = 0; c < 3; ++c) {
            const double x = image.pixels[i][c], r = reference.pixels[i][c];
            const double d = (std::isfinite(x) ? x : 1e30) - r;
            sum += d * d / (r * r + epsilon);
        }
    }
    return sum / (3.0 * image.pixels.size());
}

}  // namespace lw::reference

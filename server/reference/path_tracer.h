#pragma once
// The reference renderer: a CPU path tracer on the server's EmbreeScene with the same materials
// (diffuse albedo, emission) and the same light model (shared/light.h), the ground truth for every
// error figure (DESIGN.md "Error, run time, numerics"). Next-event estimation towards every primary
// light and emissive triangle, cosine-sampled diffuse bounces, Russian roulette.
//
// Besides the physically complete estimate it renders "what the client computes, without the
// client's approximations" (`finalVisibility = false`): the client shades every light with no
// visibility test, so the light that reaches a visible point over its last segment is summed over
// every surface behind every other one. Comparing the client with that mode isolates what instant
// radiosity approximates (VPL count, range cut, 1/d^2 clamp) from the missing shadows.
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "server/embree_scene.h"
#include "shared/image.h"
#include "shared/light.h"
#include "shared/scene.h"

namespace lw::reference {

struct RenderSettings {
    int width = 256;
    int height = 192;
    // Surface interactions whose light counts: 1 = direct light only, 2 = one indirect bounce (what
    // one-bounce VPLs approximate), ... Paths also end by Russian roulette.
    uint32_t maxBounces = 16;
    bool direct = true;    // light reaching the visible point straight from a light (and visible emission)
    bool indirect = true;  // light reaching the visible point after at least one bounce
    // false: the client's model, no visibility on the last segment towards the visible point (above).
    bool finalVisibility = true;
    bool showEmission = true;  // emission of surfaces seen by the camera (the client draws none)
    bool pixelCenters = false;  // one ray through each pixel centre, as the rasteriser samples
    uint32_t rouletteAfter = 3;  // bounces before Russian roulette starts
    // The 1/d^2 clamp of primary lights, as a fraction of the scene diagonal: the clients' value.
    float primaryMinDistanceFraction = kPrimaryMinDistanceFraction;
    uint64_t seed = 1;
};

// Radiance sums per pixel over the passes rendered so far.
struct Accumulator {
    int width = 0;
    int height = 0;
    uint32_t samples = 0;  // per pixel
    std::vector<glm::dvec3> sum;
    Image mean() const;
};

class PathTracer {
public:
    // `lights` are the primary lights at the time rendered (Scene::lightsAt); every one is shaded,
    // whatever its castsIndirect flag says (that flag only saves the server VPLs).
    PathTracer(const Scene& scene, const EmbreeScene& embree, std::vector<Light> lights, const Camera& camera, RenderSettings settings);

    // Adds `spp` samples to every pixel of `acc` (TBB over 16x16 tiles). Deterministic for a given
    // seed and pass index, whatever the thread count.
    void renderPass(Accumulator& acc, uint32_t spp) const;
    // One sample of the radiance through continuous pixel coordinates (x, y) from the top left.
    glm::vec3 samplePixel(float x, float y, uint64_t sampleIndex) const;

    uint64_t pathsTraced() const { return paths_; }
    uint64_t raysTraced() const { return rays_; }
    // Samples that came out NaN or Inf and were counted as black: 0 unless something breaks down.
    uint64_t nonFiniteSamples() const { return nonFinite_; }
    const RenderSettings& settings() const { return settings_; }
    float emissiveFlux() const { return emissiveFlux_; }

private:
    struct Rng;
    struct EmissiveTriangle {
        uint32_t mesh, triangle;
        float area;
    };
    glm::vec3 trace(float x, float y, Rng& rng) const;
    glm::vec3 directLight(const SurfaceHit& hit, bool shadows, Rng& rng) const;
    // Radiance leaving `hit` back along the ray that found it (reflected light only), with
    // `vertex` = the index of that interaction along the camera path (1 = the visible point).
    glm::vec3 reflected(const SurfaceHit& hit, uint32_t vertex, Rng& rng) const;

    const Scene& scene_;
    const EmbreeScene& embree_;
    std::vector<Light> lights_;
    RenderSettings settings_;
    glm::vec3 cameraPosition_;
    glm::mat3 worldFromView_;
    float tanHalfFov_, aspect_;
    float primaryMinDistance_, tMax_, eps_;
    std::vector<EmissiveTriangle> emitters_;
    std::vector<float> emitterCdf_;  // by area * mean emission
    float emissiveFlux_ = 0.0f;      // [W], both sides
    mutable uint64_t paths_ = 0, rays_ = 0, nonFinite_ = 0;
};

// Relative mean squared error of `image` against `reference`, averaged over pixels and channels:
// (x - r)^2 / (r^2 + epsilon), the usual form that keeps dark pixels from dominating.
double relativeMse(const Image& image, const Image& reference, double epsilon = 1e-2);

}  // namespace lw::reference

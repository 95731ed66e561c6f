#pragma once
// Multiple scattering in a homogeneous medium: a volumetric path tracer, the reference for the
// participating-media passes beyond single scattering (issue 7; thesis §3.2, Paper III, whose LPV
// approximates exactly this). It estimates the in-scattered radiance L_a of the spot lights marked
// castsVolumetricShadows along each view ray up to the first surface, the same quantity as
// media_single_scattering.h and client/media (a frame adds the surface's own radiance attenuated by
// exp(-beta t) to it), now over paths that scatter any number of times in the medium and, where asked,
// bounce off the scene's diffuse surfaces in between.
//
// Light model as in media_single_scattering.h (shared/medium.h): the medium's Henyey-Greenstein phase
// (isotropic at g = 0) with shared/medium.h's angle convention, hard cone at cosOuter, 1/d^2 cut at
// the range sphere with d clamped to kAirlightMinDistanceMeters, no range window, so that
// maxScatterEvents = 1 is an unbiased Monte Carlo twin of the closed-form single scattering
// (tests/media check it, for g = 0 and g = 0.6) and the difference between the two references is the multiple scattering an
// LPV must add.
//
// Estimator: free-flight distances sampled from the channel-averaged exponential
// p(t) = 1/3 sum_c beta_c exp(-beta_c t) (one-sample MIS over the colour channels, so a non-grey medium
// stays unbiased), next-event estimation towards the light at every scattering vertex and diffuse
// surface vertex (shadow rays through Embree, transmittance exp(-beta d), the phase at the vertex),
// phase sampling of scattered directions (uniform at g = 0, else sampleHenyeyGreenstein: pdf = phase),
// cosine-weighted diffuse bounces, Russian roulette after three scattering events.
#include <cstdint>

#include "server/embree_scene.h"
#include "shared/image.h"
#include "shared/scene.h"

namespace lw::reference {

// Which surface vertices a path may have between its medium events.
enum class SurfacePaths : uint8_t {
    None,        // surfaces end paths: light scattered in the medium only (an LPV seeded by single scattering)
    DirectOnly,  // a surface takes the light arriving straight from the spot and ends the path: one diffuse
                 // bounce of direct light, what a reflective shadow map seeds an LPV with (thesis §3.2)
    All,         // any number of diffuse bounces, of any light
};

struct MediaPathSettings {
    int width = 160;
    int height = 120;
    uint32_t samplesPerPixel = 64;
    uint32_t maxScatterEvents = 64;  // medium vertices per path; 1 = single scattering
    SurfacePaths surfaces = SurfacePaths::All;
    uint64_t seed = 1;
};

// Rays through pixel centres (row 0 at the top), as media_single_scattering.h. Empty image (0 x 0)
// without a medium. TBB over rows; deterministic for a given seed.
Image renderMediaPaths(const Scene& scene, const EmbreeScene& embree, const std::vector<Light>& lights, const Camera& camera,
                       const MediaPathSettings& settings);

// One path's estimate of L_a along origin + t direction, t in [0, first surface); `sampleKey` picks the
// random sequence.
glm::dvec3 mediaPathSample(const Scene& scene, const EmbreeScene& embree, const std::vector<Light>& lights,
                           const glm::dvec3& origin, const glm::dvec3& direction, const MediaPathSettings& settings,
                           uint64_t sampleKey);

}  // namespace lw::reference

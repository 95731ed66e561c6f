#pragma once
// Converged single scattering in a homogeneous medium with exact (ray-traced) volumetric shadows: the
// reference for the participating-media passes (issue 7; thesis §3.1, Paper II). It computes the same
// quantity as client/media's VolumetricRenderer, the airlight L_a of every spot light marked
// castsVolumetricShadows along each view ray up to the first surface, under the same light model
// (shared/medium.h: hard cone at cosOuter, 1/d^2 cut at the range sphere, no range window), so that the
// error of a GPU image against it is what the GPU method approximates: the shadow map's discretisation,
// for ray marching the sampling along the ray, and for the light volume (isotropic by construction,
// Paper II) the medium's anisotropy. The phase is the medium's Henyey-Greenstein one (the angle
// convention of shared/medium.h); isotropic media take the closed form unchanged, anisotropic ones
// airlightPointWithPhase on every lit stretch.
//
// Per view ray, the lit candidates (spotIntervals) are cut into `strata` pieces of equal angle seen
// from the light (t = tc + h tan(gamma): equiangular strata, Kulla and Fajardo 2012, which put pieces
// where 1/d^2 concentrates the integrand). Visibility of the light, traced with Embree against the
// scene's triangles, is probed at each piece's ends and at one jittered point inside it; where two
// neighbouring probes disagree, bisection finds the shadow boundary, and every lit stretch between
// boundaries adds its closed-form unshadowed airlight (airlightIntegral, times the phase). What is left
// is a blocker that enters and leaves between two probes (thinner than half a piece seen from the
// light), which falls away as the strata grow; the tool reports the difference to a run at a quarter of
// the strata.
#include <cstdint>

#include "server/embree_scene.h"
#include "shared/image.h"
#include "shared/scene.h"

namespace lw::reference {

struct SingleScatteringSettings {
    int width = 160;
    int height = 120;
    int strata = 1024;  // per lit interval of each view ray and light
    uint64_t seed = 1;
};

// Rays through pixel centres (row 0 at the top), as the rasteriser and the ray marcher sample.
// Empty image (0 x 0) when the scene has no medium. TBB over rows; deterministic for a given seed.
Image renderSingleScattering(const Scene& scene, const EmbreeScene& embree, const std::vector<Light>& lights,
                             const Camera& camera, const SingleScatteringSettings& settings);

// One view ray: the airlight of the volumetric spot lights along [0, tMax) of origin + t direction.
glm::dvec3 singleScatteringAlongRay(const Scene& scene, const EmbreeScene& embree, const std::vector<Light>& lights,
                                    const glm::dvec3& origin, const glm::dvec3& direction, double tMax, int strata,
                                    uint64_t seed);

}  // namespace lw::reference

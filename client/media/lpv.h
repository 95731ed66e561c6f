#pragma once
// Multiple scattering with a light propagation volume on desktop GL 4.5 compute (issue 7; thesis §3.2,
// Paper III, after Kaplanyan and Dachsbacher 2010). A grid of cubic cells over the scene bounds (grown
// to take in the volumetric lights, whose nearby medium scatters most, and the scene's camera and
// camera-path keys, whose view rays the gather marches from the eye through the medium) holds,
// per cell and colour channel, 2-band SH (4 coefficients) of the light that has scattered at least once:
//
//   Seed       per volumetric spot light: single scattering in each cell, sigma_s I exp(-beta d) / d^2
//              with the light's shadow map (lpv_seed.comp), injected isotropically
//   Propagate  N steps of length h (one cell) of a positive, energy-non-increasing kinetic transport
//              with exponential absorption/scattering (lpv_propagate.comp), consistent with the
//              transport equation (below); every step's state is summed into the accumulated volume
//   Gather     ray march of the accumulated volume along view rays: multiple scattering in the medium
//              (lpv_gather.frag), added like the single-scattering passes; its lookups interpolate
//              only between cells on the view ray's side of the blockers (below)
//
// Units. One step is the time light needs to cross a cell, h / c. Seeds are power per volume [W/m^3];
// after the steps the fluence is phi = h * sum_k E_k [W/m^2], E the state's energy 2 sqrt(pi) band 0.
// Single scattering itself (light scattered once, seen directly) stays with the light volumes
// (volumetric_renderer.h); the gather adds only the light that scatters a second or later time.
//
// Streaming (lpv_propagate.comp): the flux through each face is the sender's SH integrated over that
// face's sixth of the sphere (LpvFaceConstants a, b), clamped at 0 and scaled so a cell never sends
// more than it holds; it arrives in the neighbour along the face normal with band 0 phi / (2 sqrt(pi))
// and band 1 phi / (2 b). That band-1 factor makes the step consistent with the radiative transfer
// equation (thesis §3): a uniform radiance field does not change under transport (w . grad L = 0), and
// the six fluxes of a uniform field with band 1 v carry back (1 / (2 b)) (2 b v) = v. The original LPV's
// clamped-cosine lobe, band 1 phi / sqrt(3 pi), carries back only 0.55 v: every step would take 45 % of
// the net flux out of the light, a scattering of -ln(0.55) / h = 0.6 / h per metre that the medium
// does not have (6x the fog hall's beta at h = 1 m, 12x at 0.5 m), so free flight would become a random
// walk whose mean free path is the cell size, and the converged fluence in a thin medium would grow
// without bound as the grid is refined. With 1 / (2 b), for small anisotropy, the step is the
// Lax-Friedrichs scheme of the 2-band (P1) moment equations: waves travel at c / sqrt(3) for a step of
// h / c, and the diffusion limit's coefficient 1 / (3 beta) comes out (lpvStreamRate below). One face's
// arrival alone is more directional than a non-negative radiance can be (band 1 / band 0 = 2.08 > sqrt 3);
// only the sum over the faces stands for the radiance, and the face fluxes are clamped at 0, so the
// step stays positive and never creates energy.
//
// Stiff media (beta h >> 1): the step is exact for absorption over a path of length h, whatever the
// direction (exp(-sigma_a h) on band 0), and isotropic scattering decays band 1 by exp(-beta h) while
// band 0 keeps the energy; both factors lie in [0, 1] for any beta h, where the explicit Euler step's
// 1 - beta h leaves [-1, 1] at beta h > 2. A share s of each cell's light moves to the neighbours per
// step and the rest stays, s chosen so the step's diffusion coefficient is the radiative transfer
// equation's diffusion limit 1 / (3 beta) (lpvStreamRate): s -> 2 / (beta h) in stiff cells, where the
// random walk on the grid has per-axis variance s h^2 / 3 per step of length h, and s -> 1 in thin ones.
// Without it the scheme would diffuse as if the mean free path were h, however dense the medium
// (tests/media check the point-source falloff).
//
// Fuzzy blockers: scene triangles voxelised once on the CPU into occlusion volumes on the cell faces,
// one per direction of the flux: per cell and axis, the share of the face towards the next cell along
// that axis that surfaces facing the oncoming light cover (their area projected on the face, over h^2,
// clamped to 1), and the back faces of single-sided sheets, which light also reaches; that share of the
// flux crossing the face in that direction is removed. A closed object stops light once, at its near
// side (lpv.cpp says why counting both sides made the blockers depend on the resolution). Surfaces do
// not reflect the LPV's own light: the bounce they give is the one the RSM seed below carries (one
// diffuse bounce of the spot light, as in Paper III). A covered face takes the light that meets a
// wall, the cosine-weighted hemisphere (phi / 4 per unit area and time, Marshak's partial current),
// not the open face's sixth of the sphere (phi / 6), which kept a third of it in the medium beside the
// walls (lpv_propagate.comp); the border faces of the grid are voxelised too, so a wall on the border
// takes its light as well. The gather does not interpolate across covered faces: trilinear lookups
// read up to a cell past a wall, the light on its other side (lpv_gather.frag).
//
// Thin media (the fog hall, beta 0.1 / m). Measured against the path tracer (media_eval; a split of
// its paths by where the light first scatters, and a Monte Carlo estimate of the fluence per cell):
// the walls hold (with the window closed, the light scattered outside the hall puts 3-7 % of what it
// puts in through the window into the hall's cells), and the light scattered outside the hall that
// comes in through the window is 0.28 of the hall's multiple scattering in the reference, 0.34 (16^3)
// and 0.25 (32^3) in the LPV. What remains is 2-band light in a thin medium: it cannot stream like a
// beam (a beam sends half its light to the side faces every step), so light lingers; the fluence is
// 1.2-1.4x the Monte Carlo estimate's in the middle of the hall and 1.4-1.7x within half a metre of its
// walls (tests/media: ThinMediumFluenceDoesNotGrowWithResolution, ThinHallMatchesPathTracer).
//
// Surface bounce (thesis §3.2, Paper III, Kaplanyan and Dachsbacher 2010): per volumetric spot light a
// reflective shadow map from the light's shadow-map frustum (its clip transform, at its own, smaller
// resolution rsmSize: the LPV needs only a few texels per cell, and a 1024^2 shadow map would be 64x
// the injection work of 128^2) with world position, normal and reflected flux
// albedo * incident flux per texel (lpv_rsm.frag); each texel injected as a clamped-cosine lobe about
// its normal into the cell half a cell in front of it (lpv_inject.vert), before the propagation.
// Indirect light on surfaces (lpv_surface.frag) samples the accumulated volume's irradiance half a
// cell in front of each visible surface point, damped against self-illumination. The scene decides:
// without a medium, create() returns null and allocates nothing.
#include <memory>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "client/gl/gl_objects.h"
#include "client/media/volumetric_renderer.h"
#include "shared/scene.h"

namespace lw::media {

enum class LpvIntegrator {
    Exponential,    // exp(-sigma_a h), exp(-beta h), diffusion-rate streaming, band-1 arrival 1 / (2 b): the method
    NaiveExplicit,  // 1 - sigma_a h, 1 - beta h, full linear streaming, clamped-cosine arrival: the unstable
                    // baseline tests compare to
};

struct LpvSettings {
    int resolution = 32;         // cells along the longest side of the bounds (Paper III: 32^3)
    int iterations = 8;          // propagation steps (Paper III: 8 at 32^3)
    int seedSamplesPerAxis = 2;  // stratified samples per cell and axis for the single-scattering seed
    int gatherSteps = 64;        // ray-march samples per view ray
    bool rsmSeed = true;         // seed the surface bounce from reflective shadow maps (update())
    int rsmSize = 128;           // RSM texels per side
    LpvIntegrator integrator = LpvIntegrator::Exponential;
};

class LightPropagationVolume {
public:
    // Null with `error` empty when the scene has no medium (nothing allocated); null with `error` set
    // on a bad setting or a shader that fails. Needs a current desktop GL 4.5 core context.
    static std::unique_ptr<LightPropagationVolume> create(const Scene& scene, const LpvSettings& settings,
                                                          std::string& error);
    ~LightPropagationVolume();
    LightPropagationVolume(const LightPropagationVolume&) = delete;
    LightPropagationVolume& operator=(const LightPropagationVolume&) = delete;

    // Zeroes the state and the accumulated volume.
    void clear();
    // Adds every volumetric light's single scattering (needs `volumes.renderShadowMaps` first).
    void seedSingleScattering(const VolumetricRenderer& volumes);
    // Adds `powerWatts` per channel, scattered isotropically in the cell containing `position` (tests).
    void seedPoint(const glm::vec3& position, const glm::vec3& powerWatts);
    // Renders every volumetric light's reflective shadow map (needs `volumes.renderShadowMaps` first: the
    // RSM uses the light's state and clip transform from there).
    void renderReflectiveShadowMaps(const VolumetricRenderer& volumes);
    // Adds every RSM texel's reflected flux as a cosine lobe (needs renderReflectiveShadowMaps first).
    void seedSurfaceBounce();
    // `steps` propagation steps, each added into the accumulated volume.
    void propagate(int steps);
    // clear + seedSingleScattering + (settings.rsmSeed: renderReflectiveShadowMaps + seedSurfaceBounce)
    // + propagate(settings.iterations).
    void update(const VolumetricRenderer& volumes);
    // Adds the diffuse indirect light the LPV gives the visible surfaces, attenuated to the eye, into
    // colour attachment 0 of `targetFramebuffer` (RGBA32F); needs `volumes.renderSceneDistance` for this
    // camera and size first.
    void renderSurfaceIndirect(const VolumetricRenderer& volumes, const Camera& camera, GLuint targetFramebuffer,
                               int width, int height);
    // Adds the multiple scattering in the medium into colour attachment 0 of `targetFramebuffer`
    // (RGBA32F); needs `volumes.renderSceneDistance` for this camera and size first.
    void renderMediumScattering(const VolumetricRenderer& volumes, const Camera& camera, GLuint targetFramebuffer,
                                int width, int height);

    glm::ivec3 dims() const { return dims_; }
    glm::vec3 origin() const { return origin_; }
    float cellSize() const { return cellSize_; }
    const LpvSettings& settings() const { return settings_; }
    size_t gpuBytes() const;
    // Read back (tests, tools): 4 floats per texel, dims.x * dims.y * 3 dims.z texels, channel-major in z.
    std::vector<glm::vec4> readState() const;
    std::vector<glm::vec4> readAccumulated() const;
    // Per cell: covered share of its +x, +y, +z faces for light crossing them towards +x, +y, +z
    // (direction 0) or towards -x, -y, -z (direction 1); w unused. With lowerBorder, the whole
    // (dims + 1)^3 volume, cell c at c + 1 and the border faces below cell 0 at index 0 (lpv.cpp).
    std::vector<glm::vec4> readOcclusion(int direction = 0, bool lowerBorder = false) const;
    // RSM of volumetric light `light` (tests): attachment 0 position (w = 1 lit), 1 normal, 2 reflected
    // flux [W] per texel; rsmSize^2 texels, row-major.
    std::vector<glm::vec4> readReflectiveShadowMap(size_t light, int attachment) const;
    size_t reflectiveShadowMapCount() const { return rsms_.size(); }
    // Fluence [W/m^2] of channel c at cell (i, j, k) from the accumulated volume read back above.
    float fluence(const std::vector<glm::vec4>& accumulated, glm::ivec3 cell, int channel) const;

private:
    LightPropagationVolume() = default;
    size_t texelIndex(glm::ivec3 cell, int channel) const {
        return (size_t(cell.z + channel * dims_.z) * size_t(dims_.y) + size_t(cell.y)) * size_t(dims_.x) + size_t(cell.x);
    }

    LpvSettings settings_;
    Medium medium_;
    glm::ivec3 dims_{0};
    glm::vec3 origin_{0.0f};
    float cellSize_ = 0.0f;
    struct ReflectiveShadowMap {
        gl::Texture position, normal, flux;  // RGBA32F, rsmSize^2
        gl::Renderbuffer depth;
        gl::Framebuffer framebuffer;
    };
    gl::Program seedProgram_, propagateProgram_, gatherProgram_, rsmProgram_, injectProgram_, surfaceProgram_;
    gl::Texture state_[2], accum_, occlusion_[2];  // occlusion_[d]: blockers for light towards +e_k (0), -e_k (1)
    gl::Texture leavingMinus_;                     // occlusion_[1] at the cell whose -e_k faces they are (lpv.cpp)
    gl::Texture gatherBlockers_;                   // RGBA8: the gather's, either way, and its stencils' flags (lpv.cpp)
    gl::VertexArray emptyVao_, sceneVao_;
    gl::Buffer sceneVertices_;
    GLsizei sceneVertexCount_ = 0;
    std::vector<ReflectiveShadowMap> rsms_;  // one per volumetric light, made on first use
    gl::Framebuffer injectFramebuffer_;
    int current_ = 0;  // which state_ holds the latest step
};

// The SH constants of the kinetic streaming step: the flux through one face of a cube, seen from its
// centre, of band 0 (A = Y00 * 4 pi / 6) and of band 1 along the face normal (B = Y1 * int cos over the
// face). Exposed for tests/media.
struct LpvFaceConstants {
    float a = 0.0f;
    float b = 0.0f;
};
LpvFaceConstants lpvFaceConstants();

// Share s of each cell's light that streams to the neighbours per step (the rest stays), for a cell of
// optical size betaH = beta h whose band 1 is kept by keepBand1 per step: the root of the step's
// diffusion coefficient s / 6 + s^2 K / 3 = 1 / (3 beta h), K = keepBand1 / (1 - keepBand1), clamped
// to [0, 1] (see above). Exposed for tests/media.
double lpvStreamRate(double betaH, double keepBand1);

}  // namespace lw::media

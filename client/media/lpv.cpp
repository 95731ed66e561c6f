#include "client/media/lpv.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include <fmt/format.h>
#include <glm/gtc/type_ptr.hpp>

#include "client/gl/shader.h"
#include "media_shaders_embedded.h"

namespace lw::media {
namespace {

// One work group is 4^3 invocations (the shaders' local_size).
constexpr int kGroup = 4;
// 2 sqrt(pi): the energy of band-0 coefficient 1 (the integral of Y00 over the sphere).
constexpr double kBand0Energy = 3.5449077018110318;
// Two surfaces facing the same way in one dual cell can project more than a whole face; the shaders
// clamp nothing, so the occlusion is clamped here (a blocker cannot remove more than all the flux).
constexpr float kMaxOcclusion = 1.0f;
// The shadow map's frustum is cut at 80 degrees off the axis (volumetric_renderer.cpp); the RSM shares it.
constexpr float kMaxHalfAngleRadians = 1.3963f;
// Band 0 of the flux a wall takes, over that of an open face: the light crossing a plane is the
// cosine-weighted hemisphere, pi Y00 = 0.886 per unit band 0 (lpv_surface.frag's irradiance), where
// the face's sixth of the sphere holds only 4 pi / 6 Y00 = 0.591 (LpvFaceConstants::a); band 1 is the
// same for both (2 pi / 3 Y1 = b). See lpv_propagate.comp.
constexpr double kCoveredBand0 = 1.5;
// 1 / sqrt(3 pi): band 1 of a clamped-cosine lobe of unit energy (the original LPV's arriving flux, kept
// for the naive baseline).
constexpr double kLobeBand1 = 0.32573500793527993;

// Interleaved scene vertex of the surface-bounce passes: position, normal, albedo.
struct SurfaceVertex {
    glm::vec3 position, normal, albedo;
};
static_assert(sizeof(SurfaceVertex) == 36, "three tightly packed vec3 attributes");

GLint loc(GLuint program, const char* name) { return glGetUniformLocation(program, name); }

std::string withVersion(const char* body) { return std::string("#version 450 core\n") + body; }

int groups(int n) { return (n + kGroup - 1) / kGroup; }

// Fuzzy blockers per cell face (thesis §3.2; Kaplanyan and Dachsbacher 2010 shift their geometry volume
// by half a cell for the same reason), one set per direction of the flux: component k of cell i in
// covered[0] is the share of the face between cell i and i + e_k that surfaces cover for light
// crossing it towards +e_k, covered[1] towards -e_k. A surface stops the light that meets its front,
// so light travelling along +e_k is stopped by the area a |n_k| of the triangles with n_k < 0 that
// project onto that face from within its dual cell (centred on the face), over h^2, clamped to 1.
// Counting the back faces too would stop it twice at every closed object (a pillar's far side lies
// behind its near side, so it blocks as much again, and on a grid fine enough to put the two sides
// into different dual cells the two partial shares compound): the blockers would scale with the
// resolution. A single-sided sheet (the hall's walls, seen from outside) has no front to pair its back
// with, and light reaches its back: per object and axis, the share of the back-facing projected area
// that is not matched by front-facing area of the same object (max(0, A+ - A-) / A+, 1 for a sheet,
// 0 for a closed surface, which projects as much area each way) blocks from behind as well, and all
// of it for an inward-facing shell (below). So a
// wall blocks the flux crossing it without removing the medium on either side from the grid.
// Triangles are cut into sub-triangles no longer than h / 16 on a side, each counted at its centroid:
// a wall's faces get their area to ~2 % (the centroids' lattice does not line up with the cells'),
// tests/media check it.
// The grid's border faces are kept too (a wall on the border, the fog hall's north wall and, at 32^3,
// its floor): the volumes have one texel more per axis, cell c at texel c + 1, so that texel 0 along
// axis k holds the border face below cell 0 (the +e_k face of cell -1) and the last cell's +e_k face
// is the upper border. No light crosses a border face, what leaves through it is lost: the open face's
// flux where the border lies in open medium (the grid holds none beyond it), the flux a wall takes
// where a wall covers it (lpv_propagate.comp).
std::array<std::vector<glm::vec4>, 4> voxelise(const Scene& scene, glm::ivec3 dims, glm::vec3 origin, float h) {
    const glm::ivec3 texels = dims + 1;
    const size_t cells = size_t(texels.x) * texels.y * texels.z;
    std::array<std::vector<glm::vec4>, 2> covered{std::vector<glm::vec4>(cells, glm::vec4(0.0f)),
                                                  std::vector<glm::vec4>(cells, glm::vec4(0.0f))};
    // projected[k] = a n_k; backPlus[k] / backMinus[k]: the share of the object's +e_k- / -e_k-facing
    // area that also blocks the light meeting it from behind (see above).
    auto add = [&](const glm::vec3& centroid, const glm::vec3& projected, const glm::vec3& backPlus, const glm::vec3& backMinus) {
        const glm::vec3 g = (centroid - origin) / h;
        for (int k = 0; k < 3; ++k) {
            glm::vec3 shifted = g;
            shifted[k] -= 0.5f;
            const glm::ivec3 cell = glm::ivec3(glm::floor(shifted));
            glm::ivec3 lowest(0);
            lowest[k] = -1;  // the border face below cell 0
            if (glm::any(glm::lessThan(cell, lowest)) || glm::any(glm::greaterThanEqual(cell, dims))) continue;
            const glm::ivec3 t = cell + 1;
            const size_t i = (size_t(t.z) * texels.y + size_t(t.y)) * texels.x + size_t(t.x);
            const float a = std::abs(projected[k]);
            if (projected[k] < 0.0f) {  // faces -e_k: the front for light towards +e_k
                covered[0][i][k] += a;
                covered[1][i][k] += a * backMinus[k];
            } else {
                covered[1][i][k] += a;
                covered[0][i][k] += a * backPlus[k];
            }
        }
    };
    for (const Mesh& m : scene.meshes) {
        glm::dvec3 plus(0.0), minus(0.0);  // the object's projected area facing +e_k and -e_k
        glm::dvec3 centroid(0.0);
        double areaSum = 0.0;
        for (size_t t = 0; t + 2 < m.indices.size(); t += 3) {
            const glm::dvec3 a = m.positions[m.indices[t]], b = m.positions[m.indices[t + 1]], c = m.positions[m.indices[t + 2]];
            const glm::dvec3 cross = 0.5 * glm::cross(b - a, c - a);
            plus += glm::max(cross, 0.0);
            minus += glm::max(-cross, 0.0);
            centroid += glm::length(cross) * (a + b + c) / 3.0;
            areaSum += glm::length(cross);
        }
        if (areaSum > 0.0) centroid /= areaSum;
        // Enclosed volume (divergence theorem, about the centroid so an open tube gets a sensible sign):
        // > 0 for a solid whose normals point out, whose back faces only its own inside can see; < 0 for
        // an inward-facing shell (a room made of one mesh), whose back faces the outside, which light
        // reaches: all its area blocks from behind too.
        double volume = 0.0;
        for (size_t t = 0; t + 2 < m.indices.size(); t += 3) {
            const glm::dvec3 a = m.positions[m.indices[t]], b = m.positions[m.indices[t + 1]], c = m.positions[m.indices[t + 2]];
            volume += glm::dot((a + b + c) / 3.0 - centroid, 0.5 * glm::cross(b - a, c - a)) / 3.0;
        }
        glm::vec3 backPlus(1.0f), backMinus(1.0f);  // unpaired share of the +e_k- and -e_k-facing area
        if (volume > 0.0) {
            for (int k = 0; k < 3; ++k) {
                backPlus[k] = plus[k] > 0.0 ? float(std::max(0.0, plus[k] - minus[k]) / plus[k]) : 0.0f;
                backMinus[k] = minus[k] > 0.0 ? float(std::max(0.0, minus[k] - plus[k]) / minus[k]) : 0.0f;
            }
        }
        for (size_t t = 0; t + 2 < m.indices.size(); t += 3) {
            const glm::vec3 a = m.positions[m.indices[t]], b = m.positions[m.indices[t + 1]], c = m.positions[m.indices[t + 2]];
            const glm::vec3 cross = glm::cross(b - a, c - a);
            const float area = 0.5f * glm::length(cross);
            if (!(area > 0.0f)) continue;
            const float longest = std::max({glm::length(b - a), glm::length(c - b), glm::length(a - c)});
            const int n = std::clamp(int(std::ceil(longest / (h / 16.0f))), 1, 4096);
            const glm::vec3 projected = cross * (0.5f / float(n * n));  // a n_k per sub-triangle
            const glm::vec3 du = (b - a) / float(n), dv = (c - a) / float(n);
            for (int i = 0; i < n; ++i) {
                for (int j = 0; i + j < n; ++j) {
                    add(a + (float(i) + 1.0f / 3.0f) * du + (float(j) + 1.0f / 3.0f) * dv, projected, backPlus, backMinus);
                    if (i + j + 1 < n)
                        add(a + (float(i) + 2.0f / 3.0f) * du + (float(j) + 2.0f / 3.0f) * dv, projected, backPlus, backMinus);
                }
            }
        }
    }
    for (std::vector<glm::vec4>& side : covered)
        for (glm::vec4& v : side) v = glm::min(glm::vec4(glm::vec3(v) / (h * h), 0.0f), glm::vec4(kMaxOcclusion));
    // The gather's blockers (lpv_gather.frag), cell c at texel c + 1: xyz the covered share of c's +e_k
    // faces either way (the larger of the two directions), w 1 where any of the 12 inner faces of the
    // 2 x 2 x 2 cells from c up (its trilinear stencil with lower corner c) is covered, else 0: there
    // it takes the plain trilinear lookup.
    auto texel = [&](glm::ivec3 c) { return (size_t(c.z + 1) * texels.y + size_t(c.y + 1)) * texels.x + size_t(c.x + 1); };
    std::vector<glm::vec4> gather(cells, glm::vec4(0.0f));
    for (size_t i = 0; i < cells; ++i) gather[i] = glm::vec4(glm::max(glm::vec3(covered[0][i]), glm::vec3(covered[1][i])), 0.0f);
    for (int z = 0; z < dims.z; ++z)
        for (int y = 0; y < dims.y; ++y)
            for (int x = 0; x < dims.x; ++x) {
                const glm::ivec3 lo(x, y, z), hi = glm::min(lo + 1, dims - 1);
                float any = 0.0f;
                for (int k = 0; k < 3; ++k) {
                    if (hi[k] == lo[k]) continue;  // no face inside the stencil along k
                    for (int b = 0; b < 4; ++b) {
                        glm::ivec3 a = lo;
                        const int u = (k + 1) % 3, v = (k + 2) % 3;
                        a[u] = (b & 1) ? hi[u] : lo[u];
                        a[v] = (b & 2) ? hi[v] : lo[v];
                        any = std::max(any, gather[texel(a)][k]);
                    }
                }
                gather[texel(lo)].w = any > 0.0f ? 1.0f : 0.0f;
            }
    // The propagation's covered shares of each cell's -e_k faces for light leaving it through them
    // (covered[1] of the cell below along k), so that a sender's six faces take two loads
    // (lpv_propagate.comp); xyz per axis, at the cell's own texel.
    std::vector<glm::vec4> leavingMinus(cells, glm::vec4(0.0f));
    for (int z = 0; z < dims.z; ++z)
        for (int y = 0; y < dims.y; ++y)
            for (int x = 0; x < dims.x; ++x) {
                const glm::ivec3 c(x, y, z);
                for (int k = 0; k < 3; ++k) {
                    glm::ivec3 below = c;
                    below[k] -= 1;  // texel of the face below c along k (texel 0: the border)
                    leavingMinus[texel(c)][k] = covered[1][texel(below)][k];
                }
            }
    return {std::move(covered[0]), std::move(covered[1]), std::move(gather), std::move(leavingMinus)};
}

bool createVolume(gl::Texture& t, GLenum format, glm::ivec3 size) {
    GLuint name = 0;
    glCreateTextures(GL_TEXTURE_3D, 1, &name);
    t = gl::Texture(name);
    glTextureStorage3D(name, 1, format, size.x, size.y, size.z);
    glTextureParameteri(name, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTextureParameteri(name, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    for (GLenum wrap : {GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T, GL_TEXTURE_WRAP_R}) glTextureParameteri(name, wrap, GL_CLAMP_TO_EDGE);
    return name != 0;
}

}  // namespace

LpvFaceConstants lpvFaceConstants() {
    // Int over the face z = 1, |x|, |y| <= 1 of cos(theta) d omega = Int dx dy / (1 + x^2 + y^2)^2,
    // midpoint rule on 512^2 (converged to ~1e-7 relative, far below float).
    static const LpvFaceConstants k = [] {
        constexpr int n = 512;
        double sum = 0.0;
        for (int j = 0; j < n; ++j) {
            for (int i = 0; i < n; ++i) {
                const double x = -1.0 + (i + 0.5) * 2.0 / n, y = -1.0 + (j + 0.5) * 2.0 / n;
                const double r2 = 1.0 + x * x + y * y;
                sum += 1.0 / (r2 * r2);
            }
        }
        const double cosIntegral = sum * 4.0 / (double(n) * n);
        const double y00 = 0.5 / std::sqrt(std::numbers::pi), y1 = std::sqrt(3.0 / (4.0 * std::numbers::pi));
        return LpvFaceConstants{float(y00 * 4.0 * std::numbers::pi / 6.0), float(y1 * cosIntegral)};
    }();
    return k;
}

double lpvStreamRate(double betaH, double keepBand1) {
    // For slowly varying light the step (lpv_propagate.comp, band-1 arrival 1 / (2 b)) changes band 0 by
    // a_new - a = (s / 6 + s^2 K / 3) h^2 grad^2 a, K = keepBand1 / (1 - keepBand1): s / 6 from the band-0
    // exchange with the six neighbours, s^2 K / 3 from the band 1 that a gradient builds up, which the
    // step keeps by keepBand1 and streams. The radiative transfer equation's diffusion limit (thesis §3,
    // isotropic phase), D = c / (3 beta) over a step of h / c, asks for 1 / (3 beta h); s is the positive
    // root of the quadratic, at most 1. Thin cells (beta h -> 0, K -> 1 / (beta h) - 1 / 2) give s -> 1,
    // stiff ones (K -> 0) s -> 2 / (beta h), the lattice random walk's rate.
    const double target = 1.0 / (3.0 * std::max(betaH, 1e-30));
    if (!(keepBand1 < 1.0)) return 1.0;
    const double q = keepBand1 / (3.0 * (1.0 - keepBand1));
    const double s = q > 1e-12 ? (-1.0 / 6.0 + std::sqrt(1.0 / 36.0 + 4.0 * q * target)) / (2.0 * q) : 6.0 * target;
    return std::clamp(s, 0.0, 1.0);
}

LightPropagationVolume::~LightPropagationVolume() = default;

std::unique_ptr<LightPropagationVolume> LightPropagationVolume::create(const Scene& scene, const LpvSettings& settings,
                                                                       std::string& error) {
    error.clear();
    if (!scene.medium) return nullptr;  // the scene decides (DESIGN.md): no medium, no LPV
    if (settings.resolution < 2 || settings.resolution > 256) {
        error = fmt::format("LPV resolution {} must lie in 2..256", settings.resolution);
        return nullptr;
    }
    if (settings.rsmSize < 1 || settings.rsmSize > 2048) {
        error = fmt::format("LPV RSM size {} must lie in 1..2048", settings.rsmSize);
        return nullptr;
    }
    if (settings.iterations < 0 || settings.seedSamplesPerAxis < 1 || settings.seedSamplesPerAxis > 8 ||
        settings.gatherSteps < 1) {
        error = fmt::format("LPV iterations {} (>= 0), seed samples {} (1..8), gather steps {} (>= 1) out of range",
                            settings.iterations, settings.seedSamplesPerAxis, settings.gatherSteps);
        return nullptr;
    }
    if (!scene.bounds.valid() || scene.bounds.diagonal() <= 0.0f) {
        error = fmt::format("{}: LPV needs non-empty scene bounds", scene.name);
        return nullptr;
    }
    std::unique_ptr<LightPropagationVolume> r(new LightPropagationVolume());
    r->settings_ = settings;
    r->medium_ = *scene.medium;
    // The scene bounds, grown to take in every volumetric light: a light outside the geometry (the fog
    // hall's sun behind its window) first scatters in the medium between it and the scene, and that
    // light reaches the scene only if the volume holds it. Outside the grid there is no medium.
    Bounds bounds = scene.bounds;
    for (const SceneLight& sl : scene.lights)
        if (sl.castsVolumetricShadows && sl.light.type == LightType::Spot) bounds.extend(sl.light.position);
    // And the scene's viewpoints (its camera and its camera paths' keys): the medium fills space (thesis
    // §3; the path-traced reference has no bounds either) and the gather marches view rays from the eye
    // (thesis §3, Figure 6), but only through the grid. A camera outside the geometry looks through
    // medium that the light leaving the geometry scatters in (the Cornell box's open front, 2.9 m in
    // front of its camera): with the grid cut off at the geometry, that light was lost at the grid's
    // border and that part of each view ray gathered nothing, half of the box's multiple scattering
    // (media_eval against the path tracer: energy ratio 0.50 at 16^3 and 32^3, 1.06 and 1.01 with the
    // camera inside the grid). The price: the grid's cells grow with the distance of the viewpoints.
    bounds.extend(scene.camera.position);
    for (const auto& [name, keys] : scene.cameraPaths)
        for (const CameraKey& key : keys) bounds.extend(key.position);
    const glm::vec3 extent = bounds.extent();
    const float h = std::max({extent.x, extent.y, extent.z}) / float(settings.resolution);
    r->cellSize_ = h;
    r->dims_ = glm::max(glm::ivec3(glm::ceil(extent / h - 1e-4f)), glm::ivec3(1));
    r->origin_ = bounds.center() - 0.5f * glm::vec3(r->dims_) * h;

    r->seedProgram_ = gl::compileComputeProgram(withVersion(kShader_lpv_seed_comp), "lpv_seed.comp", error);
    if (!r->seedProgram_) return nullptr;
    r->propagateProgram_ = gl::compileComputeProgram(withVersion(kShader_lpv_propagate_comp), "lpv_propagate.comp", error);
    if (!r->propagateProgram_) return nullptr;
    r->gatherProgram_ = gl::compileProgram(kShader_fullscreen_vert, withVersion(kShader_lpv_gather_frag),
                                           "fullscreen.vert+lpv_gather.frag", error);
    if (!r->gatherProgram_) return nullptr;
    r->rsmProgram_ = gl::compileProgram(withVersion(kShader_lpv_surface_vert), withVersion(kShader_lpv_rsm_frag),
                                        "lpv_surface.vert+lpv_rsm.frag", error);
    if (!r->rsmProgram_) return nullptr;
    r->injectProgram_ = gl::compileProgram(withVersion(kShader_lpv_inject_vert), withVersion(kShader_lpv_inject_frag),
                                           "lpv_inject.vert+lpv_inject.frag", error);
    if (!r->injectProgram_) return nullptr;
    r->surfaceProgram_ = gl::compileProgram(withVersion(kShader_lpv_surface_vert), withVersion(kShader_lpv_surface_frag),
                                            "lpv_surface.vert+lpv_surface.frag", error);
    if (!r->surfaceProgram_) return nullptr;

    const glm::ivec3 stacked(r->dims_.x, r->dims_.y, 3 * r->dims_.z);
    static_assert(sizeof(glm::vec4) == 16, "RGBA32F texel: band 0 + 3 band-1 coefficients of one channel");
    if (!createVolume(r->state_[0], GL_RGBA32F, stacked) || !createVolume(r->state_[1], GL_RGBA32F, stacked) ||
        !createVolume(r->accum_, GL_RGBA32F, stacked) || !createVolume(r->occlusion_[0], GL_RGBA32F, r->dims_ + 1) ||
        !createVolume(r->occlusion_[1], GL_RGBA32F, r->dims_ + 1) || !createVolume(r->leavingMinus_, GL_RGBA32F, r->dims_ + 1) ||
        !createVolume(r->gatherBlockers_, GL_RGBA8, r->dims_ + 1)) {
        error = "LPV volume textures could not be created";
        return nullptr;
    }
    const std::array<std::vector<glm::vec4>, 4> occ = voxelise(scene, r->dims_, r->origin_, h);
    const gl::Texture* volumes[4] = {&r->occlusion_[0], &r->occlusion_[1], &r->gatherBlockers_, &r->leavingMinus_};
    for (int d = 0; d < 4; ++d)
        glTextureSubImage3D(volumes[d]->handle(), 0, 0, 0, 0, r->dims_.x + 1, r->dims_.y + 1, r->dims_.z + 1, GL_RGBA, GL_FLOAT,
                            occ[d].data());
    GLuint vaos[2] = {};
    glCreateVertexArrays(2, vaos);
    r->emptyVao_ = gl::VertexArray(vaos[0]);
    r->sceneVao_ = gl::VertexArray(vaos[1]);
    // Unindexed triangles: a mesh without normals gets each triangle's own.
    std::vector<SurfaceVertex> vertices;
    for (const Mesh& m : scene.meshes) {
        const glm::vec3 albedo = scene.materials.empty() ? glm::vec3(0.0f)
                                                         : scene.materials[std::min<size_t>(m.material, scene.materials.size() - 1)].albedo;
        const bool hasNormals = m.normals.size() == m.positions.size();
        for (size_t t = 0; t + 2 < m.indices.size(); t += 3) {
            const glm::vec3 a = m.positions[m.indices[t]], b = m.positions[m.indices[t + 1]], c = m.positions[m.indices[t + 2]];
            const glm::vec3 face = glm::cross(b - a, c - a);
            const glm::vec3 faceNormal = glm::length(face) > 0.0f ? glm::normalize(face) : glm::vec3(0, 1, 0);
            for (int k = 0; k < 3; ++k)
                vertices.push_back({m.positions[m.indices[t + k]], hasNormals ? m.normals[m.indices[t + k]] : faceNormal, albedo});
        }
    }
    GLuint buffer = 0;
    glCreateBuffers(1, &buffer);
    r->sceneVertices_ = gl::Buffer(buffer);
    glNamedBufferStorage(buffer, GLsizeiptr(std::max<size_t>(vertices.size(), 1) * sizeof(SurfaceVertex)),
                         vertices.empty() ? nullptr : vertices.data(), 0);
    r->sceneVertexCount_ = GLsizei(vertices.size());
    glVertexArrayVertexBuffer(vaos[1], 0, buffer, 0, sizeof(SurfaceVertex));
    for (GLuint a = 0; a < 3; ++a) {
        glEnableVertexArrayAttrib(vaos[1], a);
        glVertexArrayAttribFormat(vaos[1], a, 3, GL_FLOAT, GL_FALSE, a * 12);
        glVertexArrayAttribBinding(vaos[1], a, 0);
    }
    GLuint fb = 0;
    glCreateFramebuffers(1, &fb);
    r->injectFramebuffer_ = gl::Framebuffer(fb);
    const GLenum both[2] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1};
    glNamedFramebufferDrawBuffers(fb, 2, both);
    r->clear();
    if (const GLenum e = glGetError(); e != GL_NO_ERROR) {
        error = fmt::format("LPV setup: GL error 0x{:x}", e);
        return nullptr;
    }
    return r;
}

size_t LightPropagationVolume::gpuBytes() const {
    const size_t cells = size_t(dims_.x) * dims_.y * dims_.z;
    const size_t occlusionTexels = size_t(dims_.x + 1) * size_t(dims_.y + 1) * size_t(dims_.z + 1);  // border faces too
    const size_t rsmTexels = size_t(settings_.rsmSize) * size_t(settings_.rsmSize);
    return cells * 3 * 16 * 3 + occlusionTexels * (3 * 16 + 4) + size_t(sceneVertexCount_) * sizeof(SurfaceVertex) +
           rsms_.size() * rsmTexels * (3 * 16 + 4);
}

void LightPropagationVolume::clear() {
    const float zero[4] = {0, 0, 0, 0};
    for (const gl::Texture* t : {&state_[0], &state_[1], &accum_}) glClearTexImage(t->handle(), 0, GL_RGBA, GL_FLOAT, zero);
    current_ = 0;
}

void LightPropagationVolume::seedSingleScattering(const VolumetricRenderer& volumes) {
    const GLuint p = seedProgram_.handle();
    glUseProgram(p);
    glBindImageTexture(0, state_[current_].handle(), 0, GL_TRUE, 0, GL_READ_WRITE, GL_RGBA32F);
    glBindImageTexture(2, accum_.handle(), 0, GL_TRUE, 0, GL_READ_WRITE, GL_RGBA32F);
    glProgramUniform3iv(p, loc(p, "uDims"), 1, glm::value_ptr(dims_));
    glProgramUniform3fv(p, loc(p, "uOrigin"), 1, glm::value_ptr(origin_));
    glProgramUniform1f(p, loc(p, "uCellSize"), cellSize_);
    glProgramUniform1i(p, loc(p, "uSamples"), settings_.seedSamplesPerAxis);
    glProgramUniform3fv(p, loc(p, "uBeta"), 1, glm::value_ptr(medium_.extinction()));
    glProgramUniform1f(p, loc(p, "uMinDistance"), float(kAirlightMinDistanceMeters));
    glProgramUniform1f(p, loc(p, "uShadowBias"), volumes.shadowBias());
    glProgramUniform1i(p, loc(p, "uShadowDistance"), 0);
    for (size_t i = 0; i < volumes.volumetricLightCount(); ++i) {
        const VolumetricRenderer::ShadowView v = volumes.shadowView(i);
        const Light& l = *v.light;
        const glm::vec3 coefficient = medium_.scattering * l.intensity;
        glProgramUniform3fv(p, loc(p, "uLightPosition"), 1, glm::value_ptr(l.position));
        glProgramUniform3fv(p, loc(p, "uLightAxis"), 1, glm::value_ptr(glm::normalize(l.direction)));
        glProgramUniform3fv(p, loc(p, "uPowerCoefficient"), 1, glm::value_ptr(coefficient));
        // The single-scattering passes cut the cone at 80 degrees (one shadow-map frustum); so does the seed.
        glProgramUniform1f(p, loc(p, "uCosOuter"), std::max(l.cosOuter, std::cos(1.3963f)));
        glProgramUniform1f(p, loc(p, "uLightRange"), l.rangeMeters);
        glProgramUniformMatrix4fv(p, loc(p, "uShadowClipFromWorld"), 1, GL_FALSE, glm::value_ptr(v.shadowClipFromWorld));
        glBindTextureUnit(0, v.distanceTexture);
        glDispatchCompute(GLuint(groups(dims_.x)), GLuint(groups(dims_.y)), GLuint(groups(dims_.z)));
        glMemoryBarrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);
    }
}

void LightPropagationVolume::seedPoint(const glm::vec3& position, const glm::vec3& powerWatts) {
    const glm::ivec3 cell = glm::clamp(glm::ivec3(glm::floor((position - origin_) / cellSize_)), glm::ivec3(0), dims_ - 1);
    // Power per volume of the cell, band 0 = P / (2 sqrt(pi)), added to the state and the accumulation.
    const glm::vec3 perVolume = powerWatts / (cellSize_ * cellSize_ * cellSize_) / float(kBand0Energy);
    glMemoryBarrier(GL_TEXTURE_UPDATE_BARRIER_BIT | GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);
    for (const gl::Texture* t : {&state_[current_], &accum_}) {
        for (int c = 0; c < 3; ++c) {
            glm::vec4 texel(0.0f);
            glGetTextureSubImage(t->handle(), 0, cell.x, cell.y, cell.z + c * dims_.z, 1, 1, 1, GL_RGBA, GL_FLOAT, 16, &texel);
            texel.x += perVolume[c];
            glTextureSubImage3D(t->handle(), 0, cell.x, cell.y, cell.z + c * dims_.z, 1, 1, 1, GL_RGBA, GL_FLOAT, &texel);
        }
    }
}

void LightPropagationVolume::propagate(int steps) {
    const GLuint p = propagateProgram_.handle();
    glUseProgram(p);
    const double h = cellSize_;
    const glm::dvec3 sa(medium_.absorption), beta(medium_.extinction());
    glm::vec3 stream(1.0f), keep0(1.0f), keep1(1.0f);
    for (int c = 0; c < 3; ++c) {
        if (settings_.integrator == LpvIntegrator::Exponential) {
            keep0[c] = float(std::exp(-sa[c] * h));
            const double k1 = std::exp(-beta[c] * h);
            keep1[c] = float(k1);
            stream[c] = float(lpvStreamRate(beta[c] * h, k1));
        } else {
            keep0[c] = float(1.0 - sa[c] * h);
            keep1[c] = float(1.0 - beta[c] * h);
        }
    }
    const LpvFaceConstants k = lpvFaceConstants();
    glProgramUniform3iv(p, loc(p, "uDims"), 1, glm::value_ptr(dims_));
    glProgramUniform3fv(p, loc(p, "uStream"), 1, glm::value_ptr(stream));
    glProgramUniform3fv(p, loc(p, "uKeepBand0"), 1, glm::value_ptr(keep0));
    glProgramUniform3fv(p, loc(p, "uKeepBand1"), 1, glm::value_ptr(keep1));
    glProgramUniform1f(p, loc(p, "uFaceA"), k.a);
    glProgramUniform1f(p, loc(p, "uFaceB"), k.b);
    glProgramUniform1f(p, loc(p, "uArriveBand1"),
                       settings_.integrator == LpvIntegrator::Exponential ? 0.5f / k.b : float(kLobeBand1));
    glProgramUniform1i(p, loc(p, "uPositive"), settings_.integrator == LpvIntegrator::Exponential);
    // A covered face takes the light a wall meets (lpv_propagate.comp); the naive baseline keeps the
    // original LPV's face flux.
    glProgramUniform1f(p, loc(p, "uCoveredBand0"),
                       settings_.integrator == LpvIntegrator::Exponential ? float(kCoveredBand0) : 1.0f);
    glBindImageTexture(2, accum_.handle(), 0, GL_TRUE, 0, GL_READ_WRITE, GL_RGBA32F);
    glBindImageTexture(3, occlusion_[0].handle(), 0, GL_TRUE, 0, GL_READ_ONLY, GL_RGBA32F);
    glBindImageTexture(4, occlusion_[1].handle(), 0, GL_TRUE, 0, GL_READ_ONLY, GL_RGBA32F);
    glBindImageTexture(5, leavingMinus_.handle(), 0, GL_TRUE, 0, GL_READ_ONLY, GL_RGBA32F);
    glMemoryBarrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT | GL_TEXTURE_UPDATE_BARRIER_BIT);
    for (int s = 0; s < steps; ++s) {
        glBindImageTexture(0, state_[current_].handle(), 0, GL_TRUE, 0, GL_READ_ONLY, GL_RGBA32F);
        glBindImageTexture(1, state_[1 - current_].handle(), 0, GL_TRUE, 0, GL_WRITE_ONLY, GL_RGBA32F);
        glDispatchCompute(GLuint(groups(dims_.x)), GLuint(groups(dims_.y)), GLuint(groups(3 * dims_.z)));
        glMemoryBarrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);
        current_ = 1 - current_;
    }
    glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT | GL_TEXTURE_UPDATE_BARRIER_BIT);
}

void LightPropagationVolume::renderReflectiveShadowMaps(const VolumetricRenderer& volumes) {
    const int n = settings_.rsmSize;
    while (rsms_.size() < volumes.volumetricLightCount()) {
        ReflectiveShadowMap m;
        GLuint t[3] = {};
        glCreateTextures(GL_TEXTURE_2D, 3, t);
        m.position = gl::Texture(t[0]);
        m.normal = gl::Texture(t[1]);
        m.flux = gl::Texture(t[2]);
        GLuint rb = 0, fb = 0;
        glCreateRenderbuffers(1, &rb);
        m.depth = gl::Renderbuffer(rb);
        glNamedRenderbufferStorage(rb, GL_DEPTH_COMPONENT32F, n, n);
        glCreateFramebuffers(1, &fb);
        m.framebuffer = gl::Framebuffer(fb);
        for (int a = 0; a < 3; ++a) {
            glTextureStorage2D(t[a], 1, GL_RGBA32F, n, n);
            glTextureParameteri(t[a], GL_TEXTURE_MIN_FILTER, GL_NEAREST);
            glTextureParameteri(t[a], GL_TEXTURE_MAG_FILTER, GL_NEAREST);
            glNamedFramebufferTexture(fb, GLenum(GL_COLOR_ATTACHMENT0 + a), t[a], 0);
        }
        glNamedFramebufferRenderbuffer(fb, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, rb);
        const GLenum buffers[3] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2};
        glNamedFramebufferDrawBuffers(fb, 3, buffers);
        rsms_.push_back(std::move(m));
    }
    const GLuint p = rsmProgram_.handle();
    glUseProgram(p);
    glBindVertexArray(sceneVao_.handle());
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDisable(GL_BLEND);
    glDisable(GL_CULL_FACE);  // as the shadow map: the light sees back faces of single-sided walls
    glViewport(0, 0, n, n);
    glProgramUniform3fv(p, loc(p, "uBeta"), 1, glm::value_ptr(medium_.extinction()));
    for (size_t i = 0; i < volumes.volumetricLightCount(); ++i) {
        const VolumetricRenderer::ShadowView v = volumes.shadowView(i);
        const Light& l = *v.light;
        const float halfAngle = std::min(std::acos(std::clamp(l.cosOuter, 0.0f, 1.0f)), kMaxHalfAngleRadians);
        const float texelSide = 2.0f * std::tan(halfAngle) / float(n);
        glProgramUniformMatrix4fv(p, loc(p, "uClipFromWorld"), 1, GL_FALSE, glm::value_ptr(v.shadowClipFromWorld));
        glProgramUniform3fv(p, loc(p, "uLightPosition"), 1, glm::value_ptr(l.position));
        glProgramUniform3fv(p, loc(p, "uLightAxis"), 1, glm::value_ptr(glm::normalize(l.direction)));
        glProgramUniform3fv(p, loc(p, "uIntensity"), 1, glm::value_ptr(l.intensity));
        glProgramUniform1f(p, loc(p, "uCosOuter"), std::max(l.cosOuter, std::cos(kMaxHalfAngleRadians)));
        glProgramUniform1f(p, loc(p, "uLightRange"), l.rangeMeters);
        glProgramUniform1f(p, loc(p, "uTexelSolidAngle"), texelSide * texelSide);
        const GLuint fb = rsms_[i].framebuffer.handle();
        glBindFramebuffer(GL_FRAMEBUFFER, fb);
        const float zero[4] = {0, 0, 0, 0};
        for (GLint a = 0; a < 3; ++a) glClearNamedFramebufferfv(fb, GL_COLOR, a, zero);
        const float far = 1.0f;
        glClearNamedFramebufferfv(fb, GL_DEPTH, 0, &far);
        if (sceneVertexCount_ > 0) glDrawArrays(GL_TRIANGLES, 0, sceneVertexCount_);
    }
    glDisable(GL_DEPTH_TEST);
}

void LightPropagationVolume::seedSurfaceBounce() {
    const GLuint p = injectProgram_.handle();
    glUseProgram(p);
    glProgramUniform3iv(p, loc(p, "uDims"), 1, glm::value_ptr(dims_));
    glProgramUniform3fv(p, loc(p, "uOrigin"), 1, glm::value_ptr(origin_));
    glProgramUniform1f(p, loc(p, "uCellSize"), cellSize_);
    glProgramUniform1i(p, loc(p, "uRsmPosition"), 0);
    glProgramUniform1i(p, loc(p, "uRsmNormal"), 1);
    glProgramUniform1i(p, loc(p, "uRsmFlux"), 2);
    // The seed's image stores must land before blending reads the same texels.
    glMemoryBarrier(GL_FRAMEBUFFER_BARRIER_BIT | GL_TEXTURE_UPDATE_BARRIER_BIT);
    const GLuint fb = injectFramebuffer_.handle();
    glBindFramebuffer(GL_FRAMEBUFFER, fb);
    glViewport(0, 0, dims_.x, dims_.y);
    glDisable(GL_DEPTH_TEST);
    glDisable(GL_CULL_FACE);
    glEnable(GL_BLEND);
    glBlendEquation(GL_FUNC_ADD);
    glBlendFunc(GL_ONE, GL_ONE);
    glBindVertexArray(emptyVao_.handle());
    const GLsizei points = GLsizei(settings_.rsmSize) * GLsizei(settings_.rsmSize);
    for (const ReflectiveShadowMap& m : rsms_) {
        glBindTextureUnit(0, m.position.handle());
        glBindTextureUnit(1, m.normal.handle());
        glBindTextureUnit(2, m.flux.handle());
        for (int layer = 0; layer < 3 * dims_.z; ++layer) {
            glNamedFramebufferTextureLayer(fb, GL_COLOR_ATTACHMENT0, state_[current_].handle(), 0, layer);
            glNamedFramebufferTextureLayer(fb, GL_COLOR_ATTACHMENT1, accum_.handle(), 0, layer);
            glProgramUniform1i(p, loc(p, "uLayer"), layer);
            glDrawArrays(GL_POINTS, 0, points);
        }
    }
    glDisable(GL_BLEND);
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    glNamedFramebufferTexture(fb, GL_COLOR_ATTACHMENT0, 0, 0);
    glNamedFramebufferTexture(fb, GL_COLOR_ATTACHMENT1, 0, 0);
}

void LightPropagationVolume::update(const VolumetricRenderer& volumes) {
    clear();
    seedSingleScattering(volumes);
    if (settings_.rsmSeed) {
        renderReflectiveShadowMaps(volumes);
        seedSurfaceBounce();
    }
    propagate(settings_.iterations);
}

void LightPropagationVolume::renderSurfaceIndirect(const VolumetricRenderer& volumes, const Camera& camera,
                                                   GLuint targetFramebuffer, int width, int height) {
    beginAdditivePass(targetFramebuffer, width, height);
    const GLuint p = surfaceProgram_.handle();
    glUseProgram(p);
    const glm::mat4 clip = camera.clipFromView(float(width) / float(height)) * camera.viewFromWorld();
    glProgramUniformMatrix4fv(p, loc(p, "uClipFromWorld"), 1, GL_FALSE, glm::value_ptr(clip));
    glProgramUniform3fv(p, loc(p, "uEye"), 1, glm::value_ptr(camera.position));
    glProgramUniform3iv(p, loc(p, "uDims"), 1, glm::value_ptr(dims_));
    glProgramUniform3fv(p, loc(p, "uOrigin"), 1, glm::value_ptr(origin_));
    glProgramUniform1f(p, loc(p, "uCellSize"), cellSize_);
    glProgramUniform3fv(p, loc(p, "uBeta"), 1, glm::value_ptr(medium_.extinction()));
    glProgramUniform1i(p, loc(p, "uSceneDistance"), 0);
    glProgramUniform1i(p, loc(p, "uAccum"), 1);
    glBindTextureUnit(0, volumes.sceneDistanceTexture());
    glBindTextureUnit(1, accum_.handle());
    glBindVertexArray(sceneVao_.handle());
    if (sceneVertexCount_ > 0) glDrawArrays(GL_TRIANGLES, 0, sceneVertexCount_);
    glDisable(GL_BLEND);
}

std::vector<glm::vec4> LightPropagationVolume::readReflectiveShadowMap(size_t light, int attachment) const {
    const size_t n = size_t(settings_.rsmSize);
    std::vector<glm::vec4> out(n * n);
    if (light >= rsms_.size() || attachment < 0 || attachment > 2) return {};
    const ReflectiveShadowMap& m = rsms_[light];
    const gl::Texture& t = attachment == 0 ? m.position : attachment == 1 ? m.normal : m.flux;
    glGetTextureImage(t.handle(), 0, GL_RGBA, GL_FLOAT, GLsizei(out.size() * 16), out.data());
    return out;
}

void LightPropagationVolume::renderMediumScattering(const VolumetricRenderer& volumes, const Camera& camera,
                                                    GLuint targetFramebuffer, int width, int height) {
    beginAdditivePass(targetFramebuffer, width, height);
    const GLuint p = gatherProgram_.handle();
    glUseProgram(p);
    const glm::mat4 clip = camera.clipFromView(float(width) / float(height)) * camera.viewFromWorld();
    const glm::mat4 worldFromClip = glm::inverse(clip);
    const glm::vec3 gatherScale = medium_.scattering * float(cellSize_ * kBand0Energy / (4.0 * std::numbers::pi));
    glProgramUniformMatrix4fv(p, loc(p, "uWorldFromClip"), 1, GL_FALSE, glm::value_ptr(worldFromClip));
    glProgramUniform3fv(p, loc(p, "uEye"), 1, glm::value_ptr(camera.position));
    glProgramUniform2f(p, loc(p, "uViewportSize"), float(width), float(height));
    glProgramUniform3iv(p, loc(p, "uDims"), 1, glm::value_ptr(dims_));
    glProgramUniform3fv(p, loc(p, "uOrigin"), 1, glm::value_ptr(origin_));
    glProgramUniform1f(p, loc(p, "uCellSize"), cellSize_);
    glProgramUniform3fv(p, loc(p, "uBeta"), 1, glm::value_ptr(medium_.extinction()));
    glProgramUniform3fv(p, loc(p, "uGatherScale"), 1, glm::value_ptr(gatherScale));
    glProgramUniform1i(p, loc(p, "uSteps"), settings_.gatherSteps);
    glProgramUniform1i(p, loc(p, "uSceneDistance"), 0);
    glProgramUniform1i(p, loc(p, "uAccum"), 1);
    // The blockers keep the lookups on the view ray's side of the walls (lpv_gather.frag).
    glProgramUniform1i(p, loc(p, "uBlockers"), 2);
    glBindTextureUnit(0, volumes.sceneDistanceTexture());
    glBindTextureUnit(1, accum_.handle());
    glBindTextureUnit(2, gatherBlockers_.handle());
    glBindVertexArray(emptyVao_.handle());
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glDisable(GL_BLEND);
}

std::vector<glm::vec4> LightPropagationVolume::readState() const {
    std::vector<glm::vec4> out(size_t(dims_.x) * dims_.y * dims_.z * 3);
    glGetTextureImage(state_[current_].handle(), 0, GL_RGBA, GL_FLOAT, GLsizei(out.size() * 16), out.data());
    return out;
}

std::vector<glm::vec4> LightPropagationVolume::readAccumulated() const {
    std::vector<glm::vec4> out(size_t(dims_.x) * dims_.y * dims_.z * 3);
    glGetTextureImage(accum_.handle(), 0, GL_RGBA, GL_FLOAT, GLsizei(out.size() * 16), out.data());
    return out;
}

std::vector<glm::vec4> LightPropagationVolume::readOcclusion(int direction, bool lowerBorder) const {
    const glm::ivec3 t = dims_ + 1;
    std::vector<glm::vec4> all(size_t(t.x) * t.y * t.z);
    glGetTextureImage(occlusion_[direction == 0 ? 0 : 1].handle(), 0, GL_RGBA, GL_FLOAT, GLsizei(all.size() * 16), all.data());
    if (lowerBorder) return all;
    std::vector<glm::vec4> out(size_t(dims_.x) * dims_.y * dims_.z);
    for (int z = 0; z < dims_.z; ++z)
        for (int y = 0; y < dims_.y; ++y)
            for (int x = 0; x < dims_.x; ++x)
                out[(size_t(z) * dims_.y + y) * dims_.x + x] = all[(size_t(z + 1) * t.y + size_t(y + 1)) * t.x + size_t(x + 1)];
    return out;
}

float LightPropagationVolume::fluence(const std::vector<glm::vec4>& accumulated, glm::ivec3 cell, int channel) const {
    return float(cellSize_ * kBand0Energy) * accumulated[texelIndex(cell, channel)].x;
}

}  // namespace lw::media

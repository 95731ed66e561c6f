#include "client/media/volumetric_renderer.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <tuple>

#include <fmt/format.h>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/type_ptr.hpp>

#include "client/gl/shader.h"
#include "media_shaders_embedded.h"
#include "shared/airlight_table.h"
#include "shared/light_volume.h"
#include "shared/log.h"

namespace lw::media {
namespace {

// Shadow maps hold radial distance; where nothing was drawn they keep this ("unoccluded").
constexpr float kNoSurface = 1e30f;
// `table`: the airlight's tail from shared/airlight_table.h's texture instead of the closed form.
std::string withAirlight(const char* fragmentBody, bool table = false) {
    return std::string("#version 450 core\n") + (table ? "#define AIRLIGHT_TABLE 1\n" : "") + kShader_airlight_glsl + "\n" +
           fragmentBody;
}
// Texture units: the scene distance, the light's shadow map, the airlight table, the eye's count.
constexpr GLuint kAirlightTableUnit = 2;
constexpr GLuint kEyeCountUnit = 3;
const std::string kEyeFragment = std::string("#version 450 core\n") + kShader_light_volume_eye_frag;
// The boundaries in front of the surface are counted (VolumetricSettings::countInFrontOfSurface).
bool countsInFront(const VolumetricSettings& s) { return s.countHiddenBoundaries && s.countInFrontOfSurface; }
// The direction of the eye's counting ray (light_volume_eye.frag): from the light through the eye, or
// the light's axis when the eye sits at the light.
glm::vec3 eyeRayDirection(const glm::vec3& eye, const glm::vec3& light, const glm::vec3& axis) {
    const glm::vec3 away = eye - light;
    const float length = glm::length(away);
    return length > 1e-6f ? away / length : axis;
}
// The stages that place light-volume grid vertices share light_volume_grid.glsl (and the patch width).
std::string withGrid(const char* body, int patchCells) {
    return fmt::format("#version 450 core\n#define PATCH_CELLS {}\n{}\n{}", patchCells, kShader_light_volume_grid_glsl, body);
}
// The grid the dynamic tessellation draws: `n` vertices rounded up to whole patches.
int patchAlignedGridSize(int n, int patchCells) {
    const int cells = std::max(n - 1, 1);
    return (cells + patchCells - 1) / patchCells * patchCells + 1;
}

gl::Texture createTexture2D(GLenum format, int width, int height) {
    GLuint name = 0;
    glCreateTextures(GL_TEXTURE_2D, 1, &name);
    glTextureStorage2D(name, 1, format, width, height);
    glTextureParameteri(name, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTextureParameteri(name, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glTextureParameteri(name, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTextureParameteri(name, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    return gl::Texture(name);
}

// `stencil`: depth and stencil in one buffer (the camera's: the light volume counts hidden boundaries in
// its stencil against its depth).
bool createDistanceTarget(int width, int height, gl::Texture& color, gl::Renderbuffer& depth, gl::Framebuffer& fbo,
                          bool stencil = false) {
    color = createTexture2D(GL_R32F, width, height);
    GLuint rb = 0;
    glCreateRenderbuffers(1, &rb);
    glNamedRenderbufferStorage(rb, stencil ? GL_DEPTH32F_STENCIL8 : GL_DEPTH_COMPONENT32F, width, height);
    depth = gl::Renderbuffer(rb);
    GLuint fb = 0;
    glCreateFramebuffers(1, &fb);
    glNamedFramebufferTexture(fb, GL_COLOR_ATTACHMENT0, color.handle(), 0);
    glNamedFramebufferRenderbuffer(fb, stencil ? GL_DEPTH_STENCIL_ATTACHMENT : GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, rb);
    fbo = gl::Framebuffer(fb);
    return glCheckNamedFramebufferStatus(fb, GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE;
}

GLint loc(GLuint program, const char* name) { return glGetUniformLocation(program, name); }

}  // namespace

VolumetricRenderer::~VolumetricRenderer() = default;

std::unique_ptr<VolumetricRenderer> VolumetricRenderer::create(const Scene& scene, const VolumetricSettings& settings,
                                                               std::string& error) {
    error.clear();
    if (!scene.medium) return nullptr;  // no medium, no volumetric pass (DESIGN.md "Scenes decide the work")
    const std::vector<uint32_t> marked = lightVolumeLights(scene);
    if (marked.empty()) return nullptr;
    const int n = settings.shadowMapSize;
    if (n < 2 || n > 4096) {
        error = fmt::format("volumetric shadow-map size {} must lie in 2..4096", n);
        return nullptr;
    }
    const int gridSize = settings.lightVolumeGridSize > 0 ? settings.lightVolumeGridSize : n;
    if (gridSize < 2 || gridSize > 4096) {
        error = fmt::format("light-volume grid size {} must lie in 2..4096", gridSize);
        return nullptr;
    }
    const int patchCells = settings.tessellationPatchCells;
    if (patchCells != 4 && patchCells != 8 && patchCells != 16 && patchCells != 32) {
        error = fmt::format("light-volume tessellation patch of {} cells: expected 4, 8, 16 or 32", patchCells);
        return nullptr;
    }
    if (!(settings.tessellationTolerance >= 0.0f)) {
        error = fmt::format("light-volume tessellation tolerance {} must be >= 0", settings.tessellationTolerance);
        return nullptr;
    }
    if (!scene.medium->isotropic())
        log::warn("{}: medium phase g = {}: the LightVolume pass is approximate, rendered isotropic, because the "
                  "closed-form airlight (Sun et al. 2005, Paper II) assumes isotropic scattering (so does the LPV's "
                  "injection); the RayMarch pass evaluates Henyey-Greenstein per step",
                  scene.name, scene.medium->phaseG);

    std::unique_ptr<VolumetricRenderer> r(new VolumetricRenderer());
    r->settings_ = settings;
    r->medium_ = *scene.medium;

    r->distanceProgram_ = gl::compileProgram(kShader_scene_vert, kShader_distance_frag, "scene.vert+distance.frag", error);
    if (!r->distanceProgram_) return nullptr;
    r->lightVolumeProgram_ = gl::compileProgram(withGrid(kShader_light_volume_vert, settings.tessellationPatchCells), withAirlight(kShader_light_volume_frag, settings.airlightTable),
                                                "light_volume.vert+light_volume.frag", error);
    if (!r->lightVolumeProgram_) return nullptr;
    r->rayMarchProgram_ = gl::compileProgram(kShader_fullscreen_vert, withAirlight(kShader_ray_march_frag),
                                             "fullscreen.vert+ray_march.frag", error);
    if (!r->rayMarchProgram_) return nullptr;
    r->surfaceProgram_ = gl::compileProgram(kShader_light_volume_surface_vert, withAirlight(kShader_light_volume_surface_frag, settings.airlightTable),
                                            "light_volume_surface.vert+.frag", error);
    if (!r->surfaceProgram_) return nullptr;
    if (countsInFront(settings)) {
        r->eyeProgram_ = gl::compileProgram(withGrid(kShader_light_volume_vert, settings.tessellationPatchCells), kEyeFragment,
                                            "light_volume.vert+light_volume_eye.frag", error);
        if (!r->eyeProgram_) return nullptr;
        r->eyeCount_ = createTexture2D(GL_R32F, 1, 1);
        GLuint fb = 0;
        glCreateFramebuffers(1, &fb);
        r->eyeFramebuffer_ = gl::Framebuffer(fb);
        glNamedFramebufferTexture(fb, GL_COLOR_ATTACHMENT0, r->eyeCount_.handle(), 0);
        if (glCheckNamedFramebufferStatus(fb, GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
            error = "the light volume's eye-count target (1x1 R32F) is incomplete";
            return nullptr;
        }
    }

    // Opaque geometry, positions only: both distance passes need nothing else.
    std::vector<glm::vec3> positions;
    std::vector<uint32_t> indices;
    for (const Mesh& m : scene.meshes) {
        const uint32_t base = uint32_t(positions.size());
        positions.insert(positions.end(), m.positions.begin(), m.positions.end());
        for (uint32_t i : m.indices) indices.push_back(base + i);
    }
    static_assert(sizeof(glm::vec3) == 12, "tightly packed vec3 positions");
    GLuint names[2] = {};
    glCreateBuffers(2, names);
    r->sceneVertices_ = gl::Buffer(names[0]);
    r->sceneIndices_ = gl::Buffer(names[1]);
    glNamedBufferStorage(names[0], GLsizeiptr(std::max<size_t>(positions.size(), 1) * 12), positions.empty() ? nullptr : positions.data(), 0);
    glNamedBufferStorage(names[1], GLsizeiptr(std::max<size_t>(indices.size(), 1) * 4), indices.empty() ? nullptr : indices.data(), 0);
    r->sceneIndexCount_ = GLsizei(indices.size());
    r->sceneBytes_ = positions.size() * 12 + indices.size() * 4;
    GLuint vaos[3] = {};
    glCreateVertexArrays(3, vaos);
    r->sceneVao_ = gl::VertexArray(vaos[0]);
    r->gridVao_ = gl::VertexArray(vaos[1]);
    r->emptyVao_ = gl::VertexArray(vaos[2]);
    glVertexArrayVertexBuffer(vaos[0], 0, names[0], 0, 12);
    glEnableVertexArrayAttrib(vaos[0], 0);
    glVertexArrayAttribFormat(vaos[0], 0, 3, GL_FLOAT, GL_FALSE, 0);
    glVertexArrayAttribBinding(vaos[0], 0, 0);
    glVertexArrayElementBuffer(vaos[0], names[1]);

    if (!r->ensureLightVolumeMesh(error)) return nullptr;
    if (settings.airlightTable) {
        // Linear filtering between samples is the table's interpolation (AirlightTable::lookup). Built
        // once a process (65k closed-form evaluations), whatever the number of renderers.
        static const AirlightTable table = buildAirlightTable();
        r->airlightTable_ = createTexture2D(GL_R32F, table.angles, table.radii);
        glTextureParameteri(r->airlightTable_.handle(), GL_TEXTURE_MIN_FILTER, GL_LINEAR);
        glTextureParameteri(r->airlightTable_.handle(), GL_TEXTURE_MAG_FILTER, GL_LINEAR);
        glTextureSubImage2D(r->airlightTable_.handle(), 0, 0, 0, table.angles, table.radii, GL_RED, GL_FLOAT, table.ratio.data());
        r->airlightTableBytes_ = table.ratio.size() * sizeof(float);
    }

    for (uint32_t i : marked) {
        Volume v;
        v.lightIndex = i;
        v.light = scene.lights[i].light;
        if (!createDistanceTarget(n, n, v.distance, v.depth, v.framebuffer)) {
            error = fmt::format("volumetric shadow map {}x{} R32F: framebuffer incomplete", n, n);
            return nullptr;
        }
        r->volumes_.push_back(std::move(v));
    }
    if (const GLenum e = glGetError(); e != GL_NO_ERROR) {
        error = fmt::format("volumetric renderer setup: GL error 0x{:x}", e);
        return nullptr;
    }
    return r;
}

size_t VolumetricRenderer::gpuBytes() const {
    const size_t n = size_t(settings_.shadowMapSize);
    return sceneBytes_ + airlightTableBytes_ + size_t(indexCount_) * 4 + size_t(patches_) * size_t(patches_) * 4 + meshBytes_ +
           volumes_.size() * n * n * 8 +
           size_t(sceneWidth_) * sceneHeight_ * 8;
}

// The light volume's mesh is the same for every light of this shadow-map size: the fixed grid's index
// buffer (the whole grid plus the apex fan), or for dynamic tessellation one level per patch; vertices
// come from gl_VertexID / gl_TessCoord and the shadow map (light_volume_grid.glsl).
bool VolumetricRenderer::ensureLightVolumeMesh(std::string& error) {
    const int base = settings_.lightVolumeGridSize > 0 ? settings_.lightVolumeGridSize : settings_.shadowMapSize;
    const bool dynamic = settings_.dynamicTessellation;
    const int cells = settings_.tessellationPatchCells;
    const int n = dynamic ? patchAlignedGridSize(base, cells) : base;
    if (n == meshGridSize_ && dynamic == meshDynamic_) return true;
    if (dynamic && !tessProgram_) {
        tessProgram_ = gl::compileTessellationProgram(kShader_light_volume_patch_vert, withGrid(kShader_light_volume_tesc, cells),
                                                      withGrid(kShader_light_volume_tese, cells),
                                                      withAirlight(kShader_light_volume_frag, settings_.airlightTable),
                                                      "light_volume_patch.vert+.tesc+.tese+light_volume.frag", error);
        if (!tessProgram_) return false;
        if (countsInFront(settings_)) {
            eyeTessProgram_ = gl::compileTessellationProgram(kShader_light_volume_patch_vert, withGrid(kShader_light_volume_tesc, cells),
                                                             withGrid(kShader_light_volume_tese, cells), kEyeFragment,
                                                             "light_volume_patch.vert+.tesc+.tese+light_volume_eye.frag", error);
            if (!eyeTessProgram_) return false;
        }
        levelsProgram_ = gl::compileComputeProgram(withGrid(kShader_light_volume_levels_comp, cells), "light_volume_levels.comp", error);
        if (!levelsProgram_) return false;
        // Mesa's llvmpipe (CI) mixes up the patches of one large tessellated draw (64 patches at full
        // level already lose some and repeat others: LightVolumeSurfaceIsClosed caught it); 16 a draw
        // keeps it right there. Other drivers get the patches in one draw.
        const std::string renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
        patchesPerDraw_ = renderer.find("llvmpipe") != std::string::npos ? 16 : 0;
    }
    GLuint name = 0;
    gridIndices_ = gl::Buffer();
    levels_ = gl::Buffer();
    meshIndices_ = gl::Buffer();
    meshCommands_ = gl::Buffer();
    meshEyeCommands_ = gl::Buffer();
    meshBytes_ = 0;
    indexCount_ = 0;
    patches_ = 0;
    if (dynamic) {
        patches_ = (n - 1) / cells;
        glCreateBuffers(1, &name);
        glNamedBufferStorage(name, GLsizeiptr(size_t(patches_) * size_t(patches_) * 4), nullptr, 0);
        levels_ = gl::Buffer(name);
        if (settings_.tessellateInCompute) {
            if (!meshProgram_) {
                meshProgram_ = gl::compileComputeProgram(withGrid(kShader_light_volume_mesh_comp, cells), "light_volume_mesh.comp", error);
                if (!meshProgram_) return false;
            }
            // A slot of 2 cells^2 triangles per patch (light_volume_mesh.comp's capacity), then the fan,
            // which never changes; its command (the last) is written here, the patches' by the pass.
            const size_t patchIndices = size_t(patches_) * size_t(patches_) * 2 * size_t(cells) * size_t(cells) * 3;
            const std::vector<uint32_t> fan = lightVolumeFanIndices(n);
            glCreateBuffers(1, &name);
            meshIndices_ = gl::Buffer(name);
            glNamedBufferStorage(name, GLsizeiptr((patchIndices + fan.size()) * 4), nullptr, GL_DYNAMIC_STORAGE_BIT);
            glNamedBufferSubData(name, GLintptr(patchIndices * 4), GLsizeiptr(fan.size() * 4), fan.data());
            const size_t commandCount = size_t(patches_) * size_t(patches_) + 1;
            std::vector<uint32_t> commands(commandCount * 5, 0u);
            uint32_t* fanCommand = &commands[(commandCount - 1) * 5];
            fanCommand[0] = uint32_t(fan.size());  // count
            fanCommand[1] = 1;                     // instances
            fanCommand[2] = uint32_t(patchIndices);  // first index
            glCreateBuffers(1, &name);
            meshCommands_ = gl::Buffer(name);
            glNamedBufferStorage(name, GLsizeiptr(commands.size() * 4), commands.data(), 0);
            // The eye's count draws no fan (light_volume_grid.glsl, eyeRayMayCross).
            fanCommand[0] = 0;
            glCreateBuffers(1, &name);
            meshEyeCommands_ = gl::Buffer(name);
            glNamedBufferStorage(name, GLsizeiptr(commands.size() * 4), commands.data(), 0);
            if (!meshVao_) {
                GLuint vao = 0;
                glCreateVertexArrays(1, &vao);
                meshVao_ = gl::VertexArray(vao);
            }
            glVertexArrayElementBuffer(meshVao_.handle(), meshIndices_.handle());
            meshBytes_ = (patchIndices + fan.size()) * 4 + 2 * commands.size() * 4;
        }
    } else {
        const std::vector<uint32_t> indices = lightVolumeIndices(n);
        glCreateBuffers(1, &name);
        glNamedBufferStorage(name, GLsizeiptr(indices.size() * 4), indices.data(), 0);
        gridIndices_ = gl::Buffer(name);
        glVertexArrayElementBuffer(gridVao_.handle(), name);
        indexCount_ = GLsizei(indices.size());
    }
    gridSize_ = meshGridSize_ = n;
    meshDynamic_ = dynamic;
    if (const GLenum e = glGetError(); e != GL_NO_ERROR) {
        error = fmt::format("light-volume mesh for a {}x{} grid: GL error 0x{:x}", n, n, e);
        return false;
    }
    return true;
}

bool VolumetricRenderer::setDynamicTessellation(bool on, std::string& error) {
    error.clear();
    const bool before = settings_.dynamicTessellation;
    settings_.dynamicTessellation = on;
    if (ensureLightVolumeMesh(error)) return true;
    settings_.dynamicTessellation = before;
    return false;
}

// The level pass of one light (light_volume_levels.comp): needs the grid uniforms of setLightUniforms
// and the light's frame on levelsProgram_ already.
void VolumetricRenderer::computeTessellationLevels(const Volume& v) {
    const GLuint p = levelsProgram_.handle();
    // An unoccluded block lies on the far sphere; flattened, its triangles sag by up to 1 - cos(theta)
    // of the radius, theta its angular diameter. The disk map moves a point by at most (1.27 + 0.79)
    // per unit of the square along a diagonal, the tangent plane turns that into at most tan(outer)
    // radians, so an s-cell block spans theta <= tan(outer) * 4.44 s / (N - 1); the far sphere sits at
    // kLightVolumeFarSlack times the range, so 1 - cos(theta) <= 1 - 1 / slack keeps the sag above it.
    const float tanOuter = spotShadowFrame(v.light).tanOuter;
    const double maxTheta = std::acos(1.0 / double(kLightVolumeFarSlack));
    const double cells = maxTheta * double(gridSize_ - 1) / (4.44 * std::max(double(tanOuter), 1e-6));
    int farFlat = 1;
    while (farFlat * 2 <= settings_.tessellationPatchCells && double(farFlat * 2) <= cells) farFlat *= 2;
    glProgramUniform1i(p, loc(p, "uPatches"), patches_);
    glProgramUniform1f(p, loc(p, "uTolerance"), settings_.tessellationTolerance);
    glProgramUniform1i(p, loc(p, "uFarFlatCells"), farFlat);
    glUseProgram(p);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, levels_.handle());
    glDispatchCompute(GLuint(patches_), GLuint(patches_), 1);
}

bool VolumetricRenderer::ensureSceneTarget(int width, int height) {
    if (width == sceneWidth_ && height == sceneHeight_ && sceneFramebuffer_) return true;
    sceneWidth_ = width;
    sceneHeight_ = height;
    volumeFramebuffer_ = gl::Framebuffer();  // it holds the old depth-stencil buffer
    return createDistanceTarget(width, height, sceneDistance_, sceneDepth_, sceneFramebuffer_, true);
}

// A framebuffer with the target's colour attachment and the camera's depth-stencil buffer, for the
// hidden-boundary count; 0 where the target's attachment cannot be shared (the default framebuffer),
// and then every boundary is shaded.
GLuint VolumetricRenderer::volumeFramebuffer(GLuint targetFramebuffer) {
    if (targetFramebuffer == 0 || !sceneDepth_) return 0;
    GLint type = GL_NONE, name = 0, level = 0;
    glGetNamedFramebufferAttachmentParameteriv(targetFramebuffer, GL_COLOR_ATTACHMENT0, GL_FRAMEBUFFER_ATTACHMENT_OBJECT_TYPE, &type);
    if (type != GL_TEXTURE && type != GL_RENDERBUFFER) return 0;
    glGetNamedFramebufferAttachmentParameteriv(targetFramebuffer, GL_COLOR_ATTACHMENT0, GL_FRAMEBUFFER_ATTACHMENT_OBJECT_NAME, &name);
    if (type == GL_TEXTURE)
        glGetNamedFramebufferAttachmentParameteriv(targetFramebuffer, GL_COLOR_ATTACHMENT0, GL_FRAMEBUFFER_ATTACHMENT_TEXTURE_LEVEL, &level);
    if (volumeFramebuffer_ && volumeTarget_ == std::make_tuple(GLenum(type), GLuint(name), level)) return volumeFramebuffer_.handle();
    GLuint fb = 0;
    glCreateFramebuffers(1, &fb);
    gl::Framebuffer framebuffer(fb);
    if (type == GL_TEXTURE) glNamedFramebufferTexture(fb, GL_COLOR_ATTACHMENT0, GLuint(name), level);
    else glNamedFramebufferRenderbuffer(fb, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, GLuint(name));
    glNamedFramebufferRenderbuffer(fb, GL_DEPTH_STENCIL_ATTACHMENT, GL_RENDERBUFFER, sceneDepth_.handle());
    if (glCheckNamedFramebufferStatus(fb, GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) return 0;  // e.g. a size mismatch
    volumeFramebuffer_ = std::move(framebuffer);
    volumeTarget_ = std::make_tuple(GLenum(type), GLuint(name), level);
    return fb;
}

void VolumetricRenderer::renderSceneDistance(const Camera& camera, int width, int height) {
    if (!ensureSceneTarget(width, height)) {
        log::error("volumetric scene-distance target {}x{} is incomplete", width, height);
        return;
    }
    const float clear[4] = {kNoSurface, 0, 0, 0};
    glBindFramebuffer(GL_FRAMEBUFFER, sceneFramebuffer_.handle());
    glViewport(0, 0, width, height);
    glClearNamedFramebufferfv(sceneFramebuffer_.handle(), GL_COLOR, 0, clear);
    glClearNamedFramebufferfi(sceneFramebuffer_.handle(), GL_DEPTH_STENCIL, 0, 1.0f, 0);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDisable(GL_BLEND);
    glDisable(GL_CULL_FACE);
    glDisable(GL_DEPTH_CLAMP);
    const glm::mat4 clip = camera.clipFromView(float(width) / float(height)) * camera.viewFromWorld();
    const GLuint p = distanceProgram_.handle();
    glUseProgram(p);
    glProgramUniformMatrix4fv(p, loc(p, "uClipFromWorld"), 1, GL_FALSE, glm::value_ptr(clip));
    glProgramUniform3fv(p, loc(p, "uOrigin"), 1, glm::value_ptr(camera.position));
    glBindVertexArray(sceneVao_.handle());
    if (sceneIndexCount_ > 0) glDrawElements(GL_TRIANGLES, sceneIndexCount_, GL_UNSIGNED_INT, nullptr);
}

void VolumetricRenderer::renderShadowMaps(const std::vector<Light>& lights) {
    const int n = settings_.shadowMapSize;
    const GLuint p = distanceProgram_.handle();
    glUseProgram(p);
    glBindVertexArray(sceneVao_.handle());
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDisable(GL_BLEND);
    glDisable(GL_CULL_FACE);  // the light sees back faces of single-sided walls: they still block it
    glDisable(GL_DEPTH_CLAMP);
    glViewport(0, 0, n, n);
    for (Volume& v : volumes_) {
        if (v.lightIndex < lights.size()) v.light = lights[v.lightIndex];
        const SpotShadowFrame frame = spotShadowFrame(v.light);
        v.u = frame.u;
        v.v = frame.v;
        v.shadowClipFromWorld = frame.shadowClipFromWorld;
        const float clear[4] = {kNoSurface, 0, 0, 0};
        glBindFramebuffer(GL_FRAMEBUFFER, v.framebuffer.handle());
        glClearNamedFramebufferfv(v.framebuffer.handle(), GL_COLOR, 0, clear);
        glClearNamedFramebufferfi(v.framebuffer.handle(), GL_DEPTH_STENCIL, 0, 1.0f, 0);
        glProgramUniformMatrix4fv(p, loc(p, "uClipFromWorld"), 1, GL_FALSE, glm::value_ptr(v.shadowClipFromWorld));
        glProgramUniform3fv(p, loc(p, "uOrigin"), 1, glm::value_ptr(v.light.position));
        if (sceneIndexCount_ > 0) glDrawElements(GL_TRIANGLES, sceneIndexCount_, GL_UNSIGNED_INT, nullptr);
    }
}

void VolumetricRenderer::setLightUniforms(GLuint p, const Volume& v) const {
    const glm::vec3 beta = medium_.extinction();
    const glm::vec3 coefficient = v.light.intensity * medium_.scattering / float(4.0 * std::numbers::pi);
    glProgramUniform3fv(p, loc(p, "uLightPosition"), 1, glm::value_ptr(v.light.position));
    glProgramUniform3fv(p, loc(p, "uLightCoefficient"), 1, glm::value_ptr(coefficient));
    glProgramUniform3fv(p, loc(p, "uBeta"), 1, glm::value_ptr(beta));
    glProgramUniform1i(p, loc(p, "uGreyBeta"), beta.x == beta.y && beta.y == beta.z);
    glProgramUniform1f(p, loc(p, "uLightRange"), v.light.rangeMeters);
    glProgramUniform3fv(p, loc(p, "uLightAxis"), 1, glm::value_ptr(glm::normalize(v.light.direction)));
    glProgramUniform1f(p, loc(p, "uShadowBias"), settings_.shadowBias);
}

void beginAdditivePass(GLuint targetFramebuffer, int width, int height) {
    glBindFramebuffer(GL_FRAMEBUFFER, targetFramebuffer);
    glViewport(0, 0, width, height);
    glDisable(GL_DEPTH_TEST);
    glDisable(GL_CULL_FACE);
    glEnable(GL_BLEND);
    glBlendEquation(GL_FUNC_ADD);
    glBlendFunc(GL_ONE, GL_ONE);
}

void VolumetricRenderer::renderLightVolumes(const Camera& camera, GLuint targetFramebuffer, int width, int height,
                                            gl::PassTimer* timer) {
    const glm::mat4 clip = camera.clipFromView(float(width) / float(height)) * camera.viewFromWorld();
    drawLightVolumes(clip, camera.position, targetFramebuffer, width, height, nullptr, nullptr, timer);
}

std::vector<glm::vec3> VolumetricRenderer::captureLightVolume(size_t i) {
    if (i >= volumes_.size()) return {};
    Capture capture;
    // Tessellated: a patch at inner level L with outer levels o_e makes 2 (L-2)^2 + sum_e (o_e + L - 2)
    // triangles at most, and a fan patch (inner 1 rounds up to 2: one centre vertex) 32 + 3.
    const size_t cells = size_t(settings_.tessellationPatchCells), patches = size_t(patches_);
    capture.capacity = settings_.dynamicTessellation
                           ? patches * patches * (2 * cells * cells + 8 * cells) + 4 * patches * (cells + 3)
                           : lightVolumeTriangles();
    GLuint name = 0;
    glCreateBuffers(1, &name);
    gl::Buffer buffer(name);
    glNamedBufferStorage(name, GLsizeiptr(capture.capacity * 36), nullptr, 0);
    capture.buffer = name;
    glEnable(GL_RASTERIZER_DISCARD);
    // Any complete framebuffer: nothing reaches it.
    const GLuint fb = sceneFramebuffer_ ? sceneFramebuffer_.handle() : volumes_[i].framebuffer.handle();
    drawLightVolumes(glm::mat4(1.0f), glm::vec3(0.0f), fb, 1, 1, &volumes_[i], &capture, nullptr);
    glDisable(GL_RASTERIZER_DISCARD);
    std::vector<glm::vec3> out(capture.written * 3);
    if (!out.empty()) glGetNamedBufferSubData(name, 0, GLsizeiptr(out.size() * 12), out.data());
    return out;
}

// One draw of drawLightVolumes, recorded after what `capture` holds: GL refuses a program change while
// transform feedback records (and a resumed one must keep its program), so each draw gets its own.
template <class Draw>
void VolumetricRenderer::recordDraw(Capture* capture, Draw&& draw) {
    if (!capture) {
        draw();
        return;
    }
    glBindBufferRange(GL_TRANSFORM_FEEDBACK_BUFFER, 0, capture->buffer, GLintptr(capture->written * 36),
                      GLsizeiptr((capture->capacity - capture->written) * 36));
    GLuint query = 0;
    glGenQueries(1, &query);
    glBeginQuery(GL_TRANSFORM_FEEDBACK_PRIMITIVES_WRITTEN, query);
    glBeginTransformFeedback(GL_TRIANGLES);
    draw();
    glEndTransformFeedback();
    glEndQuery(GL_TRANSFORM_FEEDBACK_PRIMITIVES_WRITTEN);
    GLuint written = 0;
    glGetQueryObjectuiv(query, GL_QUERY_RESULT, &written);
    glDeleteQueries(1, &query);
    glBindBufferBase(GL_TRANSFORM_FEEDBACK_BUFFER, 0, 0);
    capture->written += written;
}

void VolumetricRenderer::drawLightVolumes(const glm::mat4& clip, const glm::vec3& eye, GLuint targetFramebuffer, int width,
                                          int height, const Volume* only, Capture* capture, gl::PassTimer* timer) {
    auto begin = [&](const char* name) {
        if (timer) timer->begin(name);
    };
    const bool dynamic = settings_.dynamicTessellation;
    // The grid uniforms (light_volume_grid.glsl) on every program that places grid vertices.
    auto setGrid = [&](GLuint p, const Volume& v, const SpotShadowFrame& frame) {
        setLightUniforms(p, v);
        glProgramUniform1i(p, loc(p, "uGridSize"), gridSize_);
        glProgramUniform1i(p, loc(p, "uShadowDistance"), 1);
        glProgramUniform3fv(p, loc(p, "uLightU"), 1, glm::value_ptr(v.u));
        glProgramUniform3fv(p, loc(p, "uLightV"), 1, glm::value_ptr(v.v));
        glProgramUniform1f(p, loc(p, "uTanOuter"), frame.tanOuter);
        glProgramUniform1f(p, loc(p, "uFarDistance"), frame.farDistanceMeters);
    };
    const bool tessellated = dynamic && !settings_.tessellateInCompute;  // by the tessellation stages
    const GLuint drawProgram = tessellated ? tessProgram_.handle() : lightVolumeProgram_.handle();
    glProgramUniformMatrix4fv(drawProgram, loc(drawProgram, "uClipFromWorld"), 1, GL_FALSE, glm::value_ptr(clip));
    glProgramUniform3fv(drawProgram, loc(drawProgram, "uEye"), 1, glm::value_ptr(eye));
    glProgramUniform1i(drawProgram, loc(drawProgram, "uSceneDistance"), 0);
    glProgramUniform1i(drawProgram, loc(drawProgram, "uAirlightTable"), GLint(kAirlightTableUnit));
    if (tessellated) glProgramUniform1i(drawProgram, loc(drawProgram, "uPatches"), patches_);
    for (const Volume& v : volumes_) {
        if (only != nullptr && &v != only) continue;
        const SpotShadowFrame frame = spotShadowFrame(v.light);
        const glm::vec3 eyeDirection = eyeRayDirection(eye, v.light.position, frame.axis);
        setGrid(drawProgram, v, frame);
        glBindTextureUnit(1, v.distance.handle());
        if (dynamic) {
            begin("LightVolumeLevels");
            setGrid(levelsProgram_.handle(), v, frame);
            // Patches outside the camera's view pyramid are culled, except for a capture, which wants the
            // whole surface (and has no camera).
            const GLuint lp = levelsProgram_.handle();
            glProgramUniform1i(lp, loc(lp, "uCull"), capture == nullptr && settings_.cullOffScreenPatches ? 1 : 0);
            glProgramUniformMatrix4fv(lp, loc(lp, "uCullClipFromWorld"), 1, GL_FALSE, glm::value_ptr(clip));
            // The eye's count needs the patches around its ray, seen or not.
            glProgramUniform1i(lp, loc(lp, "uKeepEyeRay"), capture == nullptr && countsInFront(settings_) ? 1 : 0);
            glProgramUniform3fv(lp, loc(lp, "uEyeDirection"), 1, glm::value_ptr(eyeDirection));
            computeTessellationLevels(v);
            glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
            if (!tessellated) {
                begin("LightVolumeMesh");
                const GLuint mp = meshProgram_.handle();
                setGrid(mp, v, frame);  // eyeRayMayCross places grid directions
                glProgramUniform1i(mp, loc(mp, "uPatches"), patches_);
                glProgramUniform3fv(mp, loc(mp, "uEyeDirection"), 1, glm::value_ptr(eyeDirection));
                glUseProgram(mp);
                glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, levels_.handle());
                glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, meshIndices_.handle());
                glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, meshCommands_.handle());
                glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 3, meshEyeCommands_.handle());
                glDispatchCompute(GLuint(patches_), GLuint(patches_), 1);
                glMemoryBarrier(GL_COMMAND_BARRIER_BIT | GL_ELEMENT_ARRAY_BARRIER_BIT);
            }
        }
        // The volume's triangles with `program` (bound here), of whichever mesh this renderer draws; for
        // the eye's count (`eyeOnly`) only those around the eye's ray (light_volume_grid.glsl,
        // eyeRayMayCross; the fixed grid's rows around it, lightVolumeRowsAround).
        auto drawVolume = [&](GLuint program, Capture* into, bool eyeOnly) {
            glUseProgram(program);
            if (dynamic && !tessellated) {
                // every patch's slot, then the fan (light_volume_mesh.comp)
                glBindVertexArray(meshVao_.handle());
                glBindBuffer(GL_DRAW_INDIRECT_BUFFER, eyeOnly ? meshEyeCommands_.handle() : meshCommands_.handle());
                const GLsizei draws = GLsizei(patches_ * patches_ + 1);
                recordDraw(into, [&] { glMultiDrawElementsIndirect(GL_TRIANGLES, GL_UNSIGNED_INT, nullptr, draws, 0); });
                glBindBuffer(GL_DRAW_INDIRECT_BUFFER, 0);
            } else if (dynamic) {
                // the grid's patches, then the fan's (light_volume.tesc)
                glBindVertexArray(gridVao_.handle());
                glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, levels_.handle());
                glPatchParameteri(GL_PATCH_VERTICES, 1);
                const int total = patches_ * patches_ + 4 * patches_;
                const int chunk = patchesPerDraw_ > 0 ? patchesPerDraw_ : total;
                recordDraw(into, [&] {
                    for (int first = 0; first < total; first += chunk) glDrawArrays(GL_PATCHES, first, std::min(chunk, total - first));
                });
            } else if (eyeOnly) {
                // lightVolumeIndices: row j of cells is indices [6 (N-1) j, 6 (N-1) (j+1))
                const GridRows rows = lightVolumeRowsAround(frame, eyeDirection, gridSize_);
                const size_t perRow = size_t(6) * size_t(gridSize_ - 1);
                glBindVertexArray(gridVao_.handle());
                if (rows.first <= rows.last)
                    glDrawElements(GL_TRIANGLES, GLsizei(perRow * size_t(rows.last - rows.first + 1)), GL_UNSIGNED_INT,
                                   reinterpret_cast<const void*>(perRow * size_t(rows.first) * 4));
            } else {
                glBindVertexArray(gridVao_.handle());
                recordDraw(into, [&] { glDrawElements(GL_TRIANGLES, indexCount_, GL_UNSIGNED_INT, nullptr); });
            }
        };
        // The boundaries on one side of the visible surface are counted in the stencil, not shaded
        // (light_volume_surface.frag adds one airlight for them after): with countInFrontOfSurface those
        // in front (depth test passed: front faces +1, back faces -1; they are shaded too), with the
        // eye's own count beside them; otherwise those behind (depth test failed: back faces +1, front
        // faces -1), the z-fail way.
        const GLuint counted = capture == nullptr && settings_.countHiddenBoundaries ? volumeFramebuffer(targetFramebuffer) : 0;
        const bool inFront = counted != 0 && countsInFront(settings_);
        // No near/far clipping: a boundary between the eye and the near plane (eye just inside or outside
        // the lit volume) must still produce its fragment; clamping only changes window depth, which
        // then sits in front of the scene, where the boundary is.
        glEnable(GL_DEPTH_CLAMP);
        if (inFront) {
            // One pixel whose ray runs from the eye straight away from the light (light_volume_eye.frag).
            begin("LightVolumeEye");
            const glm::vec3 d = eyeDirection;
            const glm::vec3 up = std::abs(d.y) < 0.9f ? glm::vec3(0, 1, 0) : glm::vec3(1, 0, 0);
            const glm::mat4 eyeClip = glm::perspective(1e-3f, 1.0f, 1e-3f, 1.0f) * glm::lookAt(eye, eye + d, up);
            const GLuint ep = tessellated ? eyeTessProgram_.handle() : eyeProgram_.handle();
            setGrid(ep, v, frame);
            glProgramUniformMatrix4fv(ep, loc(ep, "uClipFromWorld"), 1, GL_FALSE, glm::value_ptr(eyeClip));
            glProgramUniform3fv(ep, loc(ep, "uEyeDirection"), 1, glm::value_ptr(eyeDirection));
            if (tessellated) {
                glProgramUniform1i(ep, loc(ep, "uPatches"), patches_);
                glProgramUniform1i(ep, loc(ep, "uEyeRayOnly"), 1);
            }
            beginAdditivePass(eyeFramebuffer_.handle(), 1, 1);
            const float zero[4] = {0, 0, 0, 0};
            glClearNamedFramebufferfv(eyeFramebuffer_.handle(), GL_COLOR, 0, zero);
            drawVolume(ep, nullptr, true);
        }
        beginAdditivePass(counted != 0 ? counted : targetFramebuffer, width, height);
        if (counted != 0) {
            begin("LightVolumeStencilClear");
            const GLint zero = 0;
            glClearNamedFramebufferiv(counted, GL_STENCIL, 0, &zero);
            glEnable(GL_DEPTH_TEST);
            glDepthFunc(GL_LESS);
            glDepthMask(GL_FALSE);
            glEnable(GL_STENCIL_TEST);
            glStencilFunc(GL_ALWAYS, 0, 0xff);
            if (inFront) {
                glStencilOpSeparate(GL_FRONT, GL_KEEP, GL_KEEP, GL_INCR_WRAP);
                glStencilOpSeparate(GL_BACK, GL_KEEP, GL_KEEP, GL_DECR_WRAP);
            } else {
                glStencilOpSeparate(GL_FRONT, GL_KEEP, GL_DECR_WRAP, GL_KEEP);
                glStencilOpSeparate(GL_BACK, GL_KEEP, GL_INCR_WRAP, GL_KEEP);
            }
        }
        begin("LightVolumeBoundaries");
        glBindTextureUnit(0, sceneDistance_.handle());
        if (airlightTable_) glBindTextureUnit(kAirlightTableUnit, airlightTable_.handle());
        drawVolume(drawProgram, capture, false);
        if (counted != 0) {
            // One airlight to the surface where the count says it is lit: the count 1 behind the surface;
            // in front, the surface's inside minus the eye's, 1 with the eye outside and 0 with it inside.
            begin("LightVolumeSurface");
            glDisable(GL_DEPTH_TEST);
            glDepthMask(GL_TRUE);
            glStencilOp(GL_KEEP, GL_KEEP, GL_KEEP);
            const GLuint p = surfaceProgram_.handle();
            setLightUniforms(p, v);
            glProgramUniformMatrix4fv(p, loc(p, "uWorldFromClip"), 1, GL_FALSE, glm::value_ptr(glm::inverse(clip)));
            glProgramUniform3fv(p, loc(p, "uEye"), 1, glm::value_ptr(eye));
            glProgramUniform2f(p, loc(p, "uViewportSize"), float(width), float(height));
            glProgramUniform1i(p, loc(p, "uSceneDistance"), 0);
            glProgramUniform1i(p, loc(p, "uAirlightTable"), GLint(kAirlightTableUnit));
            glUseProgram(p);
            glBindVertexArray(emptyVao_.handle());
            glProgramUniform1i(p, loc(p, "uEyeCounted"), inFront ? 1 : 0);
            if (inFront) {
                glProgramUniform1i(p, loc(p, "uEyeCount"), GLint(kEyeCountUnit));
                glBindTextureUnit(kEyeCountUnit, eyeCount_.handle());
                for (const int eyeInside : {0, 1}) {
                    glStencilFunc(GL_EQUAL, 1 - eyeInside, 0xff);
                    glProgramUniform1i(p, loc(p, "uEyeInside"), eyeInside);
                    glDrawArrays(GL_TRIANGLES, 0, 3);
                }
            } else {
                glStencilFunc(GL_EQUAL, 1, 0xff);
                glDrawArrays(GL_TRIANGLES, 0, 3);
            }
            glDisable(GL_STENCIL_TEST);
        }
    }
    if (timer) timer->end();
    glDisable(GL_DEPTH_CLAMP);
    glDisable(GL_BLEND);
}

void VolumetricRenderer::renderRayMarch(const Camera& camera, GLuint targetFramebuffer, int width, int height, int steps) {
    beginAdditivePass(targetFramebuffer, width, height);
    const GLuint p = rayMarchProgram_.handle();
    glUseProgram(p);
    const glm::mat4 clip = camera.clipFromView(float(width) / float(height)) * camera.viewFromWorld();
    const glm::mat4 worldFromClip = glm::inverse(clip);
    glProgramUniformMatrix4fv(p, loc(p, "uWorldFromClip"), 1, GL_FALSE, glm::value_ptr(worldFromClip));
    glProgramUniform3fv(p, loc(p, "uEye"), 1, glm::value_ptr(camera.position));
    glProgramUniform2f(p, loc(p, "uViewportSize"), float(width), float(height));
    glProgramUniform1i(p, loc(p, "uSteps"), std::max(1, steps));
    glProgramUniform1f(p, loc(p, "uPhaseG"), medium_.phaseG);
    glProgramUniform1i(p, loc(p, "uSceneDistance"), 0);
    glProgramUniform1i(p, loc(p, "uShadowDistance"), 1);
    glBindTextureUnit(0, sceneDistance_.handle());
    glBindVertexArray(emptyVao_.handle());
    for (const Volume& v : volumes_) {
        setLightUniforms(p, v);
        glProgramUniformMatrix4fv(p, loc(p, "uShadowClipFromWorld"), 1, GL_FALSE, glm::value_ptr(v.shadowClipFromWorld));
        glProgramUniform1f(p, loc(p, "uCosOuter"), std::max(v.light.cosOuter, std::cos(kLightVolumeMaxHalfAngleRadians)));
        glBindTextureUnit(1, v.distance.handle());
        glDrawArrays(GL_TRIANGLES, 0, 3);
    }
    glDisable(GL_BLEND);
}

void VolumetricRenderer::render(const Camera& camera, const std::vector<Light>& lights, GLuint targetFramebuffer, int width,
                                int height, VolumetricMethod method, int rayMarchSteps, gl::PassTimer* timer) {
    auto begin = [&](const char* name) {
        if (timer) timer->begin(name);
    };
    begin("SceneDistance");
    renderSceneDistance(camera, width, height);
    begin("ShadowMap");
    renderShadowMaps(lights);
    if (method == VolumetricMethod::LightVolume) {
        begin("LightVolume");
        renderLightVolumes(camera, targetFramebuffer, width, height);
    } else {
        begin("RayMarch");
        renderRayMarch(camera, targetFramebuffer, width, height, rayMarchSteps);
    }
    if (timer) timer->end();
}

}  // namespace lw::media

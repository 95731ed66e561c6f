#include "client/media/volumetric_renderer.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <fmt/format.h>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/type_ptr.hpp>

#include "client/gl/shader.h"
#include "media_shaders_embedded.h"
#include "shared/light_volume.h"
#include "shared/log.h"

namespace lw::media {
namespace {

// Shadow maps hold radial distance; where nothing was drawn they keep this ("unoccluded").
constexpr float kNoSurface = 1e30f;
std::string withAirlight(const char* fragmentBody) {
    return std::string("#version 450 core\n") + kShader_airlight_glsl + "\n" + fragmentBody;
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

bool createDistanceTarget(int width, int height, gl::Texture& color, gl::Renderbuffer& depth, gl::Framebuffer& fbo) {
    color = createTexture2D(GL_R32F, width, height);
    GLuint rb = 0;
    glCreateRenderbuffers(1, &rb);
    glNamedRenderbufferStorage(rb, GL_DEPTH_COMPONENT32F, width, height);
    depth = gl::Renderbuffer(rb);
    GLuint fb = 0;
    glCreateFramebuffers(1, &fb);
    glNamedFramebufferTexture(fb, GL_COLOR_ATTACHMENT0, color.handle(), 0);
    glNamedFramebufferRenderbuffer(fb, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, rb);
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
    r->lightVolumeProgram_ = gl::compileProgram(kShader_light_volume_vert, withAirlight(kShader_light_volume_frag),
                                                "light_volume.vert+light_volume.frag", error);
    if (!r->lightVolumeProgram_) return nullptr;
    r->rayMarchProgram_ = gl::compileProgram(kShader_fullscreen_vert, withAirlight(kShader_ray_march_frag),
                                             "fullscreen.vert+ray_march.frag", error);
    if (!r->rayMarchProgram_) return nullptr;

    // Opaque geometry, positions only: both distance passes need nothing else.
    std::vector<glm::vec3> positions;
    std::vector<uint32_t> indices;
    for (const Mesh& m : scene.meshes) {
        const uint32_t base = uint32_t(positions.size());
        positions.insert(positions.end(), m.positions.begin(), m.positions.end());
        for (uint32_t i : m.indices) indices.push_back(base + i);
    }
    static_assert(sizeof(glm::vec3) == 12, "tightly packed vec3 positions");
    GLuint names[3] = {};
    glCreateBuffers(3, names);
    r->sceneVertices_ = gl::Buffer(names[0]);
    r->sceneIndices_ = gl::Buffer(names[1]);
    r->gridIndices_ = gl::Buffer(names[2]);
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

    // The light volume's grid is the same for every light of this shadow-map size: one index buffer;
    // the vertices come from gl_VertexID and the shadow map (light_volume.vert).
    const std::vector<uint32_t> grid = lightVolumeIndices(gridSize);
    r->gridSize_ = gridSize;
    glNamedBufferStorage(names[2], GLsizeiptr(grid.size() * 4), grid.data(), 0);
    r->indexCount_ = GLsizei(grid.size());
    glVertexArrayElementBuffer(vaos[1], names[2]);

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
    return sceneBytes_ + size_t(indexCount_) * 4 + volumes_.size() * n * n * 8 + size_t(sceneWidth_) * sceneHeight_ * 8;
}

bool VolumetricRenderer::ensureSceneTarget(int width, int height) {
    if (width == sceneWidth_ && height == sceneHeight_ && sceneFramebuffer_) return true;
    sceneWidth_ = width;
    sceneHeight_ = height;
    return createDistanceTarget(width, height, sceneDistance_, sceneDepth_, sceneFramebuffer_);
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

void VolumetricRenderer::renderLightVolumes(const Camera& camera, GLuint targetFramebuffer, int width, int height) {
    beginAdditivePass(targetFramebuffer, width, height);
    // No near/far clipping: a boundary between the eye and the near plane (eye just inside or outside
    // the lit volume) must still produce its fragment; clamping only changes window depth, unused here.
    glEnable(GL_DEPTH_CLAMP);
    const GLuint p = lightVolumeProgram_.handle();
    glUseProgram(p);
    const glm::mat4 clip = camera.clipFromView(float(width) / float(height)) * camera.viewFromWorld();
    glProgramUniformMatrix4fv(p, loc(p, "uClipFromWorld"), 1, GL_FALSE, glm::value_ptr(clip));
    glProgramUniform3fv(p, loc(p, "uEye"), 1, glm::value_ptr(camera.position));
    glProgramUniform1i(p, loc(p, "uGridSize"), gridSize_);
    glProgramUniform1i(p, loc(p, "uSceneDistance"), 0);
    glProgramUniform1i(p, loc(p, "uShadowDistance"), 1);
    glBindTextureUnit(0, sceneDistance_.handle());
    glBindVertexArray(gridVao_.handle());
    for (const Volume& v : volumes_) {
        setLightUniforms(p, v);
        const SpotShadowFrame frame = spotShadowFrame(v.light);
        glProgramUniform3fv(p, loc(p, "uLightU"), 1, glm::value_ptr(v.u));
        glProgramUniform3fv(p, loc(p, "uLightV"), 1, glm::value_ptr(v.v));
        glProgramUniform1f(p, loc(p, "uTanOuter"), frame.tanOuter);
        glProgramUniform1f(p, loc(p, "uFarDistance"), frame.farDistanceMeters);
        glBindTextureUnit(1, v.distance.handle());
        glDrawElements(GL_TRIANGLES, indexCount_, GL_UNSIGNED_INT, nullptr);
    }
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

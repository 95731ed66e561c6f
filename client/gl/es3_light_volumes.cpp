#include "client/gl/es3_light_volumes.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <fmt/format.h>
#include <glm/gtc/type_ptr.hpp>

#include "client/gl/gl_caps.h"
#include "client/gl/shader.h"
#include "shaders_embedded.h"  // generated from client/shaders/ at build time
#include "shared/light_volume.h"
#include "shared/log.h"

namespace lw::gl {
namespace {

// 2048 is the smallest GL_MAX_TEXTURE_SIZE ES 3.0 guarantees: a shadow map (and a grid of one vertex
// per texel) of that size works on every ES 3.0 GPU.
constexpr int kMaxShadowMapSize = 2048;
// The grid's index buffer holds 6 (N-1)^2 + 12 (N-1) 32-bit indices: 100 MB at N = 2048.
constexpr int kMaxGridSize = 2048;

GLint loc(GLuint program, const char* name) { return glGetUniformLocation(program, name); }

void setNearest(GLenum target) {
    glTexParameteri(target, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(target, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glTexParameteri(target, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(target, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
}

// A NEAREST-sampled texture of `format` and a framebuffer with it as its only attachment.
bool createTextureTarget(int width, int height, GLenum format, GLenum attachment, Texture& texture, Framebuffer& fbo) {
    GLuint tex = 0;
    glGenTextures(1, &tex);
    texture = Texture(tex);
    glBindTexture(GL_TEXTURE_2D, tex);
    glTexStorage2D(GL_TEXTURE_2D, 1, format, width, height);
    setNearest(GL_TEXTURE_2D);
    glBindTexture(GL_TEXTURE_2D, 0);
    GLuint fb = 0;
    glGenFramebuffers(1, &fb);
    fbo = Framebuffer(fb);
    glBindFramebuffer(GL_FRAMEBUFFER, fb);
    glFramebufferTexture2D(GL_FRAMEBUFFER, attachment, GL_TEXTURE_2D, tex, 0);
    if (attachment == GL_DEPTH_ATTACHMENT) {
        const GLenum none = GL_NONE;
        glDrawBuffers(1, &none);
        glReadBuffer(GL_NONE);
    }
    return glCheckFramebufferStatus(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE;
}

// A depth-only framebuffer over a DEPTH_COMPONENT32F texture (core ES 3.0, sampleable with NEAREST and
// no compare mode): distance.frag writes distance / max distance as window depth.
bool createDistanceTarget(int width, int height, Texture& depth, Framebuffer& fbo) {
    return createTextureTarget(width, height, GL_DEPTH_COMPONENT32F, GL_DEPTH_ATTACHMENT, depth, fbo);
}

void drawDistances(GLuint program, const glm::mat4& clipFromWorld, const glm::vec3& origin, float maxDistance, const SceneMesh& mesh) {
    glUseProgram(program);
    glUniformMatrix4fv(loc(program, "uClipFromWorld"), 1, GL_FALSE, glm::value_ptr(clipFromWorld));
    glUniform3fv(loc(program, "uOrigin"), 1, glm::value_ptr(origin));
    glUniform1f(loc(program, "uInvMaxDistance"), 1.0f / maxDistance);
    glClearDepthf(1.0f);
    glClear(GL_DEPTH_BUFFER_BIT);
    mesh.draw();
}

// The largest distance from the eye to a point of its view frustum: the far plane's corners.
float frustumMaxDistance(const Camera& camera, float aspect) {
    const float ty = std::tan(0.5f * camera.yfovRadians), tx = ty * aspect;
    return camera.farMeters * std::sqrt(1.0f + tx * tx + ty * ty) * 1.01f;
}

}  // namespace

FloatTargetSupport FloatTargetSupport::ofCurrentContext() {
    FloatTargetSupport s;
    s.colorBufferFloat = currentHasExtension("GL_EXT_color_buffer_float");
    s.colorBufferHalfFloat = currentHasExtension("GL_EXT_color_buffer_half_float");
    s.floatBlend = currentHasExtension("GL_EXT_float_blend");
    return s;
}

Es3LightVolumes::~Es3LightVolumes() = default;

std::unique_ptr<Es3LightVolumes> Es3LightVolumes::create(const Scene& scene, const Es3LightVolumeSettings& settings, std::string& error) {
    error.clear();
    if (!scene.medium) return nullptr;  // no medium, no volumetric pass (DESIGN.md "Scenes decide the work")
    const std::vector<uint32_t> marked = lightVolumeLights(scene);
    if (marked.empty()) return nullptr;
    const int n = settings.shadowMapSize;
    if (n < 2 || n > kMaxShadowMapSize) {
        error = fmt::format("volumetric shadow-map size {} must lie in 2..{}", n, kMaxShadowMapSize);
        return nullptr;
    }
    const int gridSize = settings.lightVolumeGridSize > 0 ? settings.lightVolumeGridSize : n;
    if (gridSize < 2 || gridSize > kMaxGridSize) {
        error = fmt::format("light-volume grid size {} must lie in 2..{}", gridSize, kMaxGridSize);
        return nullptr;
    }
    const FloatTargetSupport floats = settings.overrideFloatTargets ? settings.floatTargets : FloatTargetSupport::ofCurrentContext();
    if (!floats.any()) {
        log::warn("{}: volumetric single scattering is off: this ES 3.0 context has neither GL_EXT_color_buffer_float "
                  "nor GL_EXT_color_buffer_half_float, and the light volumes' signed additive airlight needs a "
                  "blendable float colour buffer",
                  scene.name);
        return nullptr;
    }
    if (!scene.medium->isotropic())
        log::warn("{}: medium phase g = {} is rendered isotropic: the closed-form airlight (Sun et al. 2005, "
                  "Paper II) assumes isotropic scattering",
                  scene.name, scene.medium->phaseG);

    std::unique_ptr<Es3LightVolumes> r(new Es3LightVolumes());
    r->settings_ = settings;
    r->medium_ = *scene.medium;
    // 32-bit blending needs EXT_float_blend on top of EXT_color_buffer_float; 16-bit float blending
    // comes with either colour-buffer extension. Half floats keep 11 bits, and the light volume's
    // fragments add and subtract airlight of the whole ray before cancelling, so 32 bits where possible.
    r->halfFloat_ = !(floats.colorBufferFloat && floats.floatBlend);

    r->distanceProgram_ = compileProgram(kShader_distance_vert, kShader_distance_frag, "distance.vert+distance.frag", error);
    if (!r->distanceProgram_) return nullptr;
    r->lightVolumeProgram_ = compileProgram(kShader_light_volume_vert, kShader_light_volume_frag, "light_volume.vert+light_volume.frag", error);
    if (!r->lightVolumeProgram_) return nullptr;
    r->backgroundProgram_ = compileProgram(kShader_fullscreen_far_vert, kShader_airlight_background_frag,
                                           "fullscreen_far.vert+airlight_background.frag", error);
    if (!r->backgroundProgram_) return nullptr;

    // The grid is the same for every light: one index buffer; its vertices come from gl_VertexID and
    // the shadow map (light_volume.vert), so the vertex array has no attributes.
    const std::vector<uint32_t> grid = lightVolumeIndices(gridSize);
    r->gridSize_ = gridSize;
    r->indexCount_ = GLsizei(grid.size());
    GLuint vao = 0, ibo = 0, emptyVao = 0;
    glGenVertexArrays(1, &emptyVao);
    r->emptyVao_ = VertexArray(emptyVao);
    glGenVertexArrays(1, &vao);
    r->gridVao_ = VertexArray(vao);
    glGenBuffers(1, &ibo);
    r->gridIndices_ = Buffer(ibo);
    glBindVertexArray(vao);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, ibo);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, GLsizeiptr(grid.size() * sizeof(uint32_t)), grid.data(), GL_STATIC_DRAW);
    glBindVertexArray(0);

    for (uint32_t i : marked) {
        Volume v;
        v.lightIndex = i;
        v.light = scene.lights[i].light;
        if (!createDistanceTarget(n, n, v.distance, v.framebuffer)) {
            error = fmt::format("volumetric shadow map {}x{} DEPTH_COMPONENT32F: framebuffer incomplete", n, n);
            return nullptr;
        }
        r->volumes_.push_back(std::move(v));
    }
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    if (const GLenum e = glGetError(); e != GL_NO_ERROR) {
        error = fmt::format("ES 3.0 light volumes setup: {}", glErrorName(e));
        return nullptr;
    }
    return r;
}

size_t Es3LightVolumes::gpuBytes() const {
    const size_t n = size_t(settings_.shadowMapSize);
    const size_t airlightTexel = halfFloat_ ? 8 : 16;
    return size_t(indexCount_) * 4 + volumes_.size() * n * n * 4 + size_t(width_) * size_t(height_) * (4 + airlightTexel);
}

std::string Es3LightVolumes::summary() const {
    return fmt::format("single scattering: {} light volume(s) of {} triangles, shadow map {}, {} target, {:.1f} MB", volumes_.size(),
                       lightVolumeTriangles(), settings_.shadowMapSize, halfFloat_ ? "RGBA16F" : "RGBA32F", double(gpuBytes()) / 1e6);
}

bool Es3LightVolumes::ensureTargets(int width, int height) {
    if (width == width_ && height == height_ && sceneFramebuffer_ && airlightFramebuffer_) return true;
    width_ = width;
    height_ = height;
    if (!createDistanceTarget(width, height, sceneDistance_, sceneFramebuffer_)) return false;
    return createTextureTarget(width, height, halfFloat_ ? GL_RGBA16F : GL_RGBA32F, GL_COLOR_ATTACHMENT0, airlight_, airlightFramebuffer_);
}

void Es3LightVolumes::renderSceneDistance(const Camera& camera, const SceneMesh& mesh, int width, int height) {
    const float aspect = float(width) / float(height);
    sceneMaxDistanceMeters_ = frustumMaxDistance(camera, aspect);
    glBindFramebuffer(GL_FRAMEBUFFER, sceneFramebuffer_.handle());
    glViewport(0, 0, width, height);
    drawDistances(distanceProgram_.handle(), camera.clipFromView(aspect) * camera.viewFromWorld(), camera.position, sceneMaxDistanceMeters_, mesh);
}

void Es3LightVolumes::renderShadowMaps(const SceneMesh& mesh) {
    const int n = settings_.shadowMapSize;
    glViewport(0, 0, n, n);
    for (Volume& v : volumes_) {
        const SpotShadowFrame frame = spotShadowFrame(v.light);
        // Beyond the shadow frustum's far plane (1.5 x the volume's far distance) at any corner: depth 1
        // stays "unoccluded", where the volume closes at its far distance anyway.
        v.maxDistanceMeters = 2.0f * 1.5f * frame.farDistanceMeters;
        glBindFramebuffer(GL_FRAMEBUFFER, v.framebuffer.handle());
        drawDistances(distanceProgram_.handle(), frame.shadowClipFromWorld, v.light.position, v.maxDistanceMeters, mesh);
    }
}

void Es3LightVolumes::renderLightVolumes(const Camera& camera, int width, int height) {
    glBindFramebuffer(GL_FRAMEBUFFER, airlightFramebuffer_.handle());
    glViewport(0, 0, width, height);
    glDisable(GL_DEPTH_TEST);
    glEnable(GL_BLEND);
    glBlendEquation(GL_FUNC_ADD);
    glBlendFunc(GL_ONE, GL_ONE);
    const GLuint p = lightVolumeProgram_.handle();
    glUseProgram(p);
    const float aspect = float(width) / float(height);
    const glm::mat4 clip = camera.clipFromView(aspect) * camera.viewFromWorld();
    glUniformMatrix4fv(loc(p, "uClipFromWorld"), 1, GL_FALSE, glm::value_ptr(clip));
    glUniform3fv(loc(p, "uEye"), 1, glm::value_ptr(camera.position));
    glUniform1i(loc(p, "uGridSize"), gridSize_);
    glUniform1f(loc(p, "uShadowBias"), settings_.shadowBias);
    glUniform1f(loc(p, "uSceneMaxDistance"), sceneMaxDistanceMeters_);
    glUniform1i(loc(p, "uSceneDistance"), 0);
    glUniform1i(loc(p, "uShadowDistance"), 1);
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D, sceneDistance_.handle());
    const glm::vec3 beta = medium_.extinction();
    glUniform3fv(loc(p, "uBeta"), 1, glm::value_ptr(beta));
    glUniform1i(loc(p, "uGreyBeta"), beta.x == beta.y && beta.y == beta.z);
    glBindVertexArray(gridVao_.handle());
    for (const Volume& v : volumes_) {
        const SpotShadowFrame frame = spotShadowFrame(v.light);
        const glm::vec3 coefficient = v.light.intensity * medium_.scattering / float(4.0 * std::numbers::pi);
        glUniform3fv(loc(p, "uLightPosition"), 1, glm::value_ptr(v.light.position));
        glUniform3fv(loc(p, "uLightCoefficient"), 1, glm::value_ptr(coefficient));
        glUniform1f(loc(p, "uLightRange"), v.light.rangeMeters);
        glUniform3fv(loc(p, "uLightAxis"), 1, glm::value_ptr(frame.axis));
        glUniform3fv(loc(p, "uLightU"), 1, glm::value_ptr(frame.u));
        glUniform3fv(loc(p, "uLightV"), 1, glm::value_ptr(frame.v));
        glUniform1f(loc(p, "uTanOuter"), frame.tanOuter);
        glUniform1f(loc(p, "uFarDistance"), frame.farDistanceMeters);
        glUniform1f(loc(p, "uShadowMaxDistance"), v.maxDistanceMeters);
        glActiveTexture(GL_TEXTURE1);
        glBindTexture(GL_TEXTURE_2D, v.distance.handle());
        glDrawElements(GL_TRIANGLES, indexCount_, GL_UNSIGNED_INT, nullptr);
    }
    glBindVertexArray(0);
    glActiveTexture(GL_TEXTURE0);
    glDisable(GL_BLEND);
}

void Es3LightVolumes::drawBackground(bool displayOutput, float exposure) const {
    if (!airlight_) return;
    const GLuint p = backgroundProgram_.handle();
    glUseProgram(p);
    glUniform1i(loc(p, "uAirlight"), 0);
    glUniform1f(loc(p, "uExposure"), exposure);
    glUniform1i(loc(p, "uDisplayOutput"), displayOutput ? 1 : 0);
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D, airlight_.handle());
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LEQUAL);
    glDepthMask(GL_FALSE);
    glBindVertexArray(emptyVao_.handle());
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glBindVertexArray(0);
    glDepthMask(GL_TRUE);
    glDepthFunc(GL_LESS);
}

void Es3LightVolumes::render(const Camera& camera, const std::vector<Light>& sceneLights, const SceneMesh& mesh, int width, int height,
                             PassTimer* timer) {
    auto begin = [&](const char* name) {
        if (timer) timer->begin(name);
    };
    if (!ensureTargets(width, height)) {
        log::error("ES 3.0 light volumes: the {}x{} scene-distance or airlight target is incomplete", width, height);
        return;
    }
    for (Volume& v : volumes_)
        if (v.lightIndex < sceneLights.size()) v.light = sceneLights[v.lightIndex];
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDepthMask(GL_TRUE);
    glDisable(GL_BLEND);
    glDisable(GL_CULL_FACE);  // the light sees back faces of single-sided walls: they still block it
    begin("SceneDistance");
    renderSceneDistance(camera, mesh, width, height);
    begin("ShadowMap");
    renderShadowMaps(mesh);
    begin("LightVolume");
    glBindFramebuffer(GL_FRAMEBUFFER, airlightFramebuffer_.handle());
    const float zero[4] = {0, 0, 0, 0};
    glClearBufferfv(GL_COLOR, 0, zero);
    renderLightVolumes(camera, width, height);
    if (timer) timer->end();
}

}  // namespace lw::gl

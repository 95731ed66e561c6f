#include "client/gl/forward_renderer.h"

#include <glm/gtc/type_ptr.hpp>

#include "client/gl/shader.h"
#include "shaders_embedded.h"  // generated from client/shaders/ at build time

namespace lw::gl {
std::unique_ptr<ForwardRenderer> ForwardRenderer::create(const Scene& scene, std::string& error) {
    std::unique_ptr<ForwardRenderer> r(new ForwardRenderer());
    r->program_ = compileProgram(kShader_forward_vert, kShader_forward_frag, "forward", error);
    if (!r->program_) return nullptr;
    const GLuint p = r->program_.handle();
    r->u_.clipFromWorld = glGetUniformLocation(p, "uClipFromWorld");
    r->u_.lights = glGetUniformLocation(p, "uLights");
    r->u_.lightCount = glGetUniformLocation(p, "uLightCount");
    r->u_.cameraPosition = glGetUniformLocation(p, "uCameraPosition");
    r->u_.ambient = glGetUniformLocation(p, "uAmbient");
    r->u_.exposure = glGetUniformLocation(p, "uExposure");
    r->u_.displayOutput = glGetUniformLocation(p, "uDisplayOutput");

    r->mesh_ = SceneMesh::upload(scene);
    r->primaryMinDistance_ = kPrimaryMinDistanceFraction * scene.bounds.diagonal();
    r->vplMinDistance_ = kVplMinDistanceFraction * scene.bounds.diagonal();
    r->lights_.upload({}, r->primaryMinDistance_, r->vplMinDistance_);
    return r;
}

void ForwardRenderer::setLights(const std::vector<Light>& lights) { lights_.upload(lights, primaryMinDistance_, vplMinDistance_); }

size_t ForwardRenderer::gpuBytes() const { return mesh_.gpuBytes() + lights_.gpuBytes(); }

void ForwardRenderer::render(const FrameParams& params, int width, int height) {
    glViewport(0, 0, width, height);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDisable(GL_CULL_FACE);  // surfaces are two-sided, as in the light transport
    glClearColor(0.0f, 0.0f, 0.0f, 1.0f);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);

    const glm::mat4 clipFromWorld = params.camera.clipFromView(static_cast<float>(width) / static_cast<float>(height)) *
                                    params.camera.viewFromWorld();
    glUseProgram(program_.handle());
    glUniformMatrix4fv(u_.clipFromWorld, 1, GL_FALSE, glm::value_ptr(clipFromWorld));
    glUniform3fv(u_.cameraPosition, 1, glm::value_ptr(params.camera.position));
    glUniform3fv(u_.ambient, 1, glm::value_ptr(params.ambient));
    glUniform1f(u_.exposure, params.exposure);
    glUniform1i(u_.displayOutput, params.displayOutput ? 1 : 0);
    glUniform1i(u_.lightCount, lights_.count());
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D, lights_.handle());
    glUniform1i(u_.lights, 0);
    mesh_.draw();
}

}  // namespace lw::gl

#pragma once
// Forward shading on OpenGL ES 3.0 with every known light (DESIGN.md, es3 path): scene geometry in
// one vertex buffer, lights in a float texture, one draw. Clustered light assignment narrows the
// per-fragment loop; this is the brute-force path that everything else is checked against.
#include <memory>
#include <string>
#include <vector>

#include "client/gl/gl_objects.h"
#include "client/gl/scene_mesh.h"
#include "client/gl/light_texture.h"
#include "shared/scene.h"

namespace lw::gl {

struct FrameParams {
    Camera camera;
    glm::vec3 ambient{0.0f};  // fallback radiance factor while the server's lights are unknown
    float exposure = 1.0f;
    bool displayOutput = false;  // the target holds 8-bit display values: tone-map in the shader
};

class ForwardRenderer {
public:
    // Uploads the scene's geometry. Returns null and sets `error` when a shader fails.
    static std::unique_ptr<ForwardRenderer> create(const Scene& scene, std::string& error);

    void setLights(const std::vector<Light>& lights);
    // Draws into the bound framebuffer, which is `width` x `height`.
    void render(const FrameParams& params, int width, int height);

    int lightCount() const { return lights_.count(); }
    size_t gpuBytes() const;

private:
    ForwardRenderer() = default;

    Program program_;
    SceneMesh mesh_;
    LightTexture lights_;
    float primaryMinDistance_ = 1e-3f;
    float vplMinDistance_ = 0.05f;
    struct Uniforms {
        GLint clipFromWorld = -1, lights = -1, lightCount = -1, cameraPosition = -1, ambient = -1, exposure = -1, displayOutput = -1;
    } u_;
};

}  // namespace lw::gl

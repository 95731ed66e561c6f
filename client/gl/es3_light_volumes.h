#pragma once
// Volumetric single scattering on the ES 3.0 client (issue 7; thesis §3.1, Paper II): the polygonal
// light volume method of client/media/volumetric_renderer.h, within what ES 3.0 allows. For every spot
// light the scene marks castsVolumetricShadows, the in-scattered radiance (airlight) L_a of its lit,
// unshadowed medium along every view ray, into a float target the clustered forward pass composes
// from: L = L_d exp(-beta t_surface) + L_a (the contract of volumetric_renderer.h).
//
//   SceneDistance  opaque geometry from the camera -> distance along each view ray
//   ShadowMap      per light: opaque geometry from the light -> radial distance
//   LightVolume    per light: the closed volume of lit space (shadow-map grid + fan to the apex), no
//                  depth test, no culling, additive blending of signed closed-form airlight
//   drawBackground (inside the caller's Forward pass) L = L_a where no surface was drawn
//
// What ES 3.0 changes against the GL 4.5 passes:
//   - Distances live in DEPTH_COMPONENT32F textures (distance / max distance as window depth), core
//     ES 3.0 as attachment and sampler: no colour-buffer extension for them.
//   - The additive signed target needs a blendable float colour buffer, which core ES 3.0 has not:
//     RGBA32F with EXT_color_buffer_float + EXT_float_blend (32-bit blending is its own extension),
//     else RGBA16F with EXT_color_buffer_float or EXT_color_buffer_half_float. With neither, create()
//     logs one line saying single scattering is absent and returns null; the frame goes on without it.
//   - No GL_DEPTH_CLAMP: light_volume.vert sets clip z to 0 instead (see there).
//
// The scene decides (DESIGN.md): without a medium, or with no spot light marked
// castsVolumetricShadows, create() returns null before any GL object exists.
#include <memory>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "client/gl/gl_objects.h"
#include "client/gl/scene_mesh.h"
#include "client/gl/timer.h"
#include "shared/scene.h"

namespace lw::gl {

// The float colour-buffer extensions of a context, as far as the airlight target needs them.
struct FloatTargetSupport {
    bool colorBufferFloat = false;      // EXT_color_buffer_float: 16F and 32F formats renderable
    bool colorBufferHalfFloat = false;  // EXT_color_buffer_half_float: 16F formats renderable
    bool floatBlend = false;            // EXT_float_blend: blending into 32F formats
    static FloatTargetSupport ofCurrentContext();
    bool any() const { return colorBufferFloat || colorBufferHalfFloat; }
};

struct Es3LightVolumeSettings {
    // Shadow-map resolution; as VolumetricSettings::shadowMapSize. 2048 at most: the smallest
    // GL_MAX_TEXTURE_SIZE ES 3.0 guarantees. Smaller than the GL 4.5 default: a phone-class GPU.
    int shadowMapSize = 512;
    // Vertices along each side of the light volume's grid; 0 = shadowMapSize (one per texel, Paper II).
    // The grid's indices are 32-bit (core in ES 3.0).
    int lightVolumeGridSize = 0;
    // Relative slack on shadow-map distances; the GL 4.5 renderer's value and reasons
    // (VolumetricSettings::shadowBias).
    float shadowBias = 0.0005f;
    // Test hook: use this instead of the context's extensions (e.g. none, to check the skipped path).
    bool overrideFloatTargets = false;
    FloatTargetSupport floatTargets;
};

class Es3LightVolumes {
public:
    // Null with `error` empty when there is nothing to do (no medium, no volumetric spot light) or no
    // float colour buffer (one line logged); null with `error` set when a shader fails or a setting is
    // out of range. Needs a current ES 3.0 context.
    static std::unique_ptr<Es3LightVolumes> create(const Scene& scene, const Es3LightVolumeSettings& settings, std::string& error);
    ~Es3LightVolumes();
    Es3LightVolumes(const Es3LightVolumes&) = delete;
    Es3LightVolumes& operator=(const Es3LightVolumes&) = delete;

    // Clears the airlight target (resized to width x height on demand) and adds the airlight of every
    // volumetric light, as `sceneLights` says they are now (indexed like the scene's lights, as
    // Scene::lightsAt returns them; an empty vector keeps the last ones). `mesh` is the scene's geometry
    // (attribute 0 = position). Changes the framebuffer binding, viewport and depth/blend state; the
    // caller sets its own again.
    void render(const Camera& camera, const std::vector<Light>& sceneLights, const SceneMesh& mesh, int width, int height,
                PassTimer* timer = nullptr);

    // The composite where no surface was drawn (L_d = 0 there, so L = L_a): into the bound framebuffer,
    // over the pixels whose depth still holds its clear value 1, tone-mapped like clustered.frag when
    // `displayOutput`. Call after the surfaces, with their depth buffer bound.
    void drawBackground(bool displayOutput, float exposure) const;

    // RGBA16F/32F, width x height of the last render(): L_a per pixel, sampled with texelFetch.
    GLuint airlightTexture() const { return airlight_.handle(); }
    GLuint airlightFramebuffer() const { return airlightFramebuffer_.handle(); }
    bool halfFloatTarget() const { return halfFloat_; }
    glm::vec3 extinction() const { return medium_.extinction(); }
    size_t volumetricLightCount() const { return volumes_.size(); }
    size_t lightVolumeTriangles() const { return size_t(indexCount_) / 3; }
    // Bytes of GPU memory held (textures, buffers).
    size_t gpuBytes() const;
    // One line for summaries: "single scattering: 1 light volume(s), shadow map 512, RGBA32F target".
    std::string summary() const;

private:
    Es3LightVolumes() = default;
    struct Volume {
        uint32_t lightIndex = 0;  // into the scene's lights
        Light light;              // as of the last render
        Texture distance;         // DEPTH_COMPONENT32F: radial distance / maxDistanceMeters
        Framebuffer framebuffer;
        float maxDistanceMeters = 1.0f;
    };
    bool ensureTargets(int width, int height);
    void renderSceneDistance(const Camera& camera, const SceneMesh& mesh, int width, int height);
    void renderShadowMaps(const SceneMesh& mesh);
    void renderLightVolumes(const Camera& camera, int width, int height);

    Es3LightVolumeSettings settings_;
    Medium medium_;
    std::vector<Volume> volumes_;
    bool halfFloat_ = false;
    float sceneMaxDistanceMeters_ = 1.0f;  // the camera distance that window depth 1 stands for

    Program distanceProgram_, lightVolumeProgram_, backgroundProgram_;
    VertexArray gridVao_, emptyVao_;
    Buffer gridIndices_;
    GLsizei indexCount_ = 0;
    int gridSize_ = 0;

    Texture sceneDistance_;  // DEPTH_COMPONENT32F
    Framebuffer sceneFramebuffer_;
    Texture airlight_;
    Framebuffer airlightFramebuffer_;
    int width_ = 0, height_ = 0;
};

}  // namespace lw::gl

#pragma once
// Volumetric single scattering on desktop GL 4.5 (issue 7; thesis §3.1, Paper II): for every spot light
// the scene marks castsVolumetricShadows, the in-scattered radiance (airlight) of its lit, unshadowed
// medium along every view ray, added into an RGBA32F target.
//
//   SceneDistance  opaque geometry from the camera -> R32F distance along each view ray
//   ShadowMap      per light: opaque geometry from the light -> R32F radial distance
//   LightVolume    per light: Paper II's polygonal volume of lit space (shadow-map grid + fan to the
//                  apex), no depth test, no culling, additive blending of signed closed-form airlight
//   RayMarch       (baseline, instead of LightVolume) per light: N shadow-map samples per view ray
//
// The scene decides (DESIGN.md): without a medium create() returns null and allocates nothing; with
// one, only lights marked castsVolumetricShadows get shadow maps and light volumes, the rest cost
// nothing here (their unshadowed airlight is not drawn yet: see the report in client/media/README.md).
//
// The output is the airlight L_a only. A frame composes L = L_d * exp(-beta t_surface) + L_a; the
// surface renderer owns L_d and its attenuation.
#include <memory>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "client/gl/gl_objects.h"
#include "client/gl/timer.h"
#include "shared/scene.h"

namespace lw::media {

enum class VolumetricMethod { LightVolume, RayMarch };

struct VolumetricSettings {
    // Shadow-map resolution; the light volume's grid has one vertex per texel along each side (Paper II:
    // exact with respect to the shadow map). 4096 at most: the grid's index buffer for 4096^2 is 400 MB.
    int shadowMapSize = 1024;
    int rayMarchSteps = 64;
    // Relative slack on shadow-map distances, so that the lit volume's boundary and the ray-march test
    // sit just behind lit surfaces instead of fighting them (the scene-distance clamp removes the rest).
    float shadowBias = 0.01f;
};

class VolumetricRenderer {
public:
    // Null with `error` empty when the scene has no medium or no light casts volumetric shadows (nothing
    // to do, nothing allocated); null with `error` set when a shader fails or a setting is out of range.
    // Needs a current desktop GL 4.5 core context.
    static std::unique_ptr<VolumetricRenderer> create(const Scene& scene, const VolumetricSettings& settings,
                                                      std::string& error);
    ~VolumetricRenderer();
    VolumetricRenderer(const VolumetricRenderer&) = delete;
    VolumetricRenderer& operator=(const VolumetricRenderer&) = delete;

    // Adds the airlight of every volumetric light, as `lights` says they are now (ids index the scene's
    // lights, as Scene::lightsAt returns them), into colour attachment 0 of `targetFramebuffer`
    // (RGBA32F, width x height). Does not clear it. `timer` (optional) gets one entry per pass.
    void render(const Camera& camera, const std::vector<Light>& lights, GLuint targetFramebuffer, int width, int height,
                VolumetricMethod method, int rayMarchSteps, gl::PassTimer* timer = nullptr);

    // The pieces of render(), for benchmarks that time them apart. renderSceneDistance first.
    void renderSceneDistance(const Camera& camera, int width, int height);
    void renderShadowMaps(const std::vector<Light>& lights);
    void renderLightVolumes(const Camera& camera, GLuint targetFramebuffer, int width, int height);
    void renderRayMarch(const Camera& camera, GLuint targetFramebuffer, int width, int height, int steps);

    size_t volumetricLightCount() const { return volumes_.size(); }
    int shadowMapSize() const { return settings_.shadowMapSize; }
    // Bytes of GPU memory this renderer holds (textures, buffers); 0 is never reached: create() returns
    // null instead.
    size_t gpuBytes() const;
    // Triangles drawn per light volume: 2 (N-1)^2 grid + 4 (N-1) fan.
    size_t lightVolumeTriangles() const { return indexCount_ / 3; }

private:
    VolumetricRenderer() = default;
    struct Volume {
        uint32_t lightIndex = 0;  // into the scene's lights
        Light light;              // as of the last renderShadowMaps
        glm::vec3 u{1, 0, 0}, v{0, 1, 0};  // basis across the axis: the shadow map's x and y
        glm::mat4 shadowClipFromWorld{1.0f};
        gl::Texture distance;  // R32F radial distance
        gl::Renderbuffer depth;
        gl::Framebuffer framebuffer;
    };
    bool ensureSceneTarget(int width, int height);
    void setLightUniforms(GLuint program, const Volume& v) const;

    VolumetricSettings settings_;
    Medium medium_;
    std::vector<Volume> volumes_;

    gl::Program distanceProgram_, lightVolumeProgram_, rayMarchProgram_;
    gl::VertexArray sceneVao_, gridVao_, emptyVao_;
    gl::Buffer sceneVertices_, sceneIndices_, gridIndices_;
    GLsizei sceneIndexCount_ = 0;
    GLsizei indexCount_ = 0;
    size_t sceneBytes_ = 0;

    // Camera scene distance (R32F) + depth, resized on demand.
    gl::Texture sceneDistance_;
    gl::Renderbuffer sceneDepth_;
    gl::Framebuffer sceneFramebuffer_;
    int sceneWidth_ = 0, sceneHeight_ = 0;
};

}  // namespace lw::media

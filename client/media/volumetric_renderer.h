#pragma once
// Volumetric single scattering on desktop GL 4.5 (issue 7; thesis §3.1, Paper II): for every spot light
// the scene marks castsVolumetricShadows, the in-scattered radiance (airlight) of its lit, unshadowed
// medium along every view ray, added into an RGBA32F target.
//
//   SceneDistance  opaque geometry from the camera -> R32F distance along each view ray
//   ShadowMap      per light: opaque geometry from the light -> R32F radial distance
//   LightVolume    per light: Paper II's polygonal volume of lit space (shadow-map grid + fan to the
//                  apex), no culling, additive blending of signed closed-form airlight; the grid
//                  dynamically tessellated (coarse where the shadow map's surface is flat), and the
//                  boundaries behind the visible surface not shaded: one airlight per lit surface pixel
//                  stands in for them, lit as the stencil count of the boundaries in front of it and
//                  the eye's own count (one pixel) say
//   RayMarch       (baseline, instead of LightVolume) per light: N shadow-map samples per view ray,
//                  each weighted by the medium's Henyey-Greenstein phase
//
// Anisotropy: the light volume's closed form is isotropic (Paper II), so for a medium with g != 0 it
// is approximate and create() says so once; the ray march is not. lightwire-media-eval --phase-g
// measures both against the Henyey-Greenstein reference.
//
// The scene decides (DESIGN.md): without a medium create() returns null and allocates nothing; with
// one, only lights marked castsVolumetricShadows get shadow maps and light volumes, the rest cost
// nothing here (their unshadowed airlight is not drawn yet).
//
// The output is the airlight L_a only. A frame composes L = L_d * exp(-beta t_surface) + L_a; the
// surface renderer owns L_d and its attenuation.
#include <memory>
#include <string>
#include <tuple>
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
    // Vertices along each side of the light volume's grid; 0 = shadowMapSize (one per texel, Paper II).
    // The grid samples the shadow map at its own (concentric-disk) points and interpolates between
    // them, so at one vertex per texel it resolves shadow edges more coarsely than per-texel lookups
    // (lightwire-media-eval --grid); a finer grid is the tessellation knob.
    int lightVolumeGridSize = 0;
    int rayMarchSteps = 64;
    // Dynamic tessellation (thesis §3.1, Paper II's scheme for large shadow maps): the grid is cut into
    // patches of tessellationPatchCells^2 cells, and each patch is drawn with the coarsest power-of-two
    // tessellation whose blocks are flat (client/media/shaders/light_volume_levels.comp), the grid
    // rounded up to a whole number of patches (N = cells * k + 1). Off: the fixed grid, 2 (N-1)^2
    // triangles.
    bool dynamicTessellation = true;
    // Grid cells along a patch's side: its finest level. 4, 8, 16 or 32 (GL guarantees levels up to 64;
    // the level pass holds a patch's (cells + 1)^2 points in shared memory). Smaller patches adapt more
    // finely around occluders' silhouettes, at more patches.
    int tessellationPatchCells = 32;
    // With dynamic tessellation: patches whose grid vertices all lie outside one side of the camera's
    // view pyramid are culled by the level pass (light_volume_levels.comp), so the parts of a volume
    // off screen cost no triangles. The image does not change (CullingOffScreenPatchesLeavesTheSameImage).
    bool cullOffScreenPatches = true;
    // With dynamic tessellation: each patch's triangles come from a compute pass that writes them, as
    // indices of fixed-grid vertices, into the patch's slot of an index buffer (light_volume_mesh.comp),
    // and one multi-draw with the fixed grid's vertex shader draws them, instead of the tessellation
    // stages. The same vertices and levels; the transitions between levels are fans instead of the
    // tessellator's rings. The index buffer is the fixed grid's size (2 (N-1)^2 triangles: 25 MB at
    // 1024^2), its commands 20 bytes a patch.
    bool tessellateInCompute = false;
    // Boundaries of the light volume behind the visible surface are counted in a stencil buffer instead
    // of shaded, and one airlight per lit surface pixel stands in for them
    // (client/media/shaders/light_volume_surface.frag). Needs a target whose colour attachment 0 is a
    // texture or renderbuffer (not the default framebuffer); otherwise every boundary is shaded.
    bool countHiddenBoundaries = true;
    // With the count: count the boundaries in front of the visible surface (stencil on depth pass) plus
    // whether the eye is in the lit volume (one pixel's count on a ray from the eye,
    // client/media/shaders/light_volume_eye.frag), instead of those behind it (stencil on depth fail,
    // the way z-fail shadow volumes count). The same sum by the volume's closure; but the boundaries
    // behind the surface then fail the depth test with nothing to write, so the rasteriser's coarse
    // depth test drops them tile by tile instead of testing and counting them pixel by pixel. Costs a
    // second draw of the volume into one pixel.
    bool countInFrontOfSurface = true;
    // The light volume's airlight reads its transcendental, the tail exp(z) E1(z), from a 128 x 512
    // table (shared/airlight_table.h, 256 KiB) instead of evaluating the closed form's series or
    // continued fraction per fragment: within 1.2e-5 of the tail, so a boundary's term is off by at most
    // that share of the airlight of its ray from the boundary on. On the GPU machine the pass takes the
    // same time either way (its fragments no longer bind it); lightwire-media-eval --closed-form-airlight.
    bool airlightTable = true;
    // How far the surface points a block's grid vertices read from the shadow map may lie off the plane
    // through its corners' points and the block still count as flat, relative to their distance from
    // the light (light_volume_levels.comp; lightwire-media-eval --tess-tolerance measures the error and
    // triangles against it).
    float tessellationTolerance = 1e-3f;
    // Relative slack on shadow-map distances, so that the lit volume's boundary and the ray-march test
    // sit just behind lit surfaces instead of fighting them (the scene-distance clamp removes the rest).
    // Small, because the slack also lights a sheet of medium behind every occluder, which a grazing view
    // ray sums up: in the fog hall (light ~6 m from the window) 0.01 made that sheet the largest error
    // of both methods against the ray-traced reference. lightwire-media-eval --shadow-bias, fog,
    // 160 x 120, shadow map 1024, rel. L1 of the light volume / 256-step march: 0.01 -> 0.036 / 0.031
    // (shadow map 512), 0.002 -> 0.0125 / 0.0131, 0.0005 -> 0.0099 / 0.0098, 0 -> 0.0096 / 0.0095.
    // Not 0: the light volume and the scene-distance pass rasterise the same surface apart, and a
    // little slack keeps lit medium just in front of a lit surface from flickering into shadow.
    float shadowBias = 0.0005f;
};

// GL state of the passes that add their light to a target (light volumes, ray marching, the LPV's
// gather and surface indirect): full viewport, no depth test or culling (they clip against the scene
// distance themselves, and a light volume's back faces count), additive blending.
void beginAdditivePass(GLuint targetFramebuffer, int width, int height);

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
    // `timer` (optional): per volume, LightVolumeLevels (dynamic tessellation's level pass),
    // LightVolumeMesh (with tessellateInCompute, the pass that writes the patches' triangles),
    // LightVolumeStencilClear (the hidden-boundary count's reset), LightVolumeBoundaries (the volume's
    // draw) and LightVolumeSurface (the hidden boundaries' airlight).
    void renderLightVolumes(const Camera& camera, GLuint targetFramebuffer, int width, int height,
                            gl::PassTimer* timer = nullptr);
    void renderRayMarch(const Camera& camera, GLuint targetFramebuffer, int width, int height, int steps);

    size_t volumetricLightCount() const { return volumes_.size(); }
    // What client/media/lpv.h seeds from (thesis §3.2: the LPV is seeded from the same shadow maps that
    // give single scattering): light i's state as of the last renderShadowMaps, its R32F radial-distance
    // map and the map's clip transform, and the camera's scene distance of the last renderSceneDistance.
    struct ShadowView {
        const Light* light = nullptr;
        GLuint distanceTexture = 0;
        glm::mat4 shadowClipFromWorld{1.0f};
    };
    ShadowView shadowView(size_t i) const {
        return ShadowView{&volumes_[i].light, volumes_[i].distance.handle(), volumes_[i].shadowClipFromWorld};
    }
    GLuint sceneDistanceTexture() const { return sceneDistance_.handle(); }
    float shadowBias() const { return settings_.shadowBias; }
    int shadowMapSize() const { return settings_.shadowMapSize; }
    int lightVolumeGridSize() const { return gridSize_; }
    // Bytes of GPU memory this renderer holds (textures, buffers); 0 is never reached: create() returns
    // null instead.
    size_t gpuBytes() const;
    // Triangles of the fixed grid per light volume: 2 (N-1)^2 grid + 4 (N-1) fan, N = lightVolumeGridSize();
    // with dynamic tessellation what the fixed grid of its size would draw (a GL_PRIMITIVES_GENERATED
    // query around renderLightVolumes counts what it does).
    size_t lightVolumeTriangles() const {
        const size_t n = size_t(gridSize_);
        return 2 * (n - 1) * (n - 1) + 4 * (n - 1);
    }
    // The triangles renderLightVolumes draws for volume i (world positions, three per triangle, as
    // wound), captured with transform feedback after the level pass: for tests of the surface's closure
    // and for tools. Needs the shadow maps rendered.
    std::vector<glm::vec3> captureLightVolume(size_t i);
    // Switches between the fixed grid and dynamic tessellation (building what the new mode draws on first
    // use); false with `error` set when that fails, and then the mode is unchanged.
    bool setDynamicTessellation(bool on, std::string& error);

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
    bool ensureLightVolumeMesh(std::string& error);
    GLuint volumeFramebuffer(GLuint targetFramebuffer);
    void computeTessellationLevels(const Volume& v);
    // Where captureLightVolume records: a buffer of `capacity` triangles, `written` of them so far.
    struct Capture {
        GLuint buffer = 0;
        size_t capacity = 0, written = 0;
    };
    // renderLightVolumes for every volume, or for `only` into `capture`.
    void drawLightVolumes(const glm::mat4& clip, const glm::vec3& eye, GLuint targetFramebuffer, int width, int height,
                          const Volume* only, Capture* capture, gl::PassTimer* timer);
    template <class Draw>
    void recordDraw(Capture* capture, Draw&& draw);
    void setLightUniforms(GLuint program, const Volume& v) const;

    VolumetricSettings settings_;
    Medium medium_;
    std::vector<Volume> volumes_;

    gl::Program distanceProgram_, lightVolumeProgram_, rayMarchProgram_, surfaceProgram_;
    // countInFrontOfSurface: the eye's count (light_volume_eye.frag) with the fixed grid's vertex shader
    // and with the tessellation stages, into a 1 x 1 R32F target.
    gl::Program eyeProgram_, eyeTessProgram_;
    gl::Texture eyeCount_;
    gl::Framebuffer eyeFramebuffer_;
    gl::VertexArray sceneVao_, gridVao_, emptyVao_;
    gl::Buffer sceneVertices_, sceneIndices_, gridIndices_;
    GLsizei sceneIndexCount_ = 0;
    GLsizei indexCount_ = 0;  // of gridIndices_: the fixed grid and its fan (none with dynamic tessellation)
    int gridSize_ = 0;
    int meshGridSize_ = 0;       // the grid the mesh (index buffer or patch levels) was built for, and its mode
    bool meshDynamic_ = false;
    // Dynamic tessellation: patch program, level pass, one level per patch (reused for every light).
    gl::Program tessProgram_, levelsProgram_;
    gl::Buffer levels_;
    // tessellateInCompute: the mesh pass, its index buffer (a slot per patch, then the apex fan) and
    // one indirect command per patch plus the fan's, drawn with lightVolumeProgram_ through meshVao_.
    gl::Program meshProgram_;
    gl::Buffer meshIndices_, meshCommands_, meshEyeCommands_;  // the last: countInFrontOfSurface's eye pass
    gl::VertexArray meshVao_;
    size_t meshBytes_ = 0;
    int patches_ = 0;        // along each side
    int patchesPerDraw_ = 0; // 0: all patches in one draw (a driver workaround otherwise, see there)
    size_t sceneBytes_ = 0;
    gl::Texture airlightTable_;  // R32F, linear (settings_.airlightTable)
    size_t airlightTableBytes_ = 0;

    // Camera scene distance (R32F) + depth-stencil, resized on demand.
    gl::Texture sceneDistance_;
    gl::Renderbuffer sceneDepth_;
    gl::Framebuffer sceneFramebuffer_;
    // The target's colour with sceneDepth_ (volumeFramebuffer), for the attachment it was made for.
    gl::Framebuffer volumeFramebuffer_;
    std::tuple<GLenum, GLuint, GLint> volumeTarget_{GL_NONE, 0, 0};
    int sceneWidth_ = 0, sceneHeight_ = 0;
};

}  // namespace lw::media

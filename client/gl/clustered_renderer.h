#pragma once
// The ES 3.0 client renderer with three selectable light-to-pixel mappings (DESIGN.md "Clustering"):
//   clustered: CPU cascaded cluster assignment into every potential cluster, no depth read-back
//              (thesis §4.2, Paper V) -> integer textures -> clustered forward shading;
//   tiled:     the §5.2 baseline: depth pre-pass, read back, per-tile depth bounds, CPU assignment into
//              2D tiles, forward shading with the same shader (one slice per tile);
//   brute:     every light at every fragment (forward.frag, the reference the others must match).
// A frame is a fixed list of named, timed passes: DepthPrepass (tiled only) -> ClusterAssign -> Upload
// -> [SceneDistance -> ShadowMap -> LightVolume] -> Forward. Assignment reruns only when the lights, the
// camera or the viewport changed. The bracketed passes run only when the scene has a medium with
// volumetric spot lights and the context a float colour buffer (es3_light_volumes.h); Forward then
// composes L_d exp(-beta t) + L_a, and L_a alone where no surface is (clustered and tiled modes;
// brute force keeps forward.frag as is).
#include <memory>
#include <string>
#include <vector>

#include "client/gl/clustered_textures.h"
#include "client/gl/es3_light_volumes.h"
#include "client/gl/forward_renderer.h"
#include "client/gl/gl_objects.h"
#include "client/gl/scene_mesh.h"
#include "client/gl/light_texture.h"
#include "client/gl/render_target.h"
#include "client/gl/timer.h"
#include "shared/cluster.h"
#include "shared/cluster_assign.h"
#include "shared/scene.h"

namespace lw::gl {

enum class ShadingMode { Clustered, Tiled, Brute };

// Tiled shading's default tile: the viewport height over this many rows (135 px at 1080p), apart from the
// clustered grid's settings (shared/cluster.h), so that the tiled baseline does not move with them.
inline constexpr int kTiledTileRows = 8;
const char* toString(ShadingMode mode);
bool parseShadingMode(const std::string& text, ShadingMode& mode);

enum class OutputMode {
    Radiance,  // the image
    Heatmap,   // lights evaluated per pixel as colours (blue .. red at heatmapMax); display values
    Counts,    // raw floats for measurement: R = lights evaluated, G = lights contributing (needs a float target)
};

struct ShadingStats {
    ShadingMode mode = ShadingMode::Clustered;
    uint32_t clusters = 0;      // clusters (or tiles) in the structure; 0 for brute force
    uint64_t pairs = 0;         // light-cluster pairs assigned
    uint64_t droppedPairs = 0;  // dropped to fit the GPU's textures (0 unless over capacity)
    uint32_t lightsInView = 0;
    uint32_t lightsDropped = 0;  // lights past the light texture's capacity
    unsigned threads = 1;
    size_t clusterCpuBytes = 0;  // grid + assigner scratch + lists
    size_t clusterGpuBytes = 0;  // the two integer textures
    size_t lightGpuBytes = 0;    // the light texture (shared by every mode)
    bool assigned = false;       // this frame ran the assignment (false: nothing changed)
};

class ClusteredRenderer {
public:
    static std::unique_ptr<ClusteredRenderer> create(const Scene& scene, std::string& error, const ClusterConfig& config = {},
                                                     const Es3LightVolumeSettings& volumetric = {});

    void setLights(const std::vector<Light>& lights);
    // The scene's own lights now (Scene::lightsAt), for the volumetric spot lights; the scene's lights at
    // time 0 until called. The volumetric passes rerun only when these, the camera or the viewport changed.
    void setVolumetricLights(const std::vector<Light>& sceneLights);
    // Draws into the bound framebuffer, which is `width` x `height`.
    void render(const FrameParams& params, ShadingMode mode, OutputMode output, int width, int height);

    void setHeatmapMax(float lights) { heatmapMax_ = lights; }
    // Tiled shading's tile size in pixels; 0 (the default) = the viewport height / kTiledTileRows.
    void setTilePx(int px) { tilePx_ = px; }
    // Clustered and tiled shading: a depth-only pass first, so the forward pass shades each pixel once
    // (default on; brute force is the reference and draws in one pass).
    void setDepthOnlyPass(bool on) { depthOnlyPass_ = on; }
    void setAssignThreads(unsigned threads);
    // Lowers the capacities below what this GPU's textures hold (0: keep the GPU's), as a smaller GPU
    // would have them (tests of the graceful degradation past capacity); the light cap applies from the
    // next setLights().
    void limitCapacity(uint64_t maxIndices, uint64_t maxLights);

    int lightCount() const { return static_cast<int>(lights_.size()); }
    const ShadingStats& stats() const { return stats_; }
    const ClusterGrid& grid() const { return grid_; }
    PassTimer& timer() { return timer_; }
    size_t gpuBytes() const {
        return mesh_.gpuBytes() + lightTexture_.gpuBytes() + textures_.gpuBytes() + (lightVolumes_ ? lightVolumes_->gpuBytes() : 0);
    }
    // Null when the frame has no single scattering (no medium, no volumetric light, no float target).
    const Es3LightVolumes* lightVolumes() const { return lightVolumes_.get(); }

private:
    bool updateAirlight(const Camera& cam, const glm::mat4& clipFromWorld, OutputMode output, int width, int height);
    void bindMedium(bool medium, GLint hasMedium, GLint extinction, GLint airlight);
    ClusteredRenderer() = default;
    void drawGeometry() const;
    void depthPrepass(const FrameParams& params, const glm::mat4& clipFromWorld, const glm::mat4& viewFromWorld, int width, int height);
    void setClusterUniforms(const ClusterGrid& grid, uint32_t globalCount);

    ClusterConfig config_;
    Program forward_;
    Program clustered_;
    Program depth_;
    Program depthOnly_;  // depth_only.frag: the depth-only pass before the forward pass
    GLint depthOnlyClipFromWorld_ = -1;
    bool depthOnlyPass_ = true;
    SceneMesh mesh_;
    float primaryMinDistance_ = 1e-3f;
    float vplMinDistance_ = 0.05f;

    std::vector<Light> lights_;
    LightTexture lightTexture_;
    uint64_t lightCapacity_ = 0;
    uint64_t gpuLightCapacity_ = 0;
    uint64_t indexCapacity_ = 0;
    bool warnedLightCap_ = false;
    bool warnedCoarseGrid_ = false;

    ClusterGrid grid_;
    ClusterGrid tiles_;
    ClusterAssigner assigner_;
    ClusterLists lists_;
    ClusterTextures textures_;
    RenderTarget prepassTarget_;
    std::vector<float> tileMin_, tileMax_;
    float heatmapMax_ = 64.0f;
    int tilePx_ = 0;

    // Dirty tracking: what the current lists were built from.
    bool lightsDirty_ = true;
    ShadingMode builtFor_ = ShadingMode::Brute;
    ClusterView builtView_;
    glm::mat4 builtViewFromWorld_{0.0f};
    bool haveGrid_ = false;

    ShadingStats stats_;
    PassTimer timer_;

    std::unique_ptr<Es3LightVolumes> lightVolumes_;
    std::vector<Light> volumetricLights_;
    // Dirty tracking of the airlight target: what it was last rendered for.
    bool volumetricDirty_ = true;
    glm::mat4 volumetricClipFromWorld_{0.0f};
    int volumetricWidth_ = 0, volumetricHeight_ = 0;

    struct ForwardUniforms {
        GLint clipFromWorld = -1, lights = -1, lightCount = -1, cameraPosition = -1, ambient = -1, exposure = -1, displayOutput = -1;
        GLint hasMedium = -1, extinction = -1, airlight = -1;
    } uf_;
    struct ClusteredUniforms {
        GLint clipFromWorld = -1, viewFromWorld = -1, lights = -1, ranges = -1, indices = -1, globalCount = -1, cascadeCount = -1;
        GLint depthBegin = -1, depthEnd = -1, invLogRatio = -1, slices = -1, tilePx = -1, tilesX = -1, tilesY = -1, first = -1;
        GLint cameraPosition = -1, ambient = -1, exposure = -1, displayOutput = -1, outputMode = -1, heatmapMax = -1;
        GLint hasMedium = -1, extinction = -1, airlight = -1;
    } uc_;
    struct DepthUniforms {
        GLint clipFromWorld = -1, viewFromWorld = -1, packed = -1, logNear = -1, invLogRange = -1;
    } ud_;
};

}  // namespace lw::gl

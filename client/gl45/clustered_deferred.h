#pragma once
// Clustered deferred shading on desktop GL 4.5 compute, after Paper IV (thesis §4.1) with the explicit
// cluster bounds of §5.1, and the tiled deferred baseline it is measured against. A frame is a fixed list
// of named, timed passes:
//
//   GBuffer   rasterise the scene: world position + view depth, normal, albedo (also the depth pre-pass)
//   LightBvh  view-space light spheres, their bounds (reduction), 30-bit Morton codes, radix sort
//             (gpu_primitives), 32-wide nodes whose boxes are reductions of their children
//   Keys      per sample: cluster key from the screen tile and an exponential depth slice, and §5.1's
//             10x10x10 occupancy bits of the sample inside its cluster, merged with atomicOr
//   Compact   active clusters = stream compaction of the clusters whose bits are non-zero
//   Bounds    explicit view-space box of each active cluster from its bits
//   AssignCount, AssignFill
//             BVH traversal per active cluster: count, scan (gpu_primitives), then write compact lists
//   Shade     per sample: the lights of its cluster's list, the shared/light.h model
//   Forward   (ClusteredForward instead of Shade) the geometry again, depth test EQUAL, same lists
//
// Tiled mode runs the same passes with one depth slice per tile and the tile's min/max sample depth
// (the tiled baseline of Paper IV and §5.2; its boxes also use the x/y occupancy bits, so they are, if
// anything, tighter than the classic tile frustum). Brute mode skips LightBvh..AssignFill and shades
// every light at every sample.
// Directional lights have no finite volume: they are shaded at every sample and kept out of the BVH.
//
// The active-cluster count and the total list length are read back (two small waits a frame) to size
// the dispatches and the list buffer; both reads happen between timed passes.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "client/gl/gl_objects.h"
#include "client/gl/timer.h"
#include "client/gl45/gpu_primitives.h"
#include "shared/light.h"
#include "shared/scene.h"

namespace lw::gl45 {

// Clustered and ClusteredForward share every pass up to the lists and differ in the last one.
enum class GpuShadingMode { Clustered, ClusteredForward, Tiled, Brute };
const char* toString(GpuShadingMode mode);

struct GpuClusterConfig {
    // Screen tile edge in pixels (Paper IV: 32x32 tiles at 1080p); the tiled baseline uses the same.
    int tilePx = 32;
    // Cap on exponential depth slices (Paper IV: ~100-400 at 1080p); near/far come from the camera.
    int maxSlices = 512;
    // BVH traversal: one 32-wide workgroup per cluster, a lane per child (Paper IV's warp-per-cluster
    // layout), or one thread per cluster.
    bool groupTraversal = true;
};

struct GpuFrameParams {
    Camera camera;
    glm::vec3 ambient{0.0f};
};

// View-space box: the layout Bounds writes (two vec4, w unused), 32 bytes per active cluster.
struct GpuBox {
    glm::vec4 min;
    glm::vec4 max;
};
static_assert(sizeof(GpuBox) == 32u, "std430 struct { vec4 min; vec4 max; }");

// The exponential cluster grid of one view: Paper IV §4.1's slicing, depth_k = near * (1 + 2 tan(fovY/2)
// / tilesY)^k, so clusters are about as deep as they are wide.
struct GpuClusterGrid {
    int width = 0, height = 0;
    int tilePx = 32;
    int tilesX = 1, tilesY = 1, slices = 1;
    float nearMeters = 0.05f, farMeters = 100.0f;
    float tanHalfX = 1.0f, tanHalfY = 1.0f;
    float logSliceRatio = 1.0f;  // ln(depth ratio of one slice)
    bool tiled = false;          // one slice per tile, z bounds from min/max sample depth

    static GpuClusterGrid make(const GpuClusterConfig& config, const Camera& camera, int width, int height, bool tiled);
    uint32_t clusterCount() const { return uint32_t(tilesX) * uint32_t(tilesY) * uint32_t(slices); }
    // The key the Keys pass computes for pixel (x, y) (integers, y from the bottom) at view depth `depth`.
    uint32_t clusterOf(int x, int y, float depth) const;
    float sliceDepth(int slice) const;
};

// What one frame produced, for tests and the benchmark (filled by readStats / readLists).
struct GpuClusterStats {
    uint32_t clusters = 0;        // in the grid
    uint32_t activeClusters = 0;  // after compaction
    uint64_t pairs = 0;           // light-cluster pairs in the lists
    uint32_t localLights = 0;
    uint32_t globalLights = 0;
    uint32_t bvhLevels = 0;
    uint32_t bvhNodes = 0;
};

struct GpuLightingCounts {
    uint64_t samples = 0;
    uint64_t evaluated = 0;  // light-sample pairs the shading evaluated
    uint64_t exact = 0;      // pairs where the light reaches the sample (shared lightReaches)
};

struct GpuMemory {
    size_t lightBytes = 0;    // light records, view spheres, sort keys/values
    size_t bvhBytes = 0;      // node boxes of every level
    size_t clusterBytes = 0;  // dense bits/z-range/active map, active list, bounds, counts, offsets
    size_t listBytes = 0;     // the compact light-index lists (capacity)
    size_t gbufferBytes = 0;
    size_t primitivesTempBytes = 0;  // gpu_primitives' temporaries (O(workgroups) + radix ping-pong)
};

class ClusteredDeferredRenderer {
public:
    // Needs a current GL 4.5 core context. Uploads the scene's geometry; null and `error` on failure.
    static std::unique_ptr<ClusteredDeferredRenderer> create(const Scene& scene, std::string& error,
                                                             const GpuClusterConfig& config = {});
    ~ClusteredDeferredRenderer();

    void setLights(const std::vector<Light>& lights);
    // Renders one frame into the renderer's own RGBA32F image (linear radiance), width x height.
    void render(const GpuFrameParams& params, GpuShadingMode mode, int width, int height);

    // Reruns the Shade pass of the last frame counting evaluated/exact light-sample pairs (not timed).
    GpuLightingCounts countLighting();
    const GpuClusterStats& stats() const { return stats_; }
    GpuMemory memory() const;
    gl::PassTimer& timer() { return timer_; }
    const GpuClusterGrid& grid() const { return grid_; }

    // Read-backs of the last frame (tests).
    std::vector<float> readImage() const;                // RGBA, row 0 = bottom, width*height*4
    std::vector<float> readPositionDepth() const;        // world xyz + view depth (0: no sample), row 0 = bottom
    std::vector<float> readNormals() const;              // two-sided normal (faces the camera), xyz + 0
    std::vector<float> readAlbedo() const;
    std::vector<uint32_t> readPixelClusters() const;     // key per pixel, 0xffffffff where no sample
    std::vector<uint32_t> readActiveClusters() const;    // cluster ids in increasing order
    std::vector<GpuBox> readBounds() const;              // per active cluster
    // Per active cluster the light indices (into the setLights vector) of its list.
    std::vector<std::vector<uint32_t>> readLists() const;
    std::vector<glm::vec4> readViewSpheres() const;      // per local light: view-space centre, radius
    const std::vector<uint32_t>& localLightIndices() const { return localIndex_; }
    float minDistanceFor(const Light& light) const;

private:
    ClusteredDeferredRenderer() = default;
    bool ensureTargets(int width, int height, std::string& error);
    void buildBvh(const glm::mat4& viewFromWorld);
    void clusterAndAssign();
    void dispatchAssign(uint32_t activeCount);
    void shade(const GpuFrameParams& params, bool counting);
    void forward(const GpuFrameParams& params, const glm::mat4& clipFromWorld);

    GpuClusterConfig config_;
    std::unique_ptr<GpuPrimitives> prims_;
    gl::Program gbuffer_, forward_;
    gl::Program keys_, bounds_, bvhPrep_, bvhMorton_, bvhGather_, bvhNodes_, assign_, shade_;
    gl::VertexArray vao_;
    gl::Buffer vertices_, indices_;
    int indexCount_ = 0;
    float primaryMinDistance_ = 1e-3f;
    float vplMinDistance_ = 0.05f;

    // Lights: every light packed (4 vec4), local ones indexed for the BVH, directional ones as globals.
    std::vector<Light> lights_;
    std::vector<uint32_t> localIndex_, globalIndex_;
    gl::Buffer lightBuffer_, localIndexBuffer_, globalIndexBuffer_;
    size_t lightBufferBytes_ = 0;
    gl::Buffer spheres_, sortedSpheres_, mortonKeys_, mortonValues_, sceneBox_;
    size_t sphereCapacity_ = 0;
    // BVH levels: level 0 boxes the sorted spheres in groups of 32, each higher level groups 32 nodes.
    std::vector<uint32_t> levelOffset_, levelCount_;
    gl::Buffer nodes_;
    size_t nodeCapacity_ = 0;

    // Cluster structure (dense arrays over the grid, compact arrays over active clusters).
    GpuClusterGrid grid_;
    gl::Buffer clusterBits_, clusterZ_, clusterIds_, activeIndex_;
    size_t denseCapacity_ = 0;
    gl::Buffer active_;
    size_t activeIdsCapacity_ = 0;
    gl::Buffer boundsBuf_, counts_, offsets_;
    size_t activeCapacity_ = 0;
    gl::Buffer lists_;
    size_t listCapacity_ = 0;
    gl::Buffer readback_;     // the active-cluster count and the last list's offset + count
    gl::Buffer countBuffer_;  // per-workgroup lighting counts
    size_t countBufferBytes_ = 0;

    // G-buffer and output.
    int width_ = 0, height_ = 0;
    gl::Framebuffer fbo_, forwardFbo_;
    gl::Texture gPosition_, gNormal_, gAlbedo_, output_;
    gl::Renderbuffer depth_;
    gl::Buffer pixelClusters_;

    GpuShadingMode lastMode_ = GpuShadingMode::Brute;
    GpuFrameParams lastParams_;
    GpuClusterStats stats_;
    gl::PassTimer timer_;
};

}  // namespace lw::gl45

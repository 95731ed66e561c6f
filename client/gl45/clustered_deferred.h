#pragma once
// Clustered deferred shading on desktop GL 4.5 compute, after Paper IV (thesis §4.1) with the explicit
// cluster bounds of §5.1, and the tiled deferred baseline it is measured against. A frame is a fixed list
// of named, timed passes:
//
//   GBuffer   rasterise the scene: world position + view depth, normal, albedo (also the depth pre-pass)
//   LightBvh  view-space light spheres, their bounds (reduction), 30-bit Morton codes, radix sort
//             (gpu_primitives), 32-wide nodes whose boxes are reductions of their children
//   Keys      per sample: cluster key from the screen tile and an exponential depth slice (5D: and the
//             normal's cube-face cell), and §5.1's 10x10x10 occupancy bits of the sample inside its
//             cluster, merged with atomicOr; transparent geometry then flags its fragments' clusters
//   Compact   active clusters = stream compaction of the clusters whose bits are non-zero (page table:
//             compaction of the flagged pages, then of the clusters inside them)
//   Bounds    explicit view-space box of each active cluster from its bits
//   AssignCount, AssignFill
//             BVH traversal per active cluster: count, scan (gpu_primitives), then write compact lists
//   Shade     per sample: the lights of its cluster's list, the shared/light.h model
//   Forward   (ClusteredForward instead of Shade) the geometry again, depth test EQUAL, same lists
//   Transparent  (only with transparent geometry) its fragments shaded with their clusters' lists and
//             blended over the image
//
// Tiled mode runs the same passes with one depth slice per tile and the tile's min/max sample depth
// (the tiled baseline of Paper IV and §5.2; its boxes also use the x/y occupancy bits, so they are, if
// anything, tighter than the classic tile frustum). Brute mode skips LightBvh..AssignFill and shades
// every light at every sample.
// Directional lights have no finite volume: they are shaded at every sample and kept out of the BVH.
//
// No read-back inside a frame (Paper IV §4.1 keeps the whole pipeline on the GPU): the compaction's
// count and the list-length scan stay in a small GPU buffer (cluster_dispatch.comp) that holds the
// indirect dispatch sizes of Bounds and Assign (glDispatchComputeIndirect), and the scan runs over the
// CPU-known bound min(clusters, samples) with the counts past the active ones cleared. The list buffer
// is sized from earlier frames' need (x1.5 headroom), learnt through fenced copies the CPU polls
// without waiting; AssignFill clamps every list to the capacity and raises an overflow flag, so a frame
// whose need jumped shades with truncated lists and the next frame has grown the buffer. Stats and the
// read*() calls wait for the frame (outside its timed passes); with rerenderOnOverflow a reader that
// finds the flag set grows the buffer and renders that frame once more, so what tests read is exact.
//
// Options (GpuClusterConfig): 5D clusters (Olsson, Billeter, Assarsson 2012, §5.1's extension of the
// key by a quantised normal: cube-face cells whose normal cones cull lights wholly behind every surface
// the cone allows), transparency (a pass flags the clusters of transparent fragments too, so they get
// lists and are shaded forward over the opaque image), and the page table of Paper IV for large grids.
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
    // 5D clustering (Paper IV §4.1): 0 keeps 3D clusters; N > 0 adds a normal cell of an N x N grid on
    // each cube face (6 N^2 cells) to the key of the clustered modes (tiled stays 2D). The dense arrays
    // grow by the same factor: 54x for N = 3.
    int normalGrid = 0;
    // List capacity (light-cluster pairs) before any frame has told its need.
    uint32_t initialListPairs = 1u << 16;
    // A reader (stats(), read*()) that finds this frame's lists truncated renders the frame again.
    bool rerenderOnOverflow = true;
    // Paper IV's page table (§4.1, §5.1): active flags per page of pageClusters clusters, compaction of
    // the flagged pages, then of the clusters inside them, so the compaction runs over pages, not the
    // grid. The per-cluster bit words stay dense (no page allocation on demand).
    bool pageTable = false;
    uint32_t pageClusters = 256;
    // Normal and albedo in RGBA16F instead of RGBA32F (the position and depth stay 32-bit): a third less
    // G-buffer to write. On the H200 the G-buffer pass is bound by its colour writes (its graphics
    // units are a small part of the chip): 4.24 ms instead of 5.87 at 1080p. Off by default: the
    // half-float normal moves shading by ~1e-3, past what the tests allow against the CPU's shading.
    bool halfGBuffer = false;
    // Normal in RGB10_A2 (stored n/2 + 1/2) and albedo in RGBA8: 24 bytes a pixel instead of 48 (32 with
    // halfGBuffer, which this overrides). Off by default for the same reason: 10-bit normals and 8-bit
    // albedo move shading by ~1e-3 (ClusteredDeferred.CompactGBufferShadesWithinItsQuantisation).
    bool compactGBuffer = false;
    // A depth-only pass before the G-buffer (depth_prepass.frag), so the G-buffer's colour targets are
    // written once per pixel (Paper IV's pipeline starts with one). On: at 1080p, 100k lights in the
    // atrium, the G-buffer pass takes 4.62 ms instead of 5.88 on the H100 (clustered_bench).
    bool depthPrepass = true;
};

// Which meshes of the scene are transparent (the scene model has no opacity yet, so the caller says):
// they are left out of the G-buffer, flag the clusters their fragments fall in (no depth write), get
// light lists like opaque samples, and are shaded forward and blended over the opaque image, back to
// front being the caller's business (one layer in front of opaque geometry is exact).
struct GpuTransparency {
    std::vector<uint32_t> meshes;
    float opacity = 0.5f;
};

struct GpuFrameParams {
    Camera camera;
    glm::vec3 ambient{0.0f};
};

// View-space box: the layout Bounds writes (two vec4), 32 bytes per active cluster. max.w is unused;
// in 5D min.w holds the order-preserving bits of the cone support (cone_support.comp), else 0.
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
    int normalGrid = 0;          // 5D: cells per cube-face edge (0: 3D)
    int normalCells = 1;         // 6 normalGrid^2 in 5D, else 1; key = spatial cluster * normalCells + cell

    static GpuClusterGrid make(const GpuClusterConfig& config, const Camera& camera, int width, int height, bool tiled);
    uint32_t clusterCount() const { return uint32_t(tilesX) * uint32_t(tilesY) * uint32_t(slices) * uint32_t(normalCells); }
    // The key the Keys pass computes for pixel (x, y) (integers, y from the bottom) at view depth `depth`.
    uint32_t clusterOf(int x, int y, float depth, glm::vec3 viewNormal = glm::vec3(0, 0, 1)) const;
    float sliceDepth(int slice) const;
    int sliceOf(uint32_t cluster) const { return int(cluster / uint32_t(normalCells) / uint32_t(tilesX * tilesY)); }
    // 5D: the cube-face cell of a unit view-space normal, and the cone (axis, half-angle in radians) that
    // holds every direction of the cell (the farthest direction of a spherical quad is a corner). The
    // cone a cluster gets is this one narrowed to the sub-cells its samples' normals fall in.
    uint32_t normalCellOf(glm::vec3 viewNormal) const;
    glm::vec4 normalCone(uint32_t cell) const;
};

// What one frame produced, for tests and the benchmark (read from the GPU by stats(), on demand).
struct GpuClusterStats {
    uint32_t clusters = 0;        // in the grid
    uint32_t activeClusters = 0;  // after compaction
    uint64_t pairs = 0;           // light-cluster pairs the lists need (held unless listOverflow without rerender)
    uint32_t localLights = 0;
    uint32_t globalLights = 0;
    uint32_t bvhLevels = 0;
    uint32_t bvhNodes = 0;
    uint64_t traversalTests = 0;   // sphere/box tests of the AssignCount traversal (its work)
    uint64_t listCapacity = 0;     // pairs the list buffer held this frame
    bool listOverflow = false;     // this frame's first try needed more than listCapacity
    uint32_t overflowRerenders = 0;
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
                                                             const GpuClusterConfig& config = {},
                                                             const GpuTransparency& transparency = {});
    ~ClusteredDeferredRenderer();

    void setLights(const std::vector<Light>& lights);
    // Renders one frame into the renderer's own RGBA32F image (linear radiance), width x height.
    void render(const GpuFrameParams& params, GpuShadingMode mode, int width, int height);

    // Reruns the Shade pass of the last frame counting evaluated/exact light-sample pairs (not timed).
    GpuLightingCounts countLighting();
    // Waits for the last frame and reads its figures (and rerenders it once on a list overflow).
    const GpuClusterStats& stats();
    GpuMemory memory();
    gl::PassTimer& timer() { return timer_; }
    const GpuClusterGrid& grid() const { return grid_; }

    // Read-backs of the last frame (tests).
    std::vector<float> readImage();                // RGBA, row 0 = bottom, width*height*4
    std::vector<float> readPositionDepth();        // world xyz + view depth (0: no sample), row 0 = bottom
    std::vector<float> readNormals();              // two-sided normal (faces the camera), xyz + 0
    std::vector<float> readAlbedo();
    std::vector<uint32_t> readPixelClusters();     // key per pixel, 0xffffffff where no sample
    std::vector<uint32_t> readActiveClusters();    // cluster ids in increasing order
    std::vector<GpuBox> readBounds();              // per active cluster
    // Per active cluster the light indices (into the setLights vector) of its list.
    std::vector<std::vector<uint32_t>> readLists();
    std::vector<glm::vec4> readViewSpheres();      // per local light: view-space centre, radius
    std::vector<glm::vec4> readCones();            // 5D: per active cluster its normal cone (axis, half-angle)
    const std::vector<uint32_t>& localLightIndices() const { return localIndex_; }
    float minDistanceFor(const Light& light) const;

private:
    ClusteredDeferredRenderer() = default;
    bool ensureTargets(int width, int height, std::string& error);
    void buildBvh(const glm::mat4& viewFromWorld);
    void clusterAndAssign();
    void dispatchAssign();
    void setAssignUniforms(bool fill);
    void setKeyUniforms(const gl::Program& program);
    void flagTransparent();
    void coneSupport();
    void shadeTransparent(const GpuFrameParams& params, const glm::mat4& clipFromWorld);
    // Learns the list need of finished frames from their fenced copies, without waiting.
    void absorbFinishedFrames();
    void growLists(uint64_t pairs);
    // Waits for the last frame, fills stats_ and, on a list overflow, rerenders it once.
    void settle();
    void setNormalDecode(GLuint program) const;
    void shade(const GpuFrameParams& params, bool counting);
    void forward(const GpuFrameParams& params, const glm::mat4& clipFromWorld);

    GpuClusterConfig config_;
    std::unique_ptr<GpuPrimitives> prims_;
    gl::Program gbuffer_, forward_, depthPrepass_;
    gl::Program keys_, bounds_, bvhPrep_, bvhMorton_, bvhGather_, bvhNodes_, assign_, shade_;
    gl::Program dispatchArgs_, dispatchTotal_, pageArgs_, pageExpand_, coneSupport_;
    gl::VertexArray vao_;
    gl::Buffer vertices_, indices_;
    int indexCount_ = 0;
    // Transparent geometry (GpuTransparency): its own draw, flagged into the clusters, shaded forward.
    gl::Program transparentFlag_, transparentShade_;
    gl::VertexArray transparentVao_;
    gl::Buffer transparentVertices_, transparentIndices_;
    int transparentIndexCount_ = 0;
    float transparentOpacity_ = 0.5f;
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
    gl::Buffer frameInfo_;    // GPU-only: active count, list need, overflow flag, traversal tests, dispatch sizes
    // Fenced copies of frameInfo_, one per frame in flight; the CPU reads those whose fence has passed.
    struct InfoCopy {
        gl::Buffer buffer;
        GLsync fence = nullptr;
    };
    InfoCopy infoCopies_[3];
    int nextInfoCopy_ = 0;
    uint64_t knownNeedPairs_ = 0;  // the largest list need learnt since the last frame began
    bool settled_ = true;
    bool rerendering_ = false;
    gl::Buffer normalBits_, cones_;  // 5D: dense normal sub-cell bits, cone per active cluster
    // Page table: flag per page, compacted page ids, page-local cluster ids.
    gl::Buffer pageFlags_, pageIds_, activePages_, pageCounts_, pageOffsets_;
    size_t pageCapacity_ = 0;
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

#pragma once
// Cascaded cluster grid of a view frustum (DESIGN.md "Clustering", es3 path; thesis §4.2, Paper V):
// light assignment runs up front on the CPU into *all potential* clusters, so the grid is a function of
// the camera and the viewport alone (no depth read-back). The frustum is split along view depth into
// cascades; cascade c uses screen tiles 2^c times as wide as cascade 0's and, inside a cascade, depth
// slices grow geometrically so that every cluster keeps its shape: ClusterConfig::sliceDepthScale times
// as deep as it is wide (1: Paper IV's cube-shaped exponential slicing, §4.1). Farther cascades are
// cheap: 4x fewer tiles and 2x fewer slices per unit of log-depth, which keeps the total cluster count
// small.
//
// Plain CPU code, no GL. The fragment shader (client/shaders/clustered.frag) computes the same cluster
// index from gl_FragCoord and view depth with the same formulas; keep the two in step.
//
// Spaces: view space is glm::lookAt's (right-handed, the camera looks down -z). "Depth" is -z_view in
// metres, always positive in front of the camera. Pixel coordinates are gl_FragCoord's: x from the left,
// y from the bottom, pixel centres at +0.5.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "shared/light.h"

namespace lw {

// The fragment shader holds the cascade table in uniform arrays of this size.
inline constexpr int kMaxCascades = 8;
// Entries past the end of the grid's slice and edge tables, so that eight-lane loads starting at any slice
// or row stay inside them (shared/cluster_assign_avx2.h).
inline constexpr size_t kClusterSimdPad = 8;

// The defaults were chosen by measuring both costs side by side over the grid's parameters: lighting
// computations (clustered / exact light-pixel pairs: atrium's five flythrough views with 10k VPLs, fog's
// and cornell's views with 4,096) against the CPU assignment of 10k lights at 1080p on one core
// (bench/clustering/grid_sweep.py, README "Clustered shading on ES 3.0"). They evaluate 0.97x the lighting
// computations of the previous grid (8 rows, 3 cascades, weight 0.5, slab 8, cube clusters) on atrium and
// 1.06x on fog and cornell, for 0.54x its assignment time (129k light-cluster pairs instead of 325k).
struct ClusterConfig {
    // Rows of screen tiles in cascade 0. Tiles are sized from the viewport height (tile px =
    // ceil(height / tilesY)), so the grid covers the same view angles at every resolution: the cluster
    // structure, its memory and the lighting computations per pixel do not change with resolution.
    int tilesY = 6;
    int cascadeCount = 2;  // 1..kMaxCascades
    // Depths below near * nearSlabFactor form one slab of cascade-0 tiles: sliced, the clusters there
    // would be thin (1.5 cm deep at a 5 cm near plane) and each cut by most lights near the eye, for a
    // region that rarely holds any surface (32: the first 1.6 m at that near plane). 1 turns the slab off.
    float nearSlabFactor = 32.0f;
    // Cascade c spans `cascadeLogWeight`^c of cascade 0's log-depth range: below 1 gives the finest
    // tiles to the depths where a scene's detail is and the coarse ones to the far remainder.
    float cascadeLogWeight = 0.3f;
    // A slice is this many times as deep (relative to its depth) as a tile is wide at that depth: 1 makes
    // clusters cube-shaped (Paper IV's exponential slicing, §4.1); with deeper slices each light crosses
    // fewer clusters, and each cluster holds a few more lights.
    float sliceDepthScale = 1.6f;
};

// What the grid depends on; rebuild when any of it changes (dirty flag, CONVENTIONS.md).
struct ClusterView {
    int width = 1;   // viewport in pixels
    int height = 1;
    float yfovRadians = 0.7f;
    float nearMeters = 0.05f;
    float farMeters = 100.0f;
    bool operator==(const ClusterView&) const = default;
};

struct Cascade {
    float depthBegin = 0.0f;  // metres
    float depthEnd = 0.0f;
    int slices = 1;
    float sliceLogRatio = 0.0f;   // ln(depth ratio of one slice)
    float invSliceLogRatio = 0.0f; // 1 / sliceLogRatio, 0 for a single slice
    int tilePx = 1;
    int tilesX = 1;
    int tilesY = 1;
    uint32_t firstCluster = 0;
    uint32_t clusterCount() const { return static_cast<uint32_t>(slices) * tilesX * tilesY; }
};

// View-space axis-aligned box.
struct ViewBox {
    glm::vec3 min{0.0f};
    glm::vec3 max{0.0f};
};

// One cluster's place in the grid.
struct ClusterCoord {
    int cascade = 0;
    int slice = 0;  // within the cascade
    int tileX = 0;
    int tileY = 0;
};

class ClusterGrid {
public:
    ClusterGrid() = default;
    // Grids of more than kMaxClusters clusters are built with coarser tiles instead (coarsened()).
    static ClusterGrid build(const ClusterConfig& config, const ClusterView& view);
    static constexpr uint64_t kMaxClusters = uint64_t(1) << 18;
    // True when the config asked for more than kMaxClusters and the tiles were made coarser to fit.
    bool coarsened() const { return requestedTilePx_ != 0 && cascades_.front().tilePx != requestedTilePx_; }
    int requestedTilePx() const { return requestedTilePx_; }  // cascade-0 tiles the config asked for (0: buildTiles)
    // A grid of screen tiles only (one slice from near to far), as tiled shading uses: the cluster index
    // of a pixel is its tile index.
    static ClusterGrid buildTiles(int tilePx, const ClusterView& view);

    const ClusterView& view() const { return view_; }
    const std::vector<Cascade>& cascades() const { return cascades_; }
    uint32_t clusterCount() const { return clusterCount_; }
    // ndc = tanHalf * depth: the half-extents of the frustum at unit depth.
    float tanHalfX() const { return tanHalfX_; }
    float tanHalfY() const { return tanHalfY_; }

    // Depth -> cascade / slice, clamped to the grid (depths outside [near, far] map to the end clusters).
    int cascadeOf(float depth) const;
    int sliceOf(int cascade, float depth) const;
    float sliceBegin(int cascade, int slice) const;  // depth where the slice starts
    // The cluster a fragment at pixel (px, py) (gl_FragCoord units) and `depth` falls in.
    uint32_t clusterOf(float px, float py, float depth) const;
    uint32_t clusterIndex(const ClusterCoord& c) const;
    ClusterCoord coordOf(uint32_t cluster) const;
    // Tight view-space box of a cluster (the frustum cell between its tile planes and slice depths).
    ViewBox boundsOf(uint32_t cluster) const;
    // View-space position of pixel (px, py) at `depth`.
    glm::vec3 viewPosition(float px, float py, float depth) const;
    // ndc x (or y) of a tile edge in a cascade; the last edge may lie past 1 (partial tiles).
    float tileEdgeNdcX(int cascade, int edge) const;
    float tileEdgeNdcY(int cascade, int edge) const;

    // View-space box of every cluster, built with the grid (the per-cluster cone and half-space tests).
    const std::vector<ViewBox>& boxes() const { return boxes_; }
    // Each box's bounding sphere (centre, radius), for the spot lights' per-cluster cone test.
    const std::vector<glm::vec4>& boxSpheres() const { return boxSpheres_; }
    // Tile-edge planes through the eye, per cascade: edge e of cascade c is at ndc slope
    // edgeSlopeX()[firstEdgeX(c) + e] = ndc * tanHalfX, with 1 / sqrt(1 + slope^2) beside it.
    const std::vector<float>& edgeSlopesX() const { return slopeX_; }
    const std::vector<float>& edgeSlopesY() const { return slopeY_; }
    const std::vector<float>& edgeInvNormsX() const { return invNormX_; }
    const std::vector<float>& edgeInvNormsY() const { return invNormY_; }
    uint32_t firstEdgeX(int cascade) const { return firstEdgeX_[static_cast<size_t>(cascade)]; }
    uint32_t firstEdgeY(int cascade) const { return firstEdgeY_[static_cast<size_t>(cascade)]; }
    // Slice boundary depths of a cascade (slices + 1 of them) and their reciprocals, so the assignment's
    // inner loops need no exp() or division.
    const float* sliceDepths(int cascade) const { return sliceDepth_.data() + firstSlice_[static_cast<size_t>(cascade)]; }
    const float* sliceInvDepths(int cascade) const { return sliceInvDepth_.data() + firstSlice_[static_cast<size_t>(cascade)]; }
    // Frustum side planes through the eye (unit normals pointing inwards): left, right, bottom, top.
    const glm::vec3* sidePlanes() const { return sidePlanes_; }

    size_t cpuBytes() const;

private:
    void finish();

    ClusterView view_;
    int requestedTilePx_ = 0;  // cascade-0 tile size the config asked for (build; 0: buildTiles)
    std::vector<Cascade> cascades_;
    std::vector<ViewBox> boxes_;
    std::vector<glm::vec4> boxSpheres_;
    std::vector<float> slopeX_, slopeY_, invNormX_, invNormY_;
    std::vector<uint32_t> firstEdgeX_, firstEdgeY_;
    std::vector<float> sliceDepth_, sliceInvDepth_;
    std::vector<uint32_t> firstSlice_;
    glm::vec3 sidePlanes_[4] = {};
    uint32_t clusterCount_ = 0;
    float tanHalfX_ = 1.0f;
    float tanHalfY_ = 1.0f;
};

// A light's bounding volumes in view space, as the culling tests need them.
struct ViewLight {
    glm::vec3 position{0.0f};   // view space (for directional lights: unused)
    glm::vec3 direction{0.0f};  // view space, unit
    float range = 0.0f;
    // Bounding sphere: the range sphere, or a tighter one around a spot's cone.
    glm::vec3 sphereCenter{0.0f};
    float sphereRadius = 0.0f;
    float cosOuter = -1.0f;  // spot: cone half-angle; others -1 (no cone)
    float sinOuter = 0.0f;
    LightType type = LightType::Point;
};

ViewLight toViewLight(const Light& light, const glm::mat4& viewFromWorld);

// Conservative overlap tests of a light's volume with a view-space box: false only when no point of the
// box can receive light. Sphere: exact sphere-box distance. Spot: the cone test against the box's
// bounding sphere. VPL: the half-space in front of its surface (the cosine lobe is zero behind it).
bool sphereOverlapsBox(const glm::vec3& center, float radius, const ViewBox& box);
// Bart Wronski's cone test ("Cull that cone!", 2017), conservative for any sphere. Inline: the spot
// lights' assignment runs it once per candidate cluster.
inline bool coneOverlapsSphere(const glm::vec3& apex, const glm::vec3& axis, float cosHalf, float sinHalf, float range,
                               const glm::vec3& sphereCenter, float sphereRadius) {
    const glm::vec3 v = sphereCenter - apex;
    const float lenSq = glm::dot(v, v);
    const float v1 = glm::dot(v, axis);
    const float distanceClosest = cosHalf * std::sqrt(std::max(lenSq - v1 * v1, 0.0f)) - v1 * sinHalf;
    const bool angleCull = distanceClosest > sphereRadius;
    const bool frontCull = v1 > sphereRadius + range;
    const bool backCull = v1 < -sphereRadius;
    return !(angleCull || frontCull || backCull);
}
bool halfSpaceOverlapsBox(const glm::vec3& planePoint, const glm::vec3& normal, const ViewBox& box);
bool lightOverlapsBox(const ViewLight& light, const ViewBox& box);

// Exact: does `light` deliver any light to a point (regardless of the receiver's orientation)? The
// ground truth the culling must never contradict.
bool lightReaches(const Light& light, const glm::vec3& worldPoint);

}  // namespace lw

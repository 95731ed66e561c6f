#include "shared/cluster.h"

#include <algorithm>
#include <cmath>

namespace lw {
namespace {

Cascade makeCascade(float depthBegin, float depthEnd, int slices, int tilePx, const ClusterView& view) {
    Cascade c;
    c.depthBegin = depthBegin;
    c.depthEnd = depthEnd;
    c.slices = std::max(1, slices);
    c.sliceLogRatio = std::log(depthEnd / depthBegin) / static_cast<float>(c.slices);
    c.invSliceLogRatio = c.slices > 1 ? 1.0f / c.sliceLogRatio : 0.0f;
    c.tilePx = tilePx;
    c.tilesX = (view.width + tilePx - 1) / tilePx;
    c.tilesY = (view.height + tilePx - 1) / tilePx;
    return c;
}

ClusterView sanitized(ClusterView v) {
    v.width = std::max(1, v.width);
    v.height = std::max(1, v.height);
    v.nearMeters = std::max(v.nearMeters, 1e-7f);
    v.farMeters = std::max(v.farMeters, v.nearMeters * 1.001f);
    v.yfovRadians = std::clamp(v.yfovRadians, 1e-4f, 3.1f);
    return v;
}

// The cascades of a grid with cascade-0 tiles of tilePx0 pixels (ClusterGrid::build).
std::vector<Cascade> cascadesFor(const ClusterConfig& config, const ClusterView& v, float tanHalfY, int tilePx0) {
    std::vector<Cascade> cascades;
    float begin = v.nearMeters;
    const float slabEnd = std::min(v.nearMeters * std::max(1.0f, config.nearSlabFactor), v.farMeters);
    const bool slab = slabEnd > v.nearMeters * 1.0001f && slabEnd < v.farMeters;
    const int count = std::clamp(config.cascadeCount, 1, kMaxCascades - (slab ? 1 : 0));
    if (slab) {
        cascades.push_back(makeCascade(begin, slabEnd, 1, tilePx0, v));
        begin = slabEnd;
    }
    // Cascade c gets weight^c of the log-depth range [begin, far].
    const float weight = std::clamp(config.cascadeLogWeight, 0.05f, 20.0f);
    float weightSum = 0.0f;
    for (int c = 0; c < count; ++c) weightSum += std::pow(weight, static_cast<float>(c));
    const float cascadesBegin = begin;
    const float logRange = std::log(v.farMeters / begin);
    float logDone = 0.0f;
    for (int c = 0; c < count; ++c) {
        const int tilePx = tilePx0 << c;
        logDone += logRange * std::pow(weight, static_cast<float>(c)) / weightSum;
        const float end = c + 1 == count ? v.farMeters : cascadesBegin * std::exp(logDone);
        // A slice is sliceDepthScale times as deep (relative to its depth) as a tile is wide at that depth.
        const float tileWidthPerDepth = 2.0f * tanHalfY * static_cast<float>(tilePx) / static_cast<float>(v.height);
        const float sliceDepthPerDepth = tileWidthPerDepth * std::clamp(config.sliceDepthScale, 0.05f, 100.0f);
        const double slices = std::ceil(std::log(end / begin) / std::log1p(sliceDepthPerDepth) - 1e-3);
        cascades.push_back(makeCascade(begin, end, static_cast<int>(std::min(slices, 1e8)), tilePx, v));
        begin = end;
    }
    return cascades;
}

}  // namespace

ClusterGrid ClusterGrid::build(const ClusterConfig& config, const ClusterView& viewIn) {
    ClusterGrid g;
    g.view_ = sanitized(viewIn);
    const ClusterView& v = g.view_;
    g.tanHalfY_ = std::tan(0.5f * v.yfovRadians);
    g.tanHalfX_ = g.tanHalfY_ * static_cast<float>(v.width) / static_cast<float>(v.height);
    g.requestedTilePx_ = std::max(1, (v.height + std::max(1, config.tilesY) - 1) / std::max(1, config.tilesY));
    // Past kMaxClusters (a grid of 1-pixel tiles and thin slices at 4k runs to billions) the tiles
    // double until the grid fits: coarser, never out of memory. coarsened() lets callers say so.
    for (int tilePx0 = g.requestedTilePx_;; tilePx0 *= 2) {
        g.cascades_ = cascadesFor(config, v, g.tanHalfY_, tilePx0);
        uint64_t clusters = 0;
        for (const Cascade& c : g.cascades_) clusters += uint64_t(c.slices) * uint64_t(c.tilesX) * uint64_t(c.tilesY);
        if (clusters <= kMaxClusters || tilePx0 >= v.width + v.height) break;
    }
    g.finish();
    return g;
}

ClusterGrid ClusterGrid::buildTiles(int tilePx, const ClusterView& viewIn) {
    ClusterGrid g;
    g.view_ = sanitized(viewIn);
    g.tanHalfY_ = std::tan(0.5f * g.view_.yfovRadians);
    g.tanHalfX_ = g.tanHalfY_ * static_cast<float>(g.view_.width) / static_cast<float>(g.view_.height);
    g.cascades_.push_back(makeCascade(g.view_.nearMeters, g.view_.farMeters, 1, std::max(1, tilePx), g.view_));
    g.finish();
    return g;
}

void ClusterGrid::finish() {
    uint32_t first = 0;
    for (auto& c : cascades_) {
        c.firstCluster = first;
        first += c.clusterCount();
    }
    clusterCount_ = first;
    slopeX_.clear();
    slopeY_.clear();
    invNormX_.clear();
    invNormY_.clear();
    firstEdgeX_.clear();
    firstEdgeY_.clear();
    for (int c = 0; c < static_cast<int>(cascades_.size()); ++c) {
        const Cascade& k = cascades_[static_cast<size_t>(c)];
        firstEdgeX_.push_back(static_cast<uint32_t>(slopeX_.size()));
        for (int e = 0; e <= k.tilesX; ++e) {
            const float s = tileEdgeNdcX(c, e) * tanHalfX_;
            slopeX_.push_back(s);
            invNormX_.push_back(1.0f / std::sqrt(1.0f + s * s));
        }
        firstEdgeY_.push_back(static_cast<uint32_t>(slopeY_.size()));
        for (int e = 0; e <= k.tilesY; ++e) {
            const float s = tileEdgeNdcY(c, e) * tanHalfY_;
            slopeY_.push_back(s);
            invNormY_.push_back(1.0f / std::sqrt(1.0f + s * s));
        }
    }
    sliceDepth_.clear();
    sliceInvDepth_.clear();
    firstSlice_.clear();
    for (int c = 0; c < static_cast<int>(cascades_.size()); ++c) {
        firstSlice_.push_back(static_cast<uint32_t>(sliceDepth_.size()));
        for (int s = 0; s <= cascades_[static_cast<size_t>(c)].slices; ++s) {
            sliceDepth_.push_back(sliceBegin(c, s));
            sliceInvDepth_.push_back(1.0f / sliceBegin(c, s));
        }
    }
    // The assignment's eight-lane path loads eight slices or rows from any start inside a cascade: pad.
    for (auto* table : {&slopeX_, &slopeY_, &invNormX_, &invNormY_, &sliceDepth_, &sliceInvDepth_}) table->insert(table->end(), kClusterSimdPad, 1.0f);
    // x = +-tanX * depth, y = +-tanY * depth with depth = -z; normals point into the frustum.
    sidePlanes_[0] = glm::normalize(glm::vec3(1.0f, 0.0f, -tanHalfX_));
    sidePlanes_[1] = glm::normalize(glm::vec3(-1.0f, 0.0f, -tanHalfX_));
    sidePlanes_[2] = glm::normalize(glm::vec3(0.0f, 1.0f, -tanHalfY_));
    sidePlanes_[3] = glm::normalize(glm::vec3(0.0f, -1.0f, -tanHalfY_));
    boxes_.resize(clusterCount_);
    boxSpheres_.resize(clusterCount_);
    for (uint32_t i = 0; i < clusterCount_; ++i) {
        const ClusterCoord cc = coordOf(i);
        const float d0 = sliceBegin(cc.cascade, cc.slice);
        const float d1 = sliceBegin(cc.cascade, cc.slice + 1);
        const float x0 = tileEdgeNdcX(cc.cascade, cc.tileX) * tanHalfX_, x1 = tileEdgeNdcX(cc.cascade, cc.tileX + 1) * tanHalfX_;
        const float y0 = tileEdgeNdcY(cc.cascade, cc.tileY) * tanHalfY_, y1 = tileEdgeNdcY(cc.cascade, cc.tileY + 1) * tanHalfY_;
        ViewBox b;
        b.min = glm::vec3(std::min(x0 * d0, x0 * d1), std::min(y0 * d0, y0 * d1), -d1);
        b.max = glm::vec3(std::max(x1 * d0, x1 * d1), std::max(y1 * d0, y1 * d1), -d0);
        boxes_[i] = b;
        boxSpheres_[i] = glm::vec4(0.5f * (b.min + b.max), 0.5f * glm::length(b.max - b.min));
    }
}

size_t ClusterGrid::cpuBytes() const {
    return cascades_.capacity() * sizeof(Cascade) + boxes_.capacity() * sizeof(ViewBox) + boxSpheres_.capacity() * sizeof(glm::vec4) +
           (slopeX_.capacity() + slopeY_.capacity() + invNormX_.capacity() + invNormY_.capacity()) * sizeof(float) +
           (firstEdgeX_.capacity() + firstEdgeY_.capacity() + firstSlice_.capacity()) * sizeof(uint32_t) +
           (sliceDepth_.capacity() + sliceInvDepth_.capacity()) * sizeof(float);
}

float ClusterGrid::tileEdgeNdcX(int cascade, int edge) const {
    const Cascade& c = cascades_[static_cast<size_t>(cascade)];
    return 2.0f * static_cast<float>(edge * c.tilePx) / static_cast<float>(view_.width) - 1.0f;
}

float ClusterGrid::tileEdgeNdcY(int cascade, int edge) const {
    const Cascade& c = cascades_[static_cast<size_t>(cascade)];
    return 2.0f * static_cast<float>(edge * c.tilePx) / static_cast<float>(view_.height) - 1.0f;
}

int ClusterGrid::cascadeOf(float depth) const {
    const int n = static_cast<int>(cascades_.size());
    for (int c = 0; c < n - 1; ++c)
        if (depth < cascades_[static_cast<size_t>(c)].depthEnd) return c;
    return n - 1;
}

int ClusterGrid::sliceOf(int cascade, float depth) const {
    const Cascade& c = cascades_[static_cast<size_t>(cascade)];
    if (c.slices == 1 || !(depth > c.depthBegin)) return 0;
    const float s = std::floor(std::log(depth / c.depthBegin) * c.invSliceLogRatio);
    return std::clamp(static_cast<int>(std::min(s, 1e6f)), 0, c.slices - 1);
}

float ClusterGrid::sliceBegin(int cascade, int slice) const {
    const Cascade& c = cascades_[static_cast<size_t>(cascade)];
    if (slice <= 0) return c.depthBegin;
    if (slice >= c.slices) return c.depthEnd;
    return c.depthBegin * std::exp(static_cast<float>(slice) * c.sliceLogRatio);
}

uint32_t ClusterGrid::clusterIndex(const ClusterCoord& cc) const {
    const Cascade& c = cascades_[static_cast<size_t>(cc.cascade)];
    return c.firstCluster + (static_cast<uint32_t>(cc.slice) * c.tilesY + static_cast<uint32_t>(cc.tileY)) * c.tilesX +
           static_cast<uint32_t>(cc.tileX);
}

ClusterCoord ClusterGrid::coordOf(uint32_t cluster) const {
    ClusterCoord cc;
    for (int i = static_cast<int>(cascades_.size()) - 1; i >= 0; --i) {
        if (cluster >= cascades_[static_cast<size_t>(i)].firstCluster) {
            cc.cascade = i;
            break;
        }
    }
    const Cascade& c = cascades_[static_cast<size_t>(cc.cascade)];
    uint32_t local = cluster - c.firstCluster;
    cc.tileX = static_cast<int>(local % static_cast<uint32_t>(c.tilesX));
    local /= static_cast<uint32_t>(c.tilesX);
    cc.tileY = static_cast<int>(local % static_cast<uint32_t>(c.tilesY));
    cc.slice = static_cast<int>(local / static_cast<uint32_t>(c.tilesY));
    return cc;
}

uint32_t ClusterGrid::clusterOf(float px, float py, float depth) const {
    ClusterCoord cc;
    cc.cascade = cascadeOf(depth);
    const Cascade& c = cascades_[static_cast<size_t>(cc.cascade)];
    cc.slice = sliceOf(cc.cascade, depth);
    cc.tileX = std::clamp(static_cast<int>(std::max(px, 0.0f)) / c.tilePx, 0, c.tilesX - 1);
    cc.tileY = std::clamp(static_cast<int>(std::max(py, 0.0f)) / c.tilePx, 0, c.tilesY - 1);
    return clusterIndex(cc);
}

glm::vec3 ClusterGrid::viewPosition(float px, float py, float depth) const {
    const float ndcX = 2.0f * px / static_cast<float>(view_.width) - 1.0f;
    const float ndcY = 2.0f * py / static_cast<float>(view_.height) - 1.0f;
    return glm::vec3(ndcX * tanHalfX_ * depth, ndcY * tanHalfY_ * depth, -depth);
}

ViewLight toViewLight(const Light& light, const glm::mat4& viewFromWorld) {
    ViewLight v;
    v.type = light.type;
    v.position = glm::vec3(viewFromWorld * glm::vec4(light.position, 1.0f));
    const glm::vec3 d = glm::mat3(viewFromWorld) * light.direction;
    const float len = glm::length(d);
    v.direction = len > 0.0f ? d / len : glm::vec3(0.0f, 0.0f, -1.0f);
    // Anything wider than this covers every cluster of any frustum; clamping keeps r^2 finite in float.
    v.range = std::isfinite(light.rangeMeters) ? std::clamp(light.rangeMeters, 0.0f, 1e15f) : (light.rangeMeters > 0.0f ? 1e15f : 0.0f);
    v.sphereCenter = v.position;
    v.sphereRadius = v.range;
    if (light.type == LightType::Spot && light.cosOuter > 0.0f) {
        // Tighter sphere around a cone of half-angle theta < 90 deg: for theta <= 45 deg the sphere
        // through the apex and the cap's rim, beyond that the one centred on the rim's disc.
        const float cosT = std::min(light.cosOuter, 1.0f);
        const float sinT = std::sqrt(std::max(0.0f, 1.0f - cosT * cosT));
        v.cosOuter = cosT;
        v.sinOuter = sinT;
        if (cosT >= 0.70710678f) {
            const float r = v.range / (2.0f * cosT);
            v.sphereCenter = v.position + v.direction * r;
            v.sphereRadius = r;
        } else {
            v.sphereCenter = v.position + v.direction * (cosT * v.range);
            v.sphereRadius = sinT * v.range;
        }
    }
    // A cone of 90 degrees or wider is culled by its range sphere alone: the cone test below assumes a
    // convex cone.
    return v;
}

bool sphereOverlapsBox(const glm::vec3& center, float radius, const ViewBox& box) {
    const glm::vec3 closest = glm::clamp(center, box.min, box.max);
    const glm::vec3 d = center - closest;
    return glm::dot(d, d) <= radius * radius;
}

bool halfSpaceOverlapsBox(const glm::vec3& planePoint, const glm::vec3& normal, const ViewBox& box) {
    const glm::vec3 c = 0.5f * (box.min + box.max);
    const glm::vec3 e = 0.5f * (box.max - box.min);
    return glm::dot(c - planePoint, normal) + glm::dot(e, glm::abs(normal)) >= 0.0f;
}

bool lightOverlapsBox(const ViewLight& light, const ViewBox& box) {
    if (light.type == LightType::Directional) return true;
    if (!sphereOverlapsBox(light.sphereCenter, light.sphereRadius, box)) return false;
    if (light.type == LightType::Spot && light.cosOuter > -1.0f) {
        const glm::vec3 c = 0.5f * (box.min + box.max);
        const float r = 0.5f * glm::length(box.max - box.min);
        return coneOverlapsSphere(light.position, light.direction, light.cosOuter, light.sinOuter, light.range, c, r);
    }
    if (light.type == LightType::Vpl) return halfSpaceOverlapsBox(light.position, light.direction, box);
    return true;
}

bool lightReaches(const Light& light, const glm::vec3& p) {
    if (light.type == LightType::Directional) return true;
    const glm::vec3 toPoint = p - light.position;
    const float d = glm::length(toPoint);
    if (!(d < light.rangeMeters) || d <= 0.0f) return false;
    if (light.type == LightType::Spot) return glm::dot(toPoint / d, light.direction) > light.cosOuter;
    if (light.type == LightType::Vpl) return glm::dot(toPoint, light.direction) > 0.0f;
    return true;
}

}  // namespace lw

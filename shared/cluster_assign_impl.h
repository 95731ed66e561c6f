#pragma once
// forEachCluster's body (included by shared/cluster_assign.h; a template so the visit inlines).
#include <algorithm>
#include <cmath>

namespace lw {

namespace detail {
// CPU and GPU pick a fragment's slice with separately rounded float math (log of the interpolated view
// depth on the GPU). Growing the light by this much makes a fragment that lands in the neighbouring
// slice still find the light there: relative 1e-3 of the radius, 1e-5 of the depth.
inline float inflatedRadius(float radius, float depth) { return radius * 1.001f + 1e-5f * std::abs(depth) + 1e-7f; }
}  // namespace detail

template <class Fn>
void forEachCluster(const ClusterGrid& grid, const ViewLight& light, Fn&& visit) {
    if (light.type == LightType::Directional) return;  // global list, not per cluster
    const ClusterView& view = grid.view();
    const glm::vec3 c = light.sphereCenter;
    const float d = -c.z;
    const float r = detail::inflatedRadius(light.sphereRadius, d);
    if (!(r > 0.0f) || !std::isfinite(d)) return;
    if (d + r < view.nearMeters || d - r > view.farMeters) return;  // wholly behind the near plane or past far
    // Outside a side plane of the frustum: nothing to do (cheaper than finding empty tile ranges per slice).
    const glm::vec3* planes = grid.sidePlanes();
    for (int i = 0; i < 4; ++i)
        if (glm::dot(planes[i], c) < -r) return;
    const float dmin = std::max(d - r, view.nearMeters);
    const float dmax = std::min(d + r, view.farMeters);
    const float invTanX = 1.0f / grid.tanHalfX();
    const float invTanY = 1.0f / grid.tanHalfY();
    const bool isSpot = light.type == LightType::Spot && light.cosOuter > -1.0f;
    const bool isVpl = light.type == LightType::Vpl;
    const std::vector<ViewBox>& boxes = grid.boxes();
    const auto& cascades = grid.cascades();
    const int c0 = grid.cascadeOf(dmin);
    const int c1 = grid.cascadeOf(dmax);
    for (int ci = c0; ci <= c1; ++ci) {
        const Cascade& k = cascades[static_cast<size_t>(ci)];
        const int s0 = ci == c0 ? grid.sliceOf(ci, dmin) : 0;
        const int s1 = ci == c1 ? grid.sliceOf(ci, dmax) : k.slices - 1;
        const float* slopeX = grid.edgeSlopesX().data() + grid.firstEdgeX(ci);
        const float* normX = grid.edgeInvNormsX().data() + grid.firstEdgeX(ci);
        const float* slopeY = grid.edgeSlopesY().data() + grid.firstEdgeY(ci);
        const float* normY = grid.edgeInvNormsY().data() + grid.firstEdgeY(ci);
        const float tilesPerNdcX = 0.5f * static_cast<float>(view.width) / static_cast<float>(k.tilePx);
        const float tilesPerNdcY = 0.5f * static_cast<float>(view.height) / static_cast<float>(k.tilePx);
        const float* depths = grid.sliceDepths(ci);
        const float* invDepths = grid.sliceInvDepths(ci);
        for (int s = s0; s <= s1; ++s) {
            const float za = depths[s], z1 = depths[s + 1];
            const float iza = invDepths[s], iz1 = invDepths[s + 1];
            // The sphere's part inside the slab [z0, z1] lies in the sphere centred on the nearest slab
            // plane with radius sqrt(r^2 - distance^2) (the cap argument of Persson 2015's stepping).
            float sd = d;
            float r2 = r * r;
            if (d < za) {
                r2 -= (za - d) * (za - d);
                sd = za;
            } else if (d > z1) {
                r2 -= (d - z1) * (d - z1);
                sd = z1;
            }
            if (r2 < 0.0f) continue;
            const float sr = std::sqrt(r2);
            const float yLo = c.y - sr, yHi = c.y + sr;
            const float ndcYLo = std::min(yLo * iza, yLo * iz1) * invTanY;
            const float ndcYHi = std::max(yHi * iza, yHi * iz1) * invTanY;
            int ty0 = static_cast<int>(std::floor((ndcYLo + 1.0f) * tilesPerNdcY));
            int ty1 = static_cast<int>(std::floor((ndcYHi + 1.0f) * tilesPerNdcY));
            if (ty1 < 0 || ty0 >= k.tilesY) continue;
            ty0 = std::max(ty0, 0);
            ty1 = std::min(ty1, k.tilesY - 1);
            for (int ty = ty0; ty <= ty1; ++ty) {
                // Signed distances (positive inside the row) to the row's two edge planes through the eye.
                const float ka = slopeY[ty], na = normY[ty];
                const float kb = slopeY[ty + 1], nb = normY[ty + 1];
                const float sa = (c.y - ka * sd) * na;
                const float sb = (kb * sd - c.y) * nb;
                if (sa < -sr || sb < -sr) continue;
                float rd = sd, rr2 = r2;
                if (sa < 0.0f) {  // move the centre onto the plane it lies outside of (only its depth matters below)
                    rd += sa * ka * na;
                    rr2 -= sa * sa;
                } else if (sb < 0.0f) {
                    rd -= sb * kb * nb;
                    rr2 -= sb * sb;
                }
                const float rr = std::sqrt(std::max(rr2, 0.0f));
                const float xLo = c.x - rr, xHi = c.x + rr;
                const float ndcXLo = std::min(xLo * iza, xLo * iz1) * invTanX;
                const float ndcXHi = std::max(xHi * iza, xHi * iz1) * invTanX;
                int tx0 = static_cast<int>(std::floor((ndcXLo + 1.0f) * tilesPerNdcX));
                int tx1 = static_cast<int>(std::floor((ndcXHi + 1.0f) * tilesPerNdcX));
                if (tx1 < 0 || tx0 >= k.tilesX) continue;
                tx0 = std::max(tx0, 0);
                tx1 = std::min(tx1, k.tilesX - 1);
                const uint32_t rowBase = k.firstCluster + (static_cast<uint32_t>(s) * k.tilesY + static_cast<uint32_t>(ty)) * k.tilesX;
                for (int tx = tx0; tx <= tx1; ++tx) {
                    const float qa = (c.x - slopeX[tx] * rd) * normX[tx];
                    const float qb = (slopeX[tx + 1] * rd - c.x) * normX[tx + 1];
                    if (qa < -rr || qb < -rr) continue;
                    const uint32_t cluster = rowBase + static_cast<uint32_t>(tx);
                    if (isSpot) {
                        const ViewBox& b = boxes[cluster];
                        const glm::vec3 bc = 0.5f * (b.min + b.max);
                        const float br = 0.5f * glm::length(b.max - b.min);
                        if (!coneOverlapsSphere(light.position, light.direction, light.cosOuter, light.sinOuter,
                                                detail::inflatedRadius(light.range, d), bc, br * 1.001f))
                            continue;
                    } else if (isVpl) {
                        // A VPL's cosine lobe is zero behind its surface: cull clusters wholly there.
                        const ViewBox& b = boxes[cluster];
                        const glm::vec3 bc = 0.5f * (b.min + b.max);
                        const glm::vec3 be = 0.5f * (b.max - b.min);
                        if (glm::dot(bc - light.position, light.direction) + glm::dot(be, glm::abs(light.direction)) * 1.001f + 1e-6f * d < 0.0f)
                            continue;
                    }
                    visit(cluster);
                }
            }
        }
    }
}

}  // namespace lw

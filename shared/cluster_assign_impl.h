#pragma once
// forEachClusterSpan's body (included by shared/cluster_assign.h; a template so the visit inlines).
#include <algorithm>
#include <cmath>

namespace lw {

namespace detail {
// CPU and GPU pick a fragment's slice with separately rounded float math (log of the interpolated view
// depth on the GPU). Growing the light by this much makes a fragment that lands in the neighbouring
// slice still find the light there: relative 1e-3 of the radius, 1e-5 of the depth.
inline float inflatedRadius(float radius, float depth) { return radius * 1.001f + 1e-5f * std::abs(depth) + 1e-7f; }
// floor(x) for a tile index in a row of `tiles`, clamped to [-1, tiles] first (so the conversion is
// defined for huge or NaN x: NaN maps to -1). Without SSE4.1, std::floor is a libm call and was a tenth of
// the assignment's time; the callers clamp to the row anyway.
inline int floorToInt(float x, int tiles) {
    x = std::max(-1.0f, x);  // NaN -> -1
    x = std::min(static_cast<float>(tiles), x);
    const int t = static_cast<int>(x);
    return t - (x < static_cast<float>(t) ? 1 : 0);
}
}  // namespace detail

template <class Fn>
void forEachClusterSpan(const ClusterGrid& grid, const ViewLight& light, Fn&& visitSpan) {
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
    const bool isSpot = light.type == LightType::Spot && light.cosOuter > -1.0f;
    const bool isVpl = light.type == LightType::Vpl;
    // View-space box of what the light can reach: the sphere's, or for a VPL the box of the hemisphere in
    // front of its surface (along an axis the hemisphere reaches r on the normal's side and r * sin of
    // the normal's angle to the axis on the other). It trims slices, rows and columns below.
    glm::vec3 lo = c - glm::vec3(r), hi = c + glm::vec3(r);
    if (isVpl) {
        for (int a = 0; a < 3; ++a) {
            const float na = light.direction[a];
            const float side = r * std::sqrt(std::max(0.0f, 1.0f - na * na));
            hi[a] = c[a] + (na >= 0.0f ? r : side);
            lo[a] = c[a] - (na <= 0.0f ? r : side);
        }
    }
    const float dmin = std::max(-hi.z, view.nearMeters);
    const float dmax = std::min(-lo.z, view.farMeters);
    if (!(dmin <= dmax)) return;
    const float invTanX = 1.0f / grid.tanHalfX();
    const float invTanY = 1.0f / grid.tanHalfY();
    const glm::vec3 absDirection = glm::abs(light.direction) * 1.001f;
    const float planeOffset = glm::dot(light.position, light.direction) - 1e-6f * d;
    const float coneRange = detail::inflatedRadius(light.range, d);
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
            const float yLo = std::max(c.y - sr, lo.y), yHi = std::min(c.y + sr, hi.y);
            if (!(yLo <= yHi)) continue;
            const float ndcYLo = std::min(yLo * iza, yLo * iz1) * invTanY;
            const float ndcYHi = std::max(yHi * iza, yHi * iz1) * invTanY;
            int ty0 = detail::floorToInt((ndcYLo + 1.0f) * tilesPerNdcY, k.tilesY);
            int ty1 = detail::floorToInt((ndcYHi + 1.0f) * tilesPerNdcY, k.tilesY);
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
                const float xLo = std::max(c.x - rr, lo.x), xHi = std::min(c.x + rr, hi.x);
                if (!(xLo <= xHi)) continue;
                const float ndcXLo = std::min(xLo * iza, xLo * iz1) * invTanX;
                const float ndcXHi = std::max(xHi * iza, xHi * iz1) * invTanX;
                int tx0 = detail::floorToInt((ndcXLo + 1.0f) * tilesPerNdcX, k.tilesX);
                int tx1 = detail::floorToInt((ndcXHi + 1.0f) * tilesPerNdcX, k.tilesX);
                if (tx1 < 0 || tx0 >= k.tilesX) continue;
                tx0 = std::max(tx0, 0);
                tx1 = std::min(tx1, k.tilesX - 1);
                const uint32_t rowBase = k.firstCluster + (static_cast<uint32_t>(s) * k.tilesY + static_cast<uint32_t>(ty)) * k.tilesX;
                // Every test below is monotone along the row (the tile planes' signed distances fall with
                // tx, a box's support along the VPL normal rises or falls with tx), so each can only trim
                // the run at one end: the row's clusters stay one contiguous run, visited as a span.
                auto outside = [&](int tx) {
                    const float qa = (c.x - slopeX[tx] * rd) * normX[tx];
                    const float qb = (slopeX[tx + 1] * rd - c.x) * normX[tx + 1];
                    return qa < -rr || qb < -rr;
                };
                while (tx0 <= tx1 && outside(tx0)) ++tx0;
                while (tx1 >= tx0 && outside(tx1)) --tx1;
                if (isVpl && tx0 <= tx1) {
                    // A VPL's cosine lobe is zero behind its surface: cull clusters wholly there. The row's
                    // boxes share their y and z extents, so only the x part of the box's support varies.
                    const ViewBox& rb = boxes[rowBase];
                    const float yz = light.direction.y * 0.5f * (rb.min.y + rb.max.y) + absDirection.y * 0.5f * (rb.max.y - rb.min.y) +
                                     light.direction.z * 0.5f * (rb.min.z + rb.max.z) + absDirection.z * 0.5f * (rb.max.z - rb.min.z) - planeOffset;
                    auto behind = [&](int tx) {
                        const ViewBox& b = boxes[rowBase + static_cast<uint32_t>(tx)];
                        return yz + light.direction.x * 0.5f * (b.min.x + b.max.x) + absDirection.x * 0.5f * (b.max.x - b.min.x) < 0.0f;
                    };
                    while (tx0 <= tx1 && behind(tx0)) ++tx0;
                    while (tx1 >= tx0 && behind(tx1)) --tx1;
                }
                if (tx0 > tx1) continue;
                if (!isSpot) {
                    visitSpan(rowBase + static_cast<uint32_t>(tx0), static_cast<uint32_t>(tx1 - tx0 + 1));
                    continue;
                }
                // The cone test is not monotone along a row: runs of passing clusters.
                int runStart = -1;
                for (int tx = tx0; tx <= tx1 + 1; ++tx) {
                    bool pass = false;
                    if (tx <= tx1) {
                        const ViewBox& b = boxes[rowBase + static_cast<uint32_t>(tx)];
                        const glm::vec3 bc = 0.5f * (b.min + b.max);
                        const float br = 0.5f * glm::length(b.max - b.min);
                        pass = coneOverlapsSphere(light.position, light.direction, light.cosOuter, light.sinOuter, coneRange, bc, br * 1.001f);
                    }
                    if (pass && runStart < 0) runStart = tx;
                    if (!pass && runStart >= 0) {
                        visitSpan(rowBase + static_cast<uint32_t>(runStart), static_cast<uint32_t>(tx - runStart));
                        runStart = -1;
                    }
                }
            }
        }
    }
}

}  // namespace lw

namespace lw {
template <class Fn>
void forEachCluster(const ClusterGrid& grid, const ViewLight& light, Fn&& visit) {
    forEachClusterSpan(grid, light, [&](uint32_t first, uint32_t count) {
        for (uint32_t c = first; c < first + count; ++c) visit(c);
    });
}
}  // namespace lw

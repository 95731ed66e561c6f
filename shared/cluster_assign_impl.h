#pragma once
// forEachClusterSpan's body (included by shared/cluster_assign.h; a template so the visit inlines).
#include <algorithm>
#include <cmath>
#include <cstring>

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
    // In [-1, tiles] truncation is the floor except on [-1, 0): a select, not a float round trip.
    return x < 0.0f ? -1 : static_cast<int>(x);
}
// Slopes k (lines x = k * depth through the eye, in one view plane) of the lines that meet the disc of
// radius `rad` around (u, w) (u across, w = depth): the two tangents from the eye, k = (u w -+ rad
// sqrt(u^2 + w^2 - rad^2)) / (w^2 - rad^2) (the tangent-line projection of a sphere, as in Mara and
// McGuire 2013). One sqrt and one division give a light's tile range along a row or a column directly,
// where stepping tile planes costs a test per tile and a mispredicted branch per end; with every potential
// cluster assigned on the CPU each frame (§4.2) the per-row cost is the client's budget. Valid only for a
// disc wholly in front of the eye (w > rad, and not nearly touching it, where the division loses
// precision); returns false otherwise. The range is widened by 16 float ulps of its terms, more than the
// rounding of the few operations here, so rounding never trims a tile the plane test would keep.
inline bool tangentSlopes(float u, float w, float rad, float& kLo, float& kHi) {
    const float den = w * w - rad * rad;
    if (!(w > rad) || !(den > 1e-4f * w * w)) return false;
    const float root = rad * std::sqrt(u * u + den);
    const float inv = 1.0f / den;
    const float uw = u * w;
    const float pad = 1e-6f * (std::abs(uw) + root) * inv + 1e-7f;
    kLo = (uw - root) * inv - pad;
    kHi = (uw + root) * inv + pad;
    return true;
}
// log2 to about 1.3e-3 from the float's exponent and a least-squares cubic in its mantissa (x > 0,
// finite): a hundredth of a slice, and the slice lookup below corrects it against the exact slice-depth
// table anyway, so it needs no libm call.
inline float approxLog2(float x) {
    uint32_t bits;
    std::memcpy(&bits, &x, sizeof bits);
    const int exponent = static_cast<int>((bits >> 23) & 255u) - 127;
    bits = (bits & 0x7fffffu) | 0x3f800000u;
    float m;
    std::memcpy(&m, &bits, sizeof m);
    const float t = m - 1.0f;
    return static_cast<float>(exponent) + t * (1.4234902f + t * (-0.58775347f + t * 0.16557608f));
}
// The slice s of cascade k with depths[s] <= depth < depths[s + 1] (clamped to the cascade), from the
// cascade's slice-depth table: a log estimate, then at most a step or two of exact comparisons.
inline int sliceInTable(const Cascade& k, const float* depths, float depth) {
    if (k.slices == 1 || !(depth > k.depthBegin)) return 0;
    const float est = (approxLog2(depth) - approxLog2(k.depthBegin)) * 0.69314718f * k.invSliceLogRatio;
    int s = static_cast<int>(std::clamp(est, 0.0f, static_cast<float>(k.slices - 1)));
    while (s > 0 && depths[s] > depth) --s;
    while (s < k.slices - 1 && depths[s + 1] <= depth) ++s;
    return s;
}
}  // namespace detail

namespace detail {
// The traversal, compiled once per culling volume (isSpot: + cone, isVpl: + half-space) so that a sphere's
// rows carry none of the other volumes' code or registers.
template <bool isSpot, bool isVpl, class Fn>
void clusterSpansOf(const ClusterGrid& grid, const ViewLight& light, Fn& visitSpan) {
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
    // View-space box of what the light can reach: the sphere's, or for a VPL the box of the hemisphere in
    // front of its surface (along an axis the hemisphere reaches r on the normal's side and r * sin of
    // the normal's angle to the axis on the other). It trims slices, rows and columns below.
    glm::vec3 lo = c - glm::vec3(r), hi = c + glm::vec3(r);
    if constexpr (isVpl) {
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
    const float invDx = std::abs(light.direction.x) >= 1e-4f ? 1.0f / light.direction.x : 0.0f;
    const std::vector<ViewBox>& boxes = grid.boxes();
    const glm::vec4* spheres = grid.boxSpheres().data();
    const auto& cascades = grid.cascades();
    const int c0 = grid.cascadeOf(dmin);
    const int c1 = grid.cascadeOf(dmax);
    for (int ci = c0; ci <= c1; ++ci) {
        const Cascade& k = cascades[static_cast<size_t>(ci)];
        const float* depths = grid.sliceDepths(ci);
        const float* invDepths = grid.sliceInvDepths(ci);
        const int s0 = ci == c0 ? detail::sliceInTable(k, depths, dmin) : 0;
        const int s1 = ci == c1 ? detail::sliceInTable(k, depths, dmax) : k.slices - 1;
        const float* slopeX = grid.edgeSlopesX().data() + grid.firstEdgeX(ci);
        const float* normX = grid.edgeInvNormsX().data() + grid.firstEdgeX(ci);
        const float* slopeY = grid.edgeSlopesY().data() + grid.firstEdgeY(ci);
        const float* normY = grid.edgeInvNormsY().data() + grid.firstEdgeY(ci);
        const float tilesPerNdcX = 0.5f * static_cast<float>(view.width) / static_cast<float>(k.tilePx);
        const float tilesPerNdcY = 0.5f * static_cast<float>(view.height) / static_cast<float>(k.tilePx);
        const float tileSlopeX = grid.tanHalfX() / tilesPerNdcX;  // one tile's width in edge slope
        const float tilesPerSlopeX = invTanX * tilesPerNdcX;        // column coordinate = slope * this + tilesPerNdcX
        const float vplMargin = 0.001f * std::abs(light.direction.x) * (tileSlopeX + grid.tanHalfX());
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
            float ndcYLo = std::min(yLo * iza, yLo * iz1) * invTanY;
            float ndcYHi = std::max(yHi * iza, yHi * iz1) * invTanY;
            // The slab's sphere seen from the eye: its tangent planes bound the rows whose edge-plane test
            // below can pass, tighter than the box's projection.
            float kLo, kHi;
            if (detail::tangentSlopes(c.y, sd, sr, kLo, kHi)) {
                ndcYLo = std::max(ndcYLo, kLo * invTanY);
                ndcYHi = std::min(ndcYHi, kHi * invTanY);
                if (!(ndcYLo <= ndcYHi)) continue;
            }
            int ty0 = detail::floorToInt((ndcYLo + 1.0f) * tilesPerNdcY, k.tilesY);
            int ty1 = detail::floorToInt((ndcYHi + 1.0f) * tilesPerNdcY, k.tilesY);
            if (ty1 < 0 || ty0 >= k.tilesY) continue;
            ty0 = std::max(ty0, 0);
            ty1 = std::min(ty1, k.tilesY - 1);
            // Per slab, not per row: the light box's x extent seen over the slab's depths, and the z part
            // of a VPL's half-space test (the row's boxes all span the slab's depths). Along a row
            // everything stays in edge-slope units (x / depth) until the one conversion to columns.
            const float boxKLo = std::min(lo.x * iza, lo.x * iz1);
            const float boxKHi = std::max(hi.x * iza, hi.x * iz1);
            const float zPart = -light.direction.z * 0.5f * (z1 + za) + absDirection.z * 0.5f * (z1 - za) - planeOffset;
            const float margin = vplMargin * z1;
            const uint32_t sliceBase = k.firstCluster + static_cast<uint32_t>(s) * static_cast<uint32_t>(k.tilesY * k.tilesX);
            for (int ty = ty0; ty <= ty1; ++ty) {
                // Signed distances (positive inside the row) to the row's two edge planes through the eye.
                const float ka = slopeY[ty], na = normY[ty];
                const float kb = slopeY[ty + 1], nb = normY[ty + 1];
                const float sa = (c.y - ka * sd) * na;
                const float sb = (kb * sd - c.y) * nb;
                if (sa < -sr || sb < -sr) continue;
                // Move the centre onto the plane it lies outside of (only its depth matters below); at most
                // one of sa, sb is negative for a sphere that meets the row. Selects, not branches: which
                // case a row is in is not predictable.
                const float ma = std::min(sa, 0.0f);
                const float mb = sa < 0.0f ? 0.0f : std::min(sb, 0.0f);
                const float rd = sd + ma * ka * na - mb * kb * nb;
                const float rr2 = r2 - ma * ma - mb * mb;
                const float rr = std::sqrt(std::max(rr2, 0.0f));
                // The tile columns whose edge planes the row's sphere meets, straight from its tangent
                // planes through the eye; only a sphere reaching the eye's depth steps the planes.
                float kxLo, kxHi;
                const bool tangent = detail::tangentSlopes(c.x, rd, rr, kxLo, kxHi);
                // The row sphere's x extent seen over the slab's depths also bounds it (where the sphere
                // reaches past the slab it is the tighter one), and so does the light box's.
                const float sphereLo = c.x - rr, sphereHi = c.x + rr;
                float rowKLo = std::max(boxKLo, std::min(sphereLo * iza, sphereLo * iz1));
                float rowKHi = std::min(boxKHi, std::max(sphereHi * iza, sphereHi * iz1));
                if (tangent) {
                    rowKLo = std::max(rowKLo, kxLo);
                    rowKHi = std::min(rowKHi, kxHi);
                }
                if (!(rowKLo <= rowKHi)) continue;
                const uint32_t rowBase = sliceBase + static_cast<uint32_t>(ty * k.tilesX);
                // A VPL's cosine lobe is zero behind its surface: cull clusters wholly there. The row's
                // boxes share their y and z extents, so only the x part of the box's support varies, and
                // it is monotone in the tile's edge slope: the first (last) tile in front follows from
                // one threshold slope instead of a box test per tile.
                float yz = 0.0f;
                bool vplSteps = false;
                if constexpr (isVpl) {
                    const ViewBox& rb = boxes[rowBase];
                    yz = light.direction.y * 0.5f * (rb.min.y + rb.max.y) + absDirection.y * 0.5f * (rb.max.y - rb.min.y) + zPart;
                    const float dx = light.direction.x;
                    if (std::abs(dx) >= 1e-4f) {
                        // Box test: yz + dx * centre.x + 1.001 |dx| * halfWidth.x >= 0. Bounding the 0.001
                        // term by the widest box of the row (at most (tile slope width + tanX) * z1 wide)
                        // leaves max.x >= T (dx > 0) or min.x <= T (dx < 0), with max.x = x1 * (x1 >= 0 ?
                        // z1 : za) for the tile's right edge slope x1 and min.x likewise for its left.
                        const float t = -(yz + margin) * invDx;
                        if (dx > 0.0f) {
                            const float kMin = t >= 0.0f ? t * iz1 : t * iza;
                            rowKLo = std::max(rowKLo, kMin - 1e-5f * (1.0f + std::abs(kMin)));
                        } else {
                            const float kMax = t >= 0.0f ? t * iza : t * iz1;
                            rowKHi = std::min(rowKHi, kMax + 1e-5f * (1.0f + std::abs(kMax)));
                        }
                        if (!(rowKLo <= rowKHi)) continue;
                    } else {
                        vplSteps = true;
                    }
                }
                int tx0 = detail::floorToInt(rowKLo * tilesPerSlopeX + tilesPerNdcX, k.tilesX);
                int tx1 = detail::floorToInt(rowKHi * tilesPerSlopeX + tilesPerNdcX, k.tilesX);
                if (tx1 < 0 || tx0 >= k.tilesX) continue;
                tx0 = std::max(tx0, 0);
                tx1 = std::min(tx1, k.tilesX - 1);
                // Every test below is monotone along the row (the tile planes' signed distances fall with
                // tx, a box's support along the VPL normal rises or falls with tx), so each can only trim
                // the run at one end: the row's clusters stay one contiguous run, visited as a span.
                if (!tangent) {
                    auto outside = [&](int tx) {
                        const float qa = (c.x - slopeX[tx] * rd) * normX[tx];
                        const float qb = (slopeX[tx + 1] * rd - c.x) * normX[tx + 1];
                        return qa < -rr || qb < -rr;
                    };
                    while (tx0 <= tx1 && outside(tx0)) ++tx0;
                    while (tx1 >= tx0 && outside(tx1)) --tx1;
                }
                if (vplSteps && tx0 <= tx1) {
                    // A normal nearly perpendicular to x: the threshold slope is ill-conditioned, test boxes.
                    auto behind = [&](int tx) {
                        const ViewBox& b = boxes[rowBase + static_cast<uint32_t>(tx)];
                        return yz + light.direction.x * 0.5f * (b.min.x + b.max.x) + absDirection.x * 0.5f * (b.max.x - b.min.x) < 0.0f;
                    };
                    while (tx0 <= tx1 && behind(tx0)) ++tx0;
                    while (tx1 >= tx0 && behind(tx1)) --tx1;
                }
                if (tx0 > tx1) continue;
                if constexpr (!isSpot) {
                    visitSpan(rowBase + static_cast<uint32_t>(tx0), static_cast<uint32_t>(tx1 - tx0 + 1));
                    continue;
                }
                // The cone test is not monotone along a row: runs of passing clusters.
                int runStart = -1;
                for (int tx = tx0; tx <= tx1 + 1; ++tx) {
                    bool pass = false;
                    if (tx <= tx1) {
                        const glm::vec4 b = spheres[rowBase + static_cast<uint32_t>(tx)];
                        pass = coneOverlapsSphere(light.position, light.direction, light.cosOuter, light.sinOuter, coneRange, glm::vec3(b), b.w * 1.001f);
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

}  // namespace detail

template <class Fn>
void forEachClusterSpan(const ClusterGrid& grid, const ViewLight& light, Fn&& visitSpan) {
    if (light.type == LightType::Directional) return;  // global list, not per cluster
    if (light.type == LightType::Spot && light.cosOuter > -1.0f)
        detail::clusterSpansOf<true, false>(grid, light, visitSpan);
    else if (light.type == LightType::Vpl)
        detail::clusterSpansOf<false, true>(grid, light, visitSpan);
    else
        detail::clusterSpansOf<false, false>(grid, light, visitSpan);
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

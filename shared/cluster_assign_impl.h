#pragma once
// forEachClusterSpan's body (included by shared/cluster_assign.h; a template so the visit inlines).
//
// The traversal is split into the light's set-up, the per-slice and per-row ranges, and the finishing of
// a row (stepping fallbacks, the spot's cone runs, the visit). This per-light scalar path is the
// reference; the assigner's batched AVX2 path (shared/cluster_assign_avx2.h) computes the same set-up,
// slice and row ranges and row finishing eight lanes at a time with the same operations in the same order,
// so the two give the same spans bit for bit (tests/clustering/cluster_test.cpp, BatchedAvx2EqualsScalar),
// and calls finishRow itself for the rare rows it leaves to it.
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

// What every slice and row of one light needs, computed once per light.
struct LightFrame {
    glm::vec3 c{0.0f};  // sphere centre (view space)
    float d = 0.0f;     // its depth
    float r = 0.0f;     // inflated radius
    glm::vec3 lo{0.0f}, hi{0.0f};  // view-space box of what the light can reach
    float dmin = 0.0f, dmax = 0.0f;
    float invTanY = 0.0f;
    glm::vec3 absDirection{0.0f};
    float planeOffset = 0.0f;
    float coneRange = 0.0f;
    float invDx = 0.0f;
    bool vplSteps = false;  // VPL normal nearly perpendicular to x: its half-space is tested box by box
    int c0 = 0, c1 = 0;     // cascades the light's depths span
};

// The light's bounding sphere and box; false when it reaches no cluster (behind, past far, outside a
// side plane, empty).
template <bool isVpl>
bool setUpLight(const ClusterGrid& grid, const ViewLight& light, LightFrame& f) {
    const ClusterView& view = grid.view();
    f.c = light.sphereCenter;
    f.d = -f.c.z;
    f.r = inflatedRadius(light.sphereRadius, f.d);
    const glm::vec3 c = f.c;
    const float d = f.d, r = f.r;
    if (!(r > 0.0f) || !std::isfinite(d)) return false;
    if (d + r < view.nearMeters || d - r > view.farMeters) return false;  // wholly behind the near plane or past far
    // Outside a side plane of the frustum: nothing to do (cheaper than finding empty tile ranges per slice).
    const glm::vec3* planes = grid.sidePlanes();
    for (int i = 0; i < 4; ++i)
        if (glm::dot(planes[i], c) < -r) return false;
    // View-space box of what the light can reach: the sphere's, or for a VPL the box of the hemisphere in
    // front of its surface (along an axis the hemisphere reaches r on the normal's side and r * sin of
    // the normal's angle to the axis on the other). It trims slices, rows and columns below.
    f.lo = c - glm::vec3(r);
    f.hi = c + glm::vec3(r);
    if constexpr (isVpl) {
        for (int a = 0; a < 3; ++a) {
            const float na = light.direction[a];
            const float side = r * std::sqrt(std::max(0.0f, 1.0f - na * na));
            f.hi[a] = c[a] + (na >= 0.0f ? r : side);
            f.lo[a] = c[a] - (na <= 0.0f ? r : side);
        }
    }
    f.dmin = std::max(-f.hi.z, view.nearMeters);
    f.dmax = std::min(-f.lo.z, view.farMeters);
    if (!(f.dmin <= f.dmax)) return false;
    f.invTanY = 1.0f / grid.tanHalfY();
    f.absDirection = glm::abs(light.direction) * 1.001f;
    f.planeOffset = glm::dot(light.position, light.direction) - 1e-6f * d;
    f.coneRange = inflatedRadius(light.range, d);
    f.invDx = std::abs(light.direction.x) >= 1e-4f ? 1.0f / light.direction.x : 0.0f;
    f.vplSteps = isVpl && !(std::abs(light.direction.x) >= 1e-4f);
    f.c0 = grid.cascadeOf(f.dmin);
    f.c1 = grid.cascadeOf(f.dmax);
    return true;
}

// One cascade's tables and scales.
struct CascadeFrame {
    const Cascade* k = nullptr;
    const float* depths = nullptr;
    const float* invDepths = nullptr;
    const float* slopeX = nullptr;
    const float* normX = nullptr;
    const float* slopeY = nullptr;
    const float* normY = nullptr;
    float tilesPerNdcX = 0.0f, tilesPerNdcY = 0.0f;
    float tilesPerSlopeX = 0.0f;  // column coordinate = slope * this + tilesPerNdcX
    float marginScale = 0.0f;  // (one tile's width + tanX) in edge slope, for vplMargin
    float vplMargin = 0.0f;
    int s0 = 0, s1 = 0;  // the light's slices in this cascade
};

// The light-independent part of a cascade's frame (s0, s1 and vplMargin left for setUpCascade).
inline void setUpCascadeTables(const ClusterGrid& grid, int ci, CascadeFrame& cf) {
    const ClusterView& view = grid.view();
    const Cascade& k = grid.cascades()[static_cast<size_t>(ci)];
    cf.k = &k;
    cf.depths = grid.sliceDepths(ci);
    cf.invDepths = grid.sliceInvDepths(ci);
    cf.slopeX = grid.edgeSlopesX().data() + grid.firstEdgeX(ci);
    cf.normX = grid.edgeInvNormsX().data() + grid.firstEdgeX(ci);
    cf.slopeY = grid.edgeSlopesY().data() + grid.firstEdgeY(ci);
    cf.normY = grid.edgeInvNormsY().data() + grid.firstEdgeY(ci);
    cf.tilesPerNdcX = 0.5f * static_cast<float>(view.width) / static_cast<float>(k.tilePx);
    cf.tilesPerNdcY = 0.5f * static_cast<float>(view.height) / static_cast<float>(k.tilePx);
    cf.tilesPerSlopeX = (1.0f / grid.tanHalfX()) * cf.tilesPerNdcX;
    cf.marginScale = grid.tanHalfX() / cf.tilesPerNdcX + grid.tanHalfX();  // one tile's width in edge slope + tanX
}

// The light's slices in the cascade and its VPL margin.
inline void setUpCascadeLight(const ViewLight& light, const LightFrame& f, int ci, CascadeFrame& cf) {
    const Cascade& k = *cf.k;
    cf.s0 = ci == f.c0 ? sliceInTable(k, cf.depths, f.dmin) : 0;
    cf.s1 = ci == f.c1 ? sliceInTable(k, cf.depths, f.dmax) : k.slices - 1;
    cf.vplMargin = 0.001f * std::abs(light.direction.x) * cf.marginScale;
}

inline void setUpCascade(const ClusterGrid& grid, const ViewLight& light, const LightFrame& f, int ci, CascadeFrame& cf) {
    setUpCascadeTables(grid, ci, cf);
    setUpCascadeLight(light, f, ci, cf);
}

// One slice's part of the light: the sphere's part inside the slab, the rows it may meet and the slab's
// bounds along x. No member initialisers: the eight-lane path keeps eight of these on the stack per
// pass, and zeroing them cost more than filling them (sliceRange sets every field it returns).
struct SliceFrame {
    float za, z1, iza, iz1;  // slab depths and their reciprocals
    float sd, r2, sr;        // slab sphere: depth of its centre, radius^2, radius
    float boxKLo, boxKHi;    // the light box's x extent over the slab, as slopes
    float zPart, margin;     // VPL half-space test: the slab's z part, x margin (sliceHalfSpace)
    int ty0, ty1;            // rows
    uint32_t base;           // cluster number of the slice's tile (0, 0)
};

// What a row's range computation leaves for its finishing.
struct RowRange {
    int tx0, tx1;
    float rd, rr;  // the row sphere's centre depth and radius (plane stepping)
    float yz;      // VPL: the y and z part of the half-space test (box stepping)
    bool tangent;  // false: the row sphere reaches the eye's depth, step the tile planes
};

inline bool sliceRange(const LightFrame& f, const CascadeFrame& cf, int s, SliceFrame& sf) {
    const Cascade& k = *cf.k;
    sf.za = cf.depths[s];
    sf.z1 = cf.depths[s + 1];
    sf.iza = cf.invDepths[s];
    sf.iz1 = cf.invDepths[s + 1];
    const float za = sf.za, z1 = sf.z1, iza = sf.iza, iz1 = sf.iz1;
    const glm::vec3 c = f.c;
    const float d = f.d;
    // The sphere's part inside the slab [z0, z1] lies in the sphere centred on the nearest slab
    // plane with radius sqrt(r^2 - distance^2) (the cap argument of Persson 2015's stepping).
    float sd = d;
    float r2 = f.r * f.r;
    if (d < za) {
        r2 -= (za - d) * (za - d);
        sd = za;
    } else if (d > z1) {
        r2 -= (d - z1) * (d - z1);
        sd = z1;
    }
    if (r2 < 0.0f) return false;
    const float sr = std::sqrt(r2);
    const float yLo = std::max(c.y - sr, f.lo.y), yHi = std::min(c.y + sr, f.hi.y);
    if (!(yLo <= yHi)) return false;
    float ndcYLo = std::min(yLo * iza, yLo * iz1) * f.invTanY;
    float ndcYHi = std::max(yHi * iza, yHi * iz1) * f.invTanY;
    // The slab's sphere seen from the eye: its tangent planes bound the rows whose edge-plane test
    // below can pass, tighter than the box's projection.
    float kLo, kHi;
    if (tangentSlopes(c.y, sd, sr, kLo, kHi)) {
        ndcYLo = std::max(ndcYLo, kLo * f.invTanY);
        ndcYHi = std::min(ndcYHi, kHi * f.invTanY);
        if (!(ndcYLo <= ndcYHi)) return false;
    }
    int ty0 = floorToInt((ndcYLo + 1.0f) * cf.tilesPerNdcY, k.tilesY);
    int ty1 = floorToInt((ndcYHi + 1.0f) * cf.tilesPerNdcY, k.tilesY);
    if (ty1 < 0 || ty0 >= k.tilesY) return false;
    sf.ty0 = std::max(ty0, 0);
    sf.ty1 = std::min(ty1, k.tilesY - 1);
    sf.sd = sd;
    sf.r2 = r2;
    sf.sr = sr;
    // Per slab, not per row: the light box's x extent seen over the slab's depths, and the z part
    // of a VPL's half-space test (the row's boxes all span the slab's depths). Along a row
    // everything stays in edge-slope units (x / depth) until the one conversion to columns.
    sf.boxKLo = std::min(f.lo.x * iza, f.lo.x * iz1);
    sf.boxKHi = std::max(f.hi.x * iza, f.hi.x * iz1);
    sf.base = k.firstCluster + static_cast<uint32_t>(s) * static_cast<uint32_t>(k.tilesY * k.tilesX);
    return true;
}

// The VPL's half-space terms of a slice (kept apart so spheres and spots skip them).
inline void sliceHalfSpace(const ViewLight& light, const LightFrame& f, const CascadeFrame& cf, SliceFrame& sf) {
    sf.zPart = -light.direction.z * 0.5f * (sf.z1 + sf.za) + f.absDirection.z * 0.5f * (sf.z1 - sf.za) - f.planeOffset;
    sf.margin = cf.vplMargin * sf.z1;
}

template <bool isVpl>
bool rowRange(const ViewLight& light, const LightFrame& f, const CascadeFrame& cf, const SliceFrame& sf, int ty, RowRange& row) {
    const Cascade& k = *cf.k;
    const glm::vec3 c = f.c;
    const float sd = sf.sd, sr = sf.sr, r2 = sf.r2, iza = sf.iza, iz1 = sf.iz1;
    // Signed distances (positive inside the row) to the row's two edge planes through the eye.
    const float ka = cf.slopeY[ty], na = cf.normY[ty];
    const float kb = cf.slopeY[ty + 1], nb = cf.normY[ty + 1];
    const float sa = (c.y - ka * sd) * na;
    const float sb = (kb * sd - c.y) * nb;
    if (sa < -sr || sb < -sr) return false;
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
    const bool tangent = tangentSlopes(c.x, rd, rr, kxLo, kxHi);
    // The row sphere's x extent seen over the slab's depths also bounds it (where the sphere
    // reaches past the slab it is the tighter one), and so does the light box's.
    const float sphereLo = c.x - rr, sphereHi = c.x + rr;
    float rowKLo = std::max(sf.boxKLo, std::min(sphereLo * iza, sphereLo * iz1));
    float rowKHi = std::min(sf.boxKHi, std::max(sphereHi * iza, sphereHi * iz1));
    if (tangent) {
        rowKLo = std::max(rowKLo, kxLo);
        rowKHi = std::min(rowKHi, kxHi);
    }
    if (!(rowKLo <= rowKHi)) return false;
    // A VPL's cosine lobe is zero behind its surface: cull clusters wholly there. The row's
    // boxes share their y and z extents, so only the x part of the box's support varies, and
    // it is monotone in the tile's edge slope: the first (last) tile in front follows from
    // one threshold slope instead of a box test per tile.
    float yz = 0.0f;
    if constexpr (isVpl) {
        // The row's box y extent (ClusterGrid's boxes: min(y0 d0, y0 d1), max(y1 d0, y1 d1)).
        const float minY = std::min(ka * sf.za, ka * sf.z1), maxY = std::max(kb * sf.za, kb * sf.z1);
        yz = light.direction.y * 0.5f * (minY + maxY) + f.absDirection.y * 0.5f * (maxY - minY) + sf.zPart;
        const float dx = light.direction.x;
        if (!f.vplSteps) {
            // Box test: yz + dx * centre.x + 1.001 |dx| * halfWidth.x >= 0. Bounding the 0.001
            // term by the widest box of the row (at most (tile slope width + tanX) * z1 wide)
            // leaves max.x >= T (dx > 0) or min.x <= T (dx < 0), with max.x = x1 * (x1 >= 0 ?
            // z1 : za) for the tile's right edge slope x1 and min.x likewise for its left.
            const float t = -(yz + sf.margin) * f.invDx;
            if (dx > 0.0f) {
                const float kMin = t >= 0.0f ? t * iz1 : t * iza;
                rowKLo = std::max(rowKLo, kMin - 1e-5f * (1.0f + std::abs(kMin)));
            } else {
                const float kMax = t >= 0.0f ? t * iza : t * iz1;
                rowKHi = std::min(rowKHi, kMax + 1e-5f * (1.0f + std::abs(kMax)));
            }
            if (!(rowKLo <= rowKHi)) return false;
        }
    }
    int tx0 = floorToInt(rowKLo * cf.tilesPerSlopeX + cf.tilesPerNdcX, k.tilesX);
    int tx1 = floorToInt(rowKHi * cf.tilesPerSlopeX + cf.tilesPerNdcX, k.tilesX);
    if (tx1 < 0 || tx0 >= k.tilesX) return false;
    row.tx0 = std::max(tx0, 0);
    row.tx1 = std::min(tx1, k.tilesX - 1);
    row.rd = rd;
    row.rr = rr;
    row.yz = yz;
    row.tangent = tangent;
    return true;
}

// A row's tile range, finished: the stepping fallbacks trim its ends, then the row's clusters are
// visited as one span, or for a spot as the runs that pass its cone test.
// Inlined into both paths: called out of line from the AVX2 code it ran with the upper halves of the
// vector registers dirty, several times slower.
template <bool isSpot, bool isVpl, class Fn>
[[gnu::always_inline]] inline void finishRow(const ClusterGrid& grid, const ViewLight& light, const LightFrame& f, const CascadeFrame& cf, uint32_t rowBase, RowRange row,
               Fn& visitSpan) {
    int tx0 = row.tx0, tx1 = row.tx1;
    // Every test below is monotone along the row (the tile planes' signed distances fall with
    // tx, a box's support along the VPL normal rises or falls with tx), so each can only trim
    // the run at one end: the row's clusters stay one contiguous run, visited as a span.
    if (!row.tangent) {
        auto outside = [&](int tx) {
            const float qa = (f.c.x - cf.slopeX[tx] * row.rd) * cf.normX[tx];
            const float qb = (cf.slopeX[tx + 1] * row.rd - f.c.x) * cf.normX[tx + 1];
            return qa < -row.rr || qb < -row.rr;
        };
        while (tx0 <= tx1 && outside(tx0)) ++tx0;
        while (tx1 >= tx0 && outside(tx1)) --tx1;
    }
    if constexpr (isVpl) {
        if (f.vplSteps && tx0 <= tx1) {
            // A normal nearly perpendicular to x: the threshold slope is ill-conditioned, test boxes.
            const std::vector<ViewBox>& boxes = grid.boxes();
            auto behind = [&](int tx) {
                const ViewBox& b = boxes[rowBase + static_cast<uint32_t>(tx)];
                return row.yz + light.direction.x * 0.5f * (b.min.x + b.max.x) + f.absDirection.x * 0.5f * (b.max.x - b.min.x) < 0.0f;
            };
            while (tx0 <= tx1 && behind(tx0)) ++tx0;
            while (tx1 >= tx0 && behind(tx1)) --tx1;
        }
    }
    if (tx0 > tx1) return;
    if constexpr (!isSpot) {
        visitSpan(rowBase + static_cast<uint32_t>(tx0), static_cast<uint32_t>(tx1 - tx0 + 1));
    } else {
        // The cone test is not monotone along a row: runs of passing clusters.
        const glm::vec4* spheres = grid.boxSpheres().data();
        int runStart = -1;
        for (int tx = tx0; tx <= tx1 + 1; ++tx) {
            bool pass = false;
            if (tx <= tx1) {
                const glm::vec4 b = spheres[rowBase + static_cast<uint32_t>(tx)];
                pass = coneOverlapsSphere(light.position, light.direction, light.cosOuter, light.sinOuter, f.coneRange, glm::vec3(b), b.w * 1.001f);
            }
            if (pass && runStart < 0) runStart = tx;
            if (!pass && runStart >= 0) {
                visitSpan(rowBase + static_cast<uint32_t>(runStart), static_cast<uint32_t>(tx - runStart));
                runStart = -1;
            }
        }
    }
}

// The scalar traversal, compiled once per culling volume (isSpot: + cone, isVpl: + half-space) so that a
// sphere's rows carry none of the other volumes' code or registers.
template <bool isSpot, bool isVpl, class Fn>
void clusterSpansScalar(const ClusterGrid& grid, const ViewLight& light, Fn& visitSpan) {
    LightFrame f;
    if (!setUpLight<isVpl>(grid, light, f)) return;
    for (int ci = f.c0; ci <= f.c1; ++ci) {
        CascadeFrame cf;
        setUpCascade(grid, light, f, ci, cf);
        for (int s = cf.s0; s <= cf.s1; ++s) {
            SliceFrame sf;
            if (!sliceRange(f, cf, s, sf)) continue;
            if constexpr (isVpl) sliceHalfSpace(light, f, cf, sf);
            for (int ty = sf.ty0; ty <= sf.ty1; ++ty) {
                RowRange row;
                if (!rowRange<isVpl>(light, f, cf, sf, ty, row)) continue;
                finishRow<isSpot, isVpl>(grid, light, f, cf, sf.base + static_cast<uint32_t>(ty * cf.k->tilesX), row, visitSpan);
            }
        }
    }
}

}  // namespace detail
}  // namespace lw

namespace lw {

template <class Fn>
void forEachClusterSpan(const ClusterGrid& grid, const ViewLight& light, Fn&& visitSpan) {
    if (light.type == LightType::Directional) return;  // global list, not per cluster
    if (light.type == LightType::Spot && light.cosOuter > -1.0f)
        detail::clusterSpansScalar<true, false>(grid, light, visitSpan);
    else if (light.type == LightType::Vpl)
        detail::clusterSpansScalar<false, true>(grid, light, visitSpan);
    else
        detail::clusterSpansScalar<false, false>(grid, light, visitSpan);
}

template <class Fn>
void forEachCluster(const ClusterGrid& grid, const ViewLight& light, Fn&& visit) {
    forEachClusterSpan(grid, light, [&](uint32_t first, uint32_t count) {
        for (uint32_t c = first; c < first + count; ++c) visit(c);
    });
}

}  // namespace lw

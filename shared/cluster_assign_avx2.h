#pragma once
// The assigner's batched cluster traversal: eight lanes at a time (AVX2), chosen at run time where the
// CPU has it. Included by shared/cluster_assign.cpp; tests/clustering/cluster_test.cpp
// (ClusterAssign.BatchedAvx2EqualsScalar) checks its lists against the scalar path's.
//
// With every potential cluster assigned on the CPU each frame (§4.2, Paper V) the assignment is the ES 3.0
// client's budget. Light by light, the scalar traversal waits on the latency of each row's sqrt and
// division chain and on the branches that end rows and slices, which no predictor learns. So a batch of
// lights goes through stages, each a loop over a flat queue, eight items of any mix of lights per pass:
//   A  set-up: toViewLight and setUpLight for eight lights at once (every kind, by selects), and the
//      slices of the depth range the light spans in its first and last cascade;
//   B  slices: the (light, cascade, slice) items, eight per pass; the sphere's part in each slab and its rows;
//   C  rows:   the (slice, row) items, eight per pass; each row's tile range;
//   D  finish: plane stepping and the spot's cone test, eight tiles at a time into bit masks, for the rows
//      that need them; then every row's runs of clusters, in light order.
// A light spans about 3 slices of a cascade and a slice 3 to 4 rows (1080p, 10k lights in the atrium), so
// passes over one light's slices or one slice's rows would run a third of their lanes. An item's light and
// slice terms come by one load and one permute (eight consecutive items come from at most eight
// consecutive lights or slices, as every light and slice in a queue has at least one item), the slice and
// tile-edge tables by gathers. Each stage appends its surviving lanes to the next queue with a
// permutation from a 256-entry table (no branch per lane). Operations and their order follow
// detail::toViewLight, setUpLight, sliceInTable, sliceRange, sliceHalfSpace, rowRange and finishRow one
// for one (no fused multiply-adds, the scalar code's selects where NaN or a signed zero could tell
// std::min/max from minps/maxps), so the spans are the same bit for bit, in the same order.
// The grid pads its slice and edge tables by kClusterSimdPad entries so that eight-lane loads stay inside.
#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <span>
#include <vector>

#include "shared/cluster_assign.h"

#if defined(__x86_64__)
#include <immintrin.h>
#define LW_CLUSTER_AVX2 1
#else
#define LW_CLUSTER_AVX2 0
#endif

namespace lw::detail {

inline bool clusterSimdActive() { return LW_CLUSTER_AVX2 && clusterSimdEnabled(); }

// Clusters of a run that the assigner's batched scatter (scatterRunsAvx2, pass 2 of runPasses) takes in
// fixed steps, without a loop whose exit mispredicts; its cursor table is padded by this much.
inline constexpr uint32_t kScatterLanes = 8;

// Kinds of culling volume, as forEachClusterSpan picks them.
enum class CullKind : int32_t { Sphere, Spot, Vpl };

// Queues of the batched traversal, structure of arrays so that a pass appends each field with one store.
// Kept by the caller between frames: sized once, then reused.
struct BatchQueues {
    // Stage A: lights in view, by field (what B and C fetch for eight items of up to eight lights at once).
    std::vector<float> cx, cy, d, rSq, loX, hiX, loY, hiY, zTermA, zTermB, planeOffset, marginTerm, yTermA, yTermB, invDx, dmin, dmax;
    std::vector<float> apexX, apexY, apexZ, axisX, axisY, axisZ, cosHalf, sinHalf, coneRange;  // spots, for D
    // finishes: a spot, or a VPL whose normal is nearly perpendicular to x (finishRow tests its boxes).
    std::vector<int32_t> facesRight, facesLeft, finishes, c0, c1, s0, s1, number, kind;
    // Stage A -> B: the (light, cascade, slice) items to test.
    std::vector<int32_t> itemLight, itemCascade, itemSlice;
    // Stage B -> C: slices with rows, and their (slice, row) items.
    std::vector<float> za, z1, iza, iz1, sd, r2, sr, boxKLo, boxKHi, zPart, margin;
    std::vector<int32_t> ty0, ty1, sliceBase, sliceLight, sliceCascade;
    std::vector<int32_t> rowItemSlice, rowItemRow;
    // Stage C -> D: rows that hold clusters. simple: -1 where the tile range is final, 0 where D finishes
    // the row, 1 (kFinishRow) where finishRow does.
    std::vector<int32_t> tx0, tx1, tangent, rowBase, rowLight, rowCascade, simple;
    // The row's run where it is one (count 0: none), as C and D leave it; count -1 where the row's runs are
    // taken apart one by one (finishRow's rows, and D's rows of several runs). rowNumber: its light's number.
    std::vector<int32_t> rowNumber, rowRunFirst, rowRunCount;
    std::vector<float> rd, rr, yz;
    // Stage D: the rows it steps and the spots' rows it cone-tests (numbers in the row queue), and each
    // such row's tiles as bits from tx0 (sized with the row queue).
    std::vector<int32_t> stepRows, spotRows;
    std::vector<uint64_t> tileBits;
    // The batch's runs, in light order, before they go to the sink.
    std::vector<int32_t> runLight, runFirst, runCount;

    size_t bytes() const;
    void reserveLights(size_t n);
    // The per-light and per-slice reserves test inline: out of line, their calls cost more than the loops
    // that fill the item queues.
    void reserveItems(size_t n) {
        if (itemLight.size() < n) growItems(n);
    }
    void growItems(size_t n);
    void reserveSlices(size_t n);
    void reserveRowItems(size_t n) {
        if (rowItemSlice.size() < n) growRowItems(n);
    }
    void growRowItems(size_t n);
    void reserveRows(size_t n);
    void reserveRuns(size_t n) {
        if (runLight.size() < n) growRuns(n);
    }
    void growRuns(size_t n);
};

#if LW_CLUSTER_AVX2
#define LW_AVX2 __attribute__((target("avx2")))

namespace v8 {
using F = __m256;
using I = __m256i;
LW_AVX2 inline F set(float x) { return _mm256_set1_ps(x); }
LW_AVX2 inline F load(const float* p) { return _mm256_loadu_ps(p); }
LW_AVX2 inline F add(F a, F b) { return _mm256_add_ps(a, b); }
LW_AVX2 inline F sub(F a, F b) { return _mm256_sub_ps(a, b); }
LW_AVX2 inline F mul(F a, F b) { return _mm256_mul_ps(a, b); }
// std::min(a, b) and std::max(a, b) as the scalar code writes them; equal inputs differ at most in the
// sign of a zero, which no later step tells apart.
LW_AVX2 inline F min(F a, F b) { return _mm256_min_ps(a, b); }
LW_AVX2 inline F max(F a, F b) { return _mm256_max_ps(a, b); }
LW_AVX2 inline F abs(F a) { return _mm256_andnot_ps(_mm256_set1_ps(-0.0f), a); }
// Masks: all bits set in a lane where true.
LW_AVX2 inline F lt(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_LT_OQ); }
LW_AVX2 inline F le(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_LE_OQ); }
LW_AVX2 inline F gt(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_GT_OQ); }
LW_AVX2 inline F ge(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_GE_OQ); }
LW_AVX2 inline F select(F mask, F a, F b) { return _mm256_blendv_ps(b, a, mask); }
LW_AVX2 inline F both(F a, F b) { return _mm256_and_ps(a, b); }
LW_AVX2 inline F either(F a, F b) { return _mm256_or_ps(a, b); }
LW_AVX2 inline F butNot(F a, F b) { return _mm256_andnot_ps(b, a); }  // a && !b
LW_AVX2 inline F lanesBelow(int n) {  // lanes 0 .. n-1
    return _mm256_castsi256_ps(_mm256_cmpgt_epi32(_mm256_set1_epi32(n), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7)));
}

LW_AVX2 inline I loadI(const int32_t* p) { return _mm256_loadu_si256(reinterpret_cast<const I*>(p)); }
LW_AVX2 inline void storeI(int32_t* p, I v) { _mm256_storeu_si256(reinterpret_cast<I*>(p), v); }
LW_AVX2 inline I iota() { return _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7); }
// Lane i of a per-cascade (or per-item) vector `table`, for i in each lane of `at`.
LW_AVX2 inline F pick(F table, I at) { return _mm256_permutevar8x32_ps(table, at); }
LW_AVX2 inline I pick(I table, I at) { return _mm256_permutevar8x32_epi32(table, at); }
// Entries base[at] for lanes whose `at` lies in 0..7: one load and one permute, not a gather. Eight
// consecutive items come from at most eight consecutive entries (every entry has at least one item).
LW_AVX2 inline F fetch(const std::vector<float>& q, int32_t base, I at) { return pick(load(q.data() + base), at); }
LW_AVX2 inline I fetch(const std::vector<int32_t>& q, int32_t base, I at) { return pick(loadI(q.data() + base), at); }
LW_AVX2 inline F gather(const float* table, I at) { return _mm256_i32gather_ps(table, at, 4); }
LW_AVX2 inline F neg(F a) { return _mm256_xor_ps(a, _mm256_set1_ps(-0.0f)); }
LW_AVX2 inline F div(F a, F b) { return _mm256_div_ps(a, b); }
LW_AVX2 inline I asInt(F a) { return _mm256_castps_si256(a); }
LW_AVX2 inline F asMask(I a) { return _mm256_castsi256_ps(a); }
LW_AVX2 inline F isType(I type, LightType t) { return asMask(_mm256_cmpeq_epi32(type, _mm256_set1_epi32(static_cast<int>(t)))); }

// detail::tangentSlopes, lane by lane; the mask says where it is valid.
LW_AVX2 inline F tangentSlopes(F u, F w, F rad, F& kLo, F& kHi) {
    const F den = sub(mul(w, w), mul(rad, rad));
    const F valid = both(gt(w, rad), gt(den, mul(mul(set(1e-4f), w), w)));
    const F root = mul(rad, _mm256_sqrt_ps(add(mul(u, u), den)));
    const F inv = _mm256_div_ps(set(1.0f), den);
    const F uw = mul(u, w);
    const F pad = add(mul(mul(set(1e-6f), add(abs(uw), root)), inv), set(1e-7f));
    kLo = sub(mul(sub(uw, root), inv), pad);
    kHi = add(mul(add(uw, root), inv), pad);
    return valid;
}

// detail::floorToInt, lane by lane, with each lane's tile count.
LW_AVX2 inline I floorToInt(F x, F tiles) {
    x = max(x, set(-1.0f));  // NaN -> -1: maxps returns its second operand when one is NaN
    x = min(x, tiles);
    return _mm256_blendv_epi8(_mm256_cvttps_epi32(x), _mm256_set1_epi32(-1), _mm256_castps_si256(lt(x, set(0.0f))));
}

// Lanes where [lo, hi] meets [0, tiles), with the range clamped to it.
LW_AVX2 inline F clampRange(I& lo, I& hi, I tiles) {
    const I last = _mm256_sub_epi32(tiles, _mm256_set1_epi32(1));
    const I missed = _mm256_or_si256(_mm256_cmpgt_epi32(_mm256_setzero_si256(), hi), _mm256_cmpgt_epi32(lo, last));
    lo = _mm256_max_epi32(lo, _mm256_setzero_si256());
    hi = _mm256_min_epi32(hi, last);
    return _mm256_castsi256_ps(_mm256_xor_si256(missed, _mm256_set1_epi32(-1)));
}

// Lane permutations that move the set lanes of a mask to the front, in order.
struct CompactTable {
    alignas(32) int32_t lanes[256][8];
    constexpr CompactTable() : lanes{} {
        for (int m = 0; m < 256; ++m) {
            int n = 0;
            for (int i = 0; i < 8; ++i)
                if (m >> i & 1) lanes[m][n++] = i;
            for (; n < 8; ++n) lanes[m][n] = 0;
        }
    }
};
inline constexpr CompactTable kCompact{};

// Appends the lanes of `mask` to a queue: one permute and one unaligned store (room for 8 past `at`).
struct Compactor {
    I perm;
    size_t at;
    LW_AVX2 Compactor(int mask, size_t at) : perm(_mm256_load_si256(reinterpret_cast<const I*>(kCompact.lanes[mask]))), at(at) {}
    LW_AVX2 void put(std::vector<float>& q, F v) const { _mm256_storeu_ps(q.data() + at, _mm256_permutevar8x32_ps(v, perm)); }
    LW_AVX2 void put(std::vector<int32_t>& q, I v) const {
        _mm256_storeu_si256(reinterpret_cast<I*>(q.data() + at), _mm256_permutevar8x32_epi32(v, perm));
    }
};
}  // namespace v8

// BatchQueues::simple of a row that D hands to finishRow.
inline constexpr int32_t kFinishRow = 1;

// Per-lane cascade constants: a lane's cascade number picks its entry with one permute (kMaxCascades <= 8).
struct CascadeLanes {
    v8::F tilesPerNdcY, tilesYf, marginScale, tilesPerSlopeX, tilesPerNdcX, tilesXf;
    v8::I tilesY, tilesX, firstSlice, firstEdgeY, firstCluster, sliceClusters;
};
static_assert(kMaxCascades <= 8, "a cascade's constants are one lane of a vector");

LW_AVX2 inline CascadeLanes cascadeLanes(const ClusterGrid& grid, const CascadeFrame* tables, int cascadeCount) {
    alignas(32) float f[6][8] = {};
    alignas(32) int32_t n[6][8] = {};
    for (int ci = 0; ci < cascadeCount; ++ci) {
        const CascadeFrame& cf = tables[ci];
        const Cascade& k = *cf.k;
        f[0][ci] = cf.tilesPerNdcY;
        f[1][ci] = static_cast<float>(k.tilesY);
        f[2][ci] = cf.marginScale;
        f[3][ci] = cf.tilesPerSlopeX;
        f[4][ci] = cf.tilesPerNdcX;
        f[5][ci] = static_cast<float>(k.tilesX);
        n[0][ci] = k.tilesY;
        n[1][ci] = k.tilesX;
        n[2][ci] = static_cast<int32_t>(cf.depths - grid.sliceDepths(0));
        n[3][ci] = static_cast<int32_t>(grid.firstEdgeY(ci));
        n[4][ci] = static_cast<int32_t>(k.firstCluster);
        n[5][ci] = k.tilesY * k.tilesX;
    }
    CascadeLanes cl;
    v8::F* fs[] = {&cl.tilesPerNdcY, &cl.tilesYf, &cl.marginScale, &cl.tilesPerSlopeX, &cl.tilesPerNdcX, &cl.tilesXf};
    v8::I* ns[] = {&cl.tilesY, &cl.tilesX, &cl.firstSlice, &cl.firstEdgeY, &cl.firstCluster, &cl.sliceClusters};
    for (int i = 0; i < 6; ++i) {
        *fs[i] = _mm256_load_ps(f[i]);
        *ns[i] = _mm256_load_si256(reinterpret_cast<const v8::I*>(n[i]));
    }
    return cl;
}

// What stage A needs of the grid and the view, as broadcast vectors.
struct SetUpLanes {
    v8::F m[4][3];  // viewFromWorld's columns, rows x, y, z
    v8::F plane[4][3];
    v8::F nearMeters, farMeters;
    float depthEnd[kMaxCascades];
    int cascadeCount;
    // sliceInTable's terms, a cascade per lane.
    v8::F depthBegin, log2Begin, invSliceLogRatio;
    v8::I slices, firstSlice;
    const float* depths;  // every cascade's slice depths (ClusterGrid::sliceDepths(0))
};

LW_AVX2 inline SetUpLanes setUpLanes(const ClusterGrid& grid, const glm::mat4& viewFromWorld) {
    SetUpLanes s;
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 3; ++r) s.m[c][r] = _mm256_set1_ps(viewFromWorld[c][r]);
    for (int i = 0; i < 4; ++i)
        for (int a = 0; a < 3; ++a) s.plane[i][a] = _mm256_set1_ps(grid.sidePlanes()[i][a]);
    s.nearMeters = _mm256_set1_ps(grid.view().nearMeters);
    s.farMeters = _mm256_set1_ps(grid.view().farMeters);
    s.cascadeCount = static_cast<int>(grid.cascades().size());
    alignas(32) float begin[8] = {}, log2Begin[8] = {}, invRatio[8] = {};
    alignas(32) int32_t slices[8] = {}, firstSlice[8] = {};
    for (int c = 0; c < s.cascadeCount; ++c) {
        const Cascade& k = grid.cascades()[static_cast<size_t>(c)];
        s.depthEnd[c] = k.depthEnd;
        begin[c] = k.depthBegin;
        log2Begin[c] = approxLog2(k.depthBegin);
        invRatio[c] = k.invSliceLogRatio;
        slices[c] = k.slices;
        firstSlice[c] = static_cast<int32_t>(grid.sliceDepths(c) - grid.sliceDepths(0));
    }
    s.depthBegin = _mm256_load_ps(begin);
    s.log2Begin = _mm256_load_ps(log2Begin);
    s.invSliceLogRatio = _mm256_load_ps(invRatio);
    s.slices = _mm256_load_si256(reinterpret_cast<const v8::I*>(slices));
    s.firstSlice = _mm256_load_si256(reinterpret_cast<const v8::I*>(firstSlice));
    s.depths = grid.sliceDepths(0);
    return s;
}

// detail::approxLog2 and sliceInTable, lane by lane, in cascade `c` of each lane; the stepping loops run
// until no lane steps, so every lane stops where the scalar loops would.
LW_AVX2 inline v8::F approxLog2Lanes(v8::F x) {
    using namespace v8;
    const I bits = asInt(x);
    const I exponent = _mm256_sub_epi32(_mm256_and_si256(_mm256_srli_epi32(bits, 23), _mm256_set1_epi32(255)), _mm256_set1_epi32(127));
    const F m = asMask(_mm256_or_si256(_mm256_and_si256(bits, _mm256_set1_epi32(0x7fffff)), _mm256_set1_epi32(0x3f800000)));
    const F t = sub(m, set(1.0f));
    return add(_mm256_cvtepi32_ps(exponent), mul(t, add(set(1.4234902f), mul(t, add(set(-0.58775347f), mul(t, set(0.16557608f)))))));
}
LW_AVX2 inline v8::I sliceInTableLanes(const SetUpLanes& g, v8::I c, v8::F depth) {
    using namespace v8;
    const I slices = pick(g.slices, c), last = _mm256_sub_epi32(slices, _mm256_set1_epi32(1));
    const I first = pick(g.firstSlice, c);
    const F est = mul(mul(sub(approxLog2Lanes(depth), pick(g.log2Begin, c)), set(0.69314718f)), pick(g.invSliceLogRatio, c));
    const F lastF = _mm256_cvtepi32_ps(last);
    const F clamped = select(lt(est, set(0.0f)), set(0.0f), select(lt(lastF, est), lastF, est));  // std::clamp
    // Clamped again as integers: lanes that reach no cluster may hold any depth, even NaN.
    I s = _mm256_max_epi32(_mm256_min_epi32(_mm256_cvttps_epi32(clamped), last), _mm256_setzero_si256());
    for (;;) {
        const F deeper = gt(gather(g.depths, _mm256_add_epi32(first, s)), depth);
        const I down = _mm256_and_si256(_mm256_cmpgt_epi32(s, _mm256_setzero_si256()), asInt(deeper));
        if (_mm256_testz_si256(down, down)) break;
        s = _mm256_add_epi32(s, down);
    }
    for (;;) {
        const I up = _mm256_and_si256(_mm256_cmpgt_epi32(last, s), asInt(le(gather(g.depths + 1, _mm256_add_epi32(first, s)), depth)));
        if (_mm256_testz_si256(up, up)) break;
        s = _mm256_sub_epi32(s, up);
    }
    const F early = either(asMask(_mm256_cmpeq_epi32(slices, _mm256_set1_epi32(1))), _mm256_cmp_ps(depth, pick(g.depthBegin, c), _CMP_NGT_UQ));
    return _mm256_andnot_si256(asInt(early), s);
}

// Stage A for one pass: toViewLight and setUpLight<isVpl> for lights[0 .. lanes - 1] (light numbers from
// `number`), eight lights of any kind at once, with the same operations in the same order (the kind's
// branches become selects). Appends the lights that reach a cluster to the light queue at n (the fields B
// and C fetch, and what the item loop needs) and returns the new n.
LW_AVX2 inline size_t setUpLights8(const SetUpLanes& g, const Light* lights, int lanes, uint32_t number, BatchQueues& q, size_t n) {
    using namespace v8;
    static_assert(sizeof(Light) % 4 == 0 && std::is_standard_layout_v<Light>);
    const F live = lanesBelow(lanes);
    // Eight lights' fields, sizeof(Light) apart; dead lanes read light 0.
    const I at = _mm256_and_si256(_mm256_mullo_epi32(iota(), _mm256_set1_epi32(sizeof(Light) / 4)), asInt(live));
    const float* base = reinterpret_cast<const float*>(lights);
    constexpr int kPos = offsetof(Light, position) / 4, kDir = offsetof(Light, direction) / 4;
    const F px = gather(base + kPos, at), py = gather(base + kPos + 1, at), pz = gather(base + kPos + 2, at);
    const F nx = gather(base + kDir, at), ny = gather(base + kDir + 1, at), nz = gather(base + kDir + 2, at);
    const F rangeMeters = gather(base + offsetof(Light, rangeMeters) / 4, at), cosOuter = gather(base + offsetof(Light, cosOuter) / 4, at);
    const int* words = reinterpret_cast<const int*>(lights);
    const I type = _mm256_and_si256(_mm256_i32gather_epi32(words + offsetof(Light, type) / 4, at, 4), _mm256_set1_epi32(0xff));  // uint8_t
    // toViewLight: glm's mat4 * vec4 ((m0 x + m1 y) + (m2 z + m3 1)) and mat3 * vec3 (m0 x + m1 y + m2 z).
    const F vx = add(add(mul(g.m[0][0], px), mul(g.m[1][0], py)), add(mul(g.m[2][0], pz), g.m[3][0]));
    const F vy = add(add(mul(g.m[0][1], px), mul(g.m[1][1], py)), add(mul(g.m[2][1], pz), g.m[3][1]));
    const F vz = add(add(mul(g.m[0][2], px), mul(g.m[1][2], py)), add(mul(g.m[2][2], pz), g.m[3][2]));
    const F ex = add(add(mul(g.m[0][0], nx), mul(g.m[1][0], ny)), mul(g.m[2][0], nz));
    const F ey = add(add(mul(g.m[0][1], nx), mul(g.m[1][1], ny)), mul(g.m[2][1], nz));
    const F ez = add(add(mul(g.m[0][2], nx), mul(g.m[1][2], ny)), mul(g.m[2][2], nz));
    const F len = _mm256_sqrt_ps(add(add(mul(ex, ex), mul(ey, ey)), mul(ez, ez)));
    const F hasLength = gt(len, set(0.0f));
    const F dx = select(hasLength, div(ex, len), set(0.0f)), dy = select(hasLength, div(ey, len), set(0.0f)),
            dz = select(hasLength, div(ez, len), set(-1.0f));
    const F finite = le(abs(rangeMeters), set(std::numeric_limits<float>::max()));
    const F clamped = select(lt(rangeMeters, set(0.0f)), set(0.0f), select(lt(set(1e15f), rangeMeters), set(1e15f), rangeMeters));
    const F range = select(finite, clamped, select(gt(rangeMeters, set(0.0f)), set(1e15f), set(0.0f)));
    const F spot = both(isType(type, LightType::Spot), gt(cosOuter, set(0.0f)));
    const F cosT = min(cosOuter, set(1.0f));
    const F sinT = _mm256_sqrt_ps(max(sub(set(1.0f), mul(cosT, cosT)), set(0.0f)));
    const F narrow = ge(cosT, set(0.70710678f));
    const F rNarrow = div(range, mul(set(2.0f), cosT));
    const F along = select(narrow, rNarrow, mul(cosT, range));
    const F cx = select(spot, add(vx, mul(dx, along)), vx), cy = select(spot, add(vy, mul(dy, along)), vy), cz = select(spot, add(vz, mul(dz, along)), vz);
    const F radius = select(spot, select(narrow, rNarrow, mul(sinT, range)), range);
    // setUpLight.
    const F d = neg(cz);
    const F r = add(add(mul(radius, set(1.001f)), mul(set(1e-5f), abs(d))), set(1e-7f));  // inflatedRadius
    F ok = butNot(both(live, gt(r, set(0.0f))), isType(type, LightType::Directional));
    ok = both(ok, le(abs(d), set(std::numeric_limits<float>::max())));
    ok = butNot(ok, either(lt(add(d, r), g.nearMeters), gt(sub(d, r), g.farMeters)));
    const F minusR = neg(r);
    for (int i = 0; i < 4; ++i) ok = butNot(ok, lt(add(add(mul(g.plane[i][0], cx), mul(g.plane[i][1], cy)), mul(g.plane[i][2], cz)), minusR));
    const F vpl = isType(type, LightType::Vpl);
    F lo[3] = {sub(cx, r), sub(cy, r), sub(cz, r)}, hi[3] = {add(cx, r), add(cy, r), add(cz, r)};
    const F c[3] = {cx, cy, cz}, dir[3] = {dx, dy, dz};
    for (int a = 0; a < 3; ++a) {
        const F side = mul(r, _mm256_sqrt_ps(max(sub(set(1.0f), mul(dir[a], dir[a])), set(0.0f))));
        hi[a] = select(vpl, add(c[a], select(ge(dir[a], set(0.0f)), r, side)), hi[a]);
        lo[a] = select(vpl, sub(c[a], select(le(dir[a], set(0.0f)), r, side)), lo[a]);
    }
    const F minusHiZ = neg(hi[2]), minusLoZ = neg(lo[2]);
    const F dmin = select(lt(minusHiZ, g.nearMeters), g.nearMeters, minusHiZ);  // std::max(-hi.z, near)
    const F dmax = select(lt(g.farMeters, minusLoZ), g.farMeters, minusLoZ);    // std::min(-lo.z, far)
    ok = both(ok, le(dmin, dmax));
    const F absDx = abs(dx);
    const F absDirY = mul(abs(dy), set(1.001f)), absDirZ = mul(abs(dz), set(1.001f));
    const F planeOffset = sub(add(add(mul(vx, dx), mul(vy, dy)), mul(vz, dz)), mul(set(1e-6f), d));
    const F steady = ge(absDx, set(1e-4f));
    const F invDx = select(steady, div(set(1.0f), dx), set(0.0f));
    const F vplSteps = butNot(vpl, steady);
    const F threshold = both(vpl, steady);
    // cascadeOf: the first cascade whose end lies past the depth (the ends ascend).
    I c0 = _mm256_setzero_si256(), c1 = _mm256_setzero_si256();
    for (int k = 0; k + 1 < g.cascadeCount; ++k) {
        const F end = set(g.depthEnd[k]);
        c0 = _mm256_sub_epi32(c0, asInt(ge(dmin, end)));
        c1 = _mm256_sub_epi32(c1, asInt(ge(dmax, end)));
    }
    const int mask = _mm256_movemask_ps(ok);
    const Compactor out(mask, n);
    out.put(q.cx, cx);
    out.put(q.cy, cy);
    out.put(q.d, d);
    out.put(q.rSq, mul(r, r));
    out.put(q.loX, lo[0]);
    out.put(q.hiX, hi[0]);
    out.put(q.loY, lo[1]);
    out.put(q.hiY, hi[1]);
    out.put(q.zTermA, mul(neg(dz), set(0.5f)));
    out.put(q.zTermB, mul(absDirZ, set(0.5f)));
    out.put(q.planeOffset, planeOffset);
    out.put(q.marginTerm, mul(set(0.001f), absDx));
    out.put(q.yTermA, mul(dy, set(0.5f)));
    out.put(q.yTermB, mul(absDirY, set(0.5f)));
    out.put(q.invDx, invDx);
    out.put(q.facesRight, asInt(both(threshold, gt(dx, set(0.0f)))));
    out.put(q.facesLeft, asInt(butNot(threshold, gt(dx, set(0.0f)))));
    out.put(q.finishes, asInt(either(spot, vplSteps)));
    out.put(q.apexX, vx);
    out.put(q.apexY, vy);
    out.put(q.apexZ, vz);
    out.put(q.axisX, dx);
    out.put(q.axisY, dy);
    out.put(q.axisZ, dz);
    out.put(q.cosHalf, cosT);
    out.put(q.sinHalf, sinT);
    out.put(q.coneRange, add(add(mul(range, set(1.001f)), mul(set(1e-5f), abs(d))), set(1e-7f)));  // inflatedRadius
    out.put(q.dmin, dmin);
    out.put(q.dmax, dmax);
    out.put(q.c0, c0);
    out.put(q.c1, c1);
    out.put(q.s0, sliceInTableLanes(g, c0, dmin));
    out.put(q.s1, sliceInTableLanes(g, c1, dmax));
    out.put(q.number, _mm256_add_epi32(_mm256_set1_epi32(static_cast<int32_t>(number)), iota()));
    const I sphere = _mm256_set1_epi32(static_cast<int>(CullKind::Sphere));
    const I sphereOrVpl = _mm256_blendv_epi8(sphere, _mm256_set1_epi32(static_cast<int>(CullKind::Vpl)), asInt(vpl));
    const I kind = _mm256_blendv_epi8(sphereOrVpl, _mm256_set1_epi32(static_cast<int>(CullKind::Spot)), asInt(spot));
    out.put(q.kind, kind);
    return n + static_cast<size_t>(__builtin_popcount(static_cast<unsigned>(mask)));
}

// Stage B for one pass: detail::sliceRange and sliceHalfSpace for items p .. p + lanes - 1, slices of up to
// eight lights and cascades; appends the slices that have rows to the queue at n and returns the new n.
LW_AVX2 inline size_t sliceRanges8(BatchQueues& q, const CascadeLanes& cl, const float* depthTable, const float* invDepthTable, float invTanYs,
                                   size_t p, int lanes, size_t n) {
    using namespace v8;
    const F live = lanesBelow(lanes);
    const int32_t j0 = q.itemLight[p];
    const I j = loadI(q.itemLight.data() + p);
    const I lj = _mm256_sub_epi32(j, _mm256_set1_epi32(j0));
    const I ci = loadI(q.itemCascade.data() + p);
    const I s = loadI(q.itemSlice.data() + p);
    const I at = _mm256_and_si256(_mm256_add_epi32(pick(cl.firstSlice, ci), s), _mm256_castps_si256(live));  // dead lanes read entry 0
    const F za = gather(depthTable, at), z1 = gather(depthTable + 1, at);
    const F iza = gather(invDepthTable, at), iz1 = gather(invDepthTable + 1, at);
    const F d = fetch(q.d, j0, lj), cy = fetch(q.cy, j0, lj);
    const F rSq = fetch(q.rSq, j0, lj);
    const F before = lt(d, za);
    const F after = butNot(gt(d, z1), before);
    const F dA = sub(za, d), dB = sub(d, z1);
    const F r2 = select(before, sub(rSq, mul(dA, dA)), select(after, sub(rSq, mul(dB, dB)), rSq));
    const F sd = select(before, za, select(after, z1, d));
    F ok = both(live, ge(r2, set(0.0f)));
    const F sr = _mm256_sqrt_ps(max(r2, set(0.0f)));
    const F yLo = max(sub(cy, sr), fetch(q.loY, j0, lj)), yHi = min(add(cy, sr), fetch(q.hiY, j0, lj));
    ok = both(ok, le(yLo, yHi));
    const F invTanY = set(invTanYs);
    F ndcYLo = mul(min(mul(yLo, iza), mul(yLo, iz1)), invTanY);
    F ndcYHi = mul(max(mul(yHi, iza), mul(yHi, iz1)), invTanY);
    F kLo, kHi;
    const F tangent = tangentSlopes(cy, sd, sr, kLo, kHi);
    ndcYLo = select(tangent, max(ndcYLo, mul(kLo, invTanY)), ndcYLo);
    ndcYHi = select(tangent, min(ndcYHi, mul(kHi, invTanY)), ndcYHi);
    ok = butNot(ok, butNot(tangent, le(ndcYLo, ndcYHi)));
    const F tilesPerNdcY = pick(cl.tilesPerNdcY, ci), tilesYf = pick(cl.tilesYf, ci);
    I ty0 = floorToInt(mul(add(ndcYLo, set(1.0f)), tilesPerNdcY), tilesYf);
    I ty1 = floorToInt(mul(add(ndcYHi, set(1.0f)), tilesPerNdcY), tilesYf);
    ok = both(ok, clampRange(ty0, ty1, pick(cl.tilesY, ci)));
    const int mask = _mm256_movemask_ps(ok);
    const F loX = fetch(q.loX, j0, lj), hiX = fetch(q.hiX, j0, lj);
    const Compactor out(mask, n);
    out.put(q.za, za);
    out.put(q.z1, z1);
    out.put(q.iza, iza);
    out.put(q.iz1, iz1);
    out.put(q.sd, sd);
    out.put(q.r2, r2);
    out.put(q.sr, sr);
    out.put(q.boxKLo, min(mul(loX, iza), mul(loX, iz1)));
    out.put(q.boxKHi, max(mul(hiX, iza), mul(hiX, iz1)));
    // sliceHalfSpace, for every kind (only a VPL's rows use it).
    out.put(q.zPart, sub(add(mul(fetch(q.zTermA, j0, lj), add(z1, za)), mul(fetch(q.zTermB, j0, lj), sub(z1, za))), fetch(q.planeOffset, j0, lj)));
    out.put(q.margin, mul(mul(fetch(q.marginTerm, j0, lj), pick(cl.marginScale, ci)), z1));
    out.put(q.ty0, ty0);
    out.put(q.ty1, ty1);
    out.put(q.sliceBase, _mm256_add_epi32(pick(cl.firstCluster, ci), _mm256_mullo_epi32(s, pick(cl.sliceClusters, ci))));
    out.put(q.sliceLight, j);
    out.put(q.sliceCascade, ci);
    return n + static_cast<size_t>(__builtin_popcount(static_cast<unsigned>(mask)));
}

// Stage C for one pass: detail::rowRange for row items p .. p + lanes - 1, rows of up to eight queued
// slices; appends the rows that hold clusters to the row queue at n and returns the new n, and those that
// D steps or cone-tests to its lists at `stepping` and `spots` (advanced).
LW_AVX2 inline size_t rowRanges8(BatchQueues& q, const CascadeLanes& cl, const float* slopeTable, const float* normTable, size_t p, int lanes, size_t n,
                                 size_t& stepping, size_t& spots) {
    using namespace v8;
    const F live = lanesBelow(lanes);
    const int32_t s0 = q.rowItemSlice[p];
    const I ls = _mm256_sub_epi32(loadI(q.rowItemSlice.data() + p), _mm256_set1_epi32(s0));
    const I ty = loadI(q.rowItemRow.data() + p);
    const I j = fetch(q.sliceLight, s0, ls), ci = fetch(q.sliceCascade, s0, ls);
    const int32_t j0 = q.sliceLight[static_cast<size_t>(s0)];
    const I lj = _mm256_sub_epi32(j, _mm256_set1_epi32(j0));
    const F cx = fetch(q.cx, j0, lj), cy = fetch(q.cy, j0, lj);
    const F sd = fetch(q.sd, s0, ls), sr = fetch(q.sr, s0, ls), r2 = fetch(q.r2, s0, ls), iza = fetch(q.iza, s0, ls), iz1 = fetch(q.iz1, s0, ls);
    const I at = _mm256_and_si256(_mm256_add_epi32(pick(cl.firstEdgeY, ci), ty), _mm256_castps_si256(live));  // dead lanes read entry 0
    const F ka = gather(slopeTable, at), na = gather(normTable, at);
    const F kb = gather(slopeTable + 1, at), nb = gather(normTable + 1, at);
    const F sa = mul(sub(cy, mul(ka, sd)), na);
    const F sb = mul(sub(mul(kb, sd), cy), nb);
    const F zero = set(0.0f);
    const F minusSr = sub(zero, sr);
    F ok = both(live, both(ge(sa, minusSr), ge(sb, minusSr)));
    const F ma = min(sa, zero);
    const F mb = select(lt(sa, zero), zero, min(sb, zero));
    const F rd = sub(add(sd, mul(mul(ma, ka), na)), mul(mul(mb, kb), nb));
    const F rr2 = sub(sub(r2, mul(ma, ma)), mul(mb, mb));
    const F rr = _mm256_sqrt_ps(max(rr2, zero));
    F kxLo, kxHi;
    const F tangent = tangentSlopes(cx, rd, rr, kxLo, kxHi);
    const F sphereLo = sub(cx, rr), sphereHi = add(cx, rr);
    F rowKLo = max(fetch(q.boxKLo, s0, ls), min(mul(sphereLo, iza), mul(sphereLo, iz1)));
    F rowKHi = min(fetch(q.boxKHi, s0, ls), max(mul(sphereHi, iza), mul(sphereHi, iz1)));
    rowKLo = select(tangent, max(rowKLo, kxLo), rowKLo);
    rowKHi = select(tangent, min(rowKHi, kxHi), rowKHi);
    ok = both(ok, le(rowKLo, rowKHi));
    // A VPL's half-space threshold (rowRange<true>), applied by selects: whether a row belongs to a VPL,
    // and which way its normal faces, is as unpredictable as the light order.
    const F za = fetch(q.za, s0, ls), z1 = fetch(q.z1, s0, ls);
    const F minY = min(mul(ka, za), mul(ka, z1)), maxY = max(mul(kb, za), mul(kb, z1));
    const F yz = add(add(mul(fetch(q.yTermA, j0, lj), add(minY, maxY)), mul(fetch(q.yTermB, j0, lj), sub(maxY, minY))), fetch(q.zPart, s0, ls));
    const F t = mul(sub(zero, add(yz, fetch(q.margin, s0, ls))), fetch(q.invDx, j0, lj));
    const F tPositive = ge(t, zero);
    const F kMin = select(tPositive, mul(t, iz1), mul(t, iza));
    const F kMax = select(tPositive, mul(t, iza), mul(t, iz1));
    const F facesRight = _mm256_castsi256_ps(fetch(q.facesRight, j0, lj)), facesLeft = _mm256_castsi256_ps(fetch(q.facesLeft, j0, lj));
    rowKLo = select(facesRight, max(rowKLo, sub(kMin, mul(set(1e-5f), add(set(1.0f), abs(kMin))))), rowKLo);
    rowKHi = select(facesLeft, min(rowKHi, add(kMax, mul(set(1e-5f), add(set(1.0f), abs(kMax))))), rowKHi);
    ok = butNot(ok, butNot(either(facesRight, facesLeft), le(rowKLo, rowKHi)));
    const F tilesPerSlopeX = pick(cl.tilesPerSlopeX, ci), tilesPerNdcX = pick(cl.tilesPerNdcX, ci), tilesXf = pick(cl.tilesXf, ci);
    I tx0 = floorToInt(add(mul(rowKLo, tilesPerSlopeX), tilesPerNdcX), tilesXf);
    I tx1 = floorToInt(add(mul(rowKHi, tilesPerSlopeX), tilesPerNdcX), tilesXf);
    const I tilesX = pick(cl.tilesX, ci);
    ok = both(ok, clampRange(tx0, tx1, tilesX));
    const int mask = _mm256_movemask_ps(ok);
    const Compactor out(mask, n);
    out.put(q.tx0, tx0);
    out.put(q.tx1, tx1);
    out.put(q.tangent, _mm256_castps_si256(tangent));
    // What D does with each row (BatchQueues::simple): a range that finishRow would pass through unchanged
    // is final (-1); rows longer than D's 64-bit masks and VPLs that test boxes go to finishRow itself
    // (kFinishRow); D finishes the rest, listed apart (their numbers in the row queue) by what they need,
    // plane stepping or the cone test, so that each need is a loop of its own.
    const I lightFinishes = fetch(q.finishes, j0, lj);
    const I spot = _mm256_cmpeq_epi32(fetch(q.kind, j0, lj), _mm256_set1_epi32(static_cast<int>(CullKind::Spot)));
    const I fits = _mm256_cmpgt_epi32(_mm256_set1_epi32(64), _mm256_sub_epi32(tx1, tx0));
    const I toFinishRow = _mm256_or_si256(_mm256_xor_si256(fits, _mm256_set1_epi32(-1)), _mm256_andnot_si256(spot, lightFinishes));
    const I simple = _mm256_and_si256(_mm256_andnot_si256(lightFinishes, asInt(tangent)), fits);
    out.put(q.simple, _mm256_or_si256(simple, _mm256_and_si256(toFinishRow, _mm256_set1_epi32(kFinishRow))));
    const int count = __builtin_popcount(static_cast<unsigned>(mask));
    const I rowNumbers = _mm256_add_epi32(_mm256_set1_epi32(static_cast<int32_t>(n)), iota());
    // Which of the appended rows (lanes 0 .. count - 1 after the compaction) each list takes.
    const int appended = (1 << count) - 1;
    const I stepsHere = _mm256_xor_si256(_mm256_or_si256(asInt(tangent), toFinishRow), _mm256_set1_epi32(-1));
    const int steps = _mm256_movemask_ps(asMask(_mm256_permutevar8x32_epi32(stepsHere, out.perm))) & appended;
    const int cones = _mm256_movemask_ps(asMask(_mm256_permutevar8x32_epi32(_mm256_andnot_si256(toFinishRow, spot), out.perm))) & appended;
    Compactor(steps, stepping).put(q.stepRows, rowNumbers);
    Compactor(cones, spots).put(q.spotRows, rowNumbers);
    stepping += static_cast<size_t>(__builtin_popcount(static_cast<unsigned>(steps)));
    spots += static_cast<size_t>(__builtin_popcount(static_cast<unsigned>(cones)));
    out.put(q.rd, rd);
    out.put(q.rr, rr);
    out.put(q.yz, yz);
    const I rowBase = _mm256_add_epi32(fetch(q.sliceBase, s0, ls), _mm256_mullo_epi32(ty, tilesX));
    out.put(q.rowBase, rowBase);
    out.put(q.rowLight, j);
    out.put(q.rowNumber, fetch(q.number, j0, lj));
    out.put(q.rowRunFirst, _mm256_add_epi32(rowBase, tx0));
    out.put(q.rowRunCount, _mm256_or_si256(_mm256_sub_epi32(_mm256_sub_epi32(tx1, tx0), _mm256_set1_epi32(-1)), toFinishRow));
    out.put(q.rowCascade, ci);
    return n + static_cast<size_t>(count);
}

inline uint64_t lowBits(int n) { return n >= 64 ? ~uint64_t{0} : (uint64_t{1} << n) - 1; }

// A row's run (BatchQueues::rowRunFirst, rowRunCount) from D's bits (from its tx0): none, one, or count -1
// where they hold several.
inline void setRowRun(BatchQueues& q, size_t ri, uint64_t bits) {
    const int start = bits == 0 ? 0 : __builtin_ctzll(bits);
    const uint64_t from = bits >> start;
    q.rowRunFirst[ri] = q.rowBase[ri] + q.tx0[ri] + start;
    q.rowRunCount[ri] = (from & (from + 1)) != 0 ? -1 : __builtin_popcountll(from);
}

// finishRow's plane stepping, eight tiles per step: which of the tiles tx0 .. tx0 + len - 1 (len <= 64) are
// not outside a tile plane, as bits. Its first and last set bits are where the scalar loops stop.
LW_AVX2 inline uint64_t tilesInside(const CascadeFrame& cf, float cx, float rd, float rr, int tx0, int len) {
    using namespace v8;
    const F c = set(cx), depth = set(rd), minusR = set(-rr);
    uint64_t bits = 0;
    for (int t = 0; t < len; t += 8) {
        const int tx = tx0 + t;
        const F qa = mul(sub(c, mul(load(cf.slopeX + tx), depth)), load(cf.normX + tx));
        const F qb = mul(sub(mul(load(cf.slopeX + tx + 1), depth), c), load(cf.normX + tx + 1));
        bits |= static_cast<uint64_t>(~_mm256_movemask_ps(either(lt(qa, minusR), lt(qb, minusR))) & 0xff) << t;
    }
    return bits & lowBits(len);
}

// finishRow's cone test (coneOverlapsSphere against each cluster's bounding sphere, grown by 1.001) for
// clusters first .. first + len - 1 (len <= 64) of spot j, eight per step: the clusters that pass, as bits.
LW_AVX2 inline uint64_t clustersInCone(const ClusterGrid& grid, const BatchQueues& q, size_t j, uint32_t first, int len) {
    using namespace v8;
    const float* spheres = reinterpret_cast<const float*>(grid.boxSpheres().data());
    static_assert(sizeof(glm::vec4) == 4 * sizeof(float));
    const F px = set(q.apexX[j]), py = set(q.apexY[j]), pz = set(q.apexZ[j]);
    const F ax = set(q.axisX[j]), ay = set(q.axisY[j]), az = set(q.axisZ[j]);
    const F cosHalf = set(q.cosHalf[j]), sinHalf = set(q.sinHalf[j]), range = set(q.coneRange[j]);
    uint64_t bits = 0;
    for (int t = 0; t < len; t += 8) {
        // Clusters past the run read its first (the grid's sphere table has no padding).
        const I lane = _mm256_and_si256(iota(), asInt(lanesBelow(len - t)));
        const I at = _mm256_slli_epi32(_mm256_add_epi32(_mm256_set1_epi32(static_cast<int32_t>(first) + t), lane), 2);
        const F vx = sub(gather(spheres, at), px), vy = sub(gather(spheres + 1, at), py), vz = sub(gather(spheres + 2, at), pz);
        const F radius = mul(gather(spheres + 3, at), set(1.001f));
        const F lenSq = add(add(mul(vx, vx), mul(vy, vy)), mul(vz, vz));
        const F v1 = add(add(mul(vx, ax), mul(vy, ay)), mul(vz, az));
        const F across = sub(lenSq, mul(v1, v1));
        const F closest = sub(mul(cosHalf, _mm256_sqrt_ps(select(lt(across, set(0.0f)), set(0.0f), across))), mul(v1, sinHalf));
        const F cull = either(gt(closest, radius), either(gt(v1, add(radius, range)), lt(v1, neg(radius))));
        bits |= static_cast<uint64_t>(~_mm256_movemask_ps(cull) & 0xff) << t;
    }
    return bits & lowBits(len);
}

// Every cluster span of lights[i] (light number firstNumber + i) in ascending light order, the same spans in
// the same order as forEachClusterSpan, a batch of lights at a time: sink.fileRuns(lightNumbers,
// firstClusters, counts, n) (ClusterAssigner::RunFiler).
template <class Sink>
LW_AVX2 void clusterSpansBatchAvx2(const ClusterGrid& grid, const glm::mat4& viewFromWorld, std::span<const Light> lights, uint32_t firstNumber,
                                   BatchQueues& q, Sink& sink) {
    using namespace v8;
    CascadeFrame tables[kMaxCascades];
    const int cascadeCount = static_cast<int>(grid.cascades().size());
    for (int ci = 0; ci < cascadeCount; ++ci) setUpCascadeTables(grid, ci, tables[ci]);
    const CascadeLanes cl = cascadeLanes(grid, tables, cascadeCount);
    const float* depthTable = grid.sliceDepths(0);
    const float* invDepthTable = grid.sliceInvDepths(0);
    const float* slopeTable = grid.edgeSlopesY().data();
    const float* normTable = grid.edgeInvNormsY().data();
    const float invTanY = 1.0f / grid.tanHalfY();  // LightFrame::invTanY
    const SetUpLanes setUp = setUpLanes(grid, viewFromWorld);
    // A batch's queues stay in the first cache levels.
    constexpr size_t kBatch = 64;
    q.reserveLights(kBatch);
    for (size_t b = 0; b < lights.size(); b += kBatch) {
        const size_t e = std::min(lights.size(), b + kBatch);
        // A: set-up.
        size_t inView = 0;
        for (size_t i = b; i < e; i += 8)
            inView = setUpLights8(setUp, lights.data() + i, static_cast<int>(std::min<size_t>(8, e - i)), firstNumber + static_cast<uint32_t>(i), q,
                                  inView);
        // A -> B: the slice items, eight at a time by broadcast stores (the next light's overwrite the tail).
        size_t items = 0;
        for (size_t j = 0; j < inView; ++j) {
            const int c0 = q.c0[j], c1 = q.c1[j];
            for (int ci = c0; ci <= c1; ++ci) {
                const CascadeFrame& cf = tables[ci];
                const int s0 = ci == c0 ? q.s0[j] : 0;
                const int s1 = ci == c1 ? q.s1[j] : cf.k->slices - 1;
                q.reserveItems(items + static_cast<size_t>(s1 - s0) + 9);
                for (int s = s0; s <= s1; s += 8) {
                    storeI(q.itemLight.data() + items, _mm256_set1_epi32(static_cast<int32_t>(j)));
                    storeI(q.itemCascade.data() + items, _mm256_set1_epi32(ci));
                    storeI(q.itemSlice.data() + items, _mm256_add_epi32(_mm256_set1_epi32(s), iota()));
                    items += static_cast<size_t>(std::min(8, s1 - s + 1));
                }
            }
        }
        // B: slices.
        q.reserveSlices(items + 8);
        size_t slices = 0;
        for (size_t p = 0; p < items; p += 8)
            slices = sliceRanges8(q, cl, depthTable, invDepthTable, invTanY, p, static_cast<int>(std::min<size_t>(8, items - p)), slices);
        // B -> C: the row items.
        size_t rowItems = 0;
        for (size_t si = 0; si < slices; ++si) {
            const int ty0 = q.ty0[si], ty1 = q.ty1[si];
            q.reserveRowItems(rowItems + static_cast<size_t>(ty1 - ty0) + 9);
            for (int ty = ty0; ty <= ty1; ty += 8) {
                storeI(q.rowItemSlice.data() + rowItems, _mm256_set1_epi32(static_cast<int32_t>(si)));
                storeI(q.rowItemRow.data() + rowItems, _mm256_add_epi32(_mm256_set1_epi32(ty), iota()));
                rowItems += static_cast<size_t>(std::min(8, ty1 - ty + 1));
            }
        }
        // C: rows.
        q.reserveRows(rowItems + 8);
        size_t rows = 0, stepping = 0, spots = 0;
        for (size_t p = 0; p < rowItems; p += 8)
            rows = rowRanges8(q, cl, slopeTable, normTable, p, static_cast<int>(std::min<size_t>(8, rowItems - p)), rows, stepping, spots);
        // D: finish. A third of the rows need finishRow's work: a sphere reaching the eye's depth steps the
        // tile planes, a spot's clusters take the cone test. Both run eight tiles at a time into bits (from
        // the row's tx0), each in a loop of its own, so the rows' mix of kinds costs no mispredicted
        // branches: the stepping's first and last passing tiles bound the row, the cone's runs of passing
        // clusters are its spans. finishRow itself takes the rest (kFinishRow), with the scalar path's
        // light and frame rebuilt once per light.
        for (size_t k = 0; k < stepping; ++k) {
            const size_t ri = static_cast<size_t>(q.stepRows[k]);
            const int tx0 = q.tx0[ri];
            const float cx = q.cx[static_cast<size_t>(q.rowLight[ri])];
            const uint64_t bits = tilesInside(tables[q.rowCascade[ri]], cx, q.rd[ri], q.rr[ri], tx0, q.tx1[ri] - tx0 + 1);
            q.tileBits[ri] = bits == 0 ? 0 : lowBits(64 - __builtin_clzll(bits)) & ~lowBits(__builtin_ctzll(bits));
            setRowRun(q, ri, q.tileBits[ri]);
        }
        for (size_t k = 0; k < spots; ++k) {
            const size_t ri = static_cast<size_t>(q.spotRows[k]);
            const int len = q.tx1[ri] - q.tx0[ri] + 1;
            const uint64_t bits = q.tangent[ri] ? lowBits(len) : q.tileBits[ri];
            q.tileBits[ri] = bits & clustersInCone(grid, q, static_cast<size_t>(q.rowLight[ri]), static_cast<uint32_t>(q.rowBase[ri] + q.tx0[ri]), len);
            setRowRun(q, ri, q.tileBits[ri]);
        }
        // The rows' runs, in row order (so light order), into a flat list that the sink then files in a loop
        // of its own (RunFiler::fileRuns). Eight rows at a time where each holds at most one run, as C and D
        // leave it (rowRunFirst, rowRunCount): one compaction, as the stages before append their queues.
        // A row at a time, taking its bits apart, it took 0.25 ms of the 1.9 for 10k lights (branches on the
        // row's kind and run count that no predictor learns); this way 0.03. emitRow takes the groups that
        // hold a row of several runs (a spot's) or one for finishRow.
        size_t runs = 0;
        auto append = [&](int32_t number, int32_t first, int32_t count) {
            q.reserveRuns(runs + 1);
            q.runLight[runs] = number;
            q.runFirst[runs] = first;
            q.runCount[runs] = count;
            ++runs;
        };
        size_t framed = SIZE_MAX;
        ViewLight view;
        LightFrame frame;
        auto emitRow = [&](size_t ri) {
            const size_t j = static_cast<size_t>(q.rowLight[ri]);
            const int32_t number = q.rowNumber[ri];
            if (q.rowRunCount[ri] >= 0) {
                if (q.rowRunCount[ri] > 0) append(number, q.rowRunFirst[ri], q.rowRunCount[ri]);
                return;
            }
            if (q.simple[ri] != kFinishRow) {  // D's bits hold several runs
                const int32_t base = q.rowBase[ri] + q.tx0[ri];
                uint64_t bits = q.tileBits[ri];
                while (bits != 0) {
                    const int start = __builtin_ctzll(bits);
                    const uint64_t rest = bits >> start;
                    const int run = ~rest == 0 ? 64 : __builtin_ctzll(~rest);
                    append(number, base + start, run);
                    bits &= ~lowBits(start + run);
                }
                return;
            }
            const CullKind kind = static_cast<CullKind>(q.kind[j]);
            if (j != framed) {
                view = toViewLight(lights[static_cast<uint32_t>(number) - firstNumber], viewFromWorld);
                if (kind == CullKind::Vpl)
                    setUpLight<true>(grid, view, frame);
                else
                    setUpLight<false>(grid, view, frame);
                framed = j;
            }
            auto visitSpan = [&](uint32_t first, uint32_t count) { append(number, static_cast<int32_t>(first), static_cast<int32_t>(count)); };
            RowRange row;
            row.tx0 = q.tx0[ri];
            row.tx1 = q.tx1[ri];
            row.rd = q.rd[ri];
            row.rr = q.rr[ri];
            row.yz = q.yz[ri];
            row.tangent = q.tangent[ri] != 0;
            const CascadeFrame& cf = tables[q.rowCascade[ri]];
            switch (kind) {
                case CullKind::Sphere: finishRow<false, false>(grid, view, frame, cf, static_cast<uint32_t>(q.rowBase[ri]), row, visitSpan); break;
                case CullKind::Spot: finishRow<true, false>(grid, view, frame, cf, static_cast<uint32_t>(q.rowBase[ri]), row, visitSpan); break;
                case CullKind::Vpl: finishRow<false, true>(grid, view, frame, cf, static_cast<uint32_t>(q.rowBase[ri]), row, visitSpan); break;
            }
        };
        for (size_t ri = 0; ri < rows; ri += 8) {
            const int lanes = static_cast<int>(std::min<size_t>(8, rows - ri));
            const I live = asInt(lanesBelow(lanes));
            const I count = loadI(q.rowRunCount.data() + ri);
            q.reserveRuns(runs + 8);
            if (!_mm256_testz_si256(_mm256_cmpgt_epi32(_mm256_setzero_si256(), count), live)) [[unlikely]] {
                for (size_t k = ri; k < ri + static_cast<size_t>(lanes); ++k) emitRow(k);
                continue;
            }
            const int mask = _mm256_movemask_ps(asMask(_mm256_and_si256(_mm256_cmpgt_epi32(count, _mm256_setzero_si256()), live)));
            const Compactor out(mask, runs);
            out.put(q.runLight, loadI(q.rowNumber.data() + ri));
            out.put(q.runFirst, loadI(q.rowRunFirst.data() + ri));
            out.put(q.runCount, count);
            runs += static_cast<size_t>(__builtin_popcount(static_cast<unsigned>(mask)));
        }
        sink.fileRuns(q.runLight.data(), q.runFirst.data(), q.runCount.data(), runs);
    }
}

// runPasses' scatter (scatterRuns in shared/cluster_assign.cpp), eight cursors per vector: one load,
// add and store moves a run's cursors, the eight positions (dead lanes: `trash`) go out by scalar stores.
// Cursors from `limit` on belong to another thread: a run starting within eight of it goes cluster by
// cluster.
LW_AVX2 inline void scatterRunsAvx2(const uint32_t* spans, size_t words, uint32_t* counts, uint32_t* indices, uint32_t trash, uint32_t limit) {
    static_assert(kScatterLanes == 8);
    const v8::I lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7), spare = _mm256_set1_epi32(static_cast<int32_t>(trash));
    const uint32_t lastWhole = limit - std::min(limit, kScatterLanes);  // runs starting past it step singly
    for (size_t at = 0; at < words; at += 3) {
        const uint32_t light = spans[at];
        uint32_t* cursor = counts + spans[at + 1];
        const uint32_t runLength = spans[at + 2];
        if (spans[at + 1] > lastWhole) [[unlikely]] {
            for (uint32_t k = 0; k < runLength; ++k) indices[cursor[k]++] = light;
            continue;
        }
        const v8::I c = _mm256_loadu_si256(reinterpret_cast<const v8::I*>(cursor));
        const v8::I live = _mm256_cmpgt_epi32(_mm256_set1_epi32(static_cast<int32_t>(std::min(runLength, 8u))), lane);
        _mm256_storeu_si256(reinterpret_cast<v8::I*>(cursor), _mm256_sub_epi32(c, live));
        // Lane by lane with constant lane numbers, not through a stack copy and a loop: -O2 (the project's
        // build) keeps that loop rolled, its loads wait on the vector's store, and the assignment of 10k
        // lights took 2.9 ms instead of 1.9. Two positions per 64-bit extract: half the shuffle-port work
        // of one extract per lane, the split being plain integer shifts.
        const v8::I target = _mm256_blendv_epi8(spare, c, live);
        const __m128i lo = _mm256_castsi256_si128(target), hi = _mm256_extracti128_si256(target, 1);
        const uint64_t p0 = static_cast<uint64_t>(_mm_cvtsi128_si64(lo)), p1 = static_cast<uint64_t>(_mm_extract_epi64(lo, 1));
        const uint64_t p2 = static_cast<uint64_t>(_mm_cvtsi128_si64(hi)), p3 = static_cast<uint64_t>(_mm_extract_epi64(hi, 1));
        indices[static_cast<uint32_t>(p0)] = light;
        indices[static_cast<uint32_t>(p0 >> 32)] = light;
        indices[static_cast<uint32_t>(p1)] = light;
        indices[static_cast<uint32_t>(p1 >> 32)] = light;
        indices[static_cast<uint32_t>(p2)] = light;
        indices[static_cast<uint32_t>(p2 >> 32)] = light;
        indices[static_cast<uint32_t>(p3)] = light;
        indices[static_cast<uint32_t>(p3 >> 32)] = light;
        for (uint32_t k = 8; k < runLength; ++k) indices[cursor[k]++] = light;
    }
}
#undef LW_AVX2
#endif

}  // namespace lw::detail

#pragma once
// The assigner's batched cluster traversal: eight lanes at a time (AVX2), chosen at run time where the
// CPU has it. Included by shared/cluster_assign.cpp and the test that checks it against the scalar path.
//
// With every potential cluster assigned on the CPU each frame (§4.2, Paper V) the assignment is the ES 3.0
// client's budget. Light by light, the scalar traversal waits on the latency of each row's sqrt and
// division chain and on the branches that end rows and slices, which no predictor learns; vectorising a
// light's rows alone keeps both (every light still ends in mispredicted loop exits before the next can
// start). So a batch of lights goes through four stages, each one loop over a compacted queue:
//   A  set-up: the lights that reach any cluster, with their bounds (scalar, detail::setUpLight);
//   B  slices: eight slices of one light per pass, the sphere's part in each slab and its rows;
//   C  rows:   eight rows of one slice per pass, each row's tile range;
//   D  finish: each row that holds clusters, finished as the scalar path finishes it (detail::finishRow).
// B and C append their surviving lanes to the next queue with a permutation from a 256-entry table (no
// branch per lane), so one item's chain overlaps the next one's. Operations and their order follow
// detail::sliceRange, sliceHalfSpace and rowRange one for one (no fused multiply-adds), so the spans are
// the same bit for bit, in the same order (tests/clustering/cluster_simd_test.cpp).
// The grid pads its slice and edge tables by kClusterSimdPad entries so that eight-lane loads stay inside.
#include <array>
#include <cstdint>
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

// Kinds of culling volume, as forEachClusterSpan picks them.
enum class CullKind : uint8_t { Sphere, Spot, Vpl };
inline CullKind cullKindOf(const ViewLight& v) {
    if (v.type == LightType::Spot && v.cosOuter > -1.0f) return CullKind::Spot;
    return v.type == LightType::Vpl ? CullKind::Vpl : CullKind::Sphere;
}

// Queues of the batched traversal, structure of arrays so that a pass appends each field with one store.
// Kept by the caller between frames: sized once, then reused.
struct BatchQueues {
    // Stage A: lights in view.
    std::vector<LightFrame> frames;
    std::vector<ViewLight> views;
    std::vector<uint32_t> numbers;
    std::vector<CullKind> kinds;
    // Stage B -> C: slices with rows.
    std::vector<float> za, z1, iza, iz1, sd, r2, sr, boxKLo, boxKHi, zPart, margin;
    std::vector<int32_t> ty0, ty1, sliceBase, sliceLight, sliceCascade;
    // Stage C -> D: rows that hold clusters.
    std::vector<int32_t> tx0, tx1, tangent, rowBase, rowLight, rowCascade;
    std::vector<float> rd, rr, yz;

    size_t bytes() const;
    void reserveSlices(size_t n);
    void reserveRows(size_t n);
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
LW_AVX2 inline F truth(bool b) { return _mm256_castsi256_ps(_mm256_set1_epi32(b ? -1 : 0)); }
LW_AVX2 inline F lanesBelow(int n) {  // lanes 0 .. n-1
    return _mm256_castsi256_ps(_mm256_cmpgt_epi32(_mm256_set1_epi32(n), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7)));
}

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

// detail::floorToInt, lane by lane.
LW_AVX2 inline I floorToInt(F x, int tiles) {
    x = max(x, set(-1.0f));  // NaN -> -1: maxps returns its second operand when one is NaN
    x = min(x, set(static_cast<float>(tiles)));
    return _mm256_blendv_epi8(_mm256_cvttps_epi32(x), _mm256_set1_epi32(-1), _mm256_castps_si256(lt(x, set(0.0f))));
}

// Lanes where [lo, hi] meets [0, tiles), with the range clamped to it.
LW_AVX2 inline F clampRange(I& lo, I& hi, int tiles) {
    const I last = _mm256_set1_epi32(tiles - 1);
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

// Stage B for one pass: detail::sliceRange and sliceHalfSpace for slices sBegin .. sBegin + lanes - 1 of
// light j; appends the slices that have rows to the queue at n and returns the new n.
LW_AVX2 inline size_t sliceRanges8(const ViewLight& light, const LightFrame& f, const CascadeFrame& cf, int ci, int32_t j, int sBegin, int lanes,
                                   BatchQueues& q, size_t n) {
    using namespace v8;
    const Cascade& k = *cf.k;
    const F za = load(cf.depths + sBegin), z1 = load(cf.depths + sBegin + 1);
    const F iza = load(cf.invDepths + sBegin), iz1 = load(cf.invDepths + sBegin + 1);
    const F d = set(f.d), cy = set(f.c.y);
    const F rSq = set(f.r * f.r);
    const F before = lt(d, za);
    const F after = butNot(gt(d, z1), before);
    const F dA = sub(za, d), dB = sub(d, z1);
    const F r2 = select(before, sub(rSq, mul(dA, dA)), select(after, sub(rSq, mul(dB, dB)), rSq));
    const F sd = select(before, za, select(after, z1, d));
    F ok = both(lanesBelow(lanes), ge(r2, set(0.0f)));
    const F sr = _mm256_sqrt_ps(max(r2, set(0.0f)));
    const F yLo = max(sub(cy, sr), set(f.lo.y)), yHi = min(add(cy, sr), set(f.hi.y));
    ok = both(ok, le(yLo, yHi));
    const F invTanY = set(f.invTanY);
    F ndcYLo = mul(min(mul(yLo, iza), mul(yLo, iz1)), invTanY);
    F ndcYHi = mul(max(mul(yHi, iza), mul(yHi, iz1)), invTanY);
    F kLo, kHi;
    const F tangent = tangentSlopes(cy, sd, sr, kLo, kHi);
    ndcYLo = select(tangent, max(ndcYLo, mul(kLo, invTanY)), ndcYLo);
    ndcYHi = select(tangent, min(ndcYHi, mul(kHi, invTanY)), ndcYHi);
    ok = butNot(ok, butNot(tangent, le(ndcYLo, ndcYHi)));
    const F tilesPerNdcY = set(cf.tilesPerNdcY);
    I ty0 = floorToInt(mul(add(ndcYLo, set(1.0f)), tilesPerNdcY), k.tilesY);
    I ty1 = floorToInt(mul(add(ndcYHi, set(1.0f)), tilesPerNdcY), k.tilesY);
    ok = both(ok, clampRange(ty0, ty1, k.tilesY));
    const int mask = _mm256_movemask_ps(ok);
    const F loX = set(f.lo.x), hiX = set(f.hi.x);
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
    out.put(q.zPart, sub(add(mul(mul(set(-light.direction.z), set(0.5f)), add(z1, za)), mul(mul(set(f.absDirection.z), set(0.5f)), sub(z1, za))),
                         set(f.planeOffset)));
    out.put(q.margin, mul(set(cf.vplMargin), z1));
    out.put(q.ty0, ty0);
    out.put(q.ty1, ty1);
    const int32_t sliceClusters = k.tilesY * k.tilesX;
    const I slices = _mm256_add_epi32(_mm256_set1_epi32(sBegin), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
    out.put(q.sliceBase, _mm256_add_epi32(_mm256_set1_epi32(static_cast<int32_t>(k.firstCluster)), _mm256_mullo_epi32(slices, _mm256_set1_epi32(sliceClusters))));
    out.put(q.sliceLight, _mm256_set1_epi32(j));
    out.put(q.sliceCascade, _mm256_set1_epi32(ci));
    return n + static_cast<size_t>(__builtin_popcount(static_cast<unsigned>(mask)));
}

// Stage C for one pass: detail::rowRange for rows tyBegin .. tyBegin + lanes - 1 of queued slice `si`;
// appends the rows that hold clusters to the row queue at n and returns the new n.
LW_AVX2 inline size_t rowRanges8(const ViewLight& light, const LightFrame& f, CullKind kind, const CascadeFrame& cf, const BatchQueues& qs, size_t si,
                                 int tyBegin, int lanes, BatchQueues& q, size_t n) {
    using namespace v8;
    const Cascade& k = *cf.k;
    const F cx = set(f.c.x), cy = set(f.c.y);
    const F sd = set(qs.sd[si]), sr = set(qs.sr[si]), r2 = set(qs.r2[si]), iza = set(qs.iza[si]), iz1 = set(qs.iz1[si]);
    const F ka = load(cf.slopeY + tyBegin), na = load(cf.normY + tyBegin);
    const F kb = load(cf.slopeY + tyBegin + 1), nb = load(cf.normY + tyBegin + 1);
    const F sa = mul(sub(cy, mul(ka, sd)), na);
    const F sb = mul(sub(mul(kb, sd), cy), nb);
    const F zero = set(0.0f);
    const F minusSr = sub(zero, sr);
    F ok = both(lanesBelow(lanes), both(ge(sa, minusSr), ge(sb, minusSr)));
    const F ma = min(sa, zero);
    const F mb = select(lt(sa, zero), zero, min(sb, zero));
    const F rd = sub(add(sd, mul(mul(ma, ka), na)), mul(mul(mb, kb), nb));
    const F rr2 = sub(sub(r2, mul(ma, ma)), mul(mb, mb));
    const F rr = _mm256_sqrt_ps(max(rr2, zero));
    F kxLo, kxHi;
    const F tangent = tangentSlopes(cx, rd, rr, kxLo, kxHi);
    const F sphereLo = sub(cx, rr), sphereHi = add(cx, rr);
    F rowKLo = max(set(qs.boxKLo[si]), min(mul(sphereLo, iza), mul(sphereLo, iz1)));
    F rowKHi = min(set(qs.boxKHi[si]), max(mul(sphereHi, iza), mul(sphereHi, iz1)));
    rowKLo = select(tangent, max(rowKLo, kxLo), rowKLo);
    rowKHi = select(tangent, min(rowKHi, kxHi), rowKHi);
    ok = both(ok, le(rowKLo, rowKHi));
    // A VPL's half-space threshold (rowRange<true>), applied by selects: whether a slice belongs to a VPL,
    // and which way its normal faces, is as unpredictable as the light order.
    const F za = set(qs.za[si]), z1 = set(qs.z1[si]);
    const F minY = min(mul(ka, za), mul(ka, z1)), maxY = max(mul(kb, za), mul(kb, z1));
    const F yz = add(add(mul(mul(set(light.direction.y), set(0.5f)), add(minY, maxY)), mul(mul(set(f.absDirection.y), set(0.5f)), sub(maxY, minY))),
                     set(qs.zPart[si]));
    const bool threshold = kind == CullKind::Vpl && !f.vplSteps;
    const F t = mul(sub(zero, add(yz, set(qs.margin[si]))), set(f.invDx));
    const F tPositive = ge(t, zero);
    const F kMin = select(tPositive, mul(t, iz1), mul(t, iza));
    const F kMax = select(tPositive, mul(t, iza), mul(t, iz1));
    const F facesRight = truth(threshold && light.direction.x > 0.0f), facesLeft = truth(threshold && !(light.direction.x > 0.0f));
    rowKLo = select(facesRight, max(rowKLo, sub(kMin, mul(set(1e-5f), add(set(1.0f), abs(kMin))))), rowKLo);
    rowKHi = select(facesLeft, min(rowKHi, add(kMax, mul(set(1e-5f), add(set(1.0f), abs(kMax))))), rowKHi);
    ok = butNot(ok, butNot(either(facesRight, facesLeft), le(rowKLo, rowKHi)));
    const F tilesPerSlopeX = set(cf.tilesPerSlopeX), tilesPerNdcX = set(cf.tilesPerNdcX);
    I tx0 = floorToInt(add(mul(rowKLo, tilesPerSlopeX), tilesPerNdcX), k.tilesX);
    I tx1 = floorToInt(add(mul(rowKHi, tilesPerSlopeX), tilesPerNdcX), k.tilesX);
    ok = both(ok, clampRange(tx0, tx1, k.tilesX));
    const int mask = _mm256_movemask_ps(ok);
    const Compactor out(mask, n);
    out.put(q.tx0, tx0);
    out.put(q.tx1, tx1);
    out.put(q.tangent, _mm256_castps_si256(tangent));
    out.put(q.rd, rd);
    out.put(q.rr, rr);
    out.put(q.yz, yz);
    const I rows = _mm256_add_epi32(_mm256_set1_epi32(tyBegin), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
    out.put(q.rowBase, _mm256_add_epi32(_mm256_set1_epi32(qs.sliceBase[si]), _mm256_mullo_epi32(rows, _mm256_set1_epi32(k.tilesX))));
    out.put(q.rowLight, _mm256_set1_epi32(qs.sliceLight[si]));
    out.put(q.rowCascade, _mm256_set1_epi32(qs.sliceCascade[si]));
    return n + static_cast<size_t>(__builtin_popcount(static_cast<unsigned>(mask)));
}

// Every cluster span of lights[i] (light number firstNumber + i) in ascending light order:
// visit(lightNumber, firstCluster, count), the same spans in the same order as forEachClusterSpan.
template <class Fn>
LW_AVX2 void clusterSpansBatchAvx2(const ClusterGrid& grid, const glm::mat4& viewFromWorld, std::span<const Light> lights, uint32_t firstNumber,
                                   BatchQueues& q, Fn&& visit) {
    CascadeFrame tables[kMaxCascades];
    const int cascadeCount = static_cast<int>(grid.cascades().size());
    for (int ci = 0; ci < cascadeCount; ++ci) setUpCascadeTables(grid, ci, tables[ci]);
    // A batch's queues stay in the first cache levels.
    constexpr size_t kBatch = 64;
    if (q.frames.size() < kBatch) {
        q.frames.resize(kBatch);
        q.views.resize(kBatch);
        q.numbers.resize(kBatch);
        q.kinds.resize(kBatch);
    }
    for (size_t b = 0; b < lights.size(); b += kBatch) {
        const size_t e = std::min(lights.size(), b + kBatch);
        // A: set-up.
        size_t inView = 0;
        for (size_t i = b; i < e; ++i) {
            if (lights[i].type == LightType::Directional) continue;
            q.views[inView] = toViewLight(lights[i], viewFromWorld);
            const CullKind kind = cullKindOf(q.views[inView]);
            const bool reaches = kind == CullKind::Vpl ? setUpLight<true>(grid, q.views[inView], q.frames[inView])
                                                       : setUpLight<false>(grid, q.views[inView], q.frames[inView]);
            q.kinds[inView] = kind;
            q.numbers[inView] = firstNumber + static_cast<uint32_t>(i);
            inView += reaches;
        }
        // B: slices.
        size_t slices = 0;
        for (size_t j = 0; j < inView; ++j) {
            const LightFrame& f = q.frames[j];
            for (int ci = f.c0; ci <= f.c1; ++ci) {
                CascadeFrame cf = tables[ci];
                setUpCascadeLight(q.views[j], f, ci, cf);
                q.reserveSlices(slices + static_cast<size_t>(cf.s1 - cf.s0) + 16);
                for (int s = cf.s0; s <= cf.s1; s += 8)
                    slices = sliceRanges8(q.views[j], f, cf, ci, static_cast<int32_t>(j), s, std::min(8, cf.s1 - s + 1), q, slices);
            }
        }
        // C: rows.
        size_t rows = 0;
        for (size_t si = 0; si < slices; ++si) {
            const size_t j = static_cast<size_t>(q.sliceLight[si]);
            const CascadeFrame& cf = tables[q.sliceCascade[si]];
            const int ty0 = q.ty0[si], ty1 = q.ty1[si];
            q.reserveRows(rows + static_cast<size_t>(ty1 - ty0) + 16);
            for (int ty = ty0; ty <= ty1; ty += 8)
                rows = rowRanges8(q.views[j], q.frames[j], q.kinds[j], cf, q, si, ty, std::min(8, ty1 - ty + 1), q, rows);
        }
        // D: finish.
        for (size_t ri = 0; ri < rows; ++ri) {
            const size_t j = static_cast<size_t>(q.rowLight[ri]);
            const uint32_t number = q.numbers[j];
            auto visitSpan = [&](uint32_t first, uint32_t count) { visit(number, first, count); };
            RowRange row;
            row.tx0 = q.tx0[ri];
            row.tx1 = q.tx1[ri];
            row.rd = q.rd[ri];
            row.rr = q.rr[ri];
            row.yz = q.yz[ri];
            row.tangent = q.tangent[ri] != 0;
            const CascadeFrame& cf = tables[q.rowCascade[ri]];
            const uint32_t base = static_cast<uint32_t>(q.rowBase[ri]);
            switch (q.kinds[j]) {
                case CullKind::Sphere: finishRow<false, false>(grid, q.views[j], q.frames[j], cf, base, row, visitSpan); break;
                case CullKind::Spot: finishRow<true, false>(grid, q.views[j], q.frames[j], cf, base, row, visitSpan); break;
                case CullKind::Vpl: finishRow<false, true>(grid, q.views[j], q.frames[j], cf, base, row, visitSpan); break;
            }
        }
    }
}
#undef LW_AVX2
#endif

}  // namespace lw::detail

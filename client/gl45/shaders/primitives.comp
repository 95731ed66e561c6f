#version 450
// GPU parallel primitives after Paper I (thesis §2.1): the input is cut into P contiguous chunks, one per
// workgroup, and each workgroup walks its chunk serially, one tile of WG * ITEMS elements at a time.
// Every operation is three steps: (1) each workgroup counts/reduces its chunk (KERNEL_REDUCE,
// KERNEL_RADIX_COUNT), (2) one small scan over the P per-workgroup totals (KERNEL_SCAN with P = 1, run
// in place), (3) each workgroup writes its chunk to the offsets of step 2 (KERNEL_SCAN, KERNEL_SPLIT,
// KERNEL_RADIX_MULTISPLIT or KERNEL_RADIX_SCATTER, KERNEL_SEG_REDUCE). Temporary storage is O(P), and all
// outputs keep input order (stable), which the radix sort relies on. Scan and compaction also have a
// single pass (SINGLE_PASS, below) that reads the input from DRAM once: with decoupled look-back, or
// the three steps by slices small enough that step 3 re-reads its input from L2 (SLICE_UNITS).
//
// gpu_primitives.cpp inserts its #defines right after the #version line; the defaults below are only
// there so that glslangValidator can check the file on its own.
#ifndef KERNEL
#define KERNEL 1
#endif
#ifndef WG
#define WG 256
#endif
#ifndef ITEMS
#define ITEMS 16
#endif
#ifndef USE_SUBGROUP
#define USE_SUBGROUP 0
#endif
#ifndef PRED
#define PRED 0
#endif
#ifndef HAS_VALUES
#define HAS_VALUES 0
#endif
#ifndef SPLIT_WRITE_INVALID
#define SPLIT_WRITE_INVALID 0
#endif
#ifndef SEG_OP
#define SEG_OP 0
#endif
#ifndef SINGLE_PASS
#define SINGLE_PASS 0
#endif
#ifndef LB_TILES
#define LB_TILES 1  // tiles per look-back unit of the single pass (below)
#endif
#ifndef SLICE_UNITS
#define SLICE_UNITS 0  // > 0: the single pass runs the steps by slices of this many units instead of looking back
#endif

// KERNEL_RADIX_MULTISPLIT: the multi-split's lanes are subgroup invocations (ballots, shuffles), else
// 32 threads exchanging through shared memory.
#ifndef MATCH_SUBGROUP
#define MATCH_SUBGROUP 0
#endif

#if USE_SUBGROUP
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_arithmetic : require
#extension GL_KHR_shader_subgroup_ballot : require
#extension GL_KHR_shader_subgroup_vote : require
#endif
#if MATCH_SUBGROUP
#extension GL_KHR_shader_subgroup_shuffle : require
#endif
#if SINGLE_PASS
#extension GL_ARB_gpu_shader_int64 : require
#endif

#define KERNEL_REDUCE 1
#define KERNEL_SCAN 2
#define KERNEL_SPLIT 3
#define KERNEL_RADIX_COUNT 4
#define KERNEL_RADIX_SCATTER 5
#define KERNEL_SEG_REDUCE 6
#define KERNEL_SEG_FIXUP 7
#define KERNEL_RADIX_MULTISPLIT 8

// Predicates (PRED): which elements are "valid" (kept by compaction, put first by split).
#define PRED_FLAGS 0    // flags[i] != 0 (flag buffer at binding 5)
#define PRED_NONZERO 1  // key[i] != 0
#define PRED_BIT_CLEAR 2  // bit uShift of key[i] is 0: the 2-way split of a radix sort
#define PRED_HEAD 3     // key[i] != key[i - 1] or i == 0: segment heads of a sorted key run
#define PRED_NONE 4     // plain sum of key[i] (scan, reduction)

#define TILE (WG * ITEMS)

// Striped tiles (scan and compaction): thread t holds the uvec4s j * WG + t of its tile, j < ROWS, so
// loads and the scan's stores are whole coalesced vectors, and each element's rank comes from scans of
// per-row counts instead of a whole tile staged in shared memory. Shared memory sets how many
// workgroups run at once: NVIDIA's GL gave all of an SM's workgroups about 48 KiB together, so a staged
// tile of 256 x 16 words (16 KiB) let two run per SM. Striped, a scan needs under 1 KiB and a compaction
// 5 KiB (one staged row), which leaves room for eight (README, "Striped tiles").
#define STRIPED (KERNEL == KERNEL_SCAN || (KERNEL == KERNEL_SPLIT && SPLIT_WRITE_INVALID == 0))
#define ROWS (ITEMS / 4)
// uvec4 loads and stores need whole vectors per thread.
#if (ITEMS % 4) != 0 || (WG % 16) != 0
#error "ITEMS must be a multiple of 4 and WG of 16"
#endif

layout(local_size_x = WG) in;

// SINGLE_PASS (scan and compaction only), SLICE_UNITS 0: one dispatch instead of the three steps.
// Look-back units of LB_TILES tiles are taken in order from a counter, and each workgroup finds its
// unit's start by looking back at the totals its predecessors published (decoupled look-back). With LB_TILES = 1 a unit is one
// tile, held in registers from its load to its stores, so the input is read once. With more, the
// workgroup first counts the unit's tiles (step 1's work), looks back once, then walks the tiles again
// (step 3's work): the look-back's latency is paid once per LB_TILES tiles, and the second read is
// meant to come from L2 (a unit of 8 tiles of 256 x 8 words is 64 KiB). The units form rounds of
// uNumGroups (the workgroups dispatched, about as many as are resident); the look-back words of round r
// live in set r % LB_SETS and are reused only once rounds r - LB_SETS and r - LB_SETS + 1 (its readers:
// a look-back never reaches two rounds back) are done, so the temporary storage stays O(P).
#define LB_SETS 4u

// Bindings. Two views of the same buffer (uint and uvec4) let full tiles load 16 bytes per instruction.
layout(std430, binding = 0) readonly buffer InKeys { uint inKeys[]; };
layout(std430, binding = 0) readonly buffer InKeys4 { uvec4 inKeys4[]; };
layout(std430, binding = 1) readonly buffer InVals { uint inVals[]; };
layout(std430, binding = 1) readonly buffer InVals4 { uvec4 inVals4[]; };
layout(std430, binding = 2) writeonly buffer OutKeys { uint outKeys[]; };
layout(std430, binding = 2) writeonly buffer OutKeys4 { uvec4 outKeys4[]; };
layout(std430, binding = 3) writeonly buffer OutVals { uint outVals[]; };
// Per-workgroup counts and their scan (O(P) temporary storage), plus a few totals.
layout(std430, binding = 4) buffer Partials { uint partials[]; };
layout(std430, binding = 5) readonly buffer Flags { uint flags[]; };
layout(std430, binding = 5) readonly buffer Flags4 { uvec4 flags4[]; };

layout(location = 0) uniform uint uN;           // element count
layout(location = 1) uniform uint uChunkTiles;  // tiles per workgroup (chunk length / TILE)
layout(location = 2) uniform uint uShift;       // bit of PRED_BIT_CLEAR, or lowest bit of the radix digit
layout(location = 3) uniform uint uNumGroups;   // P
layout(location = 4) uniform uint uMode;        // KERNEL_SCAN: bit 0 inclusive, bit 1 add partials[g], bit 2 write total, bit 3 start from the carry, bit 4 sum the starts, bit 5 from the chunk's end (bits 2-5 also KERNEL_SPLIT)
layout(location = 5) uniform uint uTotalIndex;  // where the grand total / valid count lives in partials[]
layout(location = 6) uniform uint uDigitBits;   // radix: bits of this pass's digit (1..8)
layout(location = 7) uniform uint uCarryIndex;  // MODE_CARRY: where the total of the slices before lives in partials[]

const uint MODE_INCLUSIVE = 1u;
const uint MODE_ADD_BASE = 2u;
const uint MODE_WRITE_TOTAL = 4u;
const uint MODE_CARRY = 8u;  // start from partials[uCarryIndex]: the total of the slices scanned before
// Step 2 folded into step 3: chunk g's start is the sum of the chunk counts partials[0..g), which its
// own workgroup adds up (chunkStartFromCounts), so one dispatch and one barrier fewer per slice.
const uint MODE_SUM_BASE = 16u;
// With MODE_SUM_BASE: step 3 walks its chunk from the last tile back to the first, from the chunk's
// end (its start plus its count, partials[g]). Step 1 read the chunk forwards, so the tiles it read last,
// the ones still in L2, are the first that step 3 reads again.
const uint MODE_FROM_END = 32u;

// ---------------------------------------------------------------------------------------------------
// Workgroup-wide exclusive scan of one uint per thread. Subgroup arithmetic where the context has
// GL_KHR_shader_subgroup (NVIDIA: 32-wide, so 8 partial sums), else a two-level shared-memory scan (16
// threads scan 16 values each, then one thread scans their 16 sums): 4 barriers, no log-step ladder,
// which also keeps llvmpipe's (costly) barriers few. Must be reached by the whole workgroup.
shared uint sScanA[WG];
shared uint sScanB[WG / 16 + 1];

uint blockExclusiveScan(uint v, out uint total) {
    uint t = gl_LocalInvocationID.x;
#if USE_SUBGROUP
    // gpu_primitives.cpp takes this path only for subgroups of >= 16, so gl_NumSubgroups <= WG / 16.
    uint inclusive = subgroupInclusiveAdd(v);
    barrier();  // the previous call's readers of sScanB are done
    if (gl_SubgroupInvocationID == gl_SubgroupSize - 1u) sScanB[gl_SubgroupID] = inclusive;
    barrier();
    if (t == 0u) {
        uint s = 0u;
        for (uint i = 0u; i < gl_NumSubgroups; ++i) {
            uint x = sScanB[i];
            sScanB[i] = s;
            s += x;
        }
        sScanB[WG / 16] = s;
    }
    barrier();
    total = sScanB[WG / 16];
    return sScanB[gl_SubgroupID] + inclusive - v;
#else
    barrier();
    sScanA[t] = v;
    barrier();
    if (t < WG / 16) {
        uint s = 0u;
        for (uint i = 0u; i < 16u; ++i) {
            uint x = sScanA[t * 16u + i];
            sScanA[t * 16u + i] = s;
            s += x;
        }
        sScanB[t] = s;
    }
    barrier();
    if (t == 0u) {
        uint s = 0u;
        for (uint i = 0u; i < WG / 16; ++i) {
            uint x = sScanB[i];
            sScanB[i] = s;
            s += x;
        }
        sScanB[WG / 16] = s;
    }
    barrier();
    total = sScanB[WG / 16];
    return sScanA[t] + sScanB[t / 16u];
#endif
}

// Chunk g's first output slot when step 2 is folded into step 3 (MODE_SUM_BASE): the counts of the
// chunks before it, P words at most (a few KiB, from L2), plus the slices' carry. Must be reached by
// the whole workgroup.
uint chunkStartFromCounts(uint g) {
    uint s = 0u;
    for (uint h = gl_LocalInvocationID.x; h < g; h += WG) s += partials[h];
    uint sum;
    blockExclusiveScan(s, sum);
    return sum + ((uMode & MODE_CARRY) != 0u ? partials[uCarryIndex] : 0u);
}

// ---------------------------------------------------------------------------------------------------
// Tile loads: thread t owns elements [first + t*ITEMS, first + (t+1)*ITEMS) ("blocked"), so a thread's
// items are consecutive in input order, which keeps every per-thread serial step stable. Full tiles
// use uvec4 loads; only the one partial tile at the end of the input takes the guarded scalar path.
void loadKeys(uint first, out uint k[ITEMS], uint pad) {
    uint i0 = first + gl_LocalInvocationID.x * ITEMS;
    if (i0 + ITEMS <= uN) {
        for (uint j = 0u; j < ITEMS / 4; ++j) {
            uvec4 v = inKeys4[(i0 >> 2) + j];
            k[4 * j] = v.x; k[4 * j + 1] = v.y; k[4 * j + 2] = v.z; k[4 * j + 3] = v.w;
        }
    } else {
        for (uint j = 0u; j < ITEMS; ++j) {
            k[j] = pad;
            if (i0 + j < uN) k[j] = inKeys[i0 + j];
        }
    }
}

void loadVals(uint first, out uint v[ITEMS]) {
    uint i0 = first + gl_LocalInvocationID.x * ITEMS;
    if (i0 + ITEMS <= uN) {
        for (uint j = 0u; j < ITEMS / 4; ++j) {
            uvec4 x = inVals4[(i0 >> 2) + j];
            v[4 * j] = x.x; v[4 * j + 1] = x.y; v[4 * j + 2] = x.z; v[4 * j + 3] = x.w;
        }
    } else {
        for (uint j = 0u; j < ITEMS; ++j) {
            v[j] = 0u;
            if (i0 + j < uN) v[j] = inVals[i0 + j];
        }
    }
}

// 1 for a valid element, 0 otherwise (and for elements past uN). PRED_NONE gives the key itself.
void loadPred(uint first, out uint p[ITEMS]) {
#if PRED == PRED_FLAGS
    uint i0 = first + gl_LocalInvocationID.x * ITEMS;
    if (i0 + ITEMS <= uN) {
        for (uint j = 0u; j < ITEMS / 4; ++j) {
            uvec4 f = uvec4(notEqual(flags4[(i0 >> 2) + j], uvec4(0u)));
            p[4 * j] = f.x; p[4 * j + 1] = f.y; p[4 * j + 2] = f.z; p[4 * j + 3] = f.w;
        }
    } else {
        for (uint j = 0u; j < ITEMS; ++j) {
            p[j] = 0u;
            if (i0 + j < uN) p[j] = flags[i0 + j] != 0u ? 1u : 0u;
        }
    }
#else
    uint k[ITEMS];
    loadKeys(first, k, 0u);
    uint i0 = first + gl_LocalInvocationID.x * ITEMS;
#if PRED == PRED_HEAD
    // The key before this thread's first item: one extra (cached) load per thread.
    uint prev = (i0 > 0u && i0 <= uN) ? inKeys[i0 - 1u] : ~k[0];
#endif
    for (uint j = 0u; j < ITEMS; ++j) {
        bool inRange = i0 + j < uN;
#if PRED == PRED_NONZERO
        p[j] = (inRange && k[j] != 0u) ? 1u : 0u;
#elif PRED == PRED_BIT_CLEAR
        p[j] = (inRange && ((k[j] >> uShift) & 1u) == 0u) ? 1u : 0u;
#elif PRED == PRED_HEAD
        p[j] = (inRange && (i0 + j == 0u || k[j] != prev)) ? 1u : 0u;
        prev = k[j];
#else
        p[j] = inRange ? k[j] : 0u;
#endif
    }
#endif
}

uint numTiles() { return (uN + (TILE - 1u)) / TILE; }
// The single pass takes the input in units of LB_TILES tiles.
uint numUnits() { return (numTiles() + uint(LB_TILES - 1)) / uint(LB_TILES); }

#if SINGLE_PASS && SLICE_UNITS == 0
// Look-back words (zeroed by the caller before each dispatch): [0] the unit counter, [1, 1 + LB_SETS)
// units done per set (cumulative over the rounds that use it), [LB_TOTAL] the grand total (written by the
// last unit), then from word 8 on LB_SETS sets of uNumGroups 64-bit descriptors: the status (round tag
// << 2 | status) in the high half, the unit's aggregate or inclusive prefix in the low half. One 64-bit
// store publishes both at once, so a reader needs one load per predecessor and neither side a fence
// between a value and the status that announces it (a status word and a value apart cost two round
// trips and a fence: compaction of 2^25 took 1.36x as long on an H200, README).
layout(std430, binding = 7) coherent volatile buffer Lookback { uint lb[]; };
layout(std430, binding = 7) coherent volatile buffer Lookback64 { uint64_t lb64[]; };
#define LB_TOTAL (1u + LB_SETS)
#define LB_DESCRIPTORS 4u  // in 64-bit words: after the 8 header words
#define ST_AGGREGATE 1u
#define ST_INCLUSIVE 2u
shared uint sTile;
shared uint sTileBase;

// Below, "tile" in the look-back is a look-back unit (LB_TILES tiles).

uint lbDescriptor(uint set, uint slot) { return LB_DESCRIPTORS + set * uNumGroups + slot; }
// Round q is done when every one of its tiles has finished its look-back.
bool roundDone(uint q) { return lb[1u + q % LB_SETS] >= uNumGroups * (q / LB_SETS + 1u); }

// The next tile (unit) in input order (numUnits() or more: none left). Before the tile's round writes its set,
// the two rounds that last read the set must be done; they have lower tiles, all taken by running
// workgroups, so the wait ends. Must be reached by the whole workgroup.
uint takeTile() {
    barrier();  // every thread has read sTile (and sTileBase) of the previous tile
    if (gl_LocalInvocationID.x == 0u) {
        uint tile = atomicAdd(lb[0], 1u);
        uint r = tile / uNumGroups;
        if (tile < numUnits() && r >= LB_SETS) {
            while (!roundDone(r - LB_SETS)) {}
            while (!roundDone(r - LB_SETS + 1u)) {}
        }
        sTile = tile;
    }
    barrier();
    return sTile;
}

// Look-back words are volatile: every read in a wait goes to memory (coherent: past the SM's cache).
void publish(uint set, uint slot, uint tag, uint status, uint value) {
    lb64[lbDescriptor(set, slot)] = packUint2x32(uvec2(value, tag | status));
}

// Waits until tile j (round rj) has published and returns its descriptor (x: value, y: status); at
// `lowest` (the first tile of the previous round) the wait is for its inclusive prefix, so that no
// look-back reaches two rounds back.
uvec2 waitPublished(uint j, uint lowest) {
    uint rj = j / uNumGroups;
    uint want = (rj + 1u) << 2;
    uint at = lbDescriptor(rj % LB_SETS, j - rj * uNumGroups);
    uvec2 d;
    do {
        d = unpackUint2x32(lb64[at]);
    } while ((d.y & ~3u) != want || (j == lowest && (d.y & 3u) != ST_INCLUSIVE));
    return d;
}

// Thread 0 (or lane 0 of subgroup 0) ends a tile's look-back: its inclusive prefix, the grand total
// from the last tile, and the count of tiles of its set done reading.
void finishLookBack(uint tile, uint prefix, uint aggregate) {
    uint r = tile / uNumGroups, slot = tile - r * uNumGroups, set = r % LB_SETS;
    publish(set, slot, (r + 1u) << 2, ST_INCLUSIVE, prefix + aggregate);
    if (tile + 1u == numUnits()) lb[LB_TOTAL] = prefix + aggregate;
    memoryBarrierBuffer();
    atomicAdd(lb[1u + set], 1u);  // this tile reads no look-back word any more
}

uint lowestLookedAt(uint tile) {
    uint r = tile / uNumGroups;
    return r > 0u ? (r - 1u) * uNumGroups : 0u;
}

// Thread 0: publishes the tile's aggregate, adds up its predecessors' back to the nearest inclusive
// prefix, publishes its own inclusive prefix and returns its exclusive one. One status read per
// predecessor: the fallback where the workgroup scan has no subgroups.
uint lookBack(uint tile, uint aggregate) {
    uint r = tile / uNumGroups;
    uint prefix = 0u;
    if (tile > 0u) {
        publish(r % LB_SETS, tile - r * uNumGroups, (r + 1u) << 2, ST_AGGREGATE, aggregate);
        uint lowest = lowestLookedAt(tile);
        for (uint j = tile - 1u;; --j) {
            uvec2 d = waitPublished(j, lowest);
            prefix += d.x;
            if ((d.y & 3u) == ST_INCLUSIVE) break;
        }
    }
    finishLookBack(tile, prefix, aggregate);
    return prefix;
}

#if USE_SUBGROUP
// Subgroup 0: lane l reads the status of tile j0 - l, so one round trip to memory covers a subgroup's
// worth of predecessors; the sum runs up to the nearest inclusive prefix in the window, or over the whole
// window and on to the next one.
uint lookBackSubgroup(uint tile, uint aggregate) {
    uint lane = gl_SubgroupInvocationID;
    uint r = tile / uNumGroups;
    uint prefix = 0u;
    if (tile > 0u) {
        if (lane == 0u) publish(r % LB_SETS, tile - r * uNumGroups, (r + 1u) << 2, ST_AGGREGATE, aggregate);
        uint lowest = lowestLookedAt(tile);
        for (uint j0 = tile - 1u;; j0 -= gl_SubgroupSize) {
            bool present = j0 >= lowest + lane;  // tile j0 - lane exists and is not past `lowest`
            uint j = j0 - lane;
            uvec2 d = present ? waitPublished(j, lowest) : uvec2(0u);
            bool inclusive = present && (d.y & 3u) == ST_INCLUSIVE;
            // A window that stops short of a full subgroup holds `lowest`, whose status is inclusive.
            bool found = subgroupAny(inclusive);
            uint nearest = subgroupBallotFindLSB(subgroupBallot(inclusive));
            prefix += subgroupAdd(present && (!found || lane <= nearest) ? d.x : 0u);
            if (found) break;
        }
    }
    if (lane == 0u) finishLookBack(tile, prefix, aggregate);
    return prefix;
}
#endif

// The first output slot of the unit: its predecessors' total. Must be reached by the whole workgroup.
uint unitStart(uint unit, uint unitTotal) {
#if USE_SUBGROUP
    if (gl_SubgroupID == 0u) {
        uint prefix = lookBackSubgroup(unit, unitTotal);
        if (gl_SubgroupInvocationID == 0u) sTileBase = prefix;
    }
#else
    if (gl_LocalInvocationID.x == 0u) sTileBase = lookBack(unit, unitTotal);
#endif
    barrier();
    return sTileBase;
}
#elif SINGLE_PASS
// SLICE_UNITS > 0: Paper I's three steps, slice by slice, in one dispatch. The input is cut into units
// of LB_TILES tiles and slices of SLICE_UNITS units, a slice small enough that once counted (step 1,
// from DRAM) it is still in L2 when its units are written (step 3), so that the input comes from DRAM
// about once, as in the single pass with look-back, but with no chain of waits from tile to tile. Tasks
// (a unit's count or its writes) are taken in order from one counter: the counts of slice 0, then for
// each slice p the counts of slice p followed by the writes of slice p - 1, then the writes of the last
// slice. The workgroup whose count completes a slice (step 2) scans the slice's unit counts in place and
// publishes the slice's end, the start of the slice after it; a write task waits for its slice's scan.
// Every wait is for tasks taken before, by running workgroups, so the pass finishes whatever number of
// workgroups is resident. Slices take turns in SL_RING slots (counts and an end); a slot is reused once
// the two slices that read it last are written, so the storage is SL_RING * SLICE_UNITS words whatever
// the input's size.
layout(std430, binding = 7) coherent volatile buffer Sliced { uint sl[]; };
layout(std430, binding = 7) coherent volatile buffer Sliced64 { uint64_t sl64[]; };
#define SL_RING 4u
#define SL_COUNTED 1u  // [1, 1 + SL_RING): unit counts done per slot (cumulative over its slices)
#define LB_TOTAL 5u    // the grand total (where the look-back keeps it: gpu_primitives.cpp)
#define SL_WRITTEN 8u  // [8, 8 + SL_RING): write tasks done per slot (cumulative)
#define SL_ENDS 8u     // in 64-bit words: a slot's slice end (low half) and the slice + 1 (high)
#define SL_COUNTS 24u  // SL_RING x SLICE_UNITS unit counts, then their scans
#define SLICE uint(SLICE_UNITS)
shared uint sTask;
shared uint sTaskBase;
shared bool sCompletes;
// Step 1's count of tiles [t0, t1) (below), and step 3 of one tile from `start` (scanTile or
// compactTile, defined with the kernel).
uint tilesCount(uint t0, uint t1);
uint writeTile(uint tile, uint start);

uint numSlices() { return (numUnits() + SLICE - 1u) / SLICE; }
uint sliceLen(uint slice) { return min(SLICE, numUnits() - slice * SLICE); }
uint countAt(uint unit) { return SL_COUNTS + ((unit / SLICE) % SL_RING) * SLICE + unit % SLICE; }

// Slices before `slice` that used its slot all have SLICE units (only the last slice is shorter).
bool sliceWritten(uint slice) { return sl[SL_WRITTEN + slice % SL_RING] >= SLICE * (slice / SL_RING + 1u); }

// Task k (0 <= k < 2 * numUnits()): its unit, and whether it writes (step 3) or counts (step 1).
uint taskUnit(uint k, out bool writes) {
    uint n = numSlices(), last = sliceLen(n - 1u);
    writes = false;
    if (k < sliceLen(0u)) return k;
    k -= sliceLen(0u);
    if (n == 1u) {
        writes = true;
        return k;
    }
    // Phases 1 .. n - 2: SLICE counts of slice p, then SLICE writes of slice p - 1.
    if (k < (n - 2u) * 2u * SLICE) {
        uint p = 1u + k / (2u * SLICE), j = k % (2u * SLICE);
        writes = j >= SLICE;
        return writes ? (p - 1u) * SLICE + (j - SLICE) : p * SLICE + j;
    }
    k -= (n - 2u) * 2u * SLICE;
    if (k < last) return (n - 1u) * SLICE + k;  // the last slice's counts
    writes = true;
    k -= last;
    return k < SLICE ? (n - 2u) * SLICE + k : (n - 1u) * SLICE + (k - SLICE);
}

// The end of slice `slice` (the start of the one after), once its scan is published.
uint waitSliceEnd(uint slice) {
    uint at = SL_ENDS + slice % SL_RING;
    for (;;) {
        uvec2 d = unpackUint2x32(sl64[at]);
        if (d.y == slice + 1u) return d.x;
    }
}

// Step 2 for one slice, by the workgroup that completed its counts: the unit counts, scanned in place
// (exclusive, from the slice's start), and the slice's end. Must be reached by the whole workgroup.
void scanSlice(uint slice) {
    uint t = gl_LocalInvocationID.x;
    uint at = countAt(slice * SLICE), len = sliceLen(slice);
    uint carry = 0u;
    for (uint b = 0u; b < len; b += WG) {
        uint i = b + t;
        uint v = i < len ? sl[at + i] : 0u;
        uint total;
        uint e = blockExclusiveScan(v, total);
        if (i < len) sl[at + i] = carry + e;
        carry += total;
    }
    memoryBarrierBuffer();  // every thread's scanned counts before the end that announces them
    barrier();
    if (t == 0u) {
        uint start = slice > 0u ? waitSliceEnd(slice - 1u) : 0u;
        uint end = start + carry;
        if (slice + 1u == numSlices()) sl[LB_TOTAL] = end;
        sl64[SL_ENDS + slice % SL_RING] = packUint2x32(uvec2(end, slice + 1u));
    }
}

// Step 1 for one unit: its count goes to its slice's slot; the workgroup that completes the slice scans
// it. Must be reached by the whole workgroup.
void countTask(uint unit) {
    uint slice = unit / SLICE;
    uint ta = unit * uint(LB_TILES), tb = min(ta + uint(LB_TILES), numTiles());
    uint total;
    blockExclusiveScan(tilesCount(ta, tb), total);
    if (gl_LocalInvocationID.x == 0u) {
        // The slot's counts and end were last read by the writes of slices slice - 4 and slice - 3.
        if (slice >= SL_RING) {
            while (!sliceWritten(slice - SL_RING)) {}
            while (!sliceWritten(slice - SL_RING + 1u)) {}
        }
        sl[countAt(unit)] = total;
        memoryBarrierBuffer();  // the count before the tally that says it is there
        uint done = atomicAdd(sl[SL_COUNTED + slice % SL_RING], 1u) + 1u;
        memoryBarrierBuffer();  // and, in the workgroup that completes the slice, before it reads them
        sCompletes = done == SLICE * (slice / SL_RING) + sliceLen(slice);
    }
    barrier();
    if (sCompletes) scanSlice(slice);
}

// Step 3 for one unit: from its slice's start plus the scanned counts before it, tile by tile. Must be
// reached by the whole workgroup.
void writeTask(uint unit) {
    uint slice = unit / SLICE;
    if (gl_LocalInvocationID.x == 0u) {
        waitSliceEnd(slice);
        uint start = slice > 0u ? waitSliceEnd(slice - 1u) : 0u;
        sTaskBase = start + sl[countAt(unit)];
        atomicAdd(sl[SL_WRITTEN + slice % SL_RING], 1u);  // its reads of the slot are done
    }
    barrier();
    uint running = sTaskBase;
    uint ta = unit * uint(LB_TILES), tb = min(ta + uint(LB_TILES), numTiles());
    for (uint tile = ta; tile < tb; ++tile) running += writeTile(tile, running);
}

// The next task (2 * numUnits() or more: none left). Must be reached by the whole workgroup.
uint takeTask() {
    barrier();  // every thread has read sTask, sTaskBase and sCompletes of the previous task
    if (gl_LocalInvocationID.x == 0u) sTask = atomicAdd(sl[0], 1u);
    barrier();
    return sTask;
}

void slicedPass() {
    for (uint k = takeTask(); k < 2u * numUnits(); k = takeTask()) {
        bool writes;
        uint unit = taskUnit(k, writes);
        if (writes) {
            writeTask(unit);
        } else {
            countTask(unit);
        }
    }
}
#endif

#if SINGLE_PASS && SLICE_UNITS == 0 && LB_TILES == 1
// One tile per unit: each tile looks back as soon as it knows its own total.
uint tileStart(uint tile, uint tileTotal, uint running) { return unitStart(tile, tileTotal); }
#define FIRST_TILE(t0) takeTile()
#define NEXT_TILE(tile) takeTile()
#define END_TILE(t1) numTiles()
#else
// Paper I (and a single pass's unit of LB_TILES tiles): the workgroup walks its own chunk, carrying the
// running total.
uint tileStart(uint tile, uint tileTotal, uint running) { return running; }
#define FIRST_TILE(t0) (t0)
#define NEXT_TILE(tile) ((tile) + 1u)
#define END_TILE(t1) (t1)
#endif

#if STRIPED
// The uvec4 at striped position (j, t) of the tile at `first`; past uN its words are 0.
#define LOAD_STRIPED(dst, buf4, buf, first)                                                                \
    if ((first) + uint(TILE) <= uN) {                                                                      \
        for (uint j = 0u; j < ROWS; ++j) dst[j] = buf4[((first) >> 2) + j * WG + gl_LocalInvocationID.x]; \
    } else {                                                                                               \
        for (uint j = 0u; j < ROWS; ++j) {                                                                 \
            uint i = (first) + 4u * (j * WG + gl_LocalInvocationID.x);                                     \
            dst[j] = uvec4(i < uN ? buf[i] : 0u, i + 1u < uN ? buf[i + 1u] : 0u,                           \
                           i + 2u < uN ? buf[i + 2u] : 0u, i + 3u < uN ? buf[i + 3u] : 0u);                \
        }                                                                                                  \
    }

// 1 where element (j, t, c) of the tile at `first` exists.
uvec4 inRange4(uint first, uint j) {
    uint i = first + 4u * (j * WG + gl_LocalInvocationID.x);
    return uvec4(lessThan(uvec4(i) + uvec4(0u, 1u, 2u, 3u), uvec4(uN)));
}

// The tile's elements are in input order row by row (j), then by thread, then by component; c[j] is
// this thread's count (or sum) in row j. off[j] becomes the tile-relative start of this thread's part
// of row j: each subgroup scans its rows, and subgroup 0 scans the ROWS x gl_NumSubgroups row totals.
// Returns the tile's total. Must be reached by the whole workgroup.
shared uint sRows[ROWS * (WG / 16)];
shared uint sRowsTotal;
uint stripedOffsets(uint c[ROWS], out uint off[ROWS], out uint rowStart[ROWS]) {
#if USE_SUBGROUP
    uint w = gl_SubgroupID, nw = gl_NumSubgroups;
    barrier();  // the previous tile's readers of sRows are done
    for (uint j = 0u; j < ROWS; ++j) {
        off[j] = subgroupExclusiveAdd(c[j]);
        uint total = subgroupAdd(c[j]);
        if (subgroupElect()) sRows[j * nw + w] = total;
    }
    barrier();
    if (w == 0u) {
        uint carry = 0u;
        for (uint b = 0u; b < ROWS * nw; b += gl_SubgroupSize) {
            uint i = b + gl_SubgroupInvocationID;
            uint v = i < ROWS * nw ? sRows[i] : 0u;
            uint e = subgroupExclusiveAdd(v);
            if (i < ROWS * nw) sRows[i] = carry + e;
            carry += subgroupAdd(v);
        }
        if (subgroupElect()) sRowsTotal = carry;
    }
    barrier();
    for (uint j = 0u; j < ROWS; ++j) {
        off[j] += sRows[j * nw + w];
        rowStart[j] = sRows[j * nw];
    }
    return sRowsTotal;
#else
    // One workgroup scan per row (its first barrier also ends the previous tile's reads).
    uint rowBase = 0u;
    for (uint j = 0u; j < ROWS; ++j) {
        uint total;
        off[j] = blockExclusiveScan(c[j], total) + rowBase;
        rowStart[j] = rowBase;
        rowBase += total;
    }
    return rowBase;
#endif
}
#endif

// This thread's count of valid elements (or sum) over tiles [t0, t1): step 1's work, and in the single
// pass a look-back unit's first walk.
uint tilesCount(uint t0, uint t1) {
    uint acc = 0u;
    for (uint tile = t0; tile < t1; ++tile) {
        uint p[ITEMS];
        loadPred(tile * TILE, p);
        for (uint j = 0u; j < ITEMS; ++j) acc += p[j];
    }
    return acc;
}

#if SINGLE_PASS
// The count (or sum) over tiles [ta, tb): a look-back unit's total, for every thread. Must be reached
// by the whole workgroup.
uint unitTotal(uint ta, uint tb) {
    uint total;
    blockExclusiveScan(tilesCount(ta, tb), total);
    return total;
}
#endif

// ===================================================================================================
#if KERNEL == KERNEL_REDUCE
// Step 1: partials[g] = sum (or count of valid elements) over chunk g.
void main() {
    uint g = gl_WorkGroupID.x;
    uint t0 = g * uChunkTiles;
    uint t1 = min(t0 + uChunkTiles, numTiles());
    uint acc = tilesCount(t0, t1);
    uint total;
    blockExclusiveScan(acc, total);
    if (gl_LocalInvocationID.x == 0u) partials[g] = total;
}

// ===================================================================================================
#elif KERNEL == KERNEL_SCAN
// Steps 2 and 3 of the scan: chunk g is scanned tile by tile, carrying the running sum; partials[g]
// (the scanned chunk totals) is the chunk's start. With P = 1 and the partials buffer bound as input
// and output this is step 2 itself: each thread reads its items before it overwrites them. With
// MODE_CARRY step 2 starts from the total it wrote for the slice before, so step 3's chunk starts, and
// the new total, count from the start of the whole input (every thread reads it before the loop's
// barriers, thread 0 overwrites it after them).
// Tiles are striped: a thread writes back the uvec4s it read, so stores are as coalesced as the loads.
// (A blocked layout, each thread on ITEMS consecutive words, needed the tile staged in shared memory:
// its stores, 16 words apart from the neighbour's, ran at two thirds of a copy's bandwidth on an H100.)
// Scans tile `tile` from `running` (with fromEnd: up to `running`, its end) and returns its total. Must
// be reached by the whole workgroup.
uint scanTile(uint tile, uint running, bool inclusive, bool fromEnd) {
    uint t = gl_LocalInvocationID.x;
    uint first = tile * TILE;
    uvec4 x[ROWS];
    LOAD_STRIPED(x, inKeys4, inKeys, first)
    uint c[ROWS], off[ROWS], rowStart[ROWS];
    for (uint j = 0u; j < ROWS; ++j) c[j] = x[j].x + x[j].y + x[j].z + x[j].w;
    uint tileTotal = stripedOffsets(c, off, rowStart);
    uint base = fromEnd ? running - tileTotal : tileStart(tile, tileTotal, running);
    bool full = first + uint(TILE) <= uN;
    for (uint j = 0u; j < ROWS; ++j) {
        uvec4 v = x[j];
        uint s = base + off[j];
        uvec4 o = uvec4(s, s + v.x, s + v.x + v.y, s + v.x + v.y + v.z);
        if (inclusive) o += v;
        uint q = (first >> 2) + j * WG + t;
        if (full) {
            outKeys4[q] = o;
        } else {
            for (uint e = 0u; e < 4u; ++e)
                if (4u * q + e < uN) outKeys[4u * q + e] = o[e];
        }
    }
    return tileTotal;
}

#if SINGLE_PASS && SLICE_UNITS > 0
uint writeTile(uint tile, uint start) { return scanTile(tile, start, (uMode & MODE_INCLUSIVE) != 0u, false); }
#endif

void main() {
    uint g = gl_WorkGroupID.x;
    uint t0 = g * uChunkTiles;
    uint t1 = min(t0 + uChunkTiles, numTiles());
    uint running = (uMode & MODE_SUM_BASE) != 0u ? chunkStartFromCounts(g)
                   : (uMode & MODE_ADD_BASE) != 0u ? partials[g]
                   : (uMode & MODE_CARRY) != 0u    ? partials[uCarryIndex]
                                                   : 0u;
    bool inclusive = (uMode & MODE_INCLUSIVE) != 0u;
    // Each thread writes the vectors it read, so the in-place step 2 stays correct.
#if SINGLE_PASS && SLICE_UNITS > 0
    slicedPass();
#elif SINGLE_PASS && LB_TILES > 1
    for (uint unit = takeTile(); unit < numUnits(); unit = takeTile()) {
        uint ta = unit * uint(LB_TILES), tb = min(ta + uint(LB_TILES), numTiles());
        running = unitStart(unit, unitTotal(ta, tb));
        for (uint tile = ta; tile < tb; ++tile) running += scanTile(tile, running, inclusive, false);
    }
#else
    // (Steps only: in the single pass, tiles start from their look-back.)
    if (SINGLE_PASS == 0 && (uMode & MODE_FROM_END) != 0u) {
        uint end = running + partials[g];
        running = end;
        for (uint tile = t1; tile > t0; --tile) end -= scanTile(tile - 1u, end, inclusive, true);
    } else {
        for (uint tile = FIRST_TILE(t0); tile < END_TILE(t1); tile = NEXT_TILE(tile))
            running += scanTile(tile, running, inclusive, false);
    }
#endif
    if ((uMode & MODE_WRITE_TOTAL) != 0u && g == uNumGroups - 1u && gl_LocalInvocationID.x == 0u)
        partials[uTotalIndex] = running;
}

// ===================================================================================================
#elif KERNEL == KERNEL_SPLIT
// Step 3 of compaction (SPLIT_WRITE_INVALID 0, striped tiles) and of the 2-way split (1). Compaction
// stages one row of kept elements at a time in shared memory, the split a whole tile (valid first, then
// invalid, each in input order); either way the stores go out with consecutive threads on consecutive
// addresses, so they coalesce even at 50 % kept.
#if STRIPED
#if HAS_VALUES
#error "compaction carries keys only (GpuPrimitives::compact)"
#endif
shared uint sRowK[4 * WG];

// Compacts tile `tile` to the output from `validBefore` (with fromEnd: up to it) and returns its count
// of kept elements. Row j's kept elements are consecutive in the output, from start + rowStart[j]. Must
// be reached by the whole workgroup.
uint compactTile(uint tile, uint validBefore, bool fromEnd) {
    uint t = gl_LocalInvocationID.x;
    uint first = tile * TILE;
    uvec4 x[ROWS], keep[ROWS];
    LOAD_STRIPED(x, inKeys4, inKeys, first)
#if PRED == PRED_FLAGS
    LOAD_STRIPED(keep, flags4, flags, first)
    for (uint j = 0u; j < ROWS; ++j) keep[j] = uvec4(notEqual(keep[j], uvec4(0u))) & inRange4(first, j);
#else
    // (compaction keeps flagged or non-zero keys; the bit predicate is the 2-way split's, below)
    for (uint j = 0u; j < ROWS; ++j) keep[j] = uvec4(notEqual(x[j], uvec4(0u))) & inRange4(first, j);
#endif
    uint c[ROWS], off[ROWS], rowStart[ROWS];
    for (uint j = 0u; j < ROWS; ++j) c[j] = keep[j].x + keep[j].y + keep[j].z + keep[j].w;
    uint tileValid = stripedOffsets(c, off, rowStart);
    uint start = fromEnd ? validBefore - tileValid : tileStart(tile, tileValid, validBefore);
    // Row by row, the kept elements go out through shared memory, consecutive threads on consecutive
    // words.
    for (uint j = 0u; j < ROWS; ++j) {
        uint at = off[j] - rowStart[j];
        for (uint e = 0u; e < 4u; ++e) {
            if (keep[j][e] != 0u) {
                sRowK[at] = x[j][e];
                ++at;
            }
        }
        barrier();
        uint rowCount = (j + 1u < ROWS ? rowStart[j + 1u] : tileValid) - rowStart[j];
        uint dst = start + rowStart[j];
        for (uint q = t; q < rowCount; q += WG) outKeys[dst + q] = sRowK[q];
        // Row j + 1 is staged over row j's words, so their readers must be done first. After the last
        // row the next tile's stripedOffsets passes a barrier before anything is staged again.
        if (j + 1u < ROWS) barrier();
    }
    return tileValid;
}
#if SINGLE_PASS && SLICE_UNITS > 0
uint writeTile(uint tile, uint start) { return compactTile(tile, start, false); }
#endif
#else
shared uint sStageK[TILE];
#if HAS_VALUES
shared uint sStageV[TILE];
#endif
#endif
void main() {
    uint g = gl_WorkGroupID.x;
    uint t = gl_LocalInvocationID.x;
    uint t0 = g * uChunkTiles;
    uint t1 = min(t0 + uChunkTiles, numTiles());
#if SINGLE_PASS
    uint validBefore = 0u;  // (each unit's start comes from its look-back)
#else
    uint validBefore = (uMode & MODE_SUM_BASE) != 0u ? chunkStartFromCounts(g) : partials[g];
#endif
#if SPLIT_WRITE_INVALID
    // The split runs in one slice, steps 1-3 apart: validBefore counts from this input's start.
    uint invalidBefore = min(t0 * TILE, uN) - validBefore;
    uint totalValid = partials[uTotalIndex];
#endif
#if STRIPED
#if SINGLE_PASS && SLICE_UNITS > 0
    slicedPass();
#elif SINGLE_PASS && LB_TILES > 1
    for (uint unit = takeTile(); unit < numUnits(); unit = takeTile()) {
        uint ta = unit * uint(LB_TILES), tb = min(ta + uint(LB_TILES), numTiles());
        validBefore = unitStart(unit, unitTotal(ta, tb));
        for (uint tile = ta; tile < tb; ++tile) validBefore += compactTile(tile, validBefore, false);
    }
#else
    // (Steps only: in the single pass, tiles start from their look-back.)
    if (SINGLE_PASS == 0 && (uMode & MODE_FROM_END) != 0u) {
        uint end = validBefore + partials[g];
        validBefore = end;
        for (uint tile = t1; tile > t0; --tile) end -= compactTile(tile - 1u, end, true);
    } else {
        for (uint tile = FIRST_TILE(t0); tile < END_TILE(t1); tile = NEXT_TILE(tile))
            validBefore += compactTile(tile, validBefore, false);
    }
#endif
#else
    // The 2-way split (SPLIT_WRITE_INVALID): the invalid elements go after all the valid ones.
    for (uint tile = FIRST_TILE(t0); tile < END_TILE(t1); tile = NEXT_TILE(tile)) {
        uint first = tile * TILE;
        uint k[ITEMS];
        loadKeys(first, k, 0u);
#if HAS_VALUES
        uint v[ITEMS];
        loadVals(first, v);
#endif
        uint p[ITEMS];
#if PRED == PRED_FLAGS
        loadPred(first, p);
#else
        // Same predicate as loadPred, on the keys already in registers.
        uint i0 = first + t * ITEMS;
        for (uint j = 0u; j < ITEMS; ++j) {
            bool inRange = i0 + j < uN;
            p[j] = (inRange && ((k[j] >> uShift) & 1u) == 0u) ? 1u : 0u;
        }
#endif
        uint c = 0u;
        for (uint j = 0u; j < ITEMS; ++j) c += p[j];
        uint tileValid;
        uint rank = blockExclusiveScan(c, tileValid);  // its barriers also end the previous tile's reads
        uint start = tileStart(tile, tileValid, validBefore);
        uint tileCount = min(uint(TILE), uN - first);
        for (uint j = 0u; j < ITEMS; ++j) {
            uint item = t * ITEMS + j;
            if (p[j] != 0u) {
                sStageK[rank] = k[j];
#if HAS_VALUES
                sStageV[rank] = v[j];
#endif
                ++rank;
            }
            else if (item < tileCount) {
                // invalid rank = items before this one minus the valid ones among them
                uint at = tileValid + item - rank;
                sStageK[at] = k[j];
#if HAS_VALUES
                sStageV[at] = v[j];
#endif
            }
        }
        barrier();
        for (uint q = t; q < tileCount; q += WG) {
            uint dst = q < tileValid ? start + q : totalValid + invalidBefore + (q - tileValid);
            outKeys[dst] = sStageK[q];
#if HAS_VALUES
            outVals[dst] = sStageV[q];
#endif
        }
        validBefore += tileValid;
        invalidBefore += tileCount - tileValid;
    }
#endif
    // Folded compaction: the last chunk ends at the total kept so far.
    if ((uMode & MODE_WRITE_TOTAL) != 0u && g == uNumGroups - 1u && gl_LocalInvocationID.x == 0u)
        partials[uTotalIndex] = validBefore;
}

// ===================================================================================================
#elif KERNEL == KERNEL_RADIX_COUNT
// Step 1 of one radix pass (the multi-way split generalising the 2-way split): the digit histogram of
// chunk g, written digit-major (partials[d * P + g]) so that one exclusive scan of it gives every
// (digit, workgroup) pair its first output slot.
#define RADIX 256
shared uint sHist[RADIX];
void main() {
    uint g = gl_WorkGroupID.x;
    uint t = gl_LocalInvocationID.x;
    uint t0 = g * uChunkTiles;
    uint t1 = min(t0 + uChunkTiles, numTiles());
    uint mask = (1u << uDigitBits) - 1u;
    for (uint d = t; d < RADIX; d += WG) sHist[d] = 0u;
    barrier();
    for (uint tile = t0; tile < t1; ++tile) {
        uint k[ITEMS];
        loadKeys(tile * TILE, k, 0u);
        uint i0 = tile * TILE + t * ITEMS;
        // Runs of one digit are added at once: nearly sorted or low-entropy keys would otherwise put
        // every thread's atomics on the same shared word.
        uint last = 0xffffffffu, run = 0u;
        for (uint j = 0u; j < ITEMS; ++j) {
            if (i0 + j < uN) {
                uint d = (k[j] >> uShift) & mask;
                if (d != last) {
                    if (run != 0u) atomicAdd(sHist[last], run);
                    last = d;
                    run = 0u;
                }
                ++run;
            }
        }
        if (run != 0u) atomicAdd(sHist[last], run);
    }
    barrier();
    uint digits = 1u << uDigitBits;
    for (uint d = t; d < digits; d += WG) partials[d * uNumGroups + g] = sHist[d];
}

// ===================================================================================================
#elif KERNEL == KERNEL_RADIX_SCATTER
// Step 3 of one radix pass. Each tile is sorted by the digit in shared memory with stable 4-bit
// ranking rounds (per-thread 8-bit counters packed in a uvec4, one 16 x WG scan in digit-major order:
// the classic rank of a block radix sort), then written out: element q of the sorted tile goes to
// base[d] + (q - tileStart[d]), so each digit's run is a consecutive, coalesced store.
#define RADIX 256
#define HIST (16 * WG)
#define PADDED(e) ((e) + ((e) >> 5))  // one pad word per 32 keeps the column walk free of bank conflicts
#define HIST_WORDS (HIST + HIST / 32)
#if HAS_VALUES
#define STAGE_WORDS (2 * TILE)
#else
#define STAGE_WORDS TILE
#endif
#define SMEM_WORDS (HIST_WORDS > STAGE_WORDS ? HIST_WORDS : STAGE_WORDS)
shared uint sMem[SMEM_WORDS];  // the rank histogram and the staged tile, never live at once
shared uint sBase[RADIX];      // next output slot of each digit for this workgroup
shared uint sStart[RADIX];     // first slot of each digit in the sorted tile

// ranks[j] = position of item j in the tile stably sorted by the 4-bit digit (key >> shift) & mask.
void rank16(uint k[ITEMS], uint shift, uint mask, out uint ranks[ITEMS]) {
    uint t = gl_LocalInvocationID.x;
    uvec4 c = uvec4(0u);  // 16 counters of 8 bits: ITEMS <= 255
    for (uint j = 0u; j < ITEMS; ++j) {
        uint d = (k[j] >> shift) & mask;
        uint w = d >> 2u, sh = (d & 3u) * 8u;
        uint cur = c[w];
        ranks[j] = (cur >> sh) & 255u;
        c[w] = cur + (1u << sh);
    }
    barrier();  // sMem may still hold a staged tile being read
    for (uint d = 0u; d < 16u; ++d) sMem[PADDED(d * WG + t)] = (c[d >> 2u] >> ((d & 3u) * 8u)) & 255u;
    barrier();
    uint local[16];
    uint s = 0u;
    for (uint i = 0u; i < 16u; ++i) {
        local[i] = sMem[PADDED(t * 16u + i)];
        s += local[i];
    }
    uint total;
    uint prefix = blockExclusiveScan(s, total);
    for (uint i = 0u; i < 16u; ++i) {
        sMem[PADDED(t * 16u + i)] = prefix;
        prefix += local[i];
    }
    barrier();
    for (uint j = 0u; j < ITEMS; ++j) {
        uint d = (k[j] >> shift) & mask;
        ranks[j] += sMem[PADDED(d * WG + t)];
    }
}

void main() {
    uint g = gl_WorkGroupID.x;
    uint t = gl_LocalInvocationID.x;
    uint t0 = g * uChunkTiles;
    uint t1 = min(t0 + uChunkTiles, numTiles());
    uint digits = 1u << uDigitBits;
    uint mask = digits - 1u;
    uint loBits = min(uDigitBits, 4u);
    for (uint d = t; d < digits; d += WG) sBase[d] = partials[d * uNumGroups + g];
    for (uint tile = t0; tile < t1; ++tile) {
        uint first = tile * TILE;
        uint tileCount = min(uint(TILE), uN - first);
        uint k[ITEMS];
        // Padding keys have every bit set: they rank after all real keys in every round.
        loadKeys(first, k, 0xffffffffu);
#if HAS_VALUES
        uint v[ITEMS];
        loadVals(first, v);
#endif
        uint ranks[ITEMS];
        rank16(k, uShift, (1u << loBits) - 1u, ranks);
        if (uDigitBits > 4u) {
            // Second round on the high nibble, in the order of the first (stable LSD inside the tile).
            barrier();
            for (uint j = 0u; j < ITEMS; ++j) {
                sMem[ranks[j]] = k[j];
#if HAS_VALUES
                sMem[TILE + ranks[j]] = v[j];
#endif
            }
            barrier();
            for (uint j = 0u; j < ITEMS; ++j) {
                k[j] = sMem[t * ITEMS + j];
#if HAS_VALUES
                v[j] = sMem[TILE + t * ITEMS + j];
#endif
            }
            rank16(k, uShift + 4u, (1u << (uDigitBits - 4u)) - 1u, ranks);
        }
        barrier();
        for (uint j = 0u; j < ITEMS; ++j) {
            sMem[ranks[j]] = k[j];
#if HAS_VALUES
            sMem[TILE + ranks[j]] = v[j];
#endif
        }
        barrier();
        // Digit runs of the sorted tile: their starts here, their lengths when the bases advance.
        uint dq[ITEMS];
        uint endMask = 0u;
        for (uint j = 0u; j < ITEMS; ++j) {
            uint q = j * WG + t;
            dq[j] = 0u;
            if (q < tileCount) {
                uint d = (sMem[q] >> uShift) & mask;
                dq[j] = d;
                if (q == 0u || ((sMem[q - 1u] >> uShift) & mask) != d) sStart[d] = q;
                if (q + 1u == tileCount || ((sMem[q + 1u] >> uShift) & mask) != d) endMask |= 1u << j;
            }
        }
        barrier();
        for (uint j = 0u; j < ITEMS; ++j) {
            uint q = j * WG + t;
            if (q < tileCount) {
                uint dst = sBase[dq[j]] + q - sStart[dq[j]];
                outKeys[dst] = sMem[q];
#if HAS_VALUES
                outVals[dst] = sMem[TILE + q];
#endif
            }
        }
        barrier();
        for (uint j = 0u; j < ITEMS; ++j) {
            if ((endMask & (1u << j)) != 0u) {
                uint q = j * WG + t;
                sBase[dq[j]] += q + 1u - sStart[dq[j]];
            }
        }
    }
}

// ===================================================================================================
#elif KERNEL == KERNEL_RADIX_MULTISPLIT
// Step 3 of one radix pass, ranked by warp-level multi-split instead of KERNEL_RADIX_SCATTER's 4-bit
// rounds: one pass over the tile ranks all 8 digit bits at once. Warp w owns the tile's w-th run of
// LANES * ITEMS keys, and its lane l holds items j * LANES + l of that run ("warp-striped"), so the
// order (warp, item, lane) is input order. For item j, the lanes holding the same digit find each other
// (one ballot per digit bit), and a key's rank in its warp is the count of its digit in the warp's
// earlier items (per-warp counters in shared memory: the group's lowest lane adds the group's size with
// one atomic and hands the old count to the others by shuffle) plus the same-digit lanes below it. A
// scan of the per-warp counts, warp-major inside each digit and then over digits, turns that into the
// key's rank in the tile, stably. Without subgroups the same code runs on 32-thread "warps" of the
// workgroup, the lane exchange done in shared memory.
#define RADIX 256
#ifndef LANES
#define LANES 32
#endif
#if MATCH_SUBGROUP && !USE_SUBGROUP
#error "MATCH_SUBGROUP needs USE_SUBGROUP"
#endif
#if (WG % LANES) != 0 || LANES > 32 || (RADIX % WG) != 0
#error "LANES must divide WG and be <= 32 (one ballot word); WG must divide RADIX"
#endif
#define WARPS (WG / LANES)
#define WARP_KEYS (LANES * ITEMS)
#define DIGITS_PER_THREAD (RADIX / WG)
#if HAS_VALUES
#define STAGE_WORDS (2 * TILE)
#else
#define STAGE_WORDS TILE
#endif
shared uint sHist[WARPS * RADIX];  // per warp: digit counts of its earlier items, then its offsets
shared uint sStage[STAGE_WORDS];   // the tile sorted by digit (keys, then values)
shared uint sBase[RADIX];          // next output slot of each digit for this workgroup
shared uint sShift[RADIX];         // output slot - tile slot for each digit of this tile

#if MATCH_SUBGROUP
uint warpId() { return gl_SubgroupID; }
uint laneId() { return gl_SubgroupInvocationID; }
#else
uint warpId() { return gl_LocalInvocationID.x / LANES; }
uint laneId() { return gl_LocalInvocationID.x % LANES; }
#endif

// ranks[j] = position of item j in the tile stably sorted by the digit (key >> uShift) & mask. sHist is
// zero on entry (and left for the caller to clear); sShift holds each digit's output slot minus its first
// slot in the sorted tile, and sBase has advanced past the tile.
void rankTile(uint k[ITEMS], uint mask, out uint ranks[ITEMS]) {
    uint t = gl_LocalInvocationID.x;
    uint lane = laneId();
    uint hist = warpId() * RADIX;
    uint below = (1u << lane) - 1u;
    for (uint j = 0u; j < ITEMS; ++j) {
        uint d = (k[j] >> uShift) & mask;
#if MATCH_SUBGROUP
        // The lanes of this warp holding digit d. (GL_NV_shader_subgroup_partitioned's subgroupPartitionNV
        // gives the same mask in one call, but the sort took 10 % longer on an H100: README.)
        uint peers = LANES == 32 ? 0xffffffffu : (1u << LANES) - 1u;
        for (uint b = 0u; b < uDigitBits; ++b) {
            bool set = ((d >> b) & 1u) != 0u;
            uint ballot = subgroupBallot(set).x;
            peers &= set ? ballot : ~ballot;
        }
        // The group's lowest lane advances the counter and hands the old count to the others. (Every
        // lane reading it, then the lowest storing it between two subgroupBarrier()s: the sort took 2.3x
        // as long on an H100.) The shuffle also keeps the next item's atomics behind this one's.
        uint leader = uint(findLSB(peers));
        uint old = 0u;
        if (lane == leader) old = atomicAdd(sHist[hist + d], uint(bitCount(peers)));
        uint before = subgroupShuffle(old, leader);
#else
        // The lane exchange in shared memory (sScanA is free outside blockExclusiveScan). The first
        // barrier also orders the previous item's counter stores before this item's reads.
        barrier();
        sScanA[t] = d;
        uint before = sHist[hist + d];
        barrier();
        uint peers = 0u;
        uint first = t - lane;
        for (uint l = 0u; l < LANES; ++l) peers |= (sScanA[first + l] == d ? 1u : 0u) << l;
        if ((peers & below) == 0u) sHist[hist + d] = before + uint(bitCount(peers));
#endif
        ranks[j] = before + uint(bitCount(peers & below));
    }
    barrier();
    // Digit d's count in warp w becomes the count in warps before w (each thread walks its own digits
    // down the warps), then the digits' totals are scanned into their first slots in the sorted tile.
    uint digitCount[DIGITS_PER_THREAD];
    uint sum = 0u;
    for (uint i = 0u; i < DIGITS_PER_THREAD; ++i) {
        uint d = t * DIGITS_PER_THREAD + i;
        uint c = 0u;
        for (uint w = 0u; w < WARPS; ++w) {
            uint x = sHist[w * RADIX + d];
            sHist[w * RADIX + d] = c;
            c += x;
        }
        digitCount[i] = c;
        sum += c;
    }
    uint total;
    uint start = blockExclusiveScan(sum, total);
    for (uint i = 0u; i < DIGITS_PER_THREAD; ++i) {
        uint d = t * DIGITS_PER_THREAD + i;
        // Warp w's offset for d: the digit's first slot in the tile plus its count in the warps before.
        for (uint w = 0u; w < WARPS; ++w) sHist[w * RADIX + d] += start;
        sShift[d] = sBase[d] - start;
        sBase[d] += digitCount[i];
        start += digitCount[i];
    }
    barrier();
    for (uint j = 0u; j < ITEMS; ++j) ranks[j] += sHist[hist + ((k[j] >> uShift) & mask)];
}

// Warp-striped loads: item j of this thread is element first + warp * WARP_KEYS + j * LANES + lane.
uint stripedIndex(uint first, uint j) { return first + warpId() * WARP_KEYS + j * LANES + laneId(); }

void main() {
    uint g = gl_WorkGroupID.x;
    uint t = gl_LocalInvocationID.x;
    uint t0 = g * uChunkTiles;
    uint t1 = min(t0 + uChunkTiles, numTiles());
    uint digits = 1u << uDigitBits;
    uint mask = digits - 1u;
    for (uint d = t; d < RADIX; d += WG) sBase[d] = d < digits ? partials[d * uNumGroups + g] : 0u;
    for (uint i = t; i < WARPS * RADIX; i += WG) sHist[i] = 0u;
    for (uint tile = t0; tile < t1; ++tile) {
        uint first = tile * TILE;
        uint tileCount = min(uint(TILE), uN - first);
        uint k[ITEMS];
#if HAS_VALUES
        uint v[ITEMS];
#endif
        // Padding keys have every bit set: the highest digit, after every real key of it in input order.
        for (uint j = 0u; j < ITEMS; ++j) {
            uint i = stripedIndex(first, j);
            k[j] = i < uN ? inKeys[i] : 0xffffffffu;
#if HAS_VALUES
            v[j] = i < uN ? inVals[i] : 0u;
#endif
        }
        barrier();  // the previous tile's reads of sStage and sShift, and the clearing of sHist, are done
        uint ranks[ITEMS];
        rankTile(k, mask, ranks);
        for (uint j = 0u; j < ITEMS; ++j) {
            sStage[ranks[j]] = k[j];
#if HAS_VALUES
            sStage[TILE + ranks[j]] = v[j];
#endif
        }
        barrier();
        for (uint i = t; i < WARPS * RADIX; i += WG) sHist[i] = 0u;
        // Element q of the sorted tile goes to base[d] + (q - start[d]): each digit's run is a
        // consecutive, coalesced store.
        for (uint j = 0u; j < ITEMS; ++j) {
            uint q = j * WG + t;
            if (q < tileCount) {
                uint key = sStage[q];
                uint dst = sShift[(key >> uShift) & mask] + q;
                outKeys[dst] = key;
#if HAS_VALUES
                outVals[dst] = sStage[TILE + q];
#endif
            }
        }
    }
}

// ===================================================================================================
#elif KERNEL == KERNEL_SEG_REDUCE || KERNEL == KERNEL_SEG_FIXUP
// Segmented reduction (reduce by key) of runs of equal consecutive keys: Paper IV builds its light
// hierarchy from sorted keys with it (thesis §2.1). Step 1 counts segment heads per chunk (KERNEL_REDUCE
// with PRED_HEAD), step 2 scans the counts, step 3 (here) reduces each chunk serially: segments inside
// the chunk are written at once; the piece before the chunk's first head (lead) goes to
// partials[P + 1 + g]; a last segment that runs on into later chunks is finished by KERNEL_SEG_FIXUP.
// partials: [0, P) heads before chunk g, [P] segment count, [P + 1, 2P + 1) lead of chunk g.
#if SEG_OP == 0
#define SEG_IDENTITY 0u
#define SEG_COMBINE(a, b) ((a) + (b))
#define SEG_ATOMIC atomicAdd
#elif SEG_OP == 1
#define SEG_IDENTITY 0xffffffffu
#define SEG_COMBINE(a, b) min(a, b)
#define SEG_ATOMIC atomicMin
#else
#define SEG_IDENTITY 0u
#define SEG_COMBINE(a, b) max(a, b)
#define SEG_ATOMIC atomicMax
#endif
const uint NO_SEGMENT = 0xffffffffu;

#if KERNEL == KERNEL_SEG_REDUCE
shared uint sAcc[TILE + 1];  // local segment s of the tile: 0 = the one running in from before
shared uint sCarry;          // partial value of the segment running out of the previous tile
shared uint sCarrySeg;       // its global index, NO_SEGMENT while it is still the chunk's lead
void main() {
    uint g = gl_WorkGroupID.x;
    uint t = gl_LocalInvocationID.x;
    uint t0 = g * uChunkTiles;
    uint t1 = min(t0 + uChunkTiles, numTiles());
    uint headsBefore = partials[g];
    if (t == 0u) {
        sCarry = SEG_IDENTITY;
        sCarrySeg = NO_SEGMENT;
    }
    for (uint tile = t0; tile < t1; ++tile) {
        uint first = tile * TILE;
        uint k[ITEMS];
        loadKeys(first, k, 0u);
        uint v[ITEMS];
        loadVals(first, v);
        uint i0 = first + t * ITEMS;
        uint prev = (i0 > 0u && i0 <= uN) ? inKeys[i0 - 1u] : ~k[0];
        uint h[ITEMS];
        uint c = 0u;
        for (uint j = 0u; j < ITEMS; ++j) {
            h[j] = (i0 + j < uN && (i0 + j == 0u || k[j] != prev)) ? 1u : 0u;
            prev = k[j];
            c += h[j];
        }
        uint tileHeads;
        uint local = blockExclusiveScan(c, tileHeads);  // barriers: the previous tile's sAcc reads are done
        for (uint s = t; s <= tileHeads; s += WG) sAcc[s] = SEG_IDENTITY;
        barrier();
        // Runs of one segment are combined in registers and flushed with one shared atomic.
        uint runSeg = local, runVal = SEG_IDENTITY;
        bool any = false;
        for (uint j = 0u; j < ITEMS; ++j) {
            if (i0 + j < uN) {
                if (h[j] != 0u) {
                    if (any) SEG_ATOMIC(sAcc[runSeg], runVal);
                    ++local;
                    runSeg = local;
                    runVal = SEG_IDENTITY;
                    outKeys[headsBefore + local - 1u] = k[j];
                }
                runVal = SEG_COMBINE(runVal, v[j]);
                any = true;
            }
        }
        if (any) SEG_ATOMIC(sAcc[runSeg], runVal);
        barrier();
        // Local segments 1 .. tileHeads-1 start and end in this tile: they are done.
        for (uint s = t + 1u; s < tileHeads; s += WG) outVals[headsBefore + s - 1u] = sAcc[s];
        if (t == 0u) {
            uint carry = SEG_COMBINE(sCarry, sAcc[0]);
            if (tileHeads == 0u) {
                sCarry = carry;
            } else {
                if (sCarrySeg == NO_SEGMENT) partials[uNumGroups + 1u + g] = carry;
                else outVals[sCarrySeg] = carry;
                sCarry = sAcc[tileHeads];
                sCarrySeg = headsBefore + tileHeads - 1u;
            }
        }
        headsBefore += tileHeads;
        barrier();
    }
    if (t == 0u) {
        if (sCarrySeg == NO_SEGMENT) partials[uNumGroups + 1u + g] = sCarry;
        else outVals[sCarrySeg] = sCarry;
    }
}
#else
// One thread per chunk that has a head: its last segment may run on through the leads of the next
// chunks, up to (and including) the first chunk that has a head of its own. Serial in P at worst (one
// segment spanning the whole input), which is O(P) work in total, like the rest of the temporary data.
// outVals must be bound read-write here, so it is redeclared.
layout(std430, binding = 6) buffer SegVals { uint segVals[]; };
void main() {
    uint g = gl_GlobalInvocationID.x;
    if (g >= uNumGroups) return;
    uint headsBefore = partials[g];
    uint headsAfter = g + 1u < uNumGroups ? partials[g + 1u] : partials[uNumGroups];
    if (headsAfter == headsBefore) return;  // no head: its content is some other chunk's lead
    uint seg = headsAfter - 1u;
    uint acc = segVals[seg];
    for (uint h = g + 1u; h < uNumGroups; ++h) {
        acc = SEG_COMBINE(acc, partials[uNumGroups + 1u + h]);
        uint hb = partials[h];
        uint ha = h + 1u < uNumGroups ? partials[h + 1u] : partials[uNumGroups];
        if (ha != hb) break;
        // a chunk that starts with a head has an identity lead and always has a head: loop ended above
    }
    segVals[seg] = acc;
}
#endif
#endif

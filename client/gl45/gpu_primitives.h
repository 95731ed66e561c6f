#pragma once
// GPU parallel primitives on desktop GL 4.5 compute, after Paper I (thesis §2, §2.1): stream compaction,
// stream split, exclusive/inclusive scan, segmented reduction (reduce by key) and an LSD radix sort
// built on a multi-way split. Every operation follows Paper I's three steps: each workgroup counts its
// own contiguous chunk serially, one small scan runs over the P per-workgroup totals, then each
// workgroup writes its chunk. Temporary storage is O(P) (P = workgroups, about a thousand), not O(N),
// except for the radix sort's second key/value buffer; every output keeps input order (stable).
//
// All buffers hold u32 elements, tightly packed from offset 0. Input and output buffers must hold at
// least n elements; the call checks and logs an error (doing nothing) when one is too small. Input and
// output must be different buffers. Calls are ordinary GL commands on the current context: they are
// queued, not waited for, except those that return a count (they read it back and so wait). Buffers
// written by a call are ready for any later GL command that reads them as SSBOs or through
// glGetBufferSubData / glCopyBufferSubData / mapping (the call ends with the matching barriers).
//
//   std::string error;
//   auto prims = GpuPrimitives::create(error);       // a GL 4.3+ context must be current
//   prims->exclusiveScan(in, out, n);
//   uint32_t kept = prims->compact(in, out, n);      // keeps in[i] != 0
//   prims->radixSort(keys, &values, n);              // in place, 32-bit keys
#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "client/gl/gl_objects.h"

namespace lw::gl45 {

// How a radix pass ranks each tile's keys by their digit (primitives.comp).
enum class RadixRanking {
    // The multi-split where subgroups carry it (ballots and shuffles, at most 32 lanes), else the rounds.
    Auto,
    // Warp-level multi-split: the lanes of a warp holding the same digit find each other with one ballot
    // per digit bit, and per-warp digit counters give every key its stable rank in one walk over the
    // tile, all 8 bits at once (KERNEL_RADIX_MULTISPLIT). Without subgroups its lanes are 32 threads
    // exchanging digits through shared memory: the same ranks, 1.4x the time of the rounds on llvmpipe.
    MultiSplit,
    // The 4-bit ranking rounds of a block radix sort: per-thread counters and a 16 x 256 scan, twice per
    // 8-bit digit (KERNEL_RADIX_SCATTER).
    Rounds,
};

struct PrimitivesOptions {
    // P, the most workgroups (chunks) one pass uses; 0 picks it from the GPU (8 per SM where
    // GL_NV_shader_thread_group tells the SM count, else 1024).
    uint32_t maxWorkgroups = 0;
    // Elements per thread per tile (multiple of 4, <= 32); 0 picks 8 (faster than 16 on an H100, README
    // "Tile size").
    uint32_t itemsPerThread = 0;
    // Digit width of one radix pass: 8 (4 passes for 32-bit keys) or 4 (8 passes).
    uint32_t radixBitsPerPass = 8;
    // Take the shared-memory workgroup scan even where subgroup arithmetic exists (tests both paths).
    bool forceSharedMemory = false;
    // Scan and compaction walk inputs longer than this in consecutive slices of this many elements
    // (rounded down to whole tiles), the three steps once per slice with the running total carried in
    // the O(P) partials, so that step 3 could re-read a slice from L2. On an H100 slower at every size
    // measured, as each slice pays its dispatches again (README), so 0: one slice.
    uint32_t sliceElements = 0;
    // Scan and compaction fold step 2 into step 3: each workgroup adds up the chunk counts before its own
    // (at most P words) instead of one workgroup scanning them in a dispatch of its own, so a slice takes
    // two dispatches instead of three (the radix sort's scan of its digit counts included). The split and
    // reduceByKey keep three: the split's rejected elements start after the whole input's kept count.
    // On an H100 one dispatch and barrier fewer saved 0.0046 ms at 2^22 (compaction 0.0331 -> 0.0285 ms)
    // and 0.0074 ms at 2^25 (0.1535 -> 0.1461; README); off: the three steps of Paper I as written.
    bool foldChunkScan = true;
    // With foldChunkScan, step 3 walks each chunk from its last tile back to its first, from the chunk's
    // end (its start plus its count), so that the tiles step 1 read last, still in L2, are read again
    // first (primitives.comp, MODE_FROM_END). Same results, in the same places. Never slower where
    // timed, but at 2^28 only 0.2-1 % faster (2-3 % at 2^26: README, "Step 3 from each chunk's end"),
    // so off.
    bool foldFromChunkEnd = false;
    // Scan and compaction in one dispatch that reads the input once: tiles are taken in order and each
    // finds its start by decoupled look-back at the totals its predecessors published, in O(P) words
    // reused round by round (primitives.comp, SINGLE_PASS). Not Paper I's chunk walk: it relies on
    // workgroups that have started to run on while others wait for them: NVIDIA's GL does, llvmpipe only
    // with LP_NUM_THREADS=1 (elsewhere on llvmpipe the steps run instead). Overrides sliceElements and
    // foldChunkScan for scan and compaction. Off: on an H100, with look-back units of 8 tiles, its
    // compaction took 1.03x (2^25) to 1.12x (2^27) the time of the folded steps and 2x at 2^22, its scan
    // 1.02x to 1.15x (README, "Look-back units"), its look-back's waits costing more than the second
    // read saves. Needs GL_ARB_gpu_shader_int64 (its look-back words are 64-bit), else the steps run.
    bool singlePass = false;
    // Tiles per look-back unit of the single pass (1 to 64): a workgroup counts its unit's tiles, looks
    // back once for the unit's start, then walks the tiles again, their second read meant to come from
    // L2 (primitives.comp, LB_TILES). 1: each tile looks back for itself, held in registers meanwhile,
    // so the input is read once; on an H100 2.4x slower at 2^27 than units of 8 (README).
    uint32_t singlePassUnitTiles = 8;
    // 0: the single pass looks back (above). Else (16 to 8192, a multiple of singlePassUnitTiles) it runs
    // Paper I's three steps slice by slice in its one dispatch instead: the counts of one slice of this
    // many tiles, a unit (singlePassUnitTiles) per task, then the writes of the slice before, whose input
    // is meant to be still in L2, so the input again comes from DRAM about once, with no wait from tile
    // to tile (primitives.comp, SLICE_UNITS). 4 words of temporary storage per unit of a slice. Needs
    // singlePass (refused without it). On an H200 no faster than the steps at 2^26 and 1.2x to 1.35x
    // slower at 2^27, at every slice and unit size tried (README, "The steps by slices").
    uint32_t singlePassSliceTiles = 0;
    // On an H100 at 2^28 keys the multi-split sorted in 12.7 ms, the rounds in 23.6 (README).
    RadixRanking radixRanking = RadixRanking::Auto;
    // Elements per thread per tile of the radix passes (multiple of 4, <= 32) and their most workgroups;
    // 0 picks, with the subgroup multi-split, 12 and 4 * maxWorkgroups (tiles of 3,072 keys; 4,224
    // workgroups on an H100), which sorted 2^28 keys in 12.7 ms there against 14.5 with tiles of 2,048
    // and 4,224 workgroups, 17.9 with tiles of 4,096 and 2,112 (README); elsewhere 16 where a workgroup
    // may have 48 KiB of shared memory, else 8 (or itemsPerThread where set), and maxWorkgroups.
    uint32_t radixItemsPerThread = 0;
    uint32_t radixWorkgroups = 0;
};

enum class ReduceOp { Sum, Min, Max };

// A buffer object that exists at once (glCreateBuffers: the DSA calls used here need that; glGenBuffers
// names only become objects on first bind) with `bytes` of undefined content. Immutable storage with only
// GL_DYNAMIC_STORAGE_BIT: the driver cannot move it to system memory after a read-back (NVIDIA's
// heuristics do that to glBufferData storage, and then a device copy runs at PCIe speed); `readBack`
// asks for client-side storage instead, for small buffers the CPU reads every frame.
gl::Buffer createBuffer(size_t bytes, bool readBack = false);

// Which elements a split puts first (and a compaction keeps).
struct SplitPredicate {
    // flags[i] != 0; when null, `bit` decides.
    const gl::Buffer* flags = nullptr;
    // key bit that must be 0 (the 2-way split of a binary radix sort).
    uint32_t bit = 0;
};

class GpuPrimitives {
public:
    // Compiles nothing yet (programs are built on first use, per variant). Returns nullptr and sets
    // `error` when the current context has no compute shaders.
    static std::unique_ptr<GpuPrimitives> create(std::string& error, const PrimitivesOptions& options = {});
    ~GpuPrimitives();
    GpuPrimitives(const GpuPrimitives&) = delete;
    GpuPrimitives& operator=(const GpuPrimitives&) = delete;

    // out[i] = sum of in[0 .. i) (exclusive) or in[0 .. i] (inclusive), modulo 2^32. out may not alias in.
    void exclusiveScan(const gl::Buffer& in, gl::Buffer& out, uint32_t n);
    void inclusiveScan(const gl::Buffer& in, gl::Buffer& out, uint32_t n);

    // Stable stream compaction: out[0 .. m) = the in[i] whose flags[i] != 0 (or, without flags, whose
    // in[i] != 0), in input order. Returns m (waits for the GPU). The variant taking countOut writes m
    // as one u32 at byte offset countOffset of countOut instead, and does not wait.
    uint32_t compact(const gl::Buffer& in, gl::Buffer& out, uint32_t n, const gl::Buffer* flags = nullptr);
    void compact(const gl::Buffer& in, gl::Buffer& out, uint32_t n, const gl::Buffer* flags, gl::Buffer& countOut,
                 size_t countOffset);

    // Stable 2-way split: elements meeting `predicate` first, then the others, each group in input
    // order; values (optional) move with their keys. Returns the size of the first group (waits).
    uint32_t split(const gl::Buffer& keys, const gl::Buffer* values, gl::Buffer& outKeys, gl::Buffer* outValues,
                   uint32_t n, const SplitPredicate& predicate);

    // Stable LSD radix sort of keys[0 .. n) by their low `bits` bits (1..32), in place; values (optional)
    // move with their keys. Uses two internal n-element buffers (keys, values) that grow as needed.
    void radixSort(gl::Buffer& keys, gl::Buffer* values, uint32_t n, uint32_t bits = 32);

    // Reduce by key: each run of equal consecutive keys is one segment; outKeys[s] is the key of segment
    // s and outValues[s] the op-reduction of its values. Returns the number of segments (waits).
    uint32_t reduceByKey(const gl::Buffer& keys, const gl::Buffer& values, gl::Buffer& outKeys,
                         gl::Buffer& outValues, uint32_t n, ReduceOp op = ReduceOp::Sum);

    enum class Op { Scan, Compact, Split, RadixSort, RadixSortWithValues, ReduceByKey };
    // Temporary GPU memory the operation needs for n elements (what it allocates, once, then reuses).
    size_t temporaryBytes(Op op, uint32_t n) const;
    // Allocates now the temporaries `op` needs for n elements (what its first call would), so that a
    // frame, or a benchmark's large buffers, see no allocation in between.
    void reserve(Op op, uint32_t n);
    // Bytes of temporary buffers held now.
    size_t allocatedBytes() const;

    // Per-kernel GPU times for benchmarks: while on, each dispatch is bracketed by two GL timestamp
    // queries. takePassTimes() waits for them and returns milliseconds per kernel ("radix count",
    // "radix multi-split", ...), in order of first use, since the last take.
    void setPassTiming(bool on) { passTiming_ = on; }
    std::vector<std::pair<std::string, double>> takePassTimes();

    // Largest n a single buffer binding allows here (GL_MAX_SHADER_STORAGE_BLOCK_SIZE / 4: 2^25 on
    // llvmpipe's 128 MiB).
    uint32_t maxElements() const { return maxElements_; }
    bool usesSubgroups() const { return useSubgroups_; }
    // Whether scan and compaction take the single pass (PrimitivesOptions::singlePass, where it runs).
    bool usesSinglePass() const { return singlePass_; }
    // How a radix pass ranks its tiles: "multi-split, ballots (32-lane subgroups)", "multi-split, lanes
    // exchanged in shared memory" or "4-bit rounds", and its tiles: "tiles 256x12, P <= 4224".
    std::string radixRanking() const;
    uint32_t itemsPerThread() const { return items_; }
    uint32_t maxWorkgroups() const { return maxGroups_; }
    // "tile 256x16, P <= 1056, subgroup arithmetic (32 wide), radix 8 bits/pass (multi-split, ballots
    // (32-lane subgroups), tiles 256x12, P <= 4224), one slice, step 2 folded into step 3, max 536870911
    // elements"
    std::string description() const;

private:
    struct Plan {
        uint32_t groups = 0;      // P
        uint32_t chunkTiles = 0;  // tiles per workgroup
    };
    GpuPrimitives() = default;
    Plan plan(uint32_t n) const { return plan(n, items_, maxGroups_); }
    Plan plan(uint32_t n, uint32_t items, uint32_t maxGroups) const;
    Plan radixPlan(uint32_t n) const { return plan(n, radixItems_, radixGroups_); }
    // The multi-split's lanes: the subgroup's where it ranks with subgroups, else 32 threads.
    uint32_t lanes() const { return matchSubgroup_ ? subgroupSize_ : 32; }
    const gl::Program& program(int kernel, int pred = 4, bool values = false, bool writeInvalid = false,
                               int segOp = 0, bool singlePass = false);
    // Bytes of partials_ a pass of plan p uses: per-chunk totals, their scan, two totals.
    static size_t partialsFor(const Plan& p);
    void ensure(gl::Buffer& buffer, size_t& capacity, size_t bytes);
    bool checkSize(const gl::Buffer& buffer, uint32_t n, const char* what, const char* call) const;
    void dispatch(const gl::Program& program, const Plan& plan, uint32_t n, uint32_t shift, uint32_t mode,
                  uint32_t totalIndex, uint32_t digitBits, uint32_t groups, uint32_t carryIndex = 0);
    // With foldChunkScan: where slice s of `slices` writes its running total (its carry for the next),
    // alternating between partials_[P + 1] and partials_[P] so that the last slice's lands at P.
    static uint32_t totalSlot(const Plan& p, uint32_t s, uint32_t slices) { return p.groups + ((slices - 1 - s) & 1u); }
    // Scan of n u32 in `in` into `out` (may be the same buffer: the in-place scan of radix counts).
    void scan(const gl::Buffer& in, gl::Buffer& out, uint32_t n, bool inclusive);
    // Steps 1-2 of compaction/split/segment count over elements [first, first + n) of keys (and flags):
    // per-chunk counts of `pred`, scanned in place in partials_, total at partials_[P]. With `carry` the
    // scan starts from the total already at partials_[P] (the slices before).
    void countAndScan(const Plan& p, const gl::Buffer& keys, const gl::Buffer* flags, uint32_t first, uint32_t n,
                      int pred, uint32_t bit, bool carry);
    // Steps 1-3 of compaction, slice by slice, or its single pass; returns where in partials_ the count
    // ends.
    uint32_t compactInto(const gl::Buffer& in, gl::Buffer& out, uint32_t n, const gl::Buffer* flags);
    // Workgroups of a single pass over n elements (the look-back's round) and the partials_ bytes it uses.
    uint32_t singlePassGroups(uint32_t n) const;
    size_t lookBackBytes(uint32_t groups) const;
    std::string singlePassDescription() const;
    // Bytes of partials_ a scan or compaction of n elements uses.
    size_t scanPartialsBytes(uint32_t n) const;
    // Zeroes the look-back words and runs `program` (KERNEL_SCAN or KERNEL_SPLIT built with SINGLE_PASS)
    // over n elements; the inputs and outputs are bound already.
    void dispatchSinglePass(const gl::Program& program, uint32_t n, uint32_t mode);
    // Elements per slice for an input of n: n itself when not slicing.
    uint32_t sliceFor(uint32_t n) const { return slice_ != 0 && n > slice_ ? slice_ : n; }
    uint32_t readPartial(uint32_t index);

    uint32_t wg_ = 256;
    uint32_t items_ = 16;
    uint32_t maxGroups_ = 1024;
    uint32_t radixBits_ = 8;
    uint32_t slice_ = 0;
    bool foldChunkScan_ = false;
    bool foldFromChunkEnd_ = false;  // PrimitivesOptions::foldFromChunkEnd
    bool singlePass_ = false;
    uint32_t unitTiles_ = 8;  // PrimitivesOptions::singlePassUnitTiles
    uint32_t sliceTiles_ = 0;  // PrimitivesOptions::singlePassSliceTiles
    uint32_t subgroupSize_ = 0;
    bool useSubgroups_ = false;
    bool multiSplit_ = false;
    bool matchSubgroup_ = false;  // the multi-split's lanes are subgroup invocations (else 32 threads)
    uint32_t radixItems_ = 16;   // ITEMS of the radix passes
    uint32_t radixGroups_ = 1024;  // their P at most
    uint32_t maxElements_ = 0;
    std::map<uint64_t, gl::Program> programs_;
    std::map<GLuint, int> programKernels_;  // program handle -> KERNEL, for the pass times
    struct TimedPass {
        int kernel;
        GLuint queries[2];
    };
    bool passTiming_ = false;
    std::vector<TimedPass> timedPasses_;

    gl::Buffer partials_;  // O(P): per-chunk totals, their scan, totals, segment leads
    size_t partialsBytes_ = 0;
    gl::Buffer counts_;  // O(radix * P): per-(digit, chunk) counts of a radix pass
    size_t countsBytes_ = 0;
    gl::Buffer sortKeys_;  // radix sort ping-pong
    size_t sortKeysBytes_ = 0;
    gl::Buffer sortValues_;
    size_t sortValuesBytes_ = 0;
};

}  // namespace lw::gl45

// GPU tests of the Paper I primitives (client/gl45/gpu_primitives.*) against CPU results, on a headless
// GL 4.5 core context. Every configuration runs twice: with the default P (about one tile per chunk at
// these sizes) and with P = 3, so that each workgroup walks many tiles serially and the carries between
// tiles and between chunks are exercised. Where the GPU has subgroup arithmetic (NVIDIA) the
// shared-memory fallback is tested too; llvmpipe only has the fallback.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "client/gl45/gpu_primitives.h"
#include "tests/support/headless_gl45.h"

namespace lw::gl45 {
namespace {

using gl::Buffer;

lw::test::HeadlessGl45Context* context() { return lw::test::headlessGl45(); }

Buffer upload(const std::vector<uint32_t>& data, size_t minElements = 0) {
    const size_t count = std::max({data.size(), minElements, size_t(1)});
    // Zeros past `data`: a new buffer's contents are undefined (llvmpipe zeroes them, NVIDIA's driver
    // hands back recycled memory), and TooSmallBufferIsRefused reads them back.
    std::vector<uint32_t> words(count, 0u);
    std::copy(data.begin(), data.end(), words.begin());
    Buffer b = createBuffer(count * 4);
    glNamedBufferSubData(b.handle(), 0, GLsizeiptr(count * 4), words.data());
    return b;
}

std::vector<uint32_t> download(const Buffer& b, size_t n) {
    std::vector<uint32_t> out(n);
    glMemoryBarrier(GL_ALL_BARRIER_BITS);
    if (n != 0) glGetNamedBufferSubData(b.handle(), 0, GLsizeiptr(n * 4), out.data());
    return out;
}

std::vector<uint32_t> randomKeys(size_t n, uint32_t seed, uint32_t mask = 0xffffffffu) {
    std::mt19937 rng(seed);
    std::vector<uint32_t> v(n);
    for (auto& x : v) x = rng() & mask;
    return v;
}

std::vector<uint32_t> iota(size_t n) {
    std::vector<uint32_t> v(n);
    std::iota(v.begin(), v.end(), 0u);
    return v;
}

// Reports the first mismatch with its index, not thousands of lines.
void expectEqual(const std::vector<uint32_t>& got, const std::vector<uint32_t>& want, const std::string& what) {
    ASSERT_EQ(got.size(), want.size()) << what;
    for (size_t i = 0; i < got.size(); ++i)
        ASSERT_EQ(got[i], want[i]) << what << ": first mismatch at i = " << i << " of " << got.size();
}

struct Config {
    uint32_t maxWorkgroups;
    bool forceSharedMemory;
    uint32_t radixBits;
    uint32_t sliceElements = 0;  // scan and compaction in slices (rounded down to whole tiles; 0: one slice)
    bool foldChunkScan = false;  // step 2 folded into step 3 (the library default), else the three steps apart
    bool singlePass = false;     // scan and compaction in one pass with decoupled look-back
    RadixRanking ranking = RadixRanking::Auto;  // how radix passes rank a tile
    uint32_t radixItems = 0;                     // their ITEMS (0: the library's choice)
    uint32_t unitTiles = 0;                      // single pass: tiles per look-back unit (0: the library's)
    uint32_t sliceTiles = 0;                     // single pass: by slices of this many tiles (0: look-back)
    bool fromChunkEnd = false;                   // folded step 3 walks each chunk from its end
};

std::string configName(const testing::TestParamInfo<Config>& info) {
    return "P" + (info.param.maxWorkgroups == 0 ? std::string("auto") : std::to_string(info.param.maxWorkgroups)) +
           (info.param.forceSharedMemory ? "_shared" : "_default") + "_radix" + std::to_string(info.param.radixBits) +
           (info.param.sliceElements != 0 ? "_slice" + std::to_string(info.param.sliceElements) : std::string()) +
           (info.param.foldChunkScan ? "_fold" : "") + (info.param.singlePass ? "_single" : "") +
           (info.param.ranking == RadixRanking::Rounds       ? "_rounds"
            : info.param.ranking == RadixRanking::MultiSplit ? "_multisplit"
                                                             : "") +
           (info.param.radixItems != 0 ? "_items" + std::to_string(info.param.radixItems) : std::string()) +
           (info.param.unitTiles != 0 ? "_unit" + std::to_string(info.param.unitTiles) : std::string()) +
           (info.param.sliceTiles != 0 ? "_slices" + std::to_string(info.param.sliceTiles) : std::string()) +
           (info.param.fromChunkEnd ? "_fromend" : "");
}

// Without it GoogleTest prints the struct's bytes, padding included: test names that change between runs.
void PrintTo(const Config& c, std::ostream* os) {
    *os << "P=" << c.maxWorkgroups << (c.forceSharedMemory ? " shared" : " default") << " radix" << c.radixBits
        << " slice " << c.sliceElements << (c.foldChunkScan ? " fold" : "") << (c.singlePass ? " single" : "")
        << " ranking " << int(c.ranking) << " radix items " << c.radixItems << " unit tiles " << c.unitTiles
        << " slice tiles " << c.sliceTiles << (c.fromChunkEnd ? " from end" : "");
}

class Primitives : public testing::TestWithParam<Config> {
protected:
    void SetUp() override {
        ASSERT_NE(context(), nullptr);
        ASSERT_TRUE(context()->makeCurrent());
        PrimitivesOptions options;
        options.maxWorkgroups = GetParam().maxWorkgroups;
        options.forceSharedMemory = GetParam().forceSharedMemory;
        options.radixBitsPerPass = GetParam().radixBits;
        options.sliceElements = GetParam().sliceElements;
        options.foldChunkScan = GetParam().foldChunkScan;
        options.foldFromChunkEnd = GetParam().fromChunkEnd;
        options.singlePass = GetParam().singlePass;
        options.radixRanking = GetParam().ranking;
        options.radixItemsPerThread = GetParam().radixItems;
        if (GetParam().unitTiles != 0) options.singlePassUnitTiles = GetParam().unitTiles;
        options.singlePassSliceTiles = GetParam().sliceTiles;
        std::string error;
        prims_ = GpuPrimitives::create(error, options);
        ASSERT_TRUE(prims_) << error;
        if (GetParam().singlePass && !prims_->usesSinglePass())
            GTEST_SKIP() << "no single pass on this context (llvmpipe: gl45_primitives_single_pass_test runs "
                            "these with LP_NUM_THREADS=1)";
        if (GetParam().forceSharedMemory && !prims_->usesSubgroups()) {
            // Same as the default configuration on a GPU without subgroup arithmetic: nothing new.
        }
    }
    void TearDown() override {
        prims_.reset();
        EXPECT_EQ(glGetError(), static_cast<GLenum>(GL_NO_ERROR));
    }

    void checkScan(const std::vector<uint32_t>& in) {
        const size_t n = in.size();
        Buffer bin = upload(in);
        Buffer bout = upload({}, n);
        std::vector<uint32_t> want(n);
        std::exclusive_scan(in.begin(), in.end(), want.begin(), 0u);
        prims_->exclusiveScan(bin, bout, uint32_t(n));
        expectEqual(download(bout, n), want, "exclusive scan, n = " + std::to_string(n));
        std::inclusive_scan(in.begin(), in.end(), want.begin());
        prims_->inclusiveScan(bin, bout, uint32_t(n));
        expectEqual(download(bout, n), want, "inclusive scan, n = " + std::to_string(n));
    }

    void checkCompact(const std::vector<uint32_t>& in, const std::vector<uint32_t>* flags) {
        const size_t n = in.size();
        std::vector<uint32_t> want;
        for (size_t i = 0; i < n; ++i)
            if (flags != nullptr ? (*flags)[i] != 0 : in[i] != 0) want.push_back(in[i]);
        Buffer bin = upload(in);
        Buffer bflags = flags != nullptr ? upload(*flags) : Buffer();
        Buffer bout = upload({}, n);
        const uint32_t m = prims_->compact(bin, bout, uint32_t(n), flags != nullptr ? &bflags : nullptr);
        ASSERT_EQ(m, want.size()) << "compact count, n = " << n;
        expectEqual(download(bout, m), want, "compact, n = " + std::to_string(n));
        // The variant that leaves the count on the GPU.
        Buffer count = upload({0xdeadbeefu, 0xdeadbeefu});
        prims_->compact(bin, bout, uint32_t(n), flags != nullptr ? &bflags : nullptr, count, 4);
        const std::vector<uint32_t> c = download(count, 2);
        EXPECT_EQ(c[0], 0xdeadbeefu);
        EXPECT_EQ(c[1], want.size());
    }

    void checkSplitBit(const std::vector<uint32_t>& keys, uint32_t bit) {
        const size_t n = keys.size();
        const std::vector<uint32_t> idx = iota(n);
        std::vector<uint32_t> wantK, wantV;
        for (int pass = 0; pass < 2; ++pass)
            for (size_t i = 0; i < n; ++i)
                if ((((keys[i] >> bit) & 1u) == 0) == (pass == 0)) {
                    wantK.push_back(keys[i]);
                    wantV.push_back(uint32_t(i));
                }
        Buffer bk = upload(keys), bv = upload(idx), ok = upload({}, n), ov = upload({}, n);
        const uint32_t first = prims_->split(bk, &bv, ok, &ov, uint32_t(n), SplitPredicate{nullptr, bit});
        const auto firstWant = uint32_t(std::count_if(keys.begin(), keys.end(),
                                                      [&](uint32_t k) { return ((k >> bit) & 1u) == 0; }));
        EXPECT_EQ(first, firstWant);
        expectEqual(download(ok, n), wantK, "split keys, bit " + std::to_string(bit));
        expectEqual(download(ov, n), wantV, "split values (stability), bit " + std::to_string(bit));
    }

    void checkSort(const std::vector<uint32_t>& keys, uint32_t bits, bool withValues) {
        const size_t n = keys.size();
        const uint32_t mask = bits == 32 ? 0xffffffffu : (1u << bits) - 1u;
        std::vector<uint32_t> order = iota(n);
        std::stable_sort(order.begin(), order.end(),
                         [&](uint32_t a, uint32_t b) { return (keys[a] & mask) < (keys[b] & mask); });
        std::vector<uint32_t> wantK(n);
        for (size_t i = 0; i < n; ++i) wantK[i] = keys[order[i]];
        Buffer bk = upload(keys), bv = upload(iota(n));
        prims_->radixSort(bk, withValues ? &bv : nullptr, uint32_t(n), bits);
        expectEqual(download(bk, n), wantK, "sorted keys, n = " + std::to_string(n) + ", bits " + std::to_string(bits));
        if (withValues) expectEqual(download(bv, n), order, "sorted values (stability), n = " + std::to_string(n));
    }

    void checkReduceByKey(const std::vector<uint32_t>& keys, const std::vector<uint32_t>& values, ReduceOp op) {
        const size_t n = keys.size();
        std::vector<uint32_t> wantK, wantV;
        for (size_t i = 0; i < n; ++i) {
            if (i == 0 || keys[i] != keys[i - 1]) {
                wantK.push_back(keys[i]);
                wantV.push_back(values[i]);
            } else {
                uint32_t& acc = wantV.back();
                acc = op == ReduceOp::Sum ? acc + values[i]
                      : op == ReduceOp::Min ? std::min(acc, values[i])
                                            : std::max(acc, values[i]);
            }
        }
        Buffer bk = upload(keys), bv = upload(values), ok = upload({}, n), ov = upload({}, n);
        const uint32_t m = prims_->reduceByKey(bk, bv, ok, ov, uint32_t(n), op);
        ASSERT_EQ(m, wantK.size());
        expectEqual(download(ok, m), wantK, "segment keys");
        expectEqual(download(ov, m), wantV, "segment values, op " + std::to_string(int(op)));
    }

    // Sizes around the tile (256 x ITEMS) and chunk edges, plus odd ones.
    std::vector<size_t> edgeSizes() const {
        const size_t tile = 256 * prims_->itemsPerThread();
        return {1, 2, 3, 5, 255, 1000, tile - 1, tile, tile + 1, 3 * tile - 7, 3 * tile, 10 * tile + 3, 100003};
    }

    std::unique_ptr<GpuPrimitives> prims_;
};

TEST_P(Primitives, DescribesItself) {
    std::printf("GpuPrimitives: %s\n", prims_->description().c_str());
    EXPECT_GE(prims_->maxElements(), 1u << 20);
    // O(P) temporaries for everything but the sort's ping-pong buffers: the three steps keep two words
    // per workgroup, the single pass two (one 64-bit descriptor) in each of its four look-back sets; by
    // slices, four slots of a count per tile of a slice, whatever the input's size.
    const size_t p = prims_->maxWorkgroups();
    const size_t bound = GetParam().sliceTiles != 0 ? (24 + 4 * size_t(GetParam().sliceTiles)) * 4
                         : GetParam().singlePass    ? (8 * p + 8) * 4
                                                    : (2 * p + 2) * 4;
    EXPECT_LE(prims_->temporaryBytes(GpuPrimitives::Op::Scan, 1u << 24), bound);
    EXPECT_LE(prims_->temporaryBytes(GpuPrimitives::Op::Compact, 1u << 24), bound);
    EXPECT_GE(prims_->temporaryBytes(GpuPrimitives::Op::RadixSortWithValues, 1u << 24), size_t(8) << 24);
}

TEST_P(Primitives, EmptyInputsDoNothing) {
    Buffer a = upload({7}), b = upload({9});
    prims_->exclusiveScan(a, b, 0);
    EXPECT_EQ(prims_->compact(a, b, 0), 0u);
    Buffer count = upload({5});
    prims_->compact(a, b, 0, nullptr, count, 0);
    EXPECT_EQ(download(count, 1)[0], 0u);
    EXPECT_EQ(prims_->split(a, nullptr, b, nullptr, 0, {}), 0u);
    prims_->radixSort(a, nullptr, 0);
    EXPECT_EQ(prims_->reduceByKey(a, a, b, b, 0), 0u);
    EXPECT_EQ(download(b, 1)[0], 9u);
    EXPECT_EQ(download(a, 1)[0], 7u);
}

TEST_P(Primitives, TooSmallBufferIsRefused) {
    Buffer a = upload(iota(10)), b = upload({}, 4);
    prims_->exclusiveScan(a, b, 10);  // logs an error, writes nothing
    EXPECT_EQ(download(b, 4), std::vector<uint32_t>(4, 0u));
}

TEST_P(Primitives, ScanRandomAndEdgeSizes) {
    for (size_t n : edgeSizes()) checkScan(randomKeys(n, uint32_t(n)));
    // Sums that wrap around 2^32.
    checkScan(std::vector<uint32_t>(5000, 0x80000001u));
}

TEST_P(Primitives, CompactPredicates) {
    for (size_t n : edgeSizes()) {
        std::vector<uint32_t> in = randomKeys(n, uint32_t(n) + 1, 1u);  // about half zero
        for (size_t i = 0; i < n; ++i) in[i] = in[i] != 0 ? uint32_t(i) + 1 : 0u;
        checkCompact(in, nullptr);
        const std::vector<uint32_t> flags = randomKeys(n, uint32_t(n) + 2, 3u);  // 75 % kept
        checkCompact(iota(n), &flags);
    }
}

TEST_P(Primitives, CompactAllAndNone) {
    for (size_t n : {size_t(1), size_t(4097), size_t(70000)}) {
        checkCompact(std::vector<uint32_t>(n, 0u), nullptr);          // none valid
        std::vector<uint32_t> all = iota(n);
        for (auto& x : all) ++x;
        checkCompact(all, nullptr);                                      // all valid
        const std::vector<uint32_t> none(n, 0u), every(n, 1u);
        checkCompact(iota(n), &none);
        checkCompact(iota(n), &every);
    }
}

TEST_P(Primitives, SplitIsStable) {
    for (size_t n : edgeSizes()) {
        const std::vector<uint32_t> keys = randomKeys(n, uint32_t(n) + 3);
        checkSplitBit(keys, 0);
        checkSplitBit(keys, 31);
    }
    checkSplitBit(std::vector<uint32_t>(9000, 0u), 4);    // all first
    checkSplitBit(std::vector<uint32_t>(9000, 16u), 4);   // all second
    // Flag predicate with values.
    const size_t n = 30011;
    const std::vector<uint32_t> flags = randomKeys(n, 5, 1u), keys = randomKeys(n, 6);
    Buffer bk = upload(keys), bv = upload(iota(n)), bf = upload(flags), ok = upload({}, n), ov = upload({}, n);
    const uint32_t first = prims_->split(bk, &bv, ok, &ov, uint32_t(n), SplitPredicate{&bf, 0});
    std::vector<uint32_t> wantV;
    for (int pass = 0; pass < 2; ++pass)
        for (size_t i = 0; i < n; ++i)
            if ((flags[i] != 0) == (pass == 0)) wantV.push_back(uint32_t(i));
    EXPECT_EQ(first, uint32_t(std::count(flags.begin(), flags.end(), 1u)));
    expectEqual(download(ov, n), wantV, "flag split values");
}

TEST_P(Primitives, RadixSortIsStable) {
    for (size_t n : edgeSizes()) checkSort(randomKeys(n, uint32_t(n) + 4), 32, true);
    // Many duplicates: stability is visible in the values.
    checkSort(randomKeys(50000, 8, 0xf00fu), 32, true);
    // Fewer bits than the key has: the bits above must not take part.
    checkSort(randomKeys(40000, 9), 12, true);
    checkSort(randomKeys(40000, 10), 7, false);
    checkSort(randomKeys(40000, 11), 1, true);
    // Already sorted, reversed, constant.
    std::vector<uint32_t> sorted = iota(33333);
    checkSort(sorted, 32, true);
    std::reverse(sorted.begin(), sorted.end());
    checkSort(sorted, 32, true);
    checkSort(std::vector<uint32_t>(33333, 0xffffffffu), 32, true);
    checkSort(randomKeys(20000, 12), 32, false);
}

TEST_P(Primitives, ReduceByKeyOps) {
    std::mt19937 rng(13);
    for (size_t n : edgeSizes()) {
        std::vector<uint32_t> keys(n);
        uint32_t key = 0;
        for (size_t i = 0; i < n; ++i) {
            if (rng() % 7 == 0) key += 1 + rng() % 3;
            keys[i] = key;
        }
        const std::vector<uint32_t> values = randomKeys(n, uint32_t(n) + 14);
        for (ReduceOp op : {ReduceOp::Sum, ReduceOp::Min, ReduceOp::Max}) checkReduceByKey(keys, values, op);
    }
    // Long segments spanning many tiles and chunks, and one segment over everything.
    const size_t n = 200000;
    std::vector<uint32_t> keys(n);
    for (size_t i = 0; i < n; ++i) keys[i] = uint32_t(i / 70001);
    checkReduceByKey(keys, randomKeys(n, 15), ReduceOp::Sum);
    checkReduceByKey(std::vector<uint32_t>(n, 42u), randomKeys(n, 16), ReduceOp::Max);
    // Every element its own segment.
    checkReduceByKey(iota(n), randomKeys(n, 17), ReduceOp::Min);
}

// 2^22 elements, the large size CI runs (llvmpipe: see the printed times).
TEST_P(Primitives, Large2e22) {
    if (GetParam().maxWorkgroups != 0) GTEST_SKIP() << "large inputs run with the default P only";
    const size_t n = size_t(1) << 22;
    auto start = std::chrono::steady_clock::now();
    auto lap = [&](const char* what) {
        const auto now = std::chrono::steady_clock::now();
        std::printf("  %s: %.0f ms\n", what, std::chrono::duration<double, std::milli>(now - start).count());
        start = now;
    };
    checkScan(randomKeys(n, 21));
    lap("scan 2^22 (exclusive + inclusive, with CPU reference)");
    std::vector<uint32_t> in = randomKeys(n, 22, 1u);
    checkCompact(in, nullptr);
    lap("compact 2^22 (twice)");
    checkSort(randomKeys(n, 23), 32, true);
    lap("radix sort 2^22 keys + values");
}

INSTANTIATE_TEST_SUITE_P(Gl45, Primitives,
                         testing::Values(Config{0, false, 8}, Config{3, false, 8}, Config{0, true, 8},
                                         Config{3, true, 4},
                                         // 9 tiles of 2048 a slice (4 of 4096 where ITEMS is 16), 3 chunks of
                                         // 3 tiles: the edge sizes take up to 6 slices, carries between them.
                                         Config{3, false, 8, 20000},
                                         // Step 2 folded: with slices and carries on the shared-memory
                                         // scan, and in one slice with P from the GPU.
                                         Config{3, true, 8, 20000, true}, Config{0, false, 8, 0, true},
                                         // The same, each chunk walked from its end.
                                         Config{3, true, 8, 20000, true, false, RadixRanking::Auto, 0, 0, 0, true},
                                         Config{0, false, 8, 0, true, false, RadixRanking::Auto, 0, 0, 0, true},
                                         // Single pass: with P from the GPU (2^22 included), and rounds of
                                         // 3 look-back units (of 8 tiles) on the shared-memory scan. Then
                                         // rounds of 3 units of 1 tile and of 3 tiles, so that the edge
                                         // sizes reuse every look-back set several times (100,003 elements
                                         // are 49 or 17 units on llvmpipe's tiles of 2,048) and end in part
                                         // of a unit.
                                         Config{0, false, 8, 0, true, true}, Config{3, true, 8, 0, false, true},
                                         Config{3, false, 8, 0, false, true, RadixRanking::Auto, 0, 1},
                                         Config{3, false, 8, 0, false, true, RadixRanking::Auto, 0, 3},
                                         // Single pass by slices of 16 tiles, in units of 4 with P from
                                         // the GPU (2^22: 128 slices, each slot reused 31 times) and of 1
                                         // with 3 workgroups on the shared-memory scan (the edge sizes: up
                                         // to 4 slices). (llvmpipe caps an invocation's loop iterations at
                                         // 65,535 over all its loops: at 2^22 in units of 1 its first
                                         // workgroup, which takes nearly every task, stopped short.)
                                         Config{0, false, 8, 0, false, true, RadixRanking::Auto, 0, 4, 16},
                                         Config{3, true, 8, 0, false, true, RadixRanking::Auto, 0, 1, 16},
                                         // Both rankings of the radix passes whatever the GPU (on llvmpipe
                                         // the multi-split's lanes are threads exchanging through shared
                                         // memory), with tiles of 256 x 12 and 256 x 4 too: the edge sizes'
                                         // multiples of 2,048 fall on their tile edges as well.
                                         Config{0, false, 8, 0, true, false, RadixRanking::Rounds, 12},
                                         Config{3, true, 4, 0, false, false, RadixRanking::Rounds},
                                         Config{0, false, 8, 0, true, false, RadixRanking::MultiSplit},
                                         Config{3, true, 8, 0, false, false, RadixRanking::MultiSplit, 4}),
                         configName);

// Options out of range are refused with an error that names them, and nothing is created.
void expectRefused(const PrimitivesOptions& options, const std::string& named) {
    ASSERT_NE(context(), nullptr);
    ASSERT_TRUE(context()->makeCurrent());
    std::string error;
    EXPECT_EQ(GpuPrimitives::create(error, options), nullptr);
    EXPECT_NE(error.find(named), std::string::npos) << error;
}

TEST(PrimitivesOptionsCheck, RefusesLookBackUnitsOutOfRange) {
    for (uint32_t tiles : {0u, 65u}) {
        PrimitivesOptions options;
        options.singlePassUnitTiles = tiles;
        expectRefused(options, "singlePassUnitTiles = " + std::to_string(tiles));
    }
}

TEST(PrimitivesOptionsCheck, RefusesSlicesOutOfRange) {
    for (uint32_t tiles : {15u, 8193u, 20u, 16u}) {  // (20: not whole units of 8 tiles; 16: no single pass)
        PrimitivesOptions options;
        options.singlePassSliceTiles = tiles;
        expectRefused(options, "singlePassSliceTiles = " + std::to_string(tiles));
    }
}

TEST(PrimitivesOptionsCheck, RefusesFromChunkEndWithoutTheFold) {
    PrimitivesOptions options;
    options.foldChunkScan = false;
    options.foldFromChunkEnd = true;
    expectRefused(options, "foldFromChunkEnd needs foldChunkScan");
}

// The benchmarks' per-kernel times: every dispatch of a sort, by kernel, and nothing left after a take.
TEST(PrimitivesPassTimes, NameEachKernelOfASort) {
    ASSERT_NE(context(), nullptr);
    ASSERT_TRUE(context()->makeCurrent());
    for (RadixRanking ranking : {RadixRanking::MultiSplit, RadixRanking::Rounds}) {
        PrimitivesOptions options;
        options.radixRanking = ranking;
        std::string error;
        auto prims = GpuPrimitives::create(error, options);
        ASSERT_TRUE(prims) << error;
        Buffer keys = upload(randomKeys(5000, 41));
        prims->setPassTiming(true);
        prims->radixSort(keys, nullptr, 5000);
        prims->setPassTiming(false);
        const auto times = prims->takePassTimes();
        std::vector<std::string> names;
        for (const auto& [name, ms] : times) {
            names.push_back(name);
            EXPECT_GE(ms, 0.0) << name;
        }
        const std::string scatter = ranking == RadixRanking::MultiSplit ? "radix multi-split" : "radix 4-bit rounds";
        EXPECT_EQ(names, (std::vector<std::string>{"radix count", "count", "scan", scatter}));
        EXPECT_TRUE(prims->takePassTimes().empty());
        prims->radixSort(keys, nullptr, 5000);  // timing off: nothing recorded
        EXPECT_TRUE(prims->takePassTimes().empty());
    }
}

// 2^26 elements: beyond llvmpipe's 128 MiB SSBO limit (2^25 u32), so disabled here; on the GPU machine:
//   ./gl45_primitives_test --gtest_also_run_disabled_tests --gtest_filter='*Huge*'
TEST(PrimitivesHuge, DISABLED_Scan_Compact_Sort_2e26) {
    ASSERT_NE(context(), nullptr);
    ASSERT_TRUE(context()->makeCurrent());
    std::string error;
    auto prims = GpuPrimitives::create(error);
    ASSERT_TRUE(prims) << error;
    const size_t n = size_t(1) << 26;
    if (prims->maxElements() < n) GTEST_SKIP() << "this GPU binds at most " << prims->maxElements() << " elements";
    const std::vector<uint32_t> keys = randomKeys(n, 31);
    std::vector<uint32_t> want(n);
    std::exclusive_scan(keys.begin(), keys.end(), want.begin(), 0u);
    std::vector<uint32_t> kept;
    std::copy_if(keys.begin(), keys.end(), std::back_inserter(kept), [](uint32_t k) { return k != 0; });
    // Scan and compaction in both designs: Paper I's steps and the single pass (16 rounds of look-back
    // with ITEMS 16 and 1,056 workgroups).
    for (bool singlePass : {false, true}) {
        PrimitivesOptions options;
        options.singlePass = singlePass;
        auto scanner = GpuPrimitives::create(error, options);
        ASSERT_TRUE(scanner) << error;
        if (scanner->usesSinglePass() != singlePass) continue;
        const std::string how = singlePass ? " (single pass)" : " (steps)";
        Buffer bin = upload(keys), bout = upload({}, n);
        scanner->exclusiveScan(bin, bout, uint32_t(n));
        expectEqual(download(bout, n), want, "scan 2^26" + how);
        const uint32_t m = scanner->compact(bin, bout, uint32_t(n));
        ASSERT_EQ(m, kept.size()) << how;
        expectEqual(download(bout, m), kept, "compact 2^26" + how);
    }
    // The radix sort with both rankings: the multi-split (the default where subgroups carry it) and the
    // 4-bit rounds.
    std::vector<uint32_t> order = iota(n);
    std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return keys[a] < keys[b]; });
    for (RadixRanking ranking : {RadixRanking::MultiSplit, RadixRanking::Rounds}) {
        PrimitivesOptions options;
        options.radixRanking = ranking;
        auto sorter = GpuPrimitives::create(error, options);
        ASSERT_TRUE(sorter) << error;
        Buffer bk = upload(keys), bv = upload(iota(n));
        sorter->radixSort(bk, &bv, uint32_t(n));
        expectEqual(download(bv, n), order, "sort 2^26 values (" + sorter->radixRanking() + ")");
    }
}

}  // namespace
}  // namespace lw::gl45

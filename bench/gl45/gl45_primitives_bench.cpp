// gl45_primitives_bench: GPU times of the Paper I primitives (client/gl45) on a headless GL 4.5 context,
// against a device-to-device copy (glCopyBufferSubData) as the bandwidth yardstick. Each figure is the
// median of --runs GL_TIME_ELAPSED queries after one warm-up run; inputs are regenerated outside the
// timed region. "GB/s" counts the bytes a single-pass method must move at least (copy: read + write;
// compaction: read N, write the kept; scan: read + write; sort: read + write per 8-bit pass for
// keys), so it compares with the copy row directly.
//
//   gl45_primitives_bench                         # N = 2^20 .. the largest that fits (2^28 on an H100)
//   gl45_primitives_bench --min-log2 24 --max-log2 28 --runs 15 --ops copy,compact,scan,sort
//   gl45_primitives_bench --workgroups 1056 --items 16 --radix-bits 8 --shared
//   gl45_primitives_bench --min-log2 24 --max-log2 28 --ops compact,sort --reserve-first --descending --storage none
//   gl45_primitives_bench --min-log2 24 --max-log2 25 --ops compact --hold-mib 4096
//   gl45_primitives_bench --min-log2 24 --max-log2 28 --ops compact,sort --lean
//   gl45_primitives_bench --min-log2 24 --max-log2 28 --ops compact,scan,sort --gpu-input --three-steps
//   gl45_primitives_bench --min-log2 22 --max-log2 28 --ops sort,sortkv --gpu-input --ranking rounds --pass-times
//                                                 # how the buffers and inputs come to be; with
//                                                 # GL_NVX_gpu_memory_info each row adds free video
//                                                 # memory and the driver's evictions so far
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "client/gl/shader.h"
#include "client/gl45/gl45_context.h"
#include "client/gl45/gpu_primitives.h"
#include "bench/gl45/gpu_timing.h"

namespace {

using lw::gl::Buffer;

// GL_NVX_gpu_memory_info: free video memory in KiB (NVIDIA only); elsewhere the SSBO limit decides.
constexpr GLenum kNvxAvailableVidmemKiB = 0x9049;
// ... and how often, and how much, the driver has evicted from video memory since the context began:
// each row prints them, to tell a row that paid for evictions (none did on the H100, README).
constexpr GLenum kNvxEvictionCount = 0x904A;
constexpr GLenum kNvxEvictedKiB = 0x904B;
bool gMemoryInfo = false;

struct Args {
    int minLog2 = 20;
    int maxLog2 = 0;  // 0: the largest that fits
    int runs = 9;
    std::string ops = "copy,compact,scan,sort,sortkv";
    lw::gl45::PrimitivesOptions options;
    bool verify = false;
    bool passTimes = false;
    bool spread = false;
    bool directUpload = false;
    // How the large buffers come to be (README: none of these moved the figures once the clocks were warm).
    bool reserveFirst = false;
    bool descending = false;
    int holdMiB = 0;
    bool lean = false;
    std::string storage = "dynamic";
    std::string ranking = "auto";
    int sliceLog2 = 0;
    bool gpuInput = false;
};

// Flags through CLI11, as every other tool of the project: a bad value names the flag, --help lists them.
Args parse(int argc, char** argv) {
    Args a;
    CLI::App app{"gl45_primitives_bench: GPU times of the Paper I primitives (stream compaction, scan, radix sort) on a headless GL 4.5 "
                 "context, beside a device-to-device copy; a table of ms, Gelem/s and GB/s per size"};
    app.add_option("--min-log2", a.minLog2, "smallest input, 2^K u32 elements")->check(CLI::Range(0, 31))->capture_default_str();
    app.add_option("--max-log2", a.maxLog2, "largest input (default: the largest the GPU's memory and SSBO limit allow)")->check(CLI::Range(1, 31));
    app.add_option("--runs", a.runs, "timed runs per figure, the median is printed")->check(CLI::Range(1, 1000))->capture_default_str();
    app.add_option("--ops", a.ops, "which rows: copy, compact, scan, sort (keys), sortkv (keys and values)")
        ->check(CLI::Validator(
            [](std::string& list) {
                std::stringstream items(list);
                for (std::string item; std::getline(items, item, ',');)
                    if (item != "copy" && item != "compact" && item != "scan" && item != "sort" && item != "sortkv") return "unknown op '" + item + "'";
                return std::string();
            },
            "LIST"))
        ->capture_default_str();
    app.add_option("--workgroups", a.options.maxWorkgroups, "at most P workgroups a pass (default: 8 per SM, else 1024)")->check(CLI::Range(1u, 65536u));
    app.add_option("--items", a.options.itemsPerThread, "elements per thread per tile, a multiple of 4 (default 8)")
        ->check(CLI::IsMember({4u, 8u, 12u, 16u, 20u, 24u, 28u, 32u}));
    app.add_option("--radix-bits", a.options.radixBitsPerPass, "digit width of one radix pass")->check(CLI::IsMember({4u, 8u}))->capture_default_str();
    app.add_option("--slice-log2", a.sliceLog2,
                   "scan and compaction walk the input in slices of 2^K elements, the three steps once per slice (0: one "
                   "slice, the library's default)")
        ->check(CLI::Range(0, 31))
        ->capture_default_str();
    app.add_flag("--fold,!--three-steps", a.options.foldChunkScan,
                 "scan and compaction: each workgroup of step 3 adds up the chunk counts before its own, no step 2 "
                 "dispatch (PrimitivesOptions::foldChunkScan, the default), or the three steps apart");
    app.add_flag("--from-end", a.options.foldFromChunkEnd,
                 "with --fold: step 3 walks each chunk from its last tile back, so that it first re-reads the tiles "
                 "step 1 read last, still in L2 (PrimitivesOptions::foldFromChunkEnd)");
    app.add_flag("--single-pass", a.options.singlePass,
                 "scan and compaction in one dispatch with decoupled look-back (PrimitivesOptions::singlePass), "
                 "reading the input once instead of twice");
    app.add_option("--unit-tiles", a.options.singlePassUnitTiles,
                   "tiles per look-back unit of the single pass: counted, one look-back, then walked again from L2 "
                   "(PrimitivesOptions::singlePassUnitTiles; 1: each tile looks back for itself)")
        ->check(CLI::Range(1, 64))
        ->capture_default_str();
    app.add_option("--slice-tiles", a.options.singlePassSliceTiles,
                   "the single pass by slices of this many tiles instead of look-back: each slice counted, then "
                   "written after the next one is counted, its input meant to be still in L2 "
                   "(PrimitivesOptions::singlePassSliceTiles; 0: look-back; needs --single-pass)")
        ->check(CLI::Range(0, 8192))
        ->capture_default_str();
    app.add_option("--ranking", a.ranking,
                   "how radix passes rank a tile: auto (the multi-split where subgroups carry it, else rounds), "
                   "multi-split, rounds (PrimitivesOptions::radixRanking)")
        ->check(CLI::IsMember({"auto", "multi-split", "rounds"}))
        ->capture_default_str();
    app.add_option("--radix-items", a.options.radixItemsPerThread,
                   "elements per thread per tile of the radix passes (default: 12 with the subgroup multi-split, "
                   "else --items)")
        ->check(CLI::IsMember({4u, 8u, 12u, 16u, 20u, 24u, 28u, 32u}));
    app.add_option("--radix-workgroups", a.options.radixWorkgroups,
                   "at most P workgroups a radix pass (default: 4x --workgroups with the subgroup multi-split)")
        ->check(CLI::Range(1u, 65536u));
    app.add_flag("--shared", a.options.forceSharedMemory, "shared-memory workgroup scans even where subgroup arithmetic exists");
    app.add_flag("--pass-times", a.passTimes,
                 "after each row, one more run with GL timestamps around every dispatch: milliseconds per kernel");
    app.add_flag("--spread", a.spread,
                 "after each row, the fastest, median and slowest of its timed runs: tells a row that was slow "
                 "throughout from one that a few slow runs pulled up");
    app.add_flag("--verify", a.verify, "check every result against the CPU (slow for large inputs)");
    app.add_flag("--direct-upload", a.directUpload,
                 "upload inputs with glBufferSubData straight into the buffers the primitives read (default: into a "
                 "staging buffer, then a GPU copy, so that the driver keeps the working buffers where it put them)");
    app.add_flag("--gpu-input", a.gpuInput,
                 "inputs written on the GPU by a fill shader (the same values as the CPU's, which only verifies): "
                 "no CPU upload at all");
    app.add_flag("--reserve-first", a.reserveFirst,
                 "allocate every large buffer, the sort's temporaries included, before any upload or kernel runs "
                 "(default: the sort's temporaries grow at its first call of each size)");
    app.add_flag("--descending", a.descending, "largest input first");
    app.add_flag("--lean", a.lean,
                 "hold only what the timed op reads and writes: the staging buffer lives for one upload, and a sort "
                 "uploads its input again before each run instead of copying it from a pristine buffer");
    app.add_option("--hold-mib", a.holdMiB, "also hold (and clear once, so that it is backed) a buffer of this many MiB that no op reads")
        ->check(CLI::Range(0, 1 << 20));
    app.add_option("--storage", a.storage,
                   "storage flags of the buffers the primitives read and write: dynamic (GL_DYNAMIC_STORAGE_BIT) or none "
                   "(0: no CPU access; needs the staged upload)")
        ->check(CLI::IsMember({"dynamic", "none"}))
        ->capture_default_str();
    try {
        app.parse(argc, argv);
        if (a.gpuInput && a.directUpload) throw CLI::ValidationError("--gpu-input", "uploads nothing: not with --direct-upload");
        if (a.lean && a.directUpload) throw CLI::ValidationError("--lean", "stages its uploads: not with --direct-upload");
        if (a.storage == "none" && a.directUpload) throw CLI::ValidationError("--storage none", "needs the staged upload, not --direct-upload");
        if (a.maxLog2 != 0 && a.maxLog2 < a.minLog2) throw CLI::ValidationError("--max-log2", "below --min-log2");
    } catch (const CLI::ParseError& e) {
        std::exit(app.exit(e));
    }
    a.options.radixRanking = a.ranking == "multi-split" ? lw::gl45::RadixRanking::MultiSplit
                             : a.ranking == "rounds"    ? lw::gl45::RadixRanking::Rounds
                                                        : lw::gl45::RadixRanking::Auto;
    if (a.sliceLog2 != 0) a.options.sliceElements = uint32_t(1) << std::min(a.sliceLog2, 31);
    return a;
}

bool wants(const Args& a, const char* op) {
    const std::string list = "," + a.ops + ",";
    return list.find(std::string(",") + op + ",") != std::string::npos;
}

Buffer makeBuffer(size_t elements, bool cpuWritable = true) {
    if (cpuWritable) return lw::gl45::createBuffer(elements * 4);
    GLuint name = 0;
    glCreateBuffers(1, &name);
    glNamedBufferStorage(name, GLsizeiptr(std::max<size_t>(elements * 4, 4)), nullptr, 0);
    return Buffer(name);
}

// The inputs, a hash of the element index (Wellons' lowbias32) so that the GPU can write the same values
// as the CPU without an upload (--gpu-input): what the rows read, 50 % kept for compaction, bytes for
// the scan (its sums wrap mod 2^32 past 2^24 elements, as the CPU's check does), full keys for the sort.
enum class Input : uint32_t { Compact = 0, Scan = 1, Sort = 2 };

uint32_t hash32(uint32_t x) {
    x ^= x >> 16;
    x *= 0x7feb352dU;
    x ^= x >> 15;
    x *= 0x846ca68bU;
    x ^= x >> 16;
    return x;
}

uint32_t inputValue(uint32_t i, uint32_t seed, Input kind) {
    const uint32_t h = hash32(i ^ (seed * 0x9e3779b9U));
    switch (kind) {
        case Input::Compact: return (h & 1U) != 0 ? (hash32(h) | 1U) : 0U;
        case Input::Scan: return h & 0xffU;
        case Input::Sort: return h;
    }
    return 0;
}

// The GPU twin of inputValue.
constexpr const char* kFillShader = R"(#version 450
layout(local_size_x = 256) in;
layout(std430, binding = 0) writeonly buffer Out { uint data[]; };
layout(location = 0) uniform uint uN;
layout(location = 1) uniform uint uSeed;
layout(location = 2) uniform uint uKind;
uint hash32(uint x) {
    x ^= x >> 16; x *= 0x7feb352du; x ^= x >> 15; x *= 0x846ca68bu; x ^= x >> 16;
    return x;
}
void main() {
    for (uint i = gl_GlobalInvocationID.x; i < uN; i += gl_NumWorkGroups.x * 256u) {
        uint h = hash32(i ^ (uSeed * 0x9e3779b9u));
        data[i] = uKind == 0u ? ((h & 1u) != 0u ? (hash32(h) | 1u) : 0u) : uKind == 1u ? (h & 0xffu) : h;
    }
}
)";

void row(const char* op, size_t n, double ms, double bytes, size_t temp) {
    std::printf("%-14s 2^%-3d %11zu %10.4f %9.2f %9.1f %14zu", op, int(std::lround(std::log2(double(n)))), n, ms,
                double(n) / (ms * 1e6), bytes / (ms * 1e6), temp);
    if (gMemoryInfo) {
        GLint freeKiB = 0, evictions = 0, evictedKiB = 0;
        glGetIntegerv(kNvxAvailableVidmemKiB, &freeKiB);
        glGetIntegerv(kNvxEvictionCount, &evictions);
        glGetIntegerv(kNvxEvictedKiB, &evictedKiB);
        std::printf(" %10d %9d %11d", freeKiB / 1024, evictions, evictedKiB / 1024);
    }
    std::printf("\n");
    std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
    const Args args = parse(argc, argv);
    std::string error;
    auto ctx = lw::gl45::createGl45Context(error);
    if (!ctx) {
        std::fprintf(stderr, "gl45_primitives_bench: no headless GL 4.5 context: %s\n", error.c_str());
        return 1;
    }
    auto prims = lw::gl45::GpuPrimitives::create(error, args.options);
    if (!prims) {
        std::fprintf(stderr, "gl45_primitives_bench: %s\n", error.c_str());
        return 1;
    }
    std::printf("context: %s\nprimitives: %s\n", ctx->description().c_str(), prims->description().c_str());

    // The largest N that fits: the SSBO binding limit, and (NVIDIA) free memory for in + out + the sort's
    // ping-pong keys and values + a pristine copy of the keys + the upload staging buffer: 7 buffers of N
    // at most.
    int maxLog2 = args.maxLog2;
    if (maxLog2 == 0) {
        // Software rasterisers (CI) would take minutes per row past 2^22.
        maxLog2 = ctx->glRenderer().find("llvmpipe") != std::string::npos ? std::max(22, args.minLog2) : 28;
        while (maxLog2 > args.minLog2 && (size_t(1) << maxLog2) > prims->maxElements()) --maxLog2;
        if (ctx->hasExtension("GL_NVX_gpu_memory_info")) {
            GLint freeKiB = 0;
            glGetIntegerv(kNvxAvailableVidmemKiB, &freeKiB);
            while (maxLog2 > args.minLog2 && 7.0 * 4.0 * double(size_t(1) << maxLog2) > 0.9 * 1024.0 * freeKiB)
                --maxLog2;
        }
    }
    std::printf("runs: median of %d after a warm-up until their times settle (bench/gl45/gpu_timing.h); N = 2^%d .. 2^%d\n\n", args.runs, args.minLog2, maxLog2);
    gMemoryInfo = ctx->hasExtension("GL_NVX_gpu_memory_info");
    std::printf("%-14s %-5s %11s %10s %9s %9s %14s", "op", "N", "elements", "ms", "Gelem/s", "GB/s", "temp bytes");
    if (gMemoryInfo) std::printf(" %10s %9s %11s", "free MiB", "evictions", "evicted MiB");
    std::printf("\n");

    const size_t maxN = size_t(1) << maxLog2;
    // Only the buffers the chosen ops need: a run holds nothing that no op reads.
    const bool sorts = wants(args, "sort") || wants(args, "sortkv");
    const bool outOfPlace = wants(args, "copy") || wants(args, "compact") || wants(args, "scan");
    const bool dynamic = args.storage == "dynamic";
    Buffer a = makeBuffer(maxN, dynamic);
    Buffer b = outOfPlace ? makeBuffer(maxN, dynamic) : Buffer();
    Buffer pristine = sorts && !args.lean && !args.gpuInput ? makeBuffer(maxN, dynamic) : Buffer();
    Buffer staging = args.directUpload || args.lean || args.gpuInput ? Buffer() : makeBuffer(maxN);
    // Inputs reach the GPU through `staging` and a device copy: NVIDIA's driver may move a buffer that
    // takes large CPU uploads to system memory, or shadow it, which the timed kernels then pay for.
    lw::gl::Program fill;
    if (args.gpuInput) {
        fill = lw::gl::compileComputeProgram(kFillShader, "gl45_primitives_bench fill", error);
        if (!fill) {
            std::fprintf(stderr, "gl45_primitives_bench: the fill shader: %s\n", error.c_str());
            return 1;
        }
    }
    auto fillOnGpu = [&](const Buffer& to, size_t n, uint32_t seed, Input kind) {
        glUseProgram(fill.handle());
        glProgramUniform1ui(fill.handle(), 0, uint32_t(n));
        glProgramUniform1ui(fill.handle(), 1, seed);
        glProgramUniform1ui(fill.handle(), 2, uint32_t(kind));
        glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, to.handle());
        glDispatchCompute(GLuint(std::min<size_t>((n + 255) / 256, 65535)), 1, 1);
        glMemoryBarrier(GL_ALL_BARRIER_BITS);
    };
    auto upload = [&](const Buffer& to, const std::vector<uint32_t>& host) {
        const auto bytes = GLsizeiptr(host.size() * 4);
        if (args.directUpload) {
            glNamedBufferSubData(to.handle(), 0, bytes, host.data());
            return;
        }
        if (args.lean) {
            Buffer once = makeBuffer(host.size());
            glNamedBufferSubData(once.handle(), 0, bytes, host.data());
            glCopyNamedBufferSubData(once.handle(), to.handle(), 0, 0, bytes);
            glFinish();  // before `once` is deleted
            return;
        }
        glNamedBufferSubData(staging.handle(), 0, bytes, host.data());
        glCopyNamedBufferSubData(staging.handle(), to.handle(), 0, 0, bytes);
    };
    // The row's input on the CPU (to verify, and for the kept count), and in `to` on the GPU.
    auto makeInput = [&](const Buffer& to, size_t n, uint32_t seed, Input kind) {
        std::vector<uint32_t> host(n);
        for (size_t i = 0; i < n; ++i) host[i] = inputValue(uint32_t(i), seed, kind);
        if (args.gpuInput) fillOnGpu(to, n, seed, kind);
        else upload(to, host);
        return host;
    };
    Buffer values = wants(args, "sortkv") ? makeBuffer(maxN, dynamic) : Buffer();
    Buffer count = makeBuffer(4);
    Buffer held;
    if (args.holdMiB > 0) {
        held = makeBuffer(size_t(args.holdMiB) << 18, false);
        const uint32_t zero = 0;
        glClearNamedBufferData(held.handle(), GL_R32UI, GL_RED_INTEGER, GL_UNSIGNED_INT, &zero);
    }
    if (args.reserveFirst) {
        const auto maxN32 = uint32_t(maxN);
        prims->reserve(lw::gl45::GpuPrimitives::Op::Compact, maxN32);
        if (sorts)
            prims->reserve(wants(args, "sortkv") ? lw::gl45::GpuPrimitives::Op::RadixSortWithValues : lw::gl45::GpuPrimitives::Op::RadixSort,
                           maxN32);
    }

    // --pass-times: one more run of `op` with a timestamp pair around each dispatch, its kernels' times.
    auto printPassTimes = [&](const std::function<void()>& setup, const std::function<void()>& op) {
        if (!args.passTimes) return;
        setup();
        prims->setPassTiming(true);
        op();
        prims->setPassTiming(false);
        std::printf("  passes (ms):");
        for (const auto& [kernel, ms] : prims->takePassTimes()) std::printf("  %s %.4f", kernel.c_str(), ms);
        std::printf("\n");
    };
    // --spread: the row's runs, fastest to slowest, and how many came within 10 % of the fastest.
    std::vector<double> samples;
    std::vector<double>* samplesOut = args.spread ? &samples : nullptr;
    auto printSpread = [&] {
        if (!args.spread || samples.empty()) return;
        const double fastest = samples.front();
        const auto near = std::count_if(samples.begin(), samples.end(), [&](double x) { return x <= 1.1 * fastest; });
        std::printf("  runs (ms): fastest %.4f, median %.4f, slowest %.4f; %d of %zu within 10 %% of the fastest\n",
                    fastest, samples[samples.size() / 2], samples.back(), int(near), samples.size());
    };
    int failures = 0;
    for (int step = 0; step <= maxLog2 - args.minLog2; ++step) {
        const int k = args.descending ? maxLog2 - step : args.minLog2 + step;
        const size_t n = size_t(1) << k;
        const auto n32 = uint32_t(n);
        if (wants(args, "copy")) {
            const double ms = lw::bench::medianGpuMs(args.runs, [] {}, [&] {
                glCopyNamedBufferSubData(a.handle(), b.handle(), 0, 0, GLsizeiptr(n * 4));
            }, samplesOut);
            row("copy", n, ms, 8.0 * double(n), 0);
            printSpread();
        }
        if (wants(args, "compact")) {
            // 50 % kept: zero or a nonzero key, at random.
            const std::vector<uint32_t> host = makeInput(a, n, uint32_t(k), Input::Compact);
            const size_t kept = size_t(std::count_if(host.begin(), host.end(), [](uint32_t x) { return x != 0; }));
            auto op = [&] { prims->compact(a, b, n32, nullptr, count, 0); };
            const double ms = lw::bench::medianGpuMs(args.runs, [] {}, op, samplesOut);
            row("compact 50%", n, ms, 4.0 * double(n + kept), prims->temporaryBytes(lw::gl45::GpuPrimitives::Op::Compact, n32));
            printSpread();
            printPassTimes([] {}, op);
            if (args.verify) {
                uint32_t m = 0;
                glGetNamedBufferSubData(count.handle(), 0, 4, &m);
                std::vector<uint32_t> got(kept);
                glGetNamedBufferSubData(b.handle(), 0, GLsizeiptr(kept * 4), got.data());
                size_t j = 0;
                bool ok = m == kept;
                for (size_t i = 0; ok && i < n; ++i)
                    if (host[i] != 0) ok = got[j++] == host[i];
                if (!ok) {
                    std::printf("  VERIFY FAILED: compaction\n");
                    ++failures;
                }
            }
        }
        if (wants(args, "scan")) {
            const std::vector<uint32_t> host = makeInput(a, n, uint32_t(k), Input::Scan);
            auto op = [&] { prims->exclusiveScan(a, b, n32); };
            const double ms = lw::bench::medianGpuMs(args.runs, [] {}, op, samplesOut);
            row("exclusive scan", n, ms, 8.0 * double(n), prims->temporaryBytes(lw::gl45::GpuPrimitives::Op::Scan, n32));
            printSpread();
            printPassTimes([] {}, op);
            if (args.verify) {
                std::vector<uint32_t> got(n);
                glGetNamedBufferSubData(b.handle(), 0, GLsizeiptr(n * 4), got.data());
                uint32_t s = 0;
                bool ok = true;
                for (size_t i = 0; ok && i < n; ++i) {
                    ok = got[i] == s;
                    s += host[i];
                }
                if (!ok) {
                    std::printf("  VERIFY FAILED: scan\n");
                    ++failures;
                }
            }
        }
        for (const bool kv : {false, true}) {
            if (!wants(args, kv ? "sortkv" : "sort")) continue;
            // On the CPU only where an upload or the check reads it (--gpu-input refills `a` on the GPU).
            std::vector<uint32_t> host(!args.gpuInput || args.verify ? n : 0);
            for (size_t i = 0; i < host.size(); ++i) host[i] = inputValue(uint32_t(i), uint32_t(k), Input::Sort);
            if (!args.lean && !args.gpuInput) upload(pristine, host);
            auto setup = [&] {
                if (args.gpuInput) fillOnGpu(a, n, uint32_t(k), Input::Sort);
                else if (args.lean) upload(a, host);
                else glCopyNamedBufferSubData(pristine.handle(), a.handle(), 0, 0, GLsizeiptr(n * 4));
            };
            auto op = [&] { prims->radixSort(a, kv ? &values : nullptr, n32, 32); };
            const double ms = lw::bench::medianGpuMs(args.runs, setup, op, samplesOut);
            row(kv ? "sort k+v u32" : "sort keys u32", n, ms, (kv ? 64.0 : 32.0) * double(n),
                prims->temporaryBytes(kv ? lw::gl45::GpuPrimitives::Op::RadixSortWithValues
                                         : lw::gl45::GpuPrimitives::Op::RadixSort,
                                      n32));
            printSpread();
            printPassTimes(setup, op);
            if (args.verify) {
                std::vector<uint32_t> got(n);
                glGetNamedBufferSubData(a.handle(), 0, GLsizeiptr(n * 4), got.data());
                std::sort(host.begin(), host.end());
                if (got != host) {
                    std::printf("  VERIFY FAILED: sort\n");
                    ++failures;
                }
            }
        }
    }
    std::printf("\nGB/s: minimal bytes moved / time (copy, scan: 8 B/elem; compaction: 4 B read + 4 B per kept;\n"
                "sort: 4 passes x (read + write) of the 8-bit-digit onesweep lower bound, 32 B/elem keys, 64 k+v)\n");
    if (failures != 0) {
        std::printf("%d verification failures\n", failures);
        return 1;
    }
    return 0;
}

#include "client/gl45/gpu_primitives.h"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <utility>

#include <fmt/format.h>

#include "client/gl/gl_caps.h"
#include "client/gl/shader.h"
#include "shared/log.h"
#include "gl45_shaders_embedded.h"

namespace lw::gl45 {

namespace {

// Kernel ids and predicates: the #defines of primitives.comp.
enum Kernel : int {
    kReduce = 1,
    kScan = 2,
    kSplit = 3,
    kRadixCount = 4,
    kRadixScatter = 5,
    kSegReduce = 6,
    kSegFixup = 7,
    kRadixMultiSplit = 8,
};
enum Pred : int { kPredFlags = 0, kPredNonZero = 1, kPredBitClear = 2, kPredHead = 3, kPredNone = 4 };

constexpr uint32_t kModeInclusive = 1;
constexpr uint32_t kModeAddBase = 2;
constexpr uint32_t kModeWriteTotal = 4;
constexpr uint32_t kModeCarry = 8;
constexpr uint32_t kModeSumBase = 16;
constexpr uint32_t kModeFromEnd = 32;

// The single pass's look-back words (primitives.comp, SINGLE_PASS): 8 words of counters and the total,
// then LB_SETS sets of one 64-bit descriptor (status and value) per workgroup of a round.
constexpr uint32_t kLookBackSets = 4;
constexpr uint32_t kLookBackTotal = 1 + kLookBackSets;
constexpr uint32_t kLookBackHeader = 8;
// By slices (SLICE_UNITS): 8 words of counters and the total, 8 of counters and SL_RING 64-bit slice
// ends, then SL_RING slots of unit counts. The total is where the look-back keeps it.
constexpr uint32_t kSlicedRing = 4;
constexpr uint32_t kSlicedHeader = 24;

// The shader's element is a tightly packed u32 (std430 uint[] has a 4-byte stride) and its vector loads
// are uvec4: buffers are read from offset 0, so the 16-byte alignment holds.
constexpr size_t kElementBytes = sizeof(uint32_t);
static_assert(kElementBytes == 4u, "u32 elements are what primitives.comp declares");
// Radix counts: 2^8 digits per chunk at most (RADIX in primitives.comp).
constexpr uint32_t kMaxRadix = 256;
// The workgroup is 256 threads: a multiple of 16 for the two-level shared scan (sScanB has WG/16 + 1
// words), 8 warps of 32 on NVIDIA. The shared-memory budget below assumes it.
constexpr uint32_t kWorkgroupSize = 256;

// Constants of GL_KHR_shader_subgroup and GL_NV_shader_thread_group (not all headers carry them).
constexpr GLenum kSubgroupSize = 0x9532;
constexpr GLenum kSubgroupStages = 0x9533;
constexpr GLenum kSubgroupFeatures = 0x9534;
constexpr GLint kSubgroupFeatureVote = 0x2;
constexpr GLint kSubgroupFeatureArithmetic = 0x4;
constexpr GLint kSubgroupFeatureBallot = 0x8;
constexpr GLint kSubgroupFeaturesUsed = kSubgroupFeatureVote | kSubgroupFeatureArithmetic | kSubgroupFeatureBallot;
constexpr GLint kSubgroupFeatureShuffle = 0x10;
constexpr GLint kComputeStageBit = 0x20;

// Inserts `defines` after the first line (#version) of `source`.
std::string withDefines(const char* source, const std::string& defines) {
    std::string text(source);
    const size_t eol = text.find('\n');
    text.insert(eol == std::string::npos ? text.size() : eol + 1, defines);
    return text;
}

uint32_t divUp(uint32_t a, uint32_t b) { return (a + b - 1) / b; }

// Binds elements [first, first + n) of `buffer` (n > 0) as SSBO `binding`: a slice's chunks start at 0.
void bindElements(GLuint binding, const gl::Buffer& buffer, uint32_t first, uint32_t n) {
    glBindBufferRange(GL_SHADER_STORAGE_BUFFER, binding, buffer.handle(), GLintptr(first) * GLintptr(kElementBytes),
                      GLsizeiptr(n) * GLsizeiptr(kElementBytes));
}

// Asks the GPU for its SM count (gl_SMCountNV): with P a multiple of it every SM gets the same number of
// equal chunks, so no SM idles through a last, partial wave.
uint32_t nvidiaSmCount() {
    std::string error;
    gl::Program program = gl::compileComputeProgram(R"(#version 450
#extension GL_NV_shader_thread_group : require
layout(local_size_x = 1) in;
layout(std430, binding = 0) writeonly buffer Out { uint smCount; };
void main() { smCount = gl_SMCountNV; }
)",
                                                    "sm_count.comp", error);
    if (!program) return 0;
    gl::Buffer buffer = createBuffer(sizeof(uint32_t), true);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, buffer.handle());
    glUseProgram(program.handle());
    glDispatchCompute(1, 1, 1);
    glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
    uint32_t sms = 0;
    glGetNamedBufferSubData(buffer.handle(), 0, sizeof(uint32_t), &sms);
    glUseProgram(0);
    return sms;
}

}  // namespace

gl::Buffer createBuffer(size_t bytes, bool readBack) {
    GLuint name = 0;
    glCreateBuffers(1, &name);
    gl::Buffer buffer(name);
    glNamedBufferStorage(name, GLsizeiptr(std::max<size_t>(bytes, 4)), nullptr,
                         GL_DYNAMIC_STORAGE_BIT | (readBack ? GL_CLIENT_STORAGE_BIT : 0));
    return buffer;
}

std::unique_ptr<GpuPrimitives> GpuPrimitives::create(std::string& error, const PrimitivesOptions& options) {
    error.clear();
    if (gl::currentIsEs() || gl::currentVersion() < 43) {
        error = fmt::format("GpuPrimitives: needs a desktop GL 4.3+ context with compute shaders, the current one "
                            "is '{}'",
                            reinterpret_cast<const char*>(glGetString(GL_VERSION)));
        return nullptr;
    }
    std::unique_ptr<GpuPrimitives> p(new GpuPrimitives());
    p->wg_ = kWorkgroupSize;

    GLint sharedBytes = 0;
    glGetIntegerv(GL_MAX_COMPUTE_SHARED_MEMORY_SIZE, &sharedBytes);
    // ITEMS = 8 for scan, compaction and the reductions: on an H100 tiles of 256 x 16 made compaction 13-40 %
    // slower than 256 x 8 from 2^22 to 2^28 (0.604 against 0.484 ms at 2^27) and the scan 1-9 % (README,
    // "Tile size"). The radix passes take their own ITEMS (below).
    p->items_ = options.itemsPerThread != 0 ? options.itemsPerThread : 8u;
    if (p->items_ % 4 != 0 || p->items_ > 32) {
        error = fmt::format("GpuPrimitives: itemsPerThread = {} must be a multiple of 4 and <= 32", p->items_);
        return nullptr;
    }
    if (options.radixBitsPerPass != 4 && options.radixBitsPerPass != 8) {
        error = fmt::format("GpuPrimitives: radixBitsPerPass = {}, expected 4 or 8", options.radixBitsPerPass);
        return nullptr;
    }
    p->radixBits_ = options.radixBitsPerPass;
    p->foldChunkScan_ = options.foldChunkScan;
    if (options.foldFromChunkEnd && !options.foldChunkScan) {
        error = "GpuPrimitives: foldFromChunkEnd needs foldChunkScan (the chunk's end comes from its count)";
        return nullptr;
    }
    p->foldFromChunkEnd_ = options.foldFromChunkEnd;
    p->singlePass_ = options.singlePass;
    if (options.singlePassUnitTiles < 1 || options.singlePassUnitTiles > 64) {
        error = fmt::format("GpuPrimitives: singlePassUnitTiles = {}, expected 1 to 64", options.singlePassUnitTiles);
        return nullptr;
    }
    p->unitTiles_ = options.singlePassUnitTiles;
    if (options.singlePassSliceTiles != 0 &&
        (options.singlePassSliceTiles < 16 || options.singlePassSliceTiles > 8192)) {
        error = fmt::format("GpuPrimitives: singlePassSliceTiles = {}, expected 0 (look-back) or 16 to 8192",
                            options.singlePassSliceTiles);
        return nullptr;
    }
    if (options.singlePassSliceTiles % options.singlePassUnitTiles != 0) {
        error = fmt::format("GpuPrimitives: singlePassSliceTiles = {} is not a multiple of singlePassUnitTiles = {}",
                            options.singlePassSliceTiles, options.singlePassUnitTiles);
        return nullptr;
    }
    if (options.singlePassSliceTiles != 0 && !options.singlePass) {
        error = fmt::format("GpuPrimitives: singlePassSliceTiles = {} needs singlePass", options.singlePassSliceTiles);
        return nullptr;
    }
    p->sliceTiles_ = options.singlePassSliceTiles;
    // llvmpipe with more than one thread gave wrong single-pass results: read back after the dispatch,
    // tiles were missing and the look-back's done counters short of the tile count, as if the dispatch
    // had ended with workgroups still waiting on their predecessors. One thread runs it correctly.
    const char* renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
    const char* lpThreads = std::getenv("LP_NUM_THREADS");
    if (p->singlePass_ && renderer != nullptr && std::strstr(renderer, "llvmpipe") != nullptr &&
        (lpThreads == nullptr || std::strcmp(lpThreads, "1") != 0)) {
        lw::log::warn("GpuPrimitives: the single pass needs LP_NUM_THREADS=1 on llvmpipe; using Paper I's steps");
        p->singlePass_ = false;
    }
    // Its look-back descriptors are 64-bit words.
    if (p->singlePass_ && !gl::currentHasExtension("GL_ARB_gpu_shader_int64")) {
        lw::log::warn("GpuPrimitives: the single pass needs GL_ARB_gpu_shader_int64; using Paper I's steps");
        p->singlePass_ = false;
    }
    // Slices are whole tiles, so a slice's first element keeps the 16-byte alignment of the vector loads;
    // the binding offset must also meet the SSBO offset alignment (16 to 256 bytes on common drivers).
    if (options.sliceElements != 0) {
        const uint32_t tile = kWorkgroupSize * p->items_;
        p->slice_ = std::max(options.sliceElements / tile, 1u) * tile;
        GLint alignment = 0;
        glGetIntegerv(GL_SHADER_STORAGE_BUFFER_OFFSET_ALIGNMENT, &alignment);
        if (alignment <= 0 || (size_t(p->slice_) * kElementBytes) % size_t(alignment) != 0) {
            error = fmt::format("GpuPrimitives: slices of {} elements do not meet this GPU's SSBO offset alignment "
                                "of {} bytes",
                                p->slice_, alignment);
            return nullptr;
        }
    }

    GLint64 maxBlock = 0;
    glGetInteger64v(GL_MAX_SHADER_STORAGE_BLOCK_SIZE, &maxBlock);
    p->maxElements_ = uint32_t(std::min<GLint64>(maxBlock / GLint64(kElementBytes), GLint64(UINT32_MAX) - 1));

    if (!options.forceSharedMemory && gl::currentHasExtension("GL_KHR_shader_subgroup")) {
        GLint size = 0, stages = 0, features = 0;
        glGetIntegerv(kSubgroupSize, &size);
        glGetIntegerv(kSubgroupStages, &stages);
        glGetIntegerv(kSubgroupFeatures, &features);
        // blockExclusiveScan keeps WG/16 + 1 subgroup sums: subgroups narrower than 16 take the fallback.
        // (vote and ballot: the single pass's look-back, one status per lane)
        if (size >= 16 && (stages & kComputeStageBit) != 0 && (features & kSubgroupFeaturesUsed) == kSubgroupFeaturesUsed) {
            p->useSubgroups_ = true;
            p->subgroupSize_ = uint32_t(size);
        }
    }
    if (options.maxWorkgroups != 0) {
        p->maxGroups_ = options.maxWorkgroups;
    } else {
        const uint32_t sms = gl::currentHasExtension("GL_NV_shader_thread_group") ? nvidiaSmCount() : 0;
        p->maxGroups_ = sms != 0 ? 8 * sms : 1024;
    }
    // One tile of the in-place step-2 scan must cover P comfortably, and the radix counts (256 * P) must
    // stay one scan's worth: P <= 2^16.
    p->maxGroups_ = std::clamp<uint32_t>(p->maxGroups_, 1, 65536);

    // Compile the scan now so a broken driver shows at create(), not in the middle of a frame; a
    // subgroup variant that does not compile falls back to shared memory.
    auto scansCompile = [&p] { return p->program(kScan) && (!p->singlePass_ || p->program(kScan, kPredNone, false, false, 0, true)); };
    if (!scansCompile()) {
        if (p->useSubgroups_) {
            lw::log::warn("GpuPrimitives: subgroup variant failed to compile; using the shared-memory scan");
            p->useSubgroups_ = false;
            p->programs_.clear();
        }
        if (!scansCompile()) {
            error = "GpuPrimitives: primitives.comp failed to compile (see log)";
            return nullptr;
        }
    }
    // The multi-split's peer masks are one ballot word, and the group's count travels by shuffle:
    // subgroups of up to 32 lanes that tile the workgroup. Elsewhere (64-wide subgroups, none at all) its
    // lanes are 32 threads exchanging digits through shared memory.
    if (p->useSubgroups_ && p->subgroupSize_ <= 32 && kWorkgroupSize % p->subgroupSize_ == 0) {
        GLint features = 0;
        glGetIntegerv(kSubgroupFeatures, &features);
        p->matchSubgroup_ = (features & kSubgroupFeatureShuffle) != 0;
    }
    // (After the scans' compile check: a subgroup variant that failed there takes the threads instead.)
    p->multiSplit_ = options.radixRanking == RadixRanking::MultiSplit ||
                     (options.radixRanking == RadixRanking::Auto && p->matchSubgroup_);
    const bool tunedRadix = p->multiSplit_ && p->matchSubgroup_;
    // Without the tuned multi-split, 16 where a workgroup may have 48 KiB of shared memory (NVIDIA's GL), 8
    // where only GL's guaranteed 32 KiB (llvmpipe), or what itemsPerThread asks for; what the scatter needs
    // of it is checked below.
    const uint32_t untunedRadixItems =
        options.itemsPerThread != 0 ? p->items_ : (sharedBytes >= 48 * 1024 ? 16u : 8u);
    p->radixItems_ = options.radixItemsPerThread != 0 ? options.radixItemsPerThread
                     : tunedRadix                      ? 12u
                                                       : untunedRadixItems;
    // The scatter with values stages 2 * 256 * ITEMS words; the rounds' rank histogram (16 * 256 words and
    // padding) shares them, the multi-split's per-warp digit counts (256 per warp) come on top; plus
    // 2 KiB of digit bases and offsets and 1 KiB of scan scratch. ITEMS = 12: 36 KiB with the
    // multi-split on 32-lane subgroups, 28 KiB with the rounds; ITEMS = 8: 28 / 20.5 KiB.
    const size_t stageWords = 2 * size_t(kWorkgroupSize) * p->radixItems_;
    const size_t scatterWords =
        (p->multiSplit_ ? stageWords + kWorkgroupSize / p->lanes() * kMaxRadix
                        : std::max(stageWords, size_t(16 * kWorkgroupSize + kWorkgroupSize / 2))) +
        4 * kMaxRadix;
    if (p->radixItems_ % 4 != 0 || p->radixItems_ > 32 || scatterWords * kElementBytes > size_t(sharedBytes)) {
        error = fmt::format("GpuPrimitives: radix items per thread = {} must be a multiple of 4, <= 32, and the "
                            "radix scatter's {} bytes of shared memory must fit this GPU's {}",
                            p->radixItems_, scatterWords * kElementBytes, sharedBytes);
        return nullptr;
    }
    // Short chunks hide the multi-split's latency: on an H100, 4,224 workgroups sorted 2^28 keys in
    // 14.5 ms against 17.4 with 1,056 (tiles of 2,048), and in 12.7 against 13.2 with 2,112 (3,072; README).
    p->radixGroups_ = std::clamp<uint32_t>(
        options.radixWorkgroups != 0 ? options.radixWorkgroups : tunedRadix ? 4 * p->maxGroups_ : p->maxGroups_, 1,
        65536);
    lw::log::debug("GpuPrimitives: {}", p->description());
    return p;
}

GpuPrimitives::~GpuPrimitives() {
    for (const TimedPass& pass : timedPasses_) glDeleteQueries(2, pass.queries);
}

std::vector<std::pair<std::string, double>> GpuPrimitives::takePassTimes() {
    auto name = [](int kernel) -> std::string {
        switch (kernel) {
            case kReduce: return "count";
            case kScan: return "scan";
            case kSplit: return "split";
            case kRadixCount: return "radix count";
            case kRadixScatter: return "radix 4-bit rounds";
            case kRadixMultiSplit: return "radix multi-split";
            case kSegReduce: return "segmented reduce";
            case kSegFixup: return "segment fix-up";
            default: return fmt::format("kernel {}", kernel);
        }
    };
    std::vector<std::pair<std::string, double>> times;
    for (const TimedPass& pass : timedPasses_) {
        GLuint64 t0 = 0, t1 = 0;
        glGetQueryObjectui64v(pass.queries[0], GL_QUERY_RESULT, &t0);
        glGetQueryObjectui64v(pass.queries[1], GL_QUERY_RESULT, &t1);
        glDeleteQueries(2, pass.queries);
        const std::string kernel = name(pass.kernel);
        auto it = std::find_if(times.begin(), times.end(), [&](const auto& t) { return t.first == kernel; });
        if (it == times.end()) it = times.insert(times.end(), {kernel, 0.0});
        it->second += double(t1 - t0) * 1e-6;
    }
    timedPasses_.clear();
    return times;
}

std::string GpuPrimitives::radixRanking() const {
    const std::string tiles = fmt::format("tiles {}x{}, P <= {}", wg_, radixItems_, radixGroups_);
    if (!multiSplit_) return "4-bit rounds, " + tiles;
    if (matchSubgroup_) return fmt::format("multi-split, ballots ({}-lane subgroups), {}", lanes(), tiles);
    return "multi-split, lanes exchanged in shared memory, " + tiles;
}

std::string GpuPrimitives::singlePassDescription() const {
    if (sliceTiles_ != 0)
        return fmt::format("scan and compaction in a single pass (the steps by slices of {} tiles, units of {})",
                           sliceTiles_, unitTiles_);
    return fmt::format("scan and compaction in a single pass (look-back units of {} tiles)", unitTiles_);
}

std::string GpuPrimitives::description() const {
    return fmt::format("tile {}x{}, P <= {}, {}, radix {} bits/pass ({}), {}, {}, max {} elements", wg_, items_,
                       maxGroups_,
                       useSubgroups_ ? fmt::format("subgroup arithmetic ({} wide)", subgroupSize_)
                                     : std::string("shared-memory scan"),
                       radixBits_, radixRanking(), slice_ != 0 ? fmt::format("slices of {} elements", slice_) : "one slice",
                       singlePass_ ? singlePassDescription() :
                       !foldChunkScan_   ? "three steps"
                       : foldFromChunkEnd_ ? "step 2 folded into step 3, each chunk from its end"
                                           : "step 2 folded into step 3",
                       maxElements_);
}

const gl::Program& GpuPrimitives::program(int kernel, int pred, bool values, bool writeInvalid, int segOp,
                                          bool singlePass) {
    const uint64_t key = uint64_t(kernel) | uint64_t(pred) << 8 | uint64_t(values) << 16 |
                         uint64_t(writeInvalid) << 17 | uint64_t(segOp) << 18 | uint64_t(singlePass) << 24;
    auto it = programs_.find(key);
    if (it != programs_.end()) return it->second;
    // The radix passes' tiles have their own ITEMS (radixPlan).
    const bool radixKernel = kernel == kRadixCount || kernel == kRadixScatter || kernel == kRadixMultiSplit;
    const std::string defines =
        fmt::format("#define KERNEL {}\n#define WG {}\n#define ITEMS {}\n#define USE_SUBGROUP {}\n#define PRED {}\n"
                    "#define HAS_VALUES {}\n#define SPLIT_WRITE_INVALID {}\n#define SEG_OP {}\n#define SINGLE_PASS {}\n"
                    "#define LANES {}\n#define MATCH_SUBGROUP {}\n#define LB_TILES {}\n#define SLICE_UNITS {}\n",
                    kernel, wg_, radixKernel ? radixItems_ : items_, useSubgroups_ ? 1 : 0, pred, values ? 1 : 0,
                    writeInvalid ? 1 : 0, segOp, singlePass ? 1 : 0, lanes(), matchSubgroup_ ? 1 : 0, unitTiles_,
                    sliceTiles_ / unitTiles_);
    std::string error;
    gl::Program prog = gl::compileComputeProgram(withDefines(kShader_primitives_comp, defines),
                                                 fmt::format("primitives.comp[kernel {}, pred {}, values {}]",
                                                             kernel, pred, values ? 1 : 0),
                                                 error);
    if (!prog) lw::log::error("{}", error);
    if (prog) programKernels_[prog.handle()] = kernel;
    return programs_.emplace(key, std::move(prog)).first->second;
}

GpuPrimitives::Plan GpuPrimitives::plan(uint32_t n, uint32_t items, uint32_t maxGroups) const {
    Plan p;
    const uint32_t tiles = divUp(n, wg_ * items);
    const uint32_t groups = std::min(std::max(tiles, 1u), maxGroups);
    p.chunkTiles = divUp(std::max(tiles, 1u), groups);
    // No workgroup without a tile: P = the chunks actually needed.
    p.groups = divUp(std::max(tiles, 1u), p.chunkTiles);
    return p;
}

size_t GpuPrimitives::partialsFor(const Plan& p) { return (2 * size_t(p.groups) + 2) * kElementBytes; }

uint32_t GpuPrimitives::singlePassGroups(uint32_t n) const {
    // One workgroup per unit, at most P.
    return std::min(std::max(divUp(n, wg_ * items_ * unitTiles_), 1u), maxGroups_);
}

size_t GpuPrimitives::lookBackBytes(uint32_t groups) const {
    if (sliceTiles_ != 0) return (kSlicedHeader + size_t(kSlicedRing) * (sliceTiles_ / unitTiles_)) * kElementBytes;
    return (kLookBackHeader + 2 * size_t(kLookBackSets) * groups) * kElementBytes;
}

void GpuPrimitives::dispatchSinglePass(const gl::Program& prog, uint32_t n, uint32_t mode) {
    const uint32_t groups = singlePassGroups(n);
    ensure(partials_, partialsBytes_, lookBackBytes(groups));
    // The counters and the descriptors (their status) start at zero.
    glClearNamedBufferSubData(partials_.handle(), GL_R32UI, 0, GLsizeiptr(lookBackBytes(groups)), GL_RED_INTEGER,
                              GL_UNSIGNED_INT, nullptr);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 7, partials_.handle());
    dispatch(prog, Plan{groups, 0}, n, 0, mode, 0, 0, groups);
}

void GpuPrimitives::ensure(gl::Buffer& buffer, size_t& capacity, size_t bytes) {
    if (buffer && capacity >= bytes) return;
    // Grow by half again, so a slowly growing n does not reallocate every call.
    const size_t size = std::max(bytes, capacity + capacity / 2);
    buffer = gl::Buffer();  // free the old one first: at 2^28 elements each is a GiB
    buffer = createBuffer(size);
    capacity = size;
}

bool GpuPrimitives::checkSize(const gl::Buffer& buffer, uint32_t n, const char* what, const char* call) const {
    if (!buffer) {
        lw::log::error("GpuPrimitives::{}: {} buffer is empty", call, what);
        return false;
    }
    GLint64 size = 0;
    glGetNamedBufferParameteri64v(buffer.handle(), GL_BUFFER_SIZE, &size);
    if (size < GLint64(n) * GLint64(kElementBytes)) {
        lw::log::error("GpuPrimitives::{}: {} buffer holds {} bytes, {} elements need {}", call, what, size, n,
                       uint64_t(n) * kElementBytes);
        return false;
    }
    if (n > maxElements_) {
        lw::log::error("GpuPrimitives::{}: n = {} exceeds this GPU's {} elements per SSBO binding", call, n,
                       maxElements_);
        return false;
    }
    return true;
}

void GpuPrimitives::dispatch(const gl::Program& prog, const Plan& p, uint32_t n, uint32_t shift, uint32_t mode,
                             uint32_t totalIndex, uint32_t digitBits, uint32_t groups, uint32_t carryIndex) {
    const GLuint h = prog.handle();
    glUseProgram(h);
    glProgramUniform1ui(h, 0, n);
    glProgramUniform1ui(h, 1, p.chunkTiles);
    glProgramUniform1ui(h, 2, shift);
    glProgramUniform1ui(h, 3, p.groups);
    glProgramUniform1ui(h, 4, mode);
    glProgramUniform1ui(h, 5, totalIndex);
    glProgramUniform1ui(h, 6, digitBits);
    glProgramUniform1ui(h, 7, carryIndex);
    if (passTiming_) {
        TimedPass pass{programKernels_[h], {0, 0}};
        glGenQueries(2, pass.queries);
        glQueryCounter(pass.queries[0], GL_TIMESTAMP);
        glDispatchCompute(groups, 1, 1);
        glQueryCounter(pass.queries[1], GL_TIMESTAMP);
        timedPasses_.push_back(pass);
    } else {
        glDispatchCompute(groups, 1, 1);
    }
    // Every pass reads what the one before wrote, as SSBO.
    glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
}

void GpuPrimitives::scan(const gl::Buffer& in, gl::Buffer& out, uint32_t n, bool inclusive) {
    if (singlePass_) {
        glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, in.handle());
        glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, out.handle());
        dispatchSinglePass(program(kScan, kPredNone, false, false, 0, true), n, inclusive ? kModeInclusive : 0);
        return;
    }
    const uint32_t step = sliceFor(n);
    const uint32_t slices = divUp(n, step);
    const Plan p = plan(step);
    ensure(partials_, partialsBytes_, partialsFor(p));
    const Plan one{1, divUp(p.groups, wg_ * items_)};
    const uint32_t inclusiveBit = inclusive ? kModeInclusive : 0;
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 4, partials_.handle());
    for (uint32_t s = 0; s < slices; ++s) {
        const uint32_t first = s * step, count = std::min(step, n - first);
        // Step 1: chunk sums.
        bindElements(0, in, first, count);
        dispatch(program(kReduce, kPredNone), p, count, 0, 0, 0, 0, p.groups);
        // (In place, as the radix counts are, stays correct: a slice's step 1 reads only elements no
        // earlier slice wrote.)
        if (foldChunkScan_) {
            // Steps 2-3: each chunk scanned from the sum of the chunks before it and the slices before.
            bindElements(2, out, first, count);
            const uint32_t carry = s > 0 ? kModeCarry : 0;
            const uint32_t fromEnd = foldFromChunkEnd_ ? kModeFromEnd : 0;
            dispatch(program(kScan), p, count, 0, kModeSumBase | kModeWriteTotal | carry | inclusiveBit | fromEnd,
                     totalSlot(p, s, slices), 0, p.groups, s > 0 ? totalSlot(p, s - 1, slices) : 0);
            continue;
        }
        // Step 2: one workgroup scans the P sums in place, from the slices' total so far; the new total
        // lands at partials_[P].
        glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, partials_.handle());
        glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, partials_.handle());
        dispatch(program(kScan), one, p.groups, 0, kModeWriteTotal | (s > 0 ? kModeCarry : 0), p.groups, 0, 1, p.groups);
        // Step 3: each chunk scanned from its offset.
        bindElements(0, in, first, count);
        bindElements(2, out, first, count);
        dispatch(program(kScan), p, count, 0, kModeAddBase | inclusiveBit, 0, 0, p.groups);
    }
}

void GpuPrimitives::exclusiveScan(const gl::Buffer& in, gl::Buffer& out, uint32_t n) {
    if (n == 0 || !checkSize(in, n, "input", "exclusiveScan") || !checkSize(out, n, "output", "exclusiveScan"))
        return;
    scan(in, out, n, false);
    glMemoryBarrier(GL_ALL_BARRIER_BITS);
}

void GpuPrimitives::inclusiveScan(const gl::Buffer& in, gl::Buffer& out, uint32_t n) {
    if (n == 0 || !checkSize(in, n, "input", "inclusiveScan") || !checkSize(out, n, "output", "inclusiveScan"))
        return;
    scan(in, out, n, true);
    glMemoryBarrier(GL_ALL_BARRIER_BITS);
}

void GpuPrimitives::countAndScan(const Plan& p, const gl::Buffer& keys, const gl::Buffer* flags, uint32_t first,
                                 uint32_t n, int pred, uint32_t bit, bool carry) {
    bindElements(0, keys, first, n);
    if (flags != nullptr) bindElements(5, *flags, first, n);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 4, partials_.handle());
    dispatch(program(kReduce, pred), p, n, bit, 0, 0, 0, p.groups);
    const Plan one{1, divUp(p.groups, wg_ * items_)};
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, partials_.handle());
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, partials_.handle());
    dispatch(program(kScan), one, p.groups, 0, kModeWriteTotal | (carry ? kModeCarry : 0), p.groups, 0, 1, p.groups);
}

uint32_t GpuPrimitives::compactInto(const gl::Buffer& in, gl::Buffer& out, uint32_t n, const gl::Buffer* flags) {
    const int pred = flags != nullptr ? kPredFlags : kPredNonZero;
    if (singlePass_) {
        glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, in.handle());
        glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, out.handle());
        if (flags != nullptr) glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 5, flags->handle());
        dispatchSinglePass(program(kSplit, pred, false, false, 0, true), n, 0);
        return kLookBackTotal;
    }
    const uint32_t step = sliceFor(n);
    const uint32_t slices = divUp(n, step);
    const Plan p = plan(step);
    ensure(partials_, partialsBytes_, partialsFor(p));
    for (uint32_t s = 0; s < slices; ++s) {
        const uint32_t first = s * step, count = std::min(step, n - first);
        uint32_t mode = 0, total = p.groups, carry = 0;
        if (foldChunkScan_) {
            // Step 1 alone; step 3 adds up the counts before each chunk and the slices' running total.
            bindElements(0, in, first, count);
            if (flags != nullptr) bindElements(5, *flags, first, count);
            glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 4, partials_.handle());
            dispatch(program(kReduce, pred), p, count, 0, 0, 0, 0, p.groups);
            mode = kModeSumBase | kModeWriteTotal | (s > 0 ? kModeCarry : 0) | (foldFromChunkEnd_ ? kModeFromEnd : 0);
            total = totalSlot(p, s, slices);
            carry = s > 0 ? totalSlot(p, s - 1, slices) : 0;
        } else {
            countAndScan(p, in, flags, first, count, pred, 0, s > 0);
        }
        // Step 3: chunk g's kept elements go to its start, which counts from the input's start.
        bindElements(0, in, first, count);
        glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, out.handle());
        if (flags != nullptr) bindElements(5, *flags, first, count);
        dispatch(program(kSplit, pred), p, count, 0, mode, total, 0, p.groups, carry);
    }
    return p.groups;
}

uint32_t GpuPrimitives::readPartial(uint32_t index) {
    glMemoryBarrier(GL_ALL_BARRIER_BITS);
    uint32_t value = 0;
    glGetNamedBufferSubData(partials_.handle(), GLintptr(index) * GLintptr(kElementBytes), kElementBytes, &value);
    return value;
}

void GpuPrimitives::compact(const gl::Buffer& in, gl::Buffer& out, uint32_t n, const gl::Buffer* flags,
                            gl::Buffer& countOut, size_t countOffset) {
    if (n == 0) {
        const uint32_t zero = 0;
        glNamedBufferSubData(countOut.handle(), GLintptr(countOffset), kElementBytes, &zero);
        return;
    }
    if (!checkSize(in, n, "input", "compact") || !checkSize(out, n, "output", "compact") ||
        (flags != nullptr && !checkSize(*flags, n, "flags", "compact")))
        return;
    const uint32_t count = compactInto(in, out, n, flags);
    glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
    glCopyNamedBufferSubData(partials_.handle(), countOut.handle(), GLintptr(count) * GLintptr(kElementBytes),
                             GLintptr(countOffset), kElementBytes);
    glMemoryBarrier(GL_ALL_BARRIER_BITS);
}

uint32_t GpuPrimitives::compact(const gl::Buffer& in, gl::Buffer& out, uint32_t n, const gl::Buffer* flags) {
    if (n == 0) return 0;
    if (!checkSize(in, n, "input", "compact") || !checkSize(out, n, "output", "compact") ||
        (flags != nullptr && !checkSize(*flags, n, "flags", "compact")))
        return 0;
    return readPartial(compactInto(in, out, n, flags));
}

uint32_t GpuPrimitives::split(const gl::Buffer& keys, const gl::Buffer* values, gl::Buffer& outKeys,
                              gl::Buffer* outValues, uint32_t n, const SplitPredicate& predicate) {
    if (n == 0) return 0;
    if ((values == nullptr) != (outValues == nullptr)) {
        lw::log::error("GpuPrimitives::split: values and outValues must both be given or both be null");
        return 0;
    }
    if (!checkSize(keys, n, "keys", "split") || !checkSize(outKeys, n, "outKeys", "split") ||
        (values != nullptr && (!checkSize(*values, n, "values", "split") ||
                               !checkSize(*outValues, n, "outValues", "split"))) ||
        (predicate.flags != nullptr && !checkSize(*predicate.flags, n, "flags", "split")))
        return 0;
    if (predicate.flags == nullptr && predicate.bit > 31) {
        lw::log::error("GpuPrimitives::split: bit = {}, expected 0..31", predicate.bit);
        return 0;
    }
    const int pred = predicate.flags != nullptr ? kPredFlags : kPredBitClear;
    // One slice: the invalid elements' offsets need the whole input's valid count.
    const Plan p = plan(n);
    ensure(partials_, partialsBytes_, partialsFor(p));
    countAndScan(p, keys, predicate.flags, 0, n, pred, predicate.bit, false);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, keys.handle());
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, outKeys.handle());
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 4, partials_.handle());
    if (values != nullptr) {
        glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, values->handle());
        glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 3, outValues->handle());
    }
    if (predicate.flags != nullptr) glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 5, predicate.flags->handle());
    dispatch(program(kSplit, pred, values != nullptr, true), p, n, predicate.bit, 0, p.groups, 0, p.groups);
    return readPartial(p.groups);
}

void GpuPrimitives::radixSort(gl::Buffer& keys, gl::Buffer* values, uint32_t n, uint32_t bits) {
    if (n <= 1) return;
    if (bits == 0 || bits > 32) {
        lw::log::error("GpuPrimitives::radixSort: bits = {}, expected 1..32", bits);
        return;
    }
    if (!checkSize(keys, n, "keys", "radixSort") || (values != nullptr && !checkSize(*values, n, "values", "radixSort")))
        return;
    const Plan p = radixPlan(n);
    reserve(values != nullptr ? Op::RadixSortWithValues : Op::RadixSort, n);

    GLuint srcK = keys.handle(), dstK = sortKeys_.handle();
    GLuint srcV = values != nullptr ? values->handle() : 0, dstV = values != nullptr ? sortValues_.handle() : 0;
    const gl::Program& count = program(kRadixCount);
    const gl::Program& scatter = program(multiSplit_ ? kRadixMultiSplit : kRadixScatter, kPredNone, values != nullptr);
    for (uint32_t shift = 0; shift < bits; shift += radixBits_) {
        const uint32_t digitBits = std::min(radixBits_, bits - shift);
        const uint32_t digits = 1u << digitBits;
        // Step 1: per-chunk digit histograms, digit-major.
        glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, srcK);
        glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 4, counts_.handle());
        dispatch(count, p, n, shift, 0, 0, digitBits, p.groups);
        // Step 2: one exclusive scan over digits * P counts (itself Paper I's scan, O(P) temporaries).
        scan(counts_, counts_, digits * p.groups, false);
        // Step 3: the multi-way split.
        glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, srcK);
        glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, dstK);
        glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 4, counts_.handle());
        if (values != nullptr) {
            glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, srcV);
            glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 3, dstV);
        }
        dispatch(scatter, p, n, shift, 0, 0, digitBits, p.groups);
        std::swap(srcK, dstK);
        std::swap(srcV, dstV);
    }
    // An odd number of passes leaves the result in the ping-pong buffers (never for 32 bits).
    if (srcK != keys.handle()) {
        glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
        glCopyNamedBufferSubData(srcK, keys.handle(), 0, 0, GLsizeiptr(n) * GLsizeiptr(kElementBytes));
        if (values != nullptr)
            glCopyNamedBufferSubData(srcV, values->handle(), 0, 0, GLsizeiptr(n) * GLsizeiptr(kElementBytes));
    }
    glMemoryBarrier(GL_ALL_BARRIER_BITS);
}

uint32_t GpuPrimitives::reduceByKey(const gl::Buffer& keys, const gl::Buffer& values, gl::Buffer& outKeys,
                                    gl::Buffer& outValues, uint32_t n, ReduceOp op) {
    if (n == 0) return 0;
    if (!checkSize(keys, n, "keys", "reduceByKey") || !checkSize(values, n, "values", "reduceByKey") ||
        !checkSize(outKeys, n, "outKeys", "reduceByKey") || !checkSize(outValues, n, "outValues", "reduceByKey"))
        return 0;
    const int segOp = op == ReduceOp::Sum ? 0 : op == ReduceOp::Min ? 1 : 2;
    // Steps 1-2: segment heads per chunk, scanned: chunk g's first segment index.
    const Plan p = plan(n);
    ensure(partials_, partialsBytes_, partialsFor(p));
    countAndScan(p, keys, nullptr, 0, n, kPredHead, 0, false);
    // Step 3: reduce each chunk; leads at partials_[P + 1 + g].
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, keys.handle());
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, values.handle());
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, outKeys.handle());
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 3, outValues.handle());
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 4, partials_.handle());
    dispatch(program(kSegReduce, kPredNone, true, false, segOp), p, n, 0, 0, p.groups, 0, p.groups);
    // Step 4: segments running across chunks take the leads of the chunks they cover.
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 6, outValues.handle());
    dispatch(program(kSegFixup, kPredNone, true, false, segOp), p, n, 0, 0, p.groups, 0, divUp(p.groups, wg_));
    return readPartial(p.groups);
}

size_t GpuPrimitives::scanPartialsBytes(uint32_t n) const {
    return singlePass_ ? lookBackBytes(singlePassGroups(n)) : partialsFor(plan(sliceFor(n)));
}

size_t GpuPrimitives::temporaryBytes(Op op, uint32_t n) const {
    const Plan p = plan(n);
    const size_t partials = partialsFor(p);
    switch (op) {
        case Op::Scan:
        case Op::Compact: return scanPartialsBytes(n);
        case Op::Split:
        case Op::ReduceByKey: return partials;
        case Op::RadixSort:
        case Op::RadixSortWithValues: {
            const Plan r = radixPlan(n);
            const size_t counts = size_t(1u << radixBits_) * r.groups * kElementBytes;
            // The counts' own scan needs partials for (radix * P) elements.
            const size_t countPartials = std::max(partials, scanPartialsBytes((1u << radixBits_) * r.groups));
            const size_t pingPong = size_t(n) * kElementBytes * (op == Op::RadixSortWithValues ? 2 : 1);
            return counts + countPartials + pingPong;
        }
    }
    return 0;
}

void GpuPrimitives::reserve(Op op, uint32_t n) {
    const Plan p = plan(n);
    size_t partials = partialsFor(p);
    if (op == Op::RadixSort || op == Op::RadixSortWithValues) {
        ensure(sortKeys_, sortKeysBytes_, size_t(n) * kElementBytes);
        if (op == Op::RadixSortWithValues) ensure(sortValues_, sortValuesBytes_, size_t(n) * kElementBytes);
        const Plan r = radixPlan(n);
        ensure(counts_, countsBytes_, size_t(kMaxRadix) * r.groups * kElementBytes);
        // the counts' own scan (radixSort)
        partials = std::max(partials, scanPartialsBytes((1u << radixBits_) * r.groups));
    } else if (op == Op::Scan || op == Op::Compact) {
        partials = scanPartialsBytes(n);
    }
    ensure(partials_, partialsBytes_, partials);
}

size_t GpuPrimitives::allocatedBytes() const {
    return partialsBytes_ + countsBytes_ + sortKeysBytes_ + sortValuesBytes_;
}

}  // namespace lw::gl45

// gl45_bandwidth_bench: what GL 4.5 compute can stream on this GPU, and which access pattern of the
// primitives (client/gl45/shaders/primitives.comp) costs what. The yardstick for gl45_primitives_bench:
// glCopyBufferSubData is not one (on NVIDIA it runs on a copy engine, far below what shaders reach).
//
// Every row streams N u32 through one compute dispatch, 256 threads a workgroup, tiles of 256 * 16
// elements (the primitives' tile), loaded as uvec4:
//   order    interleaved: tile i goes to workgroup i mod P (all resident workgroups walk one window);
//            chunked: workgroup g walks tiles [g*N/P, (g+1)*N/P) in order (Paper I's contiguous chunks)
//   lanes    striped: load j of thread t is vector tile*1024 + j*256 + t (a warp reads 512 contiguous
//            bytes); blocked: thread t owns the 16 consecutive elements t*16 .. t*16+15 (4 vectors)
//   op       read (sum, one atomic per workgroup) or copy (read + write the same pattern)
//   storage  dynamic (GL_DYNAMIC_STORAGE_BIT, what createBuffer gives) or none (flags 0: no CPU access)
//
//   gl45_bandwidth_bench                                   # N = 2^24, 2^26, 2^28 (what fits)
//   gl45_bandwidth_bench --min-log2 28 --max-log2 28 --workgroups 1056,4224 --runs 9
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "client/gl/shader.h"
#include "client/gl45/gl45_context.h"
#include "bench/gl45/gpu_timing.h"

namespace {

using lw::gl::Buffer;
using lw::gl::Program;

constexpr GLenum kNvxAvailableVidmemKiB = 0x9049;
constexpr uint32_t kWg = 256, kItems = 16, kTile = kWg * kItems;

const char* kProbeSource = R"(
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer In { uvec4 in4[]; };
layout(std430, binding = 1) writeonly buffer Out { uvec4 out4[]; };
layout(std430, binding = 2) buffer Sum { uint sum; };
layout(location = 0) uniform uint uTiles;
layout(location = 1) uniform uint uGroups;
#define V 4u  // vectors a thread per tile (16 elements)
void main() {
    uint g = gl_WorkGroupID.x, t = gl_LocalInvocationID.x;
#if CHUNKED
    uint per = (uTiles + uGroups - 1u) / uGroups;
    uint first = g * per, last = min(first + per, uTiles), step = 1u;
#else
    uint first = g, last = uTiles, step = uGroups;
#endif
    uvec4 acc = uvec4(0u);
    for (uint tile = first; tile < last; tile += step) {
        uvec4 v[V];
        uint idx[V];
        for (uint j = 0u; j < V; ++j) {
#if BLOCKED
            idx[j] = tile * (256u * V) + t * V + j;
#else
            idx[j] = tile * (256u * V) + j * 256u + t;
#endif
            v[j] = in4[idx[j]];
        }
#if COPY
        for (uint j = 0u; j < V; ++j) out4[idx[j]] = v[j];
#else
        for (uint j = 0u; j < V; ++j) acc += v[j];
#endif
    }
#if !COPY
    uint s = acc.x + acc.y + acc.z + acc.w;
    if (s == 0xdeadbeefu) atomicAdd(sum, 1u);  // keeps the loads alive, almost never taken
#endif
}
)";

const char* kFillSource = R"(#version 450
layout(local_size_x = 256) in;
layout(std430, binding = 0) writeonly buffer Out { uvec4 out4[]; };
layout(location = 0) uniform uint uVectors;
void main() {
    for (uint i = gl_GlobalInvocationID.x; i < uVectors; i += gl_NumWorkGroups.x * 256u)
        out4[i] = uvec4(i * 2654435761u, i ^ 0x9e3779b9u, i + 7u, i * 40503u);
}
)";

Buffer makeBuffer(size_t bytes, GLbitfield flags) {
    GLuint name = 0;
    glCreateBuffers(1, &name);
    glNamedBufferStorage(name, GLsizeiptr(bytes), nullptr, flags);
    return Buffer(name);
}

std::vector<uint32_t> parseList(const std::string& list) {
    std::vector<uint32_t> out;
    size_t at = 0;
    while (at <= list.size()) {
        const size_t comma = std::min(list.find(',', at), list.size());
        out.push_back(uint32_t(std::stoul(list.substr(at, comma - at))));
        at = comma + 1;
    }
    return out;
}

}  // namespace

int main(int argc, char** argv) {
    int minLog2 = 24, maxLog2 = 28, runs = 5;
    std::string groupList = "1056,4224";
    CLI::App app{"gl45_bandwidth_bench: GB/s of GL 4.5 compute streaming reads and copies, by tile order (interleaved, "
                 "chunked), lane layout (striped, blocked) and buffer storage flags, beside glCopyBufferSubData"};
    app.add_option("--min-log2", minLog2, "smallest input, 2^K u32")->check(CLI::Range(14, 31))->capture_default_str();
    app.add_option("--max-log2", maxLog2, "largest input, 2^K u32 (lowered to what fits)")->check(CLI::Range(14, 31))->capture_default_str();
    app.add_option("--runs", runs, "timed runs per row, the median is printed")->check(CLI::Range(1, 1000))->capture_default_str();
    app.add_option("--workgroups", groupList, "comma-separated workgroup counts P; 0 means one tile a workgroup")
        ->check(CLI::Validator(
            [](std::string& s) {
                for (char c : s)
                    if ((c < '0' || c > '9') && c != ',') return std::string("expected numbers separated by commas");
                return std::string();
            },
            "LIST"))
        ->capture_default_str();
    CLI11_PARSE(app, argc, argv);
    if (maxLog2 < minLog2) {
        std::fprintf(stderr, "gl45_bandwidth_bench: --max-log2 %d is below --min-log2 %d\n", maxLog2, minLog2);
        return 2;
    }
    const std::vector<uint32_t> groups = parseList(groupList);

    std::string error;
    auto ctx = lw::gl45::createGl45Context(error);
    if (!ctx) {
        std::fprintf(stderr, "gl45_bandwidth_bench: no headless GL 4.5 context: %s\n", error.c_str());
        return 1;
    }
    std::printf("context: %s\n", ctx->description().c_str());
    GLint64 maxBlock = 0;
    glGetInteger64v(GL_MAX_SHADER_STORAGE_BLOCK_SIZE, &maxBlock);
    while (maxLog2 > minLog2 && (int64_t(4) << maxLog2) > maxBlock) --maxLog2;
    if (ctx->hasExtension("GL_NVX_gpu_memory_info")) {
        GLint freeKiB = 0;
        glGetIntegerv(kNvxAvailableVidmemKiB, &freeKiB);
        // two storage kinds x (in + out)
        while (maxLog2 > minLog2 && 4.0 * 4.0 * double(size_t(1) << maxLog2) > 0.9 * 1024.0 * freeKiB) --maxLog2;
    }
    if (ctx->glRenderer().find("llvmpipe") != std::string::npos) maxLog2 = std::min(maxLog2, std::max(minLog2, 20));

    Program programs[2][2][2];  // [chunked][blocked][copy]
    for (int c = 0; c < 2; ++c)
        for (int b = 0; b < 2; ++b)
            for (int k = 0; k < 2; ++k) {
                const std::string src = fmt::format("#version 450\n#define CHUNKED {}\n#define BLOCKED {}\n#define COPY {}\n{}", c, b, k, kProbeSource);
                programs[c][b][k] = lw::gl::compileComputeProgram(src, "bandwidth_probe.comp", error);
                if (!programs[c][b][k]) {
                    std::fprintf(stderr, "gl45_bandwidth_bench: %s\n", error.c_str());
                    return 1;
                }
            }
    Program fill = lw::gl::compileComputeProgram(kFillSource, "bandwidth_fill.comp", error);
    if (!fill) {
        std::fprintf(stderr, "gl45_bandwidth_bench: %s\n", error.c_str());
        return 1;
    }

    const size_t maxBytes = size_t(4) << maxLog2;
    struct Storage {
        const char* name;
        GLbitfield flags;
        Buffer in, out;
    } storages[2] = {{"dynamic", GL_DYNAMIC_STORAGE_BIT, {}, {}}, {"none", 0, {}, {}}};
    for (Storage& s : storages) {
        s.in = makeBuffer(maxBytes, s.flags);
        s.out = makeBuffer(maxBytes, s.flags);
        glUseProgram(fill.handle());
        glUniform1ui(0, uint32_t(maxBytes / 16));
        glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, s.in.handle());
        glDispatchCompute(4096, 1, 1);
        glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT | GL_BUFFER_UPDATE_BARRIER_BIT);
    }
    Buffer sum = makeBuffer(4, GL_DYNAMIC_STORAGE_BIT);

    auto timeMs = [&](auto body) { return lw::bench::medianGpuMs(runs, [] {}, body); };

    std::printf("runs: median of %d after a warm-up until their times settle; tile %u elements; GB/s counts bytes read (+ written)\n\n", runs, kTile);
    std::printf("%-8s %-5s %-12s %-8s %-5s %7s %10s %9s\n", "storage", "N", "order", "lanes", "op", "P", "ms", "GB/s");
    for (int k = minLog2; k <= maxLog2; ++k) {
        const size_t n = size_t(1) << k;
        const uint32_t tiles = uint32_t(std::max<size_t>(n / kTile, 1));
        for (Storage& s : storages) {
            const double copyMs = timeMs([&] { glCopyNamedBufferSubData(s.in.handle(), s.out.handle(), 0, 0, GLsizeiptr(n * 4)); });
            std::printf("%-8s 2^%-3d %-12s %-8s %-5s %7s %10.4f %9.1f\n", s.name, k, "glCopyBuffer", "-", "copy", "-", copyMs,
                        8.0 * double(n) / (copyMs * 1e6));
            for (uint32_t p0 : groups) {
                const uint32_t p = p0 == 0 ? tiles : std::min(p0, tiles);
                for (int c = 0; c < 2; ++c)
                    for (int b = 0; b < 2; ++b)
                        for (int op = 0; op < 2; ++op) {
                            if (p == tiles && c == 1) continue;  // one tile each: both orders are the same
                            const double ms = timeMs([&] {
                                glUseProgram(programs[c][b][op].handle());
                                glUniform1ui(0, tiles);
                                glUniform1ui(1, p);
                                glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, s.in.handle());
                                glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, s.out.handle());
                                glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, sum.handle());
                                glDispatchCompute(p, 1, 1);
                            });
                            const double bytes = (op == 1 ? 8.0 : 4.0) * double(n);
                            std::printf("%-8s 2^%-3d %-12s %-8s %-5s %7u %10.4f %9.1f\n", s.name, k, c ? "chunked" : "interleaved",
                                        b ? "blocked" : "striped", op ? "copy" : "read", p, ms, bytes / (ms * 1e6));
                        }
            }
        }
        std::fflush(stdout);
    }
    return 0;
}

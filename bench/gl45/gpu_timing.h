#pragma once
// The timing both GL 4.5 benchmarks share (gl45_primitives_bench, gl45_bandwidth_bench): median GPU
// milliseconds from GL_TIME_ELAPSED queries, each run bracketed by glFinish, after a warm-up that keeps the
// GPU busy long enough for its clocks to rise and its times to settle.
#include <algorithm>
#include <chrono>
#include <limits>
#include <utility>
#include <vector>

#include "client/gl/gl_objects.h"

namespace lw::bench {

// Warm-up before the timed runs: at least this much wall time of back-to-back runs. NVIDIA's governor
// lowers an idle GPU's SM clock and raises it only under sustained load: on an H100 the SM clock fell
// from 1980 to 345 MHz (memory clock unchanged) within half a second of the CPU preparing a 2^28 input,
// and a few timed runs of milliseconds, each after a glFinish, did not raise it again, so every row
// after the first large one ran 3-4x slower (README, parallel primitives).
constexpr double kWarmupMs = 200.0;
// ... and, where the GPU's timer answers, until no run has been 5 % faster than every run before it for
// this long (at most kWarmupCapMs). At 2^28 a fresh process's first few hundred milliseconds of runs can
// all be 2-5x slow, both kernels of a compaction alike, and then turn fast: 200 ms of warm-up then left
// rows whose nine runs were all slow, while 301 runs had a fast median (an H200, README).
constexpr double kSettleMs = 600.0;
constexpr double kWarmupCapMs = 5000.0;

// One run of `body` after `prepare`, bracketed by glFinish: GPU milliseconds from a GL_TIME_ELAPSED
// query and the wall milliseconds.
template <class Prepare, class Body>
std::pair<double, double> timedRun(const gl::Query& query, Prepare& prepare, Body& body) {
    prepare();
    glFinish();
    const auto start = std::chrono::steady_clock::now();
    glBeginQuery(GL_TIME_ELAPSED, query.handle());
    body();
    glEndQuery(GL_TIME_ELAPSED);
    glFinish();
    const auto end = std::chrono::steady_clock::now();
    GLuint64 ns = 0;
    glGetQueryObjectui64v(query.handle(), GL_QUERY_RESULT, &ns);
    return {double(ns) * 1e-6, std::chrono::duration<double, std::milli>(end - start).count()};
}

// Median GPU milliseconds of `body` over `runs`, with `prepare` run (untimed) before each run, after
// the warm-up above (its first run also compiles programs and grows buffers). llvmpipe answers
// GL_TIME_ELAPSED with ~0: then the wall time (glFinish to glFinish) stands in, and the warm-up is
// kWarmupMs alone; a real GPU's elapsed time is never below 1 % of that wall time here. With `samples`,
// every timed run's milliseconds (the same clock as the median), in ascending order.
template <class Prepare, class Body>
double medianGpuMs(int runs, Prepare prepare, Body body, std::vector<double>* samples = nullptr) {
    gl::Query query = gl::Query::create();
    using Clock = std::chrono::steady_clock;
    auto msSince = [](Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); };
    const auto warmupStart = Clock::now();
    auto lastFaster = warmupStart;
    double best = std::numeric_limits<double>::infinity();
    for (;;) {
        const auto [gpu, cpu] = timedRun(query, prepare, body);
        const bool timerAnswers = gpu >= 0.01 * cpu;
        if (gpu < 0.95 * best) lastFaster = Clock::now();
        best = std::min(best, gpu);
        const double elapsed = msSince(warmupStart);
        if (elapsed >= kWarmupCapMs || (elapsed >= kWarmupMs && (!timerAnswers || msSince(lastFaster) >= kSettleMs)))
            break;
    }
    std::vector<double> ms, wall;
    for (int r = 0; r < runs; ++r) {
        const auto [gpu, cpu] = timedRun(query, prepare, body);
        ms.push_back(gpu);
        wall.push_back(cpu);
    }
    std::sort(ms.begin(), ms.end());
    std::sort(wall.begin(), wall.end());
    const double gpu = ms[ms.size() / 2], cpu = wall[wall.size() / 2];
    const bool useGpu = gpu >= 0.01 * cpu;
    if (samples) *samples = useGpu ? ms : wall;
    return useGpu ? gpu : cpu;
}

}  // namespace lw::bench

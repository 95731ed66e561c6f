#pragma once
// The timing both GL 4.5 benchmarks share (gl45_primitives_bench, gl45_bandwidth_bench): median GPU
// milliseconds from GL_TIME_ELAPSED queries, each run bracketed by glFinish, after a warm-up that keeps the
// GPU busy long enough for its clocks to rise.
#include <algorithm>
#include <chrono>
#include <vector>

#include "client/gl/gl_objects.h"

namespace lw::bench {

// Warm-up before the timed runs: at least this much wall time of back-to-back runs. NVIDIA's governor
// lowers an idle GPU's SM clock and raises it only under sustained load: on an H100 the SM clock fell
// from 1980 to 345 MHz (memory clock unchanged) within half a second of the CPU preparing a 2^28 input,
// and a few timed runs of milliseconds, each after a glFinish, did not raise it again, so every row
// after the first large one ran 3-4x slower (README, parallel primitives).
constexpr double kWarmupMs = 200.0;

// Median GPU milliseconds of `body` over `runs`, with `prepare` run (untimed) before each run, after
// warm-up runs (the first also compiles programs and grows buffers) for kWarmupMs. llvmpipe answers
// GL_TIME_ELAPSED with ~0: then the wall time (glFinish to glFinish) stands in; a real GPU's elapsed
// time is never below 1 % of that wall time here. With `samples`, every timed run's milliseconds (the
// same clock as the median), in ascending order.
template <class Prepare, class Body>
double medianGpuMs(int runs, Prepare prepare, Body body, std::vector<double>* samples = nullptr) {
    gl::Query query = gl::Query::create();
    const auto warmupStart = std::chrono::steady_clock::now();
    do {
        prepare();
        body();
        glFinish();
    } while (std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - warmupStart).count() <
             kWarmupMs);
    std::vector<double> ms, wall;
    for (int r = 0; r < runs; ++r) {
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
        ms.push_back(double(ns) * 1e-6);
        wall.push_back(std::chrono::duration<double, std::milli>(end - start).count());
    }
    std::sort(ms.begin(), ms.end());
    std::sort(wall.begin(), wall.end());
    const double gpu = ms[ms.size() / 2], cpu = wall[wall.size() / 2];
    const bool useGpu = gpu >= 0.01 * cpu;
    if (samples) *samples = useGpu ? ms : wall;
    return useGpu ? gpu : cpu;
}

}  // namespace lw::bench

#pragma once
// The timing both GL 4.5 benchmarks share (gl45_primitives_bench, gl45_bandwidth_bench): median GPU
// milliseconds from GL_TIME_ELAPSED queries, each run bracketed by glFinish, after one warm-up run.
#include <algorithm>
#include <chrono>
#include <vector>

#include "client/gl/gl_objects.h"

namespace lw::bench {

// Median GPU milliseconds of `body` over `runs`, with `prepare` run (untimed) before each run and one
// warm-up run first (program compilation, buffer growth). llvmpipe answers GL_TIME_ELAPSED with ~0:
// then the wall time (glFinish to glFinish) stands in; a real GPU's elapsed time is never below 1 % of
// that wall time here.
template <class Prepare, class Body>
double medianGpuMs(int runs, Prepare prepare, Body body) {
    gl::Query query = gl::Query::create();
    std::vector<double> ms, wall;
    for (int r = -1; r < runs; ++r) {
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
        if (r >= 0) {
            ms.push_back(double(ns) * 1e-6);
            wall.push_back(std::chrono::duration<double, std::milli>(end - start).count());
        }
    }
    std::sort(ms.begin(), ms.end());
    std::sort(wall.begin(), wall.end());
    const double gpu = ms[ms.size() / 2], cpu = wall[wall.size() / 2];
    return gpu >= 0.01 * cpu ? gpu : cpu;
}

}  // namespace lw::bench

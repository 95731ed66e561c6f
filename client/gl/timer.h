#pragma once
// Per-pass timing of a frame: CPU milliseconds always (time spent issuing the pass on this thread),
// GPU milliseconds where the context has timer queries (ES: GL_EXT_disjoint_timer_query; desktop GL 3.3+
// core). GPU results arrive a frame or more later, so results are per completed frame.
//
//   PassTimer timer;                       // context current
//   timer.begin("ClusterAssign"); ...; timer.end();
//   timer.begin("Forward");       ...; timer.end();
//   timer.endFrame();
//   for (const PassTiming& t : timer.latest()) ...   // the newest frame whose GPU times are in
//
// Passes are sequential, not nested (GL_TIME_ELAPSED queries cannot nest): begin() while a pass is
// open ends that pass first. Destroy the timer while its context is current (it owns query names).
#include <chrono>
#include <deque>
#include <string>
#include <string_view>
#include <vector>

#include "client/gl/gl_objects.h"

namespace lw::gl {

struct PassTiming {
    std::string name;
    double cpuMs = 0.0;
    double gpuMs = 0.0;
    // false without timer queries, when the GPU reported a disjoint event, or when the result is
    // impossible (longer than the wall time since begin(): llvmpipe does that, see timer.cpp)
    bool hasGpu = false;
};

class PassTimer {
public:
    // Needs a current context: detects timer-query support and fetches the 64-bit result entry point.
    PassTimer();
    ~PassTimer() = default;
    PassTimer(const PassTimer&) = delete;
    PassTimer& operator=(const PassTimer&) = delete;
    PassTimer(PassTimer&&) noexcept = default;
    PassTimer& operator=(PassTimer&&) noexcept = default;

    bool gpuTimersAvailable() const { return gpuAvailable_; }

    void begin(std::string_view name);
    void end();
    // Closes the frame's list of passes and collects any frames whose GPU results have arrived.
    void endFrame();
    // Blocks until every ended frame's GPU results are in (tests, benchmarks, the last frame of a run).
    void flush();

    // Newest completed frame (empty before the first one completes).
    const std::vector<PassTiming>& latest() const { return latest_; }
    // "ClusterAssign 0.42/1.30 ms, Forward 0.10/65.2 ms" (cpu/gpu; gpu "-" when unavailable).
    std::string report() const;

private:
    struct PendingPass {
        PassTiming timing;
        Query query;  // empty without GPU timers
        std::chrono::steady_clock::time_point begunAt;
    };
    struct PendingFrame {
        std::vector<PendingPass> passes;
    };
    bool frameReady(const PendingFrame& frame) const;
    void resolve(PendingFrame& frame);
    Query takeQuery();

    using Clock = std::chrono::steady_clock;
    using GetQueryObjectUi64 = void (*)(GLuint id, GLenum pname, unsigned long long* params);

    bool gpuAvailable_ = false;
    bool checkDisjoint_ = false;  // ES only: GL_GPU_DISJOINT_EXT
    GetQueryObjectUi64 getQueryObjectUi64_ = nullptr;
    bool open_ = false;
    Clock::time_point openedAt_;
    PendingFrame current_;
    std::deque<PendingFrame> pending_;
    std::vector<Query> freeQueries_;
    std::vector<PassTiming> latest_;
    bool warnedImplausible_ = false;
};

}  // namespace lw::gl

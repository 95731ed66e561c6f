#include "client/gl/timer.h"

#include <fmt/format.h>

#include "client/gl/gl_caps.h"
#include "shared/log.h"

namespace lw::gl {

namespace {

constexpr GLenum kTimeElapsed = 0x88BF;  // GL_TIME_ELAPSED (GL 3.3) == GL_TIME_ELAPSED_EXT (ES extension)
constexpr GLenum kGpuDisjoint = 0x8FBB;  // GL_GPU_DISJOINT_EXT
// Frames of GPU latency tolerated before endFrame() waits on the oldest: bounds memory and query count.
constexpr size_t kMaxPendingFrames = 6;

}  // namespace

PassTimer::PassTimer() {
    const char* entry = nullptr;
    if (currentIsEs()) {
        if (currentHasExtension("GL_EXT_disjoint_timer_query")) {
            entry = "glGetQueryObjectui64vEXT";
            checkDisjoint_ = true;
        }
    } else if (currentVersion() >= 33 || currentHasExtension("GL_ARB_timer_query")) {
        entry = "glGetQueryObjectui64v";
    }
    if (entry != nullptr) {
        // GLuint64 is unsigned 64-bit in both header sets; the typedef is not shared, so spell it out.
        static_assert(sizeof(unsigned long long) == 8);
        getQueryObjectUi64_ = reinterpret_cast<GetQueryObjectUi64>(procAddress(entry));
    }
    gpuAvailable_ = getQueryObjectUi64_ != nullptr;
    if (!gpuAvailable_) lw::log::info("GL: no timer queries on this context, pass timings are CPU only");
}

Query PassTimer::takeQuery() {
    if (freeQueries_.empty()) return Query::create();
    Query q = std::move(freeQueries_.back());
    freeQueries_.pop_back();
    return q;
}

void PassTimer::begin(std::string_view name) {
    if (open_) end();
    PendingPass pass;
    pass.timing.name = std::string(name);
    if (gpuAvailable_) {
        pass.query = takeQuery();
        glBeginQuery(kTimeElapsed, pass.query.handle());
    }
    open_ = true;
    openedAt_ = Clock::now();
    pass.begunAt = openedAt_;
    current_.passes.push_back(std::move(pass));
}

void PassTimer::end() {
    if (!open_) {
        lw::log::warn("PassTimer::end() without begin()");
        return;
    }
    if (gpuAvailable_) glEndQuery(kTimeElapsed);
    current_.passes.back().timing.cpuMs =
        std::chrono::duration<double, std::milli>(Clock::now() - openedAt_).count();
    open_ = false;
}

bool PassTimer::frameReady(const PendingFrame& frame) const {
    // Results become available in order, so the last pass of a frame stands for all of it.
    if (!gpuAvailable_ || frame.passes.empty()) return true;
    GLuint available = GL_FALSE;
    glGetQueryObjectuiv(frame.passes.back().query.handle(), GL_QUERY_RESULT_AVAILABLE, &available);
    return available == GL_TRUE;
}

void PassTimer::resolve(PendingFrame& frame) {
    // A disjoint event (clock change, context loss) makes every in-flight result meaningless.
    GLint disjoint = 0;
    if (gpuAvailable_ && checkDisjoint_) glGetIntegerv(kGpuDisjoint, &disjoint);
    latest_.clear();
    for (PendingPass& pass : frame.passes) {
        if (pass.query) {
            unsigned long long ns = 0;
            getQueryObjectUi64_(pass.query.handle(), GL_QUERY_RESULT, &ns);  // blocks if not yet available
            const Clock::time_point now = Clock::now();
            const double gpuMs = static_cast<double>(ns) * 1e-6;
            // The GPU cannot have spent longer on a pass than the wall time since it was issued. Mesa
            // llvmpipe (22.3) bins glBeginQuery into its tiled scene, and a full-target clear right after
            // it resets that scene: the begin is lost and the result is the absolute clock (minutes).
            // NVIDIA's driver 580 gave one such result too (clustered_bench's G-buffer pass, 1.7e13 ms),
            // so the check is not llvmpipe's alone.
            const double wallMs = std::chrono::duration<double, std::milli>(now - pass.begunAt).count();
            const bool plausible = gpuMs <= wallMs * 1.05 + 1.0;
            if (!plausible && !warnedImplausible_) {
                lw::log::warn("GL: timer query for pass '{}' gave {:.1f} ms, more than the {:.1f} ms since it began; "
                              "dropping such GPU times",
                              pass.timing.name, gpuMs, wallMs);
                warnedImplausible_ = true;
            }
            pass.timing.hasGpu = disjoint == 0 && plausible;
            pass.timing.gpuMs = pass.timing.hasGpu ? gpuMs : 0.0;
            freeQueries_.push_back(std::move(pass.query));
        }
        latest_.push_back(std::move(pass.timing));
    }
}

void PassTimer::endFrame() {
    if (open_) end();
    pending_.push_back(std::move(current_));
    current_ = {};
    while (!pending_.empty() && (pending_.size() > kMaxPendingFrames || frameReady(pending_.front()))) {
        resolve(pending_.front());
        pending_.pop_front();
    }
}

void PassTimer::flush() {
    if (open_ || !current_.passes.empty()) endFrame();
    while (!pending_.empty()) {
        resolve(pending_.front());
        pending_.pop_front();
    }
}

std::string PassTimer::report() const {
    std::string out;
    for (const PassTiming& t : latest_) {
        if (!out.empty()) out += ", ";
        out += t.hasGpu ? fmt::format("{} {:.2f}/{:.2f} ms", t.name, t.cpuMs, t.gpuMs)
                        : fmt::format("{} {:.2f}/- ms", t.name, t.cpuMs);
    }
    return out;
}

}  // namespace lw::gl

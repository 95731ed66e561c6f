#pragma once
// Threads kept between calls for work that is split across cores every frame (the cluster assigner's
// passes, shared/cluster_assign.cpp). Spawning a thread costs the caller ~45 us and the thread another
// ~100 us before it runs (measured on a 2-core machine like CI's): with 16 cores, spawning per frame
// would put ~0.7 ms (15 x 45 us) in front of shares of ~0.1 ms each. Here the helpers park on a futex
// (std::atomic wait) between calls, and a call only wakes them.
#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

namespace lw {

class WorkerPool {
public:
    // `threads` workers in all (at most 255): the caller of run() is worker 0, so threads - 1 helpers
    // (started when a call first needs them).
    explicit WorkerPool(unsigned threads);
    ~WorkerPool();
    WorkerPool(const WorkerPool&) = delete;
    WorkerPool& operator=(const WorkerPool&) = delete;

    unsigned size() const { return threads_; }

    // Calls fn(w) for every w in [0, n) (n <= size()), fn(0) on this thread, and returns when all have
    // returned. fn must not throw. One call at a time.
    template <class Fn>
    void run(unsigned n, Fn& fn) {
        runErased(n, &fn, [](void* f, unsigned w) { (*static_cast<Fn*>(f))(w); });
    }

private:
    void runErased(unsigned n, void* fn, void (*call)(void*, unsigned));
    void helper(unsigned w, uint32_t seen);

    static constexpr unsigned kMaxThreads = 255;
    unsigned threads_ = 1;
    std::vector<std::jthread> helpers_;
    // The current call: its function, then one word that helpers wait on, the call's number above its
    // worker count (bits 0-7), so that a helper reads both at once: one that wakes late for a call it
    // is not part of must not take the next call's count for this one's.
    void* fn_ = nullptr;
    void (*call_)(void*, unsigned) = nullptr;
    std::atomic<uint32_t> state_{0};
    std::atomic<uint32_t> pending_{0};  // helpers of the current call not yet done
    std::atomic<bool> stop_{false};
};

}  // namespace lw

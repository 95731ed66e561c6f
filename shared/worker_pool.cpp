#include "shared/worker_pool.h"

#include <algorithm>

namespace lw {

WorkerPool::WorkerPool(unsigned threads) : threads_(std::clamp(threads, 1u, kMaxThreads)) {}

WorkerPool::~WorkerPool() {
    stop_.store(true, std::memory_order_release);
    state_.fetch_add(1u << 8, std::memory_order_release);
    state_.notify_all();
    helpers_.clear();  // joins
}

void WorkerPool::runErased(unsigned n, void* fn, void (*call)(void*, unsigned)) {
    n = std::clamp(n, 1u, threads_);
    if (n == 1) {
        call(fn, 0);
        return;
    }
    // A new helper waits for the state after the one it starts under, which is this call's.
    const uint32_t before = state_.load(std::memory_order_relaxed);
    while (helpers_.size() + 1 < n) {
        const unsigned w = static_cast<unsigned>(helpers_.size()) + 1;
        helpers_.emplace_back([this, w, before] { helper(w, before); });
    }
    fn_ = fn;
    call_ = call;
    pending_.store(n - 1, std::memory_order_relaxed);
    // The release publishes fn_ and call_ to the helpers that acquire the new state.
    state_.store(((before >> 8) + 1) << 8 | n, std::memory_order_release);
    state_.notify_all();
    call(fn, 0);
    for (uint32_t left = pending_.load(std::memory_order_acquire); left != 0; left = pending_.load(std::memory_order_acquire))
        pending_.wait(left, std::memory_order_acquire);
}

void WorkerPool::helper(unsigned w, uint32_t seen) {
    for (;;) {
        state_.wait(seen, std::memory_order_acquire);
        seen = state_.load(std::memory_order_acquire);
        if (stop_.load(std::memory_order_acquire)) return;
        if (w >= (seen & 0xffu)) continue;  // a call that needs fewer workers
        call_(fn_, w);
        if (pending_.fetch_sub(1, std::memory_order_acq_rel) == 1) pending_.notify_one();
    }
}

}  // namespace lw

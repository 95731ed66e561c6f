// shared/worker_pool.h: every worker of a call runs exactly once and the call returns only after all
// have; helpers are reused across calls of different sizes; a pool with parked helpers shuts down.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include "shared/worker_pool.h"

namespace lw {
namespace {

TEST(WorkerPool, EachWorkerRunsOncePerCallAndTheCallWaitsForAll) {
    WorkerPool pool(4);
    EXPECT_EQ(pool.size(), 4u);
    std::vector<std::atomic<int>> runs(4);
    // Sizes that grow, shrink and repeat: a helper left out of one call must not run in it, nor run the
    // next call twice.
    const unsigned sizes[] = {2, 4, 1, 3, 4, 2, 2, 4, 3, 1, 4};
    for (int round = 0; round < 50; ++round) {
        for (unsigned n : sizes) {
            for (auto& r : runs) r.store(0);
            std::atomic<int> finished{0};
            auto fn = [&](unsigned w) {
                EXPECT_LT(w, n);
                // Uneven work: the call must still wait for the slowest worker.
                if (w == n - 1) std::this_thread::sleep_for(std::chrono::microseconds(200));
                runs[w].fetch_add(1);
                finished.fetch_add(1);
            };
            pool.run(n, fn);
            EXPECT_EQ(finished.load(), static_cast<int>(n));
            for (unsigned w = 0; w < 4; ++w) EXPECT_EQ(runs[w].load(), w < n ? 1 : 0) << "worker " << w << " of " << n;
        }
    }
}

TEST(WorkerPool, WorkerZeroIsTheCaller) {
    WorkerPool pool(3);
    const std::thread::id caller = std::this_thread::get_id();
    std::vector<std::thread::id> ids(3);
    auto fn = [&](unsigned w) { ids[w] = std::this_thread::get_id(); };
    pool.run(3, fn);
    EXPECT_EQ(ids[0], caller);
    EXPECT_NE(ids[1], caller);
    EXPECT_NE(ids[2], caller);
    EXPECT_NE(ids[1], ids[2]);
}

TEST(WorkerPool, RequestsPastItsSizeUseItsSize) {
    WorkerPool pool(2);
    std::atomic<int> calls{0};
    auto fn = [&](unsigned w) {
        EXPECT_LT(w, 2u);
        calls.fetch_add(1);
    };
    pool.run(16, fn);
    EXPECT_EQ(calls.load(), 2);
    pool.run(0, fn);  // at least the caller
    EXPECT_EQ(calls.load(), 3);
}

TEST(WorkerPool, ShutsDownWithParkedHelpers) {
    for (int i = 0; i < 20; ++i) {
        WorkerPool pool(3);
        auto fn = [](unsigned) {};
        if (i % 2 == 0) pool.run(3, fn);  // odd rounds: no helper ever started
    }
    SUCCEED();
}

}  // namespace
}  // namespace lw

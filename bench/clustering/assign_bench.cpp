// CPU cluster light assignment (shared/cluster_assign.h) at 1080p: 1k, 10k, 100k lights; one thread
// (target: <= 1 ms for 10k lights on one core of the CI machine), all threads and 1 ... 16; the batched AVX2
// traversal and, side by side, the scalar one. Counters: clusters,
// light-cluster pairs, and the CPU bytes the structures hold.
#include <benchmark/benchmark.h>

#include <thread>

#include "bench/clustering/bench_lights.h"
#include "shared/cluster.h"
#include "shared/cluster_assign.h"

namespace {

// The batched AVX2 traversal where the CPU has it; the scalar one side by side (BM_*Scalar).
bool setClusterSimdOrSkip(benchmark::State& state, bool simd) {
    if (lw::setClusterSimd(simd) != simd) {
        state.SkipWithError("this CPU has no AVX2: only the scalar traversal runs here");
        return true;
    }
    return false;
}

void assignBench(benchmark::State& state, unsigned threads, bool simd = true, int tilesY = 0) {
    if (setClusterSimdOrSkip(state, simd)) return;
    const size_t n = static_cast<size_t>(state.range(0));
    const lw::Camera cam = lw::bench::atriumCamera();
    lw::ClusterView view;
    view.width = 1920;
    view.height = 1080;
    view.yfovRadians = cam.yfovRadians;
    view.nearMeters = cam.nearMeters;
    view.farMeters = cam.farMeters;
    lw::ClusterConfig config;
    if (tilesY > 0) config.tilesY = tilesY;
    const lw::ClusterGrid grid = lw::ClusterGrid::build(config, view);
    const std::vector<lw::Light> lights = lw::bench::syntheticLights(n);
    lw::ClusterAssigner assigner(threads);
    lw::ClusterLists lists;
    const glm::mat4 viewFromWorld = cam.viewFromWorld();
    for (auto _ : state) {
        assigner.assign(grid, viewFromWorld, lights, lists);
        benchmark::DoNotOptimize(lists.indices.data());
    }
    state.counters["clusters"] = grid.clusterCount();
    state.counters["pairs"] = static_cast<double>(assigner.stats().pairs);
    state.counters["threads"] = assigner.stats().threads;
    state.counters["simd"] = assigner.stats().simd ? 1 : 0;
    state.counters["cpuKiB"] = static_cast<double>(assigner.stats().cpuBytes + grid.cpuBytes()) / 1024.0;
    state.counters["lights/s"] = benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsIterationInvariantRate);
}

// range(1): cascade-0 tile rows (0 = the ClusterConfig default).
void BM_AssignOneThread(benchmark::State& state) { assignBench(state, 1, true, static_cast<int>(state.range(1))); }
void BM_AssignAllThreads(benchmark::State& state) { assignBench(state, 0, true, static_cast<int>(state.range(1))); }
void BM_AssignOneThreadScalar(benchmark::State& state) { assignBench(state, 1, false, static_cast<int>(state.range(1))); }
// range(1): threads (the assigner still uses at most one per 1,024 lights).
void BM_AssignThreads(benchmark::State& state) { assignBench(state, static_cast<unsigned>(state.range(1))); }

void BM_GridBuild1080p(benchmark::State& state) {
    lw::ClusterView view;
    view.width = 1920;
    view.height = 1080;
    view.yfovRadians = glm::radians(60.0f);
    for (auto _ : state) {
        lw::ClusterGrid g = lw::ClusterGrid::build(lw::ClusterConfig{}, view);
        benchmark::DoNotOptimize(g.clusterCount());
    }
}

}  // namespace

// Args: lights, cascade-0 tile rows (0 = the ClusterConfig default).
BENCHMARK(BM_AssignOneThread)->ArgsProduct({{1000, 10000, 100000}, {0}})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_AssignOneThreadScalar)->ArgsProduct({{1000, 10000, 100000}, {0}})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_AssignAllThreads)->ArgsProduct({{1000, 10000, 100000}, {0}})->Unit(benchmark::kMillisecond)->UseRealTime();
// How the cost follows the thread count (the GPU machine has 16 cores, this one 2).
BENCHMARK(BM_AssignThreads)->ArgsProduct({{10000, 100000}, {1, 2, 4, 8, 16}})->Unit(benchmark::kMillisecond)->UseRealTime();
// How the cost follows the grid's resolution.
BENCHMARK(BM_AssignOneThread)->ArgsProduct({{10000}, {4, 6, 8, 12, 16}})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_GridBuild1080p)->Unit(benchmark::kMillisecond);

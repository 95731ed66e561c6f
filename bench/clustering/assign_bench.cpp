// CPU cluster light assignment (shared/cluster_assign.h) at 1080p: 1k, 10k, 100k lights; one thread
// (target: <= 1 ms for 10k lights on one core of the CI machine), all threads and 1 ... 16; the batched AVX2
// traversal and, side by side, the scalar one; the default grid beside the previous one
// (BM_AssignPreviousGrid) and beside coarser and finer ones. Counters: clusters, light-cluster pairs, and
// the CPU bytes the structures hold.
//
// Any grid (bench/clustering/grid_sweep.py sweeps them): these flags, before Google Benchmark's, add
// BM_AssignGrid/1000, /10000 and /100000 on that grid (flags not given keep ClusterConfig's defaults):
//   cluster_assign_bench --cluster-tiles=8 --cascades=3 --cascade-weight=0.5 --near-slab=8 --slice-depth=1
//                        --benchmark_filter=AssignGrid/10000
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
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

// The grid the defaults replaced (8 rows, three cascades of weight 0.5, a slab to 8x the near plane, cube
// clusters): 2.5x the light-cluster pairs of the default for 10k lights, 1.03x its lighting computations
// on atrium (ClusterConfig's comment).
lw::ClusterConfig previousGrid() {
    lw::ClusterConfig c;
    c.tilesY = 8;
    c.cascadeCount = 3;
    c.cascadeLogWeight = 0.5f;
    c.nearSlabFactor = 8.0f;
    c.sliceDepthScale = 1.0f;
    return c;
}

lw::ClusterConfig withTileRows(int tilesY) {
    lw::ClusterConfig c;
    if (tilesY > 0) c.tilesY = tilesY;
    return c;
}

void assignBench(benchmark::State& state, unsigned threads, bool simd = true, const lw::ClusterConfig& config = {}) {
    if (setClusterSimdOrSkip(state, simd)) return;
    const size_t n = static_cast<size_t>(state.range(0));
    const lw::Camera cam = lw::bench::atriumCamera();
    lw::ClusterView view;
    view.width = 1920;
    view.height = 1080;
    view.yfovRadians = cam.yfovRadians;
    view.nearMeters = cam.nearMeters;
    view.farMeters = cam.farMeters;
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
void BM_AssignOneThread(benchmark::State& state) { assignBench(state, 1, true, withTileRows(static_cast<int>(state.range(1)))); }
void BM_AssignAllThreads(benchmark::State& state) { assignBench(state, 0, true, withTileRows(static_cast<int>(state.range(1)))); }
void BM_AssignOneThreadScalar(benchmark::State& state) { assignBench(state, 1, false, withTileRows(static_cast<int>(state.range(1)))); }
void BM_AssignPreviousGrid(benchmark::State& state) { assignBench(state, 1, true, previousGrid()); }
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
// The grid the defaults replaced, and how the cost follows the grid's resolution.
BENCHMARK(BM_AssignPreviousGrid)->Arg(1000)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_AssignOneThread)->ArgsProduct({{10000}, {4, 5, 8, 12, 16}})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_GridBuild1080p)->Unit(benchmark::kMillisecond);

// Takes this harness's grid flags out of argv (Google Benchmark rejects flags it does not know), then runs.
int main(int argc, char** argv) {
    lw::ClusterConfig grid;
    bool gridGiven = false;
    int kept = 1;
    for (int i = 1; i < argc; ++i) {
        const char* arg = argv[i];
        const char* eq = std::strchr(arg, '=');
        const std::string flag = eq != nullptr ? std::string(arg, eq) : std::string(arg);
        auto value = [&](double lo, double hi) {
            char* end = nullptr;
            const double x = eq != nullptr ? std::strtod(eq + 1, &end) : 0.0;
            if (eq == nullptr || end == eq + 1 || *end != '\0' || !(x >= lo && x <= hi)) {
                std::fprintf(stderr, "cluster_assign_bench: bad value in '%s' (a number in %g .. %g)\n", arg, lo, hi);
                std::exit(2);
            }
            gridGiven = true;
            return x;
        };
        if (flag == "--cluster-tiles") grid.tilesY = static_cast<int>(value(1, 4096));
        else if (flag == "--cascades") grid.cascadeCount = static_cast<int>(value(1, lw::kMaxCascades - 1));
        else if (flag == "--cascade-weight") grid.cascadeLogWeight = static_cast<float>(value(0.05, 20));
        else if (flag == "--near-slab") grid.nearSlabFactor = static_cast<float>(value(1, 1e4));
        else if (flag == "--slice-depth") grid.sliceDepthScale = static_cast<float>(value(0.05, 100));
        else argv[kept++] = argv[i];
    }
    argc = kept;
    if (gridGiven)
        for (int n : {1000, 10000, 100000})
            benchmark::RegisterBenchmark("BM_AssignGrid", [grid](benchmark::State& state) { assignBench(state, 1, true, grid); })
                ->Arg(n)
                ->Unit(benchmark::kMillisecond);
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}

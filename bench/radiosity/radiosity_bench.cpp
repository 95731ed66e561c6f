// Instant radiosity and reference renderer throughput on the built scenes (issue 3 targets: a
// 16k-VPL atrium solution in <= 10 ms per tick on 2 threads, one light's update in <= 1 ms).
// Run: build/radiosity_bench [--benchmark_filter=...]; speed is measured here, never asserted.
// Wall time is the figure of the targets; cpu_ms (all threads) shows how much of it was work.
#include <time.h>

#include <algorithm>
#include <map>
#include <memory>
#include <string>

#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include "server/embree_scene.h"
#include "server/instant_radiosity.h"
#include "server/light_state.h"
#include "server/lighting_solver.h"
#include "server/reference/path_tracer.h"
#include "shared/scene.h"

namespace {

struct Loaded {
    lw::Scene scene;
    std::unique_ptr<lw::EmbreeScene> embree;
};

const Loaded& loaded(const std::string& name) {
    static std::map<std::string, std::unique_ptr<Loaded>> cache;
    auto& slot = cache[name];
    if (!slot) {
        slot = std::make_unique<Loaded>();
        slot->scene = lw::loadScene(std::string(LIGHTWIRE_SCENES_DIR) + "/" + name + "/" + name + ".gltf");
        slot->embree = std::make_unique<lw::EmbreeScene>(slot->scene);
    }
    return *slot;
}

// CPU time of the whole process (every thread) [ms]. The machine is shared: wall time includes the
// time other processes held the cores, CPU time does not, so both are reported; CPU time divided
// by the thread count is the wall time on otherwise idle cores.
double processCpuMs() {
    timespec ts{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

struct CpuCounter {
    double start = processCpuMs();
    void report(benchmark::State& state) const {
        state.counters["cpu_ms"] = (processCpuMs() - start) / static_cast<double>(std::max<benchmark::IterationCount>(1, state.iterations()));
    }
};

// Whole solution: every light that casts indirect light, as at the first tick.
void solveAll(benchmark::State& state, const std::string& name) {
    const tbb::global_control threads(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(state.range(1)));
    const Loaded& l = loaded(name);
    const lw::InstantRadiosity ir(l.scene, *l.embree, lw::VplSettings{static_cast<uint32_t>(state.range(0)), 1, 0.05f});
    const auto lights = l.scene.lightsAt(0.0);
    lw::VplStats stats;
    size_t vpls = 0;
    const CpuCounter cpu;
    for (auto _ : state) {
        auto out = ir.solve(lights, &stats);
        vpls += out.size();
        benchmark::DoNotOptimize(out.data());
    }
    cpu.report(state);
    state.counters["VPLs/s"] = benchmark::Counter(static_cast<double>(vpls), benchmark::Counter::kIsRate);
    state.counters["rays/s"] = benchmark::Counter(static_cast<double>(stats.raysTraced), benchmark::Counter::kIsRate);
    state.counters["VPLs"] = static_cast<double>(vpls) / state.iterations();
}

// One light's update: what a tick costs when only that light moved (the atrium's orbiting wisp).
void solveOne(benchmark::State& state, const std::string& name, const std::string& lightName) {
    const tbb::global_control threads(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(state.range(1)));
    const Loaded& l = loaded(name);
    const lw::InstantRadiosity ir(l.scene, *l.embree, lw::VplSettings{static_cast<uint32_t>(state.range(0)), 1, 0.05f});
    uint32_t index = 0;
    while (index < l.scene.lights.size() && l.scene.lights[index].name != lightName) ++index;
    if (index == l.scene.lights.size()) {
        state.SkipWithError(("no light named " + lightName).c_str());
        return;
    }
    lw::VplStats stats;
    size_t vpls = 0;
    double t = 0.0;
    const CpuCounter cpu;
    for (auto _ : state) {
        const auto lights = l.scene.lightsAt(t += 1.0 / 30.0);
        auto out = ir.solveLight(index, lights[index], &stats);
        vpls += out.size();
        benchmark::DoNotOptimize(out.data());
    }
    cpu.report(state);
    state.counters["VPLs/s"] = benchmark::Counter(static_cast<double>(vpls), benchmark::Counter::kIsRate);
    state.counters["rays/s"] = benchmark::Counter(static_cast<double>(stats.raysTraced), benchmark::Counter::kIsRate);
    state.counters["VPLs"] = static_cast<double>(vpls) / state.iterations();
}

// A server tick as lightwire-server runs it: the animated scene at 30 Hz, LightingSolver re-solving
// what changed (in the atrium: the orbiting wisp) and handing back the whole light set.
void tick(benchmark::State& state, const std::string& name) {
    const tbb::global_control threads(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(state.range(1)));
    const Loaded& l = loaded(name);
    lw::LightingSolver solver(l.scene, lw::VplSettings{static_cast<uint32_t>(state.range(0)), 1, 0.05f});
    lw::TickStats first;
    solver.update(0.0, first);
    double t = 0.0;
    uint32_t resolved = 0, vpls = 0;
    const CpuCounter cpu;
    for (auto _ : state) {
        lw::TickStats stats;
        auto out = solver.update(t += 1.0 / 30.0, stats);
        resolved += stats.lightsResolved;
        vpls = stats.vplCount;
        benchmark::DoNotOptimize(out.data());
    }
    cpu.report(state);
    state.counters["VPLs"] = vpls;
    state.counters["lights_resolved"] = static_cast<double>(resolved) / static_cast<double>(state.iterations());
}

// The same tick followed by what lightwire-server does next with the light set: LightState::replace
// quantises and diffs every light against the last version (server/main.cpp's tick). The bounds
// are the geometry's, padded, as the server's are for a scene whose lights stay inside it.
void tickWithState(benchmark::State& state, const std::string& name) {
    const tbb::global_control threads(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(state.range(1)));
    const Loaded& l = loaded(name);
    lw::LightingSolver solver(l.scene, lw::VplSettings{static_cast<uint32_t>(state.range(0)), 1, 0.05f});
    const glm::vec3 margin = 0.01f * l.scene.bounds.extent() + glm::vec3(1e-3f);
    lw::LightState lightState(lw::protocol::QuantizationContext{{l.scene.bounds.min - margin, l.scene.bounds.max + margin}});
    lw::TickStats first;
    lightState.replace(solver.update(0.0, first));
    double t = 0.0;
    const CpuCounter cpu;
    for (auto _ : state) {
        lw::TickStats stats;
        benchmark::DoNotOptimize(lightState.replace(solver.update(t += 1.0 / 30.0, stats)));
    }
    cpu.report(state);
    state.counters["lights"] = static_cast<double>(lightState.size());
}

void referencePaths(benchmark::State& state, const std::string& name) {
    const tbb::global_control threads(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(state.range(0)));
    const Loaded& l = loaded(name);
    lw::reference::RenderSettings rs;
    rs.width = 64;
    rs.height = 48;
    const lw::reference::PathTracer tracer(l.scene, *l.embree, l.scene.lightsAt(0.0), l.scene.camera, rs);
    lw::reference::Accumulator acc;
    const CpuCounter cpu;
    for (auto _ : state) tracer.renderPass(acc, 4);
    cpu.report(state);
    state.counters["paths/s"] = benchmark::Counter(static_cast<double>(tracer.pathsTraced()), benchmark::Counter::kIsRate);
    state.counters["rays/s"] = benchmark::Counter(static_cast<double>(tracer.raysTraced()), benchmark::Counter::kIsRate);
}

}  // namespace

// The atrium's sun sends part of its paths past the geometry, so a budget of 16384 paths gives ~10.4k VPLs;
// 25600 gives the ~16k VPLs of the target.
BENCHMARK_CAPTURE(solveAll, atrium, std::string("atrium"))->ArgsProduct({{1024, 4096, 16384, 25600}, {1, 2}})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(solveAll, cornell, std::string("cornell"))->ArgsProduct({{16384}, {2}})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(solveOne, atrium_wisp, std::string("atrium"), std::string("wisp"))->ArgsProduct({{25600}, {1, 2}})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(solveOne, atrium_sun, std::string("atrium"), std::string("sun"))->ArgsProduct({{25600}, {2}})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(tick, atrium, std::string("atrium"))->ArgsProduct({{25600}, {2}})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(tickWithState, atrium, std::string("atrium"))->ArgsProduct({{25600}, {2}})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(referencePaths, cornell, std::string("cornell"))->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(referencePaths, atrium, std::string("atrium"))->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK_MAIN();

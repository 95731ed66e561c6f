// clustered_bench: the gl45 clustered deferred path (client/gl45/clustered_deferred.*) on a scene with
// N random lights, against the tiled deferred baseline and (for small N) brute force. Per pass: the
// median GPU time (GL_TIME_ELAPSED) over --frames frames after one warm-up frame; then the lighting
// computations of the last frame (light-sample pairs evaluated, and the exact count of lights that
// reach each sample) and the GPU memory of light data, BVH and cluster lists.
//
//   clustered_bench --scene <build>/scenes/atrium/atrium.gltf                 # 1920x1080, 1k..1M lights
//   clustered_bench --scene ... --lights 1000,100000 --modes clustered,tiled --frames 9 --tile 32
//   clustered_bench --scene ... --traversal thread          # one thread per cluster instead of 32 lanes
//   clustered_bench --scene ... --5d --page-table            # 5D keys (--normal-grid cells a face), page table
//   clustered_bench --scene ... --lighting-table --views 5 --lights 10000 --width 480 --height 270
//       # lighting computations of exact, tiled, clustered 3D and 5D (--normal-grid) at --views views
//       # along the scene's first camera path, and whether 5D pays on each (see printLightingTable)
//
// Does 5D pay? On the atrium's flythrough (5 views, 3x3 cells a face, 32-px tiles at 960x540) 5D
// evaluates 9-23 % fewer light-sample pairs than 3D; net of its 2-3x traversal tests it pays on every
// view with 100k lights (net +1.1M..+3.3M pairs of ~20M) and on none with 10k (net -0.05M..-0.7M), nor at
// 480x270 with 16-px tiles (fewer samples share each cluster's cost). Reproduce with
//   clustered_bench --scene <build>/scenes/atrium/atrium.gltf --lighting-table --views 5
//                   --lights 10000,100000 --width 960 --height 540 --tile 32         (one line)
//
// Lights: 80 % points, 20 % spots, uniform in the scene's bounds; ranges are set from the light density
// so that about --overlap lights reach an average point of the volume (x0.5..1.5 jitter), which keeps
// the lighting work per sample comparable across N, as in Paper IV's scaling runs.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "client/gl45/gl45_context.h"
#include "client/gl45/clustered_deferred.h"
#include "shared/scene.h"

namespace {

using lw::gl45::GpuShadingMode;

struct Args {
    std::string scene = "scenes/atrium/atrium.gltf";
    int width = 1920;
    int height = 1080;
    std::vector<uint32_t> lights = {1000, 10000, 100000, 1000000};
    std::vector<GpuShadingMode> modes = {GpuShadingMode::Clustered, GpuShadingMode::ClusteredForward, GpuShadingMode::Tiled,
                                         GpuShadingMode::Brute};
    uint32_t bruteMaxLights = 10000;
    int frames = 7;
    int tile = 32;
    float overlap = 8.0f;
    uint32_t seed = 1;
    bool groupTraversal = true;
    bool lightingTable = false;
    int views = 5;
    int normalGrid = 3;
    bool fiveD = false;  // time the clustered modes with 5D keys (--normal-grid cells a face)
    bool pageTable = false;
    bool halfGBuffer = false;
    bool compactGBuffer = false;
    bool depthPrepass = lw::gl45::GpuClusterConfig{}.depthPrepass;
};

// Flags through CLI11, as every other tool of the project: a bad value names the flag, --help lists them.
Args parse(int argc, char** argv) {
    Args a;
    CLI::App app{"clustered_bench: GPU time per pass of the GL 4.5 clustered deferred/forward path with N random lights, beside tiled "
                 "deferred and brute force; lighting computations and GPU memory of the last frame"};
    app.add_option("--scene", a.scene, "glTF scene")->capture_default_str();
    app.add_option("--width", a.width, "render width")->check(CLI::Range(16, 16384))->capture_default_str();
    app.add_option("--height", a.height, "render height")->check(CLI::Range(16, 16384))->capture_default_str();
    app.add_option("--lights", a.lights, "light counts to run, comma-separated")->delimiter(',')->check(CLI::Range(0u, 100000000u))->capture_default_str();
    std::vector<std::string> modes;
    app.add_option("--modes", modes, "clustered (deferred), clustered-forward, tiled (deferred), brute; comma-separated (default: all)")
        ->delimiter(',')
        ->check(CLI::IsMember({"clustered", "clustered-forward", "tiled", "brute"}));
    app.add_option("--brute-max", a.bruteMaxLights, "brute force only up to N lights")->check(CLI::Range(0u, 100000000u))->capture_default_str();
    app.add_option("--frames", a.frames, "timed frames, the median is printed")->check(CLI::Range(1, 1000))->capture_default_str();
    app.add_option("--tile", a.tile, "screen tile of clusters and of the tiled baseline, pixels")->check(CLI::Range(4, 256))->capture_default_str();
    app.add_option("--overlap", a.overlap, "lights reaching an average point of the volume (sets the ranges)")->check(CLI::Range(0.01f, 1e4f))->capture_default_str();
    app.add_option("--seed", a.seed, "light placement seed")->capture_default_str();
    std::string traversal = "group";
    app.add_option("--traversal", traversal, "BVH traversal per cluster: group (32 lanes) or thread")->check(CLI::IsMember({"group", "thread"}))->capture_default_str();
    app.add_flag("--page-table", a.pageTable, "active clusters through the page table instead of dense flags");
    app.add_flag("--half-gbuffer", a.halfGBuffer, "normal and albedo in RGBA16F instead of RGBA32F");
    app.add_flag("--compact-gbuffer", a.compactGBuffer, "normal in RGB10_A2 and albedo in RGBA8 (overrides --half-gbuffer)");
    app.add_flag("--depth-prepass,!--no-depth-prepass", a.depthPrepass,
                 "a depth-only pass before the G-buffer, which then writes each pixel once (on by default)");
    app.add_flag("--5d", a.fiveD, "5D cluster keys (position and normal cone)");
    app.add_option("--normal-grid", a.normalGrid, "normal cells per cube face for 5D")->check(CLI::Range(1, 16))->capture_default_str();
    app.add_flag("--lighting-table", a.lightingTable, "lighting computations of exact, tiled, 3D and 5D clustering along the scene's camera path instead of timings");
    app.add_option("--views", a.views, "--lighting-table: views along the camera path")->check(CLI::Range(1, 1000))->capture_default_str();
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        std::exit(app.exit(e));
    }
    a.groupTraversal = traversal == "group";
    if (!modes.empty()) {
        a.modes.clear();
        for (const std::string& m : modes)
            a.modes.push_back(m == "clustered" ? GpuShadingMode::Clustered
                              : m == "clustered-forward" ? GpuShadingMode::ClusteredForward
                              : m == "tiled" ? GpuShadingMode::Tiled
                                             : GpuShadingMode::Brute);
    }
    return a;
}

std::vector<lw::Light> randomLights(const lw::Scene& scene, uint32_t count, float overlap, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    const glm::vec3 lo = scene.bounds.min, ext = scene.bounds.extent();
    const float volume = std::max(ext.x * ext.y * ext.z, 1e-6f);
    // overlap = N * (4/3 pi r^3) / V
    const float radius = std::cbrt(3.0f * volume * overlap / (4.0f * 3.14159265f * float(std::max(count, 1u))));
    std::vector<lw::Light> lights(count);
    for (uint32_t i = 0; i < count; ++i) {
        lw::Light& l = lights[i];
        l.id = i;
        l.type = u(rng) < 0.8f ? lw::LightType::Point : lw::LightType::Spot;
        l.position = lo + ext * glm::vec3(u(rng), u(rng), u(rng));
        l.direction = glm::normalize(glm::vec3(u(rng) - 0.5f, -1.0f, u(rng) - 0.5f));
        l.rangeMeters = radius * (0.5f + u(rng));
        // Intensity so that the light gives ~0.05 W/m^2 at half its range: images stay in range at any N.
        l.intensity = glm::vec3(0.5f + u(rng), 0.5f + u(rng), 0.5f + u(rng)) * (0.0125f * l.rangeMeters * l.rangeMeters);
        l.cosOuter = 0.5f + 0.3f * u(rng);
        l.cosInner = l.cosOuter + 0.1f;
    }
    return lights;
}

double median(std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

double mib(size_t bytes) { return double(bytes) / (1024.0 * 1024.0); }

// Lighting computations (light-sample pairs evaluated: DESIGN.md's hardware-independent figure) of the
// tiled baseline and of 3D and 5D clustering, with the exact count, at evenly spaced times along the
// scene's first camera path. 5D (Olsson, Billeter, Assarsson 2012) shades fewer pairs but has more
// active clusters, so more traversal and list work; "net" counts its shading saved minus the extra
// traversal tests (one sphere/box test ~ one light evaluation, both a few dozen flops), and 5D pays on
// a view where net > 0.
int printLightingTable(const Args& args, const lw::Scene& scene, lw::gl45::Gl45Context& context) {
    if (scene.cameraPaths.empty()) {
        std::fprintf(stderr, "clustered_bench: --lighting-table needs a scene with a camera path (sidecar cameraPaths)\n");
        return 1;
    }
    const auto& [pathName, keys] = *scene.cameraPaths.begin();
    std::string error;
    lw::gl45::GpuClusterConfig config3;
    config3.tilePx = args.tile;
    config3.groupTraversal = args.groupTraversal;
    config3.pageTable = args.pageTable;
    config3.halfGBuffer = args.halfGBuffer;
    config3.compactGBuffer = args.compactGBuffer;
    config3.depthPrepass = args.depthPrepass;
    lw::gl45::GpuClusterConfig config5 = config3;
    config5.normalGrid = args.normalGrid;
    auto three = lw::gl45::ClusteredDeferredRenderer::create(scene, error, config3);
    auto five = three ? lw::gl45::ClusteredDeferredRenderer::create(scene, error, config5) : nullptr;
    if (!three || !five) {
        std::fprintf(stderr, "clustered_bench: %s\n", error.c_str());
        return 1;
    }
    const float end = keys.empty() ? 0.0f : keys.back().timeSeconds;
    std::printf("# %s\n# scene %s, path '%s', %dx%d, tile %d px, 5D: %d x %d cells a cube face (%d cones)\n",
                context.description().c_str(), scene.name.c_str(), pathName.c_str(), args.width, args.height, args.tile,
                args.normalGrid, args.normalGrid, 6 * args.normalGrid * args.normalGrid);
    std::printf("%8s %6s %8s %12s %12s %12s %12s %8s %8s %11s %11s %12s %5s\n", "lights", "t s", "samples", "exact", "tiled",
                "clustered3D", "clustered5D", "act3D", "act5D", "tests3D", "tests5D", "net5D", "pays");
    for (uint32_t n : args.lights) {
        const std::vector<lw::Light> lights = randomLights(scene, n, args.overlap, args.seed);
        three->setLights(lights);
        five->setLights(lights);
        for (int v = 0; v < args.views; ++v) {
            const double t = args.views == 1 ? 0.0 : double(end) * double(v) / double(args.views - 1);
            lw::gl45::GpuFrameParams params;
            params.camera = lw::cameraOnPath(scene, pathName, t).value_or(scene.camera);
            three->render(params, GpuShadingMode::Tiled, args.width, args.height);
            const lw::gl45::GpuLightingCounts tiled = three->countLighting();
            three->render(params, GpuShadingMode::Clustered, args.width, args.height);
            const lw::gl45::GpuLightingCounts c3 = three->countLighting();
            const lw::gl45::GpuClusterStats s3 = three->stats();
            five->render(params, GpuShadingMode::Clustered, args.width, args.height);
            const lw::gl45::GpuLightingCounts c5 = five->countLighting();
            const lw::gl45::GpuClusterStats s5 = five->stats();
            // 3D lists miss no light that reaches a sample (the gl45 tests check it), so its count is exact.
            const long long net = (long long)c3.evaluated - (long long)c5.evaluated - ((long long)s5.traversalTests - (long long)s3.traversalTests);
            std::printf("%8u %6.1f %8llu %12llu %12llu %12llu %12llu %8u %8u %11llu %11llu %12lld %5s\n", n, t,
                        (unsigned long long)c3.samples, (unsigned long long)c3.exact, (unsigned long long)tiled.evaluated,
                        (unsigned long long)c3.evaluated, (unsigned long long)c5.evaluated, s3.activeClusters, s5.activeClusters,
                        (unsigned long long)s3.traversalTests, (unsigned long long)s5.traversalTests, net, net > 0 ? "yes" : "no");
            std::fflush(stdout);
        }
    }
    std::printf("# exact: light-sample pairs where the light reaches the sample; tiled/clustered3D/clustered5D: pairs\n"
                "# evaluated; act: active clusters; tests: AssignCount's sphere/box tests; net5D = (3D - 5D\n"
                "# evaluated) - (5D - 3D tests): 5D pays on a view where it is > 0.\n");
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    const Args args = parse(argc, argv);
    lw::Scene scene;
    try {
        scene = lw::loadScene(args.scene);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "clustered_bench: cannot load scene '%s': %s\n", args.scene.c_str(), e.what());
        return 1;
    }
    std::string error;
    auto context = lw::gl45::createGl45Context(error);
    if (!context) {
        std::fprintf(stderr, "clustered_bench: no GL 4.5 core context: %s\n", error.c_str());
        return 1;
    }
    if (args.lightingTable) return printLightingTable(args, scene, *context);
    lw::gl45::GpuClusterConfig config;
    config.tilePx = args.tile;
    config.groupTraversal = args.groupTraversal;
    config.pageTable = args.pageTable;
    config.halfGBuffer = args.halfGBuffer;
    config.compactGBuffer = args.compactGBuffer;
    config.depthPrepass = args.depthPrepass;
    if (args.fiveD) config.normalGrid = args.normalGrid;
    auto renderer = lw::gl45::ClusteredDeferredRenderer::create(scene, error, config);
    if (!renderer) {
        std::fprintf(stderr, "clustered_bench: %s\n", error.c_str());
        return 1;
    }
    lw::gl45::GpuFrameParams params;
    params.camera = scene.camera;
    std::printf("# %s\n# scene %s (%zu triangles), %dx%d, tile %d px, %d timed frames (median), overlap %.1f, %s traversal%s%s\n",
                context->description().c_str(), scene.name.c_str(), scene.triangleCount(), args.width, args.height, args.tile,
                args.frames, double(args.overlap), args.groupTraversal ? "group" : "thread",
                args.fiveD ? (", 5D " + std::to_string(6 * args.normalGrid * args.normalGrid) + " normal cells").c_str() : "",
                args.pageTable ? ", page table" : "");

    const char* passes[] = {"GBuffer", "LightBvh", "Keys", "Compact", "Bounds", "AssignCount", "AssignFill", "Shade", "Forward"};
    std::printf("%9s %-17s", "lights", "mode");
    for (const char* p : passes) std::printf(" %11s", p);
    std::printf(" %8s %8s %8s | %9s %9s %12s %12s %7s %7s | %8s %8s %8s %8s %8s\n", "bvh+asg", "gpu ms", "wall ms", "clusters",
                "active", "evaluated", "exact", "eval/s", "exact/s", "lightMiB", "bvhMiB", "clstMiB", "listMiB", "tempMiB");
    for (uint32_t n : args.lights) {
        renderer->setLights(randomLights(scene, n, args.overlap, args.seed));
        for (GpuShadingMode mode : args.modes) {
            if (mode == GpuShadingMode::Brute && n > args.bruteMaxLights) continue;
            std::map<std::string, std::vector<double>> gpu;
            std::vector<double> wall;
            for (int f = 0; f <= args.frames; ++f) {
                const auto t0 = std::chrono::steady_clock::now();
                renderer->render(params, mode, args.width, args.height);
                renderer->timer().flush();
                glFinish();
                const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
                if (f == 0) continue;  // warm-up: first-use compiles, allocations
                wall.push_back(ms);
                for (const auto& t : renderer->timer().latest())
                    if (t.hasGpu) gpu[t.name].push_back(t.gpuMs);
            }
            const lw::gl45::GpuLightingCounts counts = renderer->countLighting();
            const lw::gl45::GpuMemory mem = renderer->memory();
            const lw::gl45::GpuClusterStats st = renderer->stats();
            std::printf("%9u %-17s", n, lw::gl45::toString(mode));
            double total = 0.0;
            for (const char* p : passes) {
                const auto it = gpu.find(p);
                if (it == gpu.end()) {
                    std::printf(" %11s", "-");
                    continue;
                }
                const double m = median(it->second);
                total += m;
                std::printf(" %11.3f", m);
            }
            double bvhAssign = 0.0;
            for (const char* p : {"LightBvh", "AssignCount", "AssignFill"})
                if (gpu.count(p)) bvhAssign += median(gpu[p]);
            const double samples = double(std::max<uint64_t>(counts.samples, 1));
            std::printf(" %8.3f %8.3f %8.2f | %9u %9u %12llu %12llu %7.1f %7.1f | %8.2f %8.2f %8.2f %8.2f %8.2f\n", bvhAssign, total,
                        median(wall), st.clusters, st.activeClusters, (unsigned long long)counts.evaluated,
                        (unsigned long long)counts.exact, double(counts.evaluated) / samples, double(counts.exact) / samples,
                        mib(mem.lightBytes), mib(mem.bvhBytes), mib(mem.clusterBytes), mib(mem.listBytes), mib(mem.primitivesTempBytes));
            std::fflush(stdout);
        }
    }
    std::printf("# eval/s, exact/s: lighting computations per sample. bvh+asg: LightBvh + AssignCount + AssignFill\n"
                "# (issue 6's 'assigned'); gpu ms: the sum of the passes.\n"
                "# wall ms: render + timer flush + glFinish; the frame reads nothing back (sizes stay on the GPU).\n");
    return 0;
}

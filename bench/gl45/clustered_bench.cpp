// clustered_bench: the gl45 clustered deferred path (client/gl45/clustered_deferred.*) on a scene with
// N random lights, against the tiled deferred baseline and (for small N) brute force. Per pass: the
// median GPU time (GL_TIME_ELAPSED) over --frames frames after one warm-up frame; then the lighting
// computations of the last frame (light-sample pairs evaluated, and the exact count of lights that
// reach each sample) and the GPU memory of light data, BVH and cluster lists.
//
//   clustered_bench --scene <build>/scenes/atrium/atrium.gltf                 # 1920x1080, 1k..1M lights
//   clustered_bench --scene ... --lights 1000,100000 --modes clustered,tiled --frames 9 --tile 32
//   clustered_bench --scene ... --traversal thread          # one thread per cluster instead of 32 lanes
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
#include <sstream>
#include <string>
#include <vector>

#include "client/gl/egl_context.h"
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
};

[[noreturn]] void usage(const std::string& bad) {
    std::fprintf(stderr,
                 "clustered_bench: bad argument '%s'\n"
                 "usage: clustered_bench [--scene FILE.gltf] [--width W] [--height H] [--lights N,N,...]\n"
                 "                       [--modes clustered,clustered-forward,tiled,brute] [--brute-max N] [--frames F] [--tile PX]\n"
                 "                       [--overlap K] [--seed S] [--traversal group|thread]\n",
                 bad.c_str());
    std::exit(2);
}

Args parse(int argc, char** argv) {
    Args a;
    for (int i = 1; i < argc; ++i) {
        const std::string s = argv[i];
        auto next = [&]() -> std::string {
            if (i + 1 >= argc) usage(s);
            return argv[++i];
        };
        auto number = [&](const std::string& v, double lo, double hi) {
            char* end = nullptr;
            const double x = std::strtod(v.c_str(), &end);
            if (end == v.c_str() || *end != '\0' || x < lo || x > hi) usage(s + " " + v);
            return x;
        };
        if (s == "--scene") a.scene = next();
        else if (s == "--width") a.width = int(number(next(), 16, 16384));
        else if (s == "--height") a.height = int(number(next(), 16, 16384));
        else if (s == "--frames") a.frames = int(number(next(), 1, 1000));
        else if (s == "--tile") a.tile = int(number(next(), 4, 256));
        else if (s == "--overlap") a.overlap = float(number(next(), 0.01, 1e4));
        else if (s == "--seed") a.seed = uint32_t(number(next(), 0, 4e9));
        else if (s == "--traversal") {
            const std::string v = next();
            if (v != "group" && v != "thread") usage(s + " " + v);
            a.groupTraversal = v == "group";
        } else if (s == "--brute-max") a.bruteMaxLights = uint32_t(number(next(), 0, 1e8));
        else if (s == "--lights") {
            a.lights.clear();
            std::stringstream list(next());
            for (std::string item; std::getline(list, item, ',');) a.lights.push_back(uint32_t(number(item, 0, 1e8)));
        } else if (s == "--modes") {
            a.modes.clear();
            std::stringstream list(next());
            for (std::string item; std::getline(list, item, ',');) {
                if (item == "clustered") a.modes.push_back(GpuShadingMode::Clustered);
                else if (item == "clustered-forward") a.modes.push_back(GpuShadingMode::ClusteredForward);
                else if (item == "tiled") a.modes.push_back(GpuShadingMode::Tiled);
                else if (item == "brute") a.modes.push_back(GpuShadingMode::Brute);
                else usage("--modes " + item);
            }
        } else usage(s);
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
    auto context = lw::gl::EglContext::createHeadless(lw::gl::Api::Gl45Core, error);
    if (!context) {
        std::fprintf(stderr, "clustered_bench: no GL 4.5 core context: %s\n", error.c_str());
        return 1;
    }
    lw::gl45::GpuClusterConfig config;
    config.tilePx = args.tile;
    config.groupTraversal = args.groupTraversal;
    auto renderer = lw::gl45::ClusteredDeferredRenderer::create(scene, error, config);
    if (!renderer) {
        std::fprintf(stderr, "clustered_bench: %s\n", error.c_str());
        return 1;
    }
    lw::gl45::GpuFrameParams params;
    params.camera = scene.camera;
    std::printf("# %s\n# scene %s (%zu triangles), %dx%d, tile %d px, %d timed frames (median), overlap %.1f, %s traversal\n",
                context->description().c_str(), scene.name.c_str(), scene.triangleCount(), args.width, args.height, args.tile,
                args.frames, double(args.overlap), args.groupTraversal ? "group" : "thread");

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
            const lw::gl45::GpuClusterStats& st = renderer->stats();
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
                "# wall ms includes the two read-backs a frame (active count, list length) and the timer flush.\n");
    return 0;
}

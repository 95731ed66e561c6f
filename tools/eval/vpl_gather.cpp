// lightwire-vplgather: the client's shading evaluated on the CPU (server/reference/vpl_gather.h)
// with the server's VPLs, for the settings the client has no flag for yet: several VPL 1/d^2 clamp
// distances in one pass.
// lightwire-eval checks it against the real client at the client's own clamp (0.01 of the diagonal).
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "server/lighting_solver.h"
#include "server/reference/vpl_gather.h"
#include "shared/image.h"
#include "shared/log.h"
#include "shared/scene.h"
#include "shared/scene_path.h"

namespace {

struct Options {
    std::string scene = "cornell";
    uint32_t vpls = 1024;
    uint32_t bounces = 1;
    float rangeThreshold = 0.05f;
    std::vector<float> minDistances{lw::kVplMinDistanceFraction};
    int width = 256;
    int height = 192;
    std::string out = "gather";
    double time = 0.0;
};

int run(const Options& opt) {
    using namespace lw;
    const Scene scene = loadScene(resolveScenePath(opt.scene));
    VplSettings settings;
    settings.vplCount = opt.vpls;
    settings.bounces = opt.bounces;
    settings.rangeThreshold = opt.rangeThreshold;
    LightingSolver solver(scene, settings);
    TickStats stats;
    const std::vector<Light> lights = solver.update(opt.time, stats);
    std::printf("solve:    %u VPLs from %u lights, %llu rays in %.2f ms (%u ranges at the floor)\n", stats.vplCount, stats.lightsResolved,
                static_cast<unsigned long long>(stats.vpl.raysTraced), stats.vpl.milliseconds, stats.vpl.rangesClamped);

    const auto start = std::chrono::steady_clock::now();
    const std::vector<Image> images = reference::gatherVpls(scene, solver.embree(), lights, scene.camera, opt.width, opt.height, opt.minDistances);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    std::printf("gather:   %dx%d, %zu lights, %zu clamp distances in %.1f ms\n", opt.width, opt.height, lights.size(), opt.minDistances.size(), ms);
    std::string error;
    for (size_t c = 0; c < images.size(); ++c) {
        const std::string path = fmt::format("{}_clamp{:g}.pfm", opt.out, opt.minDistances[c]);
        if (!writePfm(path, images[c], error)) {
            log::error("{}", error);
            return 1;
        }
        std::printf("wrote:    %s\n", path.c_str());
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    lw::log::setTag("lightwire-vplgather");
    Options opt;
    CLI::App app{"lightwire-vplgather: the client's shading on the CPU with the server's VPLs, for sweeps of the VPL clamp distance"};
    app.add_option("--scene", opt.scene, "glTF file, or the name of a built-in scene (cornell, atrium)")->capture_default_str();
    app.add_option("--vpls", opt.vpls, "VPL budget over all lights")->capture_default_str()->check(CLI::Range(0u, 1u << 22));
    app.add_option("--bounces", opt.bounces, "indirect bounces per light path")->capture_default_str()->check(CLI::Range(1u, 8u));
    app.add_option("--vpl-range-threshold", opt.rangeThreshold, "as lightwire-server's flag")->capture_default_str()->check(CLI::Range(1e-6f, 10.0f));
    app.add_option("--vpl-min-distance", opt.minDistances, "VPL 1/d^2 clamp distances, as fractions of the scene diagonal (one image each)")
        ->capture_default_str()
        ->check(CLI::Range(0.0f, 1.0f));
    app.add_option("--width", opt.width, "image width in pixels")->capture_default_str()->check(CLI::Range(1, 16384));
    app.add_option("--height", opt.height, "image height in pixels")->capture_default_str()->check(CLI::Range(1, 16384));
    app.add_option("--out", opt.out, "output prefix: <out>_clamp<value>.pfm")->capture_default_str();
    app.add_option("--time", opt.time, "scene time [s] of the light animation")->capture_default_str();
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e);
    }
    try {
        return run(opt);
    } catch (const lw::SceneError& e) {
        lw::log::error("{}", e.what());
        return 2;
    } catch (const std::exception& e) {
        lw::log::error("{}", e.what());
        return 1;
    }
}

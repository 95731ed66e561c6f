// lightwire-reference: the ground truth for every error figure (DESIGN.md "Error, run time,
// numerics"). A progressive CPU path tracer on the server's Embree scene and light model; writes
// linear EXR (and PFM) for metrics and a tone-mapped PNG for people.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <tbb/global_control.h>

#include "server/embree_scene.h"
#include "server/reference/exr.h"
#include "server/reference/path_tracer.h"
#include "shared/image.h"
#include "shared/log.h"
#include "shared/scene.h"
#include "shared/scene_path.h"

namespace {

struct Options {
    std::string scene = "cornell";
    uint32_t spp = 256;
    uint32_t passSpp = 8;
    int width = 256;
    int height = 192;
    std::string out = "out/reference.exr";
    std::string png;
    std::string pfm;
    uint32_t maxBounces = 16;
    bool directOnly = false;
    bool indirectOnly = false;
    bool noFinalVisibility = false;
    bool clientModel = false;
    bool pixelCenters = false;
    bool hideEmission = false;
    std::string cameraPath;
    double time = 0.0;
    uint64_t seed = 1;
    int threads = 0;
    float exposure = 1.0f;
    bool quiet = false;
};

std::string formatSeconds(double s) {
    if (s < 60.0) return fmt::format("{:.0f} s", s);
    if (s < 3600.0) return fmt::format("{:.0f} min {:02.0f} s", std::floor(s / 60.0), std::fmod(s, 60.0));
    return fmt::format("{:.0f} h {:02.0f} min", std::floor(s / 3600.0), std::fmod(s / 60.0, 60.0));
}

void progress(uint32_t done, uint32_t total, double elapsed, double pathsPerSecond) {
    constexpr int kWidth = 30;
    const double f = total ? static_cast<double>(done) / total : 1.0;
    const int filled = static_cast<int>(f * kWidth);
    const double eta = f > 0.0 ? elapsed * (1.0 - f) / f : 0.0;
    std::fprintf(stderr, "\r[%s%s] %3.0f%%  %u/%u spp  %.2f Mpaths/s  elapsed %s  ETA %s   ", std::string(filled, '#').c_str(),
                 std::string(kWidth - filled, '.').c_str(), 100.0 * f, done, total, pathsPerSecond * 1e-6, formatSeconds(elapsed).c_str(),
                 formatSeconds(eta).c_str());
    std::fflush(stderr);
}

int run(const Options& opt) {
    using namespace lw;
    const Scene scene = loadScene(resolveScenePath(opt.scene));
    Camera camera = scene.camera;
    if (!opt.cameraPath.empty()) {
        const auto c = cameraOnPath(scene, opt.cameraPath, opt.time);
        if (!c) {
            std::string known;
            for (const auto& [name, keys] : scene.cameraPaths) known += (known.empty() ? "" : ", ") + name;
            log::error("--camera-path {}: scene {} has no such path (it has: {})", opt.cameraPath, scene.sourcePath.string(),
                       known.empty() ? "none" : known);
            return 2;
        }
        camera = *c;
    }
    const EmbreeScene embree(scene);

    reference::RenderSettings rs;
    rs.width = opt.width;
    rs.height = opt.height;
    rs.maxBounces = opt.directOnly ? 1 : opt.maxBounces;
    rs.direct = !opt.indirectOnly;
    rs.finalVisibility = !(opt.noFinalVisibility || opt.clientModel);
    rs.showEmission = !(opt.hideEmission || opt.clientModel);
    rs.pixelCenters = opt.pixelCenters || opt.clientModel;
    rs.seed = opt.seed;
    const reference::PathTracer tracer(scene, embree, scene.lightsAt(opt.time), camera, rs);
    if (!opt.quiet)
        std::fprintf(stderr, "lightwire-reference: %s, %zu triangles, %zu lights, %zu emissive W; %dx%d, %u spp, bounces <= %u%s%s%s\n",
                     scene.sourcePath.string().c_str(), scene.triangleCount(), scene.lights.size(),
                     static_cast<size_t>(tracer.emissiveFlux()), opt.width, opt.height, opt.spp, rs.maxBounces,
                     rs.direct ? "" : ", indirect only", rs.finalVisibility ? "" : ", client model (no final visibility)",
                     rs.pixelCenters ? ", pixel centres" : "");

    reference::Accumulator acc;
    const auto start = std::chrono::steady_clock::now();
    while (acc.samples < opt.spp) {
        tracer.renderPass(acc, std::min(opt.passSpp, opt.spp - acc.samples));
        const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        if (!opt.quiet) progress(acc.samples, opt.spp, elapsed, tracer.pathsTraced() / std::max(elapsed, 1e-9));
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (!opt.quiet) std::fprintf(stderr, "\n");

    const Image image = acc.mean();
    std::string error;
    const std::filesystem::path out(opt.out);
    if (out.has_parent_path()) std::filesystem::create_directories(out.parent_path());
    if (!reference::writeExr(out, image, error)) {
        log::error("{}", error);
        return 1;
    }
    std::filesystem::path png = opt.png.empty() ? std::filesystem::path(out).replace_extension(".png") : std::filesystem::path(opt.png);
    if (!writePng(png, image, opt.exposure, error) || (!opt.pfm.empty() && !writePfm(opt.pfm, image, error))) {
        log::error("{}", error);
        return 1;
    }
    std::printf("rendered: %dx%d, %u spp in %.2f s: %.3g paths/s, %.3g rays/s\n", opt.width, opt.height, acc.samples, seconds,
                tracer.pathsTraced() / std::max(seconds, 1e-9), tracer.raysTraced() / std::max(seconds, 1e-9));
    if (tracer.nonFiniteSamples() > 0)
        log::warn("{} samples came out NaN or Inf and were counted as black: the image is biased there", tracer.nonFiniteSamples());
    std::printf("wrote:    %s, %s%s%s\n", out.string().c_str(), png.string().c_str(), opt.pfm.empty() ? "" : ", ", opt.pfm.c_str());
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    lw::log::setTag("lightwire-reference");
    Options opt;
    CLI::App app{"lightwire-reference: CPU path tracer on the server's Embree scene and light model, the ground truth for error figures"};
    app.add_option("--scene", opt.scene, "glTF file, or the name of a built-in scene (cornell, atrium)")->capture_default_str();
    app.add_option("--spp", opt.spp, "samples per pixel in all")->capture_default_str()->check(CLI::Range(1u, 1u << 24));
    app.add_option("--pass-spp", opt.passSpp, "samples per pixel per progressive pass")->capture_default_str()->check(CLI::Range(1u, 1u << 16));
    app.add_option("--width", opt.width, "image width in pixels")->capture_default_str()->check(CLI::Range(1, 16384));
    app.add_option("--height", opt.height, "image height in pixels")->capture_default_str()->check(CLI::Range(1, 16384));
    app.add_option("--out", opt.out, "linear 32-bit float EXR to write")->capture_default_str();
    app.add_option("--png", opt.png, "tone-mapped PNG to write (default: --out with .png)");
    app.add_option("--pfm", opt.pfm, "also write linear radiance as PFM (what lightwire-client --linear-out writes)");
    app.add_option("--exposure", opt.exposure, "exposure of the PNG")->capture_default_str()->check(CLI::Range(1e-6f, 1e6f));
    app.add_option("--max-bounces", opt.maxBounces,
                   "surface interactions whose light counts: 1 = direct light only, 2 = one indirect bounce (one-bounce VPLs), ...")
        ->capture_default_str()
        ->check(CLI::Range(1u, 1024u));
    app.add_flag("--direct-only", opt.directOnly, "direct light only (same as --max-bounces 1)");
    app.add_flag("--indirect-only", opt.indirectOnly, "leave out light that reaches the visible point straight from a light, and visible emission");
    app.add_flag("--no-final-visibility", opt.noFinalVisibility,
                 "no shadows on the last segment towards the visible point, direct and indirect: the client's shading model");
    app.add_flag("--client-model", opt.clientModel,
                 "what lightwire-client computes without its approximations: --no-final-visibility, no visible emission, pixel centres");
    app.add_flag("--pixel-centers", opt.pixelCenters, "one ray through each pixel centre, as the rasteriser samples (no anti-aliasing)");
    app.add_flag("--hide-emission", opt.hideEmission, "do not show emissive surfaces' own radiance to the camera");
    app.add_option("--camera-path", opt.cameraPath, "render from this named camera path of the scene sidecar at --time");
    app.add_option("--time", opt.time, "scene time [s]: light animation and camera path")->capture_default_str();
    app.add_option("--seed", opt.seed, "random seed")->capture_default_str();
    app.add_option("--threads", opt.threads, "worker threads (0: all cores)")->capture_default_str()->check(CLI::Range(0, 1024));
    app.add_flag("--quiet", opt.quiet, "no progress bar");
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e);
    }
    std::optional<tbb::global_control> threads;
    if (opt.threads > 0) threads.emplace(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(opt.threads));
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

// cluster_lighting_table: the clustering figures of merit on a headless ES 3.0 context.
//
//   cluster_lighting_table [--scene atrium] [--path flythrough] [--views 5] [--lights 4096] [--width 320 --height 180]
//                          [--heatmaps DIR]
//     Lighting computations (light-sample pairs evaluated) per view of the camera path for clustered,
//     tiled and brute-force shading, next to the exact number of lights that reach each pixel
//     (DESIGN.md "Clustering": the hardware-independent figure of merit). Heat maps per view and mode.
//   cluster_lighting_table ... --clustered-only [--cluster-tiles 8 --cascades 3 --cascade-weight 0.5 --near-slab 8
//                          --slice-depth 1]
//     The clustered column alone, on any grid (bench/clustering/grid_sweep.py sweeps them).
//   cluster_lighting_table --memory [--lights 65536] [--width 1920 --height 1080]
//     CPU and GPU bytes of the cluster structures (and the light data) for one frame.
//   cluster_lighting_table --frame-time [--lights 4096] [--width 1920 --height 1080] [--frames 30]
//     GPU frame time through EGL ES 3.0 (GL timer queries where the driver has them; run on the GPU machine).
//
// Lights: VPLs on the scene's surfaces (area-weighted, lobe along the surface normal, ranges 0.5-3 m,
// as a server's indirect light looks) plus the scene's primary lights.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <random>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "client/cluster_grid_flags.h"
#include "client/gl/clustered_renderer.h"
#include "client/gl/egl_context.h"
#include "client/gl/render_target.h"
#include "shared/cluster_heatmap.h"
#include "shared/log.h"
#include "shared/scene.h"
#include "shared/scene_path.h"

namespace {

using namespace lw;

std::vector<Light> surfaceVpls(const Scene& scene, size_t n, uint32_t seed) {
    std::vector<double> cdf;
    std::vector<std::pair<size_t, size_t>> tris;
    double total = 0.0;
    for (size_t m = 0; m < scene.meshes.size(); ++m) {
        const Mesh& mesh = scene.meshes[m];
        for (size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
            const glm::vec3 a = mesh.positions[mesh.indices[t]], b = mesh.positions[mesh.indices[t + 1]], c = mesh.positions[mesh.indices[t + 2]];
            total += 0.5 * glm::length(glm::cross(b - a, c - a));
            cdf.push_back(total);
            tris.emplace_back(m, t);
        }
    }
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<Light> lights;
    for (const auto& sl : scene.lights) lights.push_back(sl.light);
    for (size_t i = 0; i < n && total > 0.0; ++i) {
        const size_t k = static_cast<size_t>(std::lower_bound(cdf.begin(), cdf.end(), u(rng) * total) - cdf.begin());
        const Mesh& mesh = scene.meshes[tris[std::min(k, tris.size() - 1)].first];
        const size_t t = tris[std::min(k, tris.size() - 1)].second;
        float s1 = static_cast<float>(u(rng)), s2 = static_cast<float>(u(rng));
        if (s1 + s2 > 1.0f) s1 = 1.0f - s1, s2 = 1.0f - s2;
        const glm::vec3 a = mesh.positions[mesh.indices[t]], b = mesh.positions[mesh.indices[t + 1]], c = mesh.positions[mesh.indices[t + 2]];
        const glm::vec3 na = mesh.normals[mesh.indices[t]];
        Light l;
        l.id = static_cast<uint32_t>(lights.size());
        l.type = LightType::Vpl;
        l.direction = glm::normalize(na);
        l.position = a + s1 * (b - a) + s2 * (c - a) + 1e-3f * l.direction;
        l.intensity = glm::vec3(0.05f + 0.3f * static_cast<float>(u(rng)));
        l.rangeMeters = 0.5f + 2.5f * static_cast<float>(u(rng));
        lights.push_back(l);
    }
    return lights;
}

double mib(size_t b) { return static_cast<double>(b) / (1024.0 * 1024.0); }

}  // namespace

int main(int argc, char** argv) {
    log::setTag("cluster_lighting_table");
    std::string sceneName = "atrium", pathName = "flythrough", heatmaps;
    int views = 5, width = 320, height = 180, frames = 30, tilePx = 0;
    float heatmapMax = 64.0f;
    size_t lightCount = 4096;
    bool memory = false, frameTime = false, clusteredOnly = false;
    ClusterConfig config;
    CLI::App app{"clustering figures of merit: lighting computations, memory, GPU frame time"};
    app.add_option("--scene", sceneName)->capture_default_str();
    app.add_option("--path", pathName, "camera path of the scene's sidecar")->capture_default_str();
    app.add_option("--views", views, "views along the path")->capture_default_str();
    app.add_option("--lights", lightCount, "VPLs on the scene's surfaces (plus its primary lights)")->capture_default_str();
    app.add_option("--width", width)->capture_default_str();
    app.add_option("--height", height)->capture_default_str();
    app.add_option("--frames", frames, "--frame-time: frames to time")->capture_default_str();
    addClusterGridFlags(app, config);
    app.add_option("--tile-px", tilePx, "tiled shading's tile size (default: the viewport height / 8)")->check(CLI::Range(1, 4096));
    app.add_flag("--clustered-only", clusteredOnly, "lighting computations of clustered shading alone (no tiled, brute or exact)");
    app.add_option("--heatmaps", heatmaps, "directory for heat-map PNGs (lights evaluated per pixel)");
    app.add_option("--heatmap-max", heatmapMax, "lights per pixel drawn red in the heat maps")->capture_default_str();
    app.add_flag("--memory", memory, "print the bytes of the cluster structures for one frame");
    app.add_flag("--frame-time", frameTime, "print GPU frame times of clustered shading");
    CLI11_PARSE(app, argc, argv);

    std::string error;
    auto context = gl::EglContext::createHeadless(gl::Api::Gles3, error);
    if (!context) {
        log::error("no headless ES 3.0 context: {}", error);
        return 1;
    }
    Scene scene;
    try {
        scene = loadScene(resolveScenePath(sceneName));
    } catch (const SceneError& e) {
        log::error("{}", e.what());
        return 2;
    }
    const std::vector<Light> lights = surfaceVpls(scene, lightCount, 1);
    std::printf("context: %s\nscene:   %s, %zu lights (%zu VPLs on its surfaces + %zu primary), %dx%d\n", context->description().c_str(),
                scene.sourcePath.string().c_str(), lights.size(), lightCount, scene.lights.size(), width, height);

    if (memory) {
        // The structures exactly as the renderer builds them for one frame of the default view.
        ClusterView view{width, height, scene.camera.yfovRadians, scene.camera.nearMeters, scene.camera.farMeters};
        const ClusterGrid grid = ClusterGrid::build(config, view);
        gl::ClusterTextures textures;
        ClusterAssigner assigner;
        assigner.setIndexCapacity(textures.indexCapacity());
        ClusterLists lists;
        const auto t0 = std::chrono::steady_clock::now();
        assigner.assign(grid, scene.camera.viewFromWorld(), lights, lists);
        const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        textures.upload(lists);
        gl::LightTexture lightTexture;
        lightTexture.upload(lights, 1e-3f, 0.05f);
        glFinish();
        const size_t cpu = grid.cpuBytes() + assigner.stats().cpuBytes;
        std::printf("clusters:            %u in %zu cascades, %llu light-cluster pairs, %u lights in view, assigned in %.2f ms on %u thread(s)\n",
                    grid.clusterCount(), grid.cascades().size(), static_cast<unsigned long long>(assigner.stats().pairs), assigner.stats().lightsInView,
                    ms, assigner.stats().threads);
        std::printf("cluster structures:  CPU %.2f MiB (grid %.2f, lists + scratch %.2f), GPU %.2f MiB (RG32UI ranges + R32UI indices)\n", mib(cpu),
                    mib(grid.cpuBytes()), mib(assigner.stats().cpuBytes), mib(textures.gpuBytes()));
        std::printf("together:            %.2f MiB (goal <= 32 MiB)\n", mib(cpu + textures.gpuBytes()));
        std::printf("light data:          GPU %.2f MiB (RGBA32F, 64 B per light), CPU staging %.2f MiB\n", mib(lightTexture.gpuBytes()),
                    mib(lights.size() * sizeof(gl::PackedLight)));
        return 0;
    }

    auto renderer = gl::ClusteredRenderer::create(scene, error, config);
    if (!renderer) {
        log::error("{}", error);
        return 1;
    }
    if (tilePx > 0) renderer->setTilePx(tilePx);
    renderer->setLights(lights);
    auto target = gl::RenderTarget::create(width, height, true, error);
    if (!target) {
        log::error("{}", error);
        return 1;
    }
    gl::FrameParams params;
    params.camera = scene.camera;
    params.displayOutput = !target.isFloat();

    if (frameTime) {
        std::printf("GPU timers: %s\n", renderer->timer().gpuTimersAvailable() ? "yes" : "no (CPU times only)");
        double sumMs = 0.0;
        for (int f = 0; f < frames; ++f) {
            const auto t0 = std::chrono::steady_clock::now();
            target.bind();
            // A moving camera so that every frame reassigns (the expensive case).
            params.camera = cameraOnPath(scene, pathName, 20.0 * f / std::max(1, frames - 1)).value_or(scene.camera);
            renderer->render(params, gl::ShadingMode::Clustered, gl::OutputMode::Radiance, width, height);
            glFinish();
            const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
            if (f > 0) sumMs += ms;  // the first frame allocates
            renderer->timer().flush();
            std::printf("frame %3d: %7.2f ms wall  [%s]\n", f, ms, renderer->timer().report().c_str());
        }
        std::printf("mean over frames 1..%d: %.2f ms per frame (clustered, %zu lights, %dx%d)\n", frames - 1, sumMs / std::max(1, frames - 1),
                    lights.size(), width, height);
        return 0;
    }

    if (!heatmaps.empty()) std::filesystem::create_directories(heatmaps);
    const auto keys = scene.cameraPaths.count(pathName) ? scene.cameraPaths.at(pathName) : std::vector<CameraKey>{};
    const double duration = keys.empty() ? 0.0 : keys.back().timeSeconds - keys.front().timeSeconds;
    std::printf("\nlighting computations per frame (light-pixel pairs evaluated), %dx%d, views along '%s':\n", width, height, pathName.c_str());
    std::printf("%-6s %12s %12s %12s %12s %10s %10s %9s %9s\n", "view", "exact", "clustered", "tiled", "brute", "clu/exact", "tile/exact",
                "clu ms", "tile ms");
    double sums[4] = {0, 0, 0, 0};
    for (int v = 0; v < views; ++v) {
        const double t = keys.empty() ? 0.0 : keys.front().timeSeconds + duration * v / std::max(1, views - 1);
        params.camera = cameraOnPath(scene, pathName, t).value_or(scene.camera);
        double evaluated[3] = {0, 0, 0}, exact = 0.0, assignMs[3] = {0, 0, 0};
        const gl::ShadingMode modes[3] = {gl::ShadingMode::Clustered, gl::ShadingMode::Tiled, gl::ShadingMode::Brute};
        for (int m = 0; m < (clusteredOnly ? 1 : 3); ++m) {
            target.bind();
            renderer->render(params, modes[m], gl::OutputMode::Counts, width, height);
            const std::vector<float> rgba = target.readRgba();
            renderer->timer().flush();
            for (const auto& p : renderer->timer().latest())
                if (p.name == "ClusterAssign") assignMs[m] = p.cpuMs;
            std::vector<float> count(static_cast<size_t>(width) * height);
            double contributing = 0.0;
            for (size_t i = 0; i < count.size(); ++i) {
                count[i] = rgba[4 * i];
                evaluated[m] += rgba[4 * i];
                contributing += rgba[4 * i + 1];
            }
            if (m == 2) exact = contributing;
            if (!heatmaps.empty() && m < 2) {
                const std::string file = fmt::format("{}/view{}_{}.png", heatmaps, v, toString(modes[m]));
                if (!writeHeatmapPng(file, count, width, height, heatmapMax, error)) log::error("{}", error);
            }
            if (!heatmaps.empty() && m == 2) {
                for (size_t i = 0; i < count.size(); ++i) count[i] = rgba[4 * i + 1];
                const std::string file = fmt::format("{}/view{}_exact.png", heatmaps, v);
                if (!writeHeatmapPng(file, count, width, height, heatmapMax, error)) log::error("{}", error);
            }
        }
        std::printf("t=%-4.1f %12.0f %12.0f %12.0f %12.0f %10.2f %10.2f %9.2f %9.2f\n", t, exact, evaluated[0], evaluated[1], evaluated[2],
                    exact > 0 ? evaluated[0] / exact : 0.0, exact > 0 ? evaluated[1] / exact : 0.0, assignMs[0], assignMs[1]);
        std::fflush(stdout);
        sums[0] += exact;
        sums[1] += evaluated[0];
        sums[2] += evaluated[1];
        sums[3] += evaluated[2];
    }
    std::printf("%-6s %12.0f %12.0f %12.0f %12.0f %10.2f %10.2f\n", "all", sums[0], sums[1], sums[2], sums[3], sums[0] > 0 ? sums[1] / sums[0] : 0.0,
                sums[0] > 0 ? sums[2] / sums[0] : 0.0);
    if (clusteredOnly) std::printf("(--clustered-only: exact, tiled and brute not run, shown as 0)\n");
    std::printf("(heat maps: blue = 1 light, red = %.0f+ lights evaluated per pixel%s)\n", heatmapMax,
                heatmaps.empty() ? "; --heatmaps DIR writes them" : (", in " + heatmaps).c_str());
    return 0;
}

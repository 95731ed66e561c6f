// lightwire-media-eval: error against run time of the volumetric single-scattering passes (issue 7;
// thesis §3.1, Paper II): polygonal light volumes against shadow-map ray marching at 16 ... 256 steps,
// both against a converged reference with exact, ray-traced volumetric shadows
// (server/reference/media_single_scattering.h). Writes media_eval.csv, one row per method, and the
// images (PFM + PNG); plot_media_eval.py turns the CSV into the plot and the README table.
// With --multiple-spp, also the light propagation volume (thesis §3.2, Paper III; client/media/lpv.h)
// per --lpv-resolutions x --lpv-iterations against the path-traced multiple scattering in the medium:
// media_eval_lpv.csv and media_eval_lpv.md (the README table), seed, propagation and gather timed apart;
// each row set without the reflective-shadow-map seed and with it (against the reference with diffuse
// surface bounces).
//
// With --phase-g G (a Henyey-Greenstein medium, |G| < 1), the references and the ray march weight by the
// phase while the light volume stays isotropic (Paper II's closed form): the same rows then measure the
// light volume's anisotropy error against the HG reference instead of assuming it small (column phase_g).
//
// Run time is the method's own pass (LightVolume or RayMarch), median over --frames frames, each
// bracketed by glFinish; the scene-distance and shadow-map passes both methods share are a separate
// column. With GL timer queries that report plausible values (a real GPU) the GPU time is used, on
// llvmpipe the wall time (client/gl/timer.cpp explains why its timer results cannot be trusted).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "client/gl/egl_context.h"
#include "client/gl/render_target.h"
#include "client/gl/timer.h"
#include "client/media/lpv.h"
#include "client/media/volumetric_renderer.h"
#include "server/embree_scene.h"
#include "server/reference/media_path_tracer.h"
#include "server/reference/media_single_scattering.h"
#include "shared/image.h"
#include "shared/medium.h"
#include "shared/scene.h"

namespace {

using namespace lw;

double relativeL1(const Image& a, const Image& ref) {
    double num = 0.0, den = 0.0;
    for (size_t i = 0; i < a.pixels.size(); ++i) {
        for (int c = 0; c < 3; ++c) {
            num += std::abs(double(a.pixels[i][c]) - ref.pixels[i][c]);
            den += ref.pixels[i][c];
        }
    }
    return den > 0.0 ? num / den : num;
}

// Root mean square error over the mean of the reference: independent of the scene's brightness.
double relativeRmse(const Image& a, const Image& ref) {
    double se = 0.0, mean = 0.0;
    const double n = double(a.pixels.size()) * 3.0;
    for (size_t i = 0; i < a.pixels.size(); ++i) {
        for (int c = 0; c < 3; ++c) {
            const double d = double(a.pixels[i][c]) - ref.pixels[i][c];
            se += d * d;
            mean += ref.pixels[i][c];
        }
    }
    mean /= n;
    return mean > 0.0 ? std::sqrt(se / n) / mean : std::sqrt(se / n);
}

double nowMs() {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double median(std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

// Per pixel of a pass: samples that passed the depth and stencil tests, fragment-shader invocations
// (-1: not counted here).
struct Fragments {
    double samplesPassed = 0.0, shaderInvocations = -1.0;
};

// Where a pass's time goes: the median GPU time of each named part (summed over lights) over `frames`
// runs of `pass(timer)`, on one line (timer queries cannot nest in timePass's: these are runs of their own).
template <class F>
void printPassBreakdown(int frames, F&& pass) {
    gl::PassTimer timer;
    if (!timer.gpuTimersAvailable()) return;
    std::vector<std::string> names;
    std::vector<std::vector<double>> ms;
    for (int i = 0; i < frames; ++i) {
        pass(timer);
        timer.endFrame();
        timer.flush();
        // A part repeats once per light: its frame's time is the sum.
        std::vector<double> frame(names.size(), 0.0);
        for (const gl::PassTiming& p : timer.latest()) {
            if (!p.hasGpu) continue;
            const size_t k = size_t(std::find(names.begin(), names.end(), p.name) - names.begin());
            if (k == names.size()) names.push_back(p.name), ms.emplace_back(), frame.push_back(0.0);
            frame[k] += p.gpuMs;
        }
        for (size_t k = 0; k < frame.size(); ++k) ms[k].push_back(frame[k]);
    }
    std::printf("%16s", "passes:");
    for (size_t k = 0; k < names.size(); ++k) {
        std::sort(ms[k].begin(), ms[k].end());
        std::printf("  %s %.3f ms", names[k].c_str(), ms[k][ms[k].size() / 2]);
    }
    std::printf("\n");
}

struct Timing {
    double wallMs = 0.0, gpuMs = -1.0;  // gpuMs < 0: no plausible timer-query result
    double firstMs = -1.0;              // the first call, shader compilation included
};

// Median over `frames` of `pass`, each bracketed by glFinish (and a GL_TIME_ELAPSED query).
template <class F>
Timing timePass(int frames, bool trustTimerQueries, F&& pass) {
    GLuint query = 0;
    glGenQueries(1, &query);
    std::vector<double> wall, gpu;
    for (int i = 0; i < frames; ++i) {
        glFinish();
        const double t0 = nowMs();
        glBeginQuery(GL_TIME_ELAPSED, query);
        pass();
        glEndQuery(GL_TIME_ELAPSED);
        glFinish();
        const double ms = nowMs() - t0;
        GLuint64 ns = 0;
        glGetQueryObjectui64v(query, GL_QUERY_RESULT, &ns);
        wall.push_back(ms);
        gpu.push_back(double(ns) * 1e-6);
    }
    glDeleteQueries(1, &query);
    Timing t;
    t.wallMs = median(wall);
    const double g = median(gpu);
    // A GPU time longer than the wall time around it is impossible (llvmpipe reports those).
    if (trustTimerQueries && g > 0.0 && g <= t.wallMs * 1.05) t.gpuMs = g;
    return t;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"lightwire-media-eval: error against run time of volumetric light volumes vs ray marching (issue 7)"};
    std::string scenePath, outDir = "media_eval";
    int width = 160, height = 120, shadowMap = 1024, strata = 1024, frames = 5;
    std::vector<int> steps{16, 32, 64, 128, 256};
    app.add_option("--scene", scenePath, "scene .gltf with a medium sidecar (e.g. <build>/scenes/fog/fog.gltf)")->required();
    app.add_option("--out", outDir, "output folder (CSV, images, cached reference)");
    app.add_option("--width", width, "image width")->check(CLI::Range(8, 4096));
    app.add_option("--height", height, "image height")->check(CLI::Range(8, 4096));
    app.add_option("--shadow-map", shadowMap, "shadow-map size (light-volume grid N = size)")->check(CLI::Range(2, 4096));
    app.add_option("--strata", strata, "reference: equiangular strata per lit interval and view ray")->check(CLI::Range(4, 1 << 20));
    app.add_option("--frames", frames, "timed frames per method (median)")->check(CLI::Range(1, 1000));
    app.add_option("--steps", steps, "ray-marching step counts");
    float shadowBias = media::VolumetricSettings{}.shadowBias;
    app.add_option("--shadow-bias", shadowBias, "relative shadow-map distance slack (VolumetricSettings::shadowBias)")
        ->check(CLI::Range(0.0f, 1.0f));
    int convergedSteps = 4096;
    app.add_option("--converged-steps", convergedSteps,
                   "ray-marching steps of the shadow-map-converged image (the second error column)")
        ->check(CLI::Range(1, 1 << 20));
    int gridSize = 0;
    app.add_option("--grid", gridSize, "light-volume grid vertices per side (0: one per shadow-map texel)")->check(CLI::Range(0, 4096));
    float tessTolerance = media::VolumetricSettings{}.tessellationTolerance;
    app.add_option("--tess-tolerance", tessTolerance,
                   "dynamic tessellation: how far off its block's plane a grid vertex may lie and count as flat, relative "
                   "to its distance from the light (VolumetricSettings::tessellationTolerance)")
        ->check(CLI::Range(0.0f, 1.0f))
        ->capture_default_str();
    bool shadeHidden = false;
    app.add_flag("--shade-hidden-boundaries", shadeHidden,
                 "shade the light volume's boundaries behind the visible surface too, instead of counting them in the "
                 "stencil buffer (VolumetricSettings::countHiddenBoundaries off)");
    bool countInFront = media::VolumetricSettings{}.countInFrontOfSurface;
    app.add_flag("--count-in-front,!--count-behind", countInFront,
                 "light volumes: count the boundaries in front of the visible surface (plus the eye's count) or those "
                 "behind it, z-fail style (VolumetricSettings::countInFrontOfSurface)");
    bool closedFormAirlight = false;
    app.add_flag("--closed-form-airlight", closedFormAirlight,
                 "light volumes: evaluate the airlight's exp(z) E1(z) in closed form per fragment instead of reading "
                 "its table (VolumetricSettings::airlightTable off)");
    bool tessellateInCompute = media::VolumetricSettings{}.tessellateInCompute;
    app.add_flag("--tessellate-in-compute,!--tessellate-in-stages", tessellateInCompute,
                 "dynamic tessellation: the patches' triangles written by a compute pass and drawn with one multi-draw, or "
                 "made by the tessellation stages (VolumetricSettings::tessellateInCompute)");
    int patchCells = media::VolumetricSettings{}.tessellationPatchCells;
    app.add_option("--patch-cells", patchCells, "dynamic tessellation: grid cells along a patch's side (its finest level)")
        ->check(CLI::IsMember({4, 8, 16, 32}))
        ->capture_default_str();
    std::vector<float> addMedium;
    app.add_option("--add-medium", addMedium,
                   "give the scene a grey medium SIGMA_A SIGMA_S [1/m] (replacing its own) and mark every spot light as "
                   "casting volumetric shadows: for scenes without a medium sidecar, such as cornell")
        ->expected(2);
    uint32_t multipleSpp = 0;
    app.add_option("--multiple-spp", multipleSpp,
                   "also render the multiple-scattering reference (volumetric path tracer) at this many samples per "
                   "pixel and report how much light single scattering leaves out (0: skip)");
    std::vector<int> lpvResolutions{16, 32}, lpvIterations{4, 8, 16, 32};
    app.add_option("--lpv-resolutions", lpvResolutions,
                   "LPV cells along the longest side of the scene, one row set each (with --multiple-spp)")
        ->check(CLI::Range(2, 256));
    app.add_option("--lpv-iterations", lpvIterations, "LPV propagation steps per row (with --multiple-spp)")
        ->check(CLI::Range(0, 1024));
    int lpvSeedSamples = media::LpvSettings{}.seedSamplesPerAxis;
    app.add_option("--lpv-seed-samples", lpvSeedSamples, "LPV single-scattering seed samples per cell and axis")
        ->check(CLI::Range(1, 8));
    std::optional<float> phaseG;
    app.add_option("--phase-g", phaseG,
                   "override the medium's Henyey-Greenstein g (|g| < 1): the references and the ray march follow it, the "
                   "light volume stays isotropic (Paper II), so its rows measure what anisotropy costs it")
        ->check(CLI::Range(-0.999f, 0.999f));
    CLI11_PARSE(app, argc, argv);

    Scene scene;
    try {
        scene = loadScene(scenePath);
    } catch (const SceneError& e) {
        std::fprintf(stderr, "lightwire-media-eval: --scene: %s\n", e.what());
        return 2;
    }
    if (addMedium.size() == 2) {
        scene.medium = Medium{glm::vec3(addMedium[0]), glm::vec3(addMedium[1]), 0.0f};
        if (const std::string e = validateMedium(*scene.medium); !e.empty()) {
            std::fprintf(stderr, "--add-medium: %s\n", e.c_str());
            return 1;
        }
        for (SceneLight& l : scene.lights)
            if (l.light.type == LightType::Spot) l.castsVolumetricShadows = true;
    }
    if (!scene.medium) {
        std::fprintf(stderr, "%s has no medium: nothing to evaluate\n", scenePath.c_str());
        return 1;
    }
    if (phaseG) scene.medium->phaseG = *phaseG;
    const float g = scene.medium->phaseG;
    // Cached images depend on the phase: g != 0 gets its own file names (g = 0 keeps the old ones).
    const std::string phaseTag = g == 0.0f ? std::string() : fmt::format("_g{}", g);
    std::filesystem::create_directories(outDir);
    const std::vector<Light> lights = scene.lightsAt(0.0);
    std::string error;

    // Reference, cached: it does not depend on anything the GPU side sweeps.
    const std::filesystem::path refPath =
        std::filesystem::path(outDir) / fmt::format("reference_{}{}_{}x{}_s{}.pfm", scene.name, phaseTag, width, height, strata);
    const std::filesystem::path coarsePath =
        std::filesystem::path(outDir) / fmt::format("reference_{}{}_{}x{}_s{}.pfm", scene.name, phaseTag, width, height, strata / 4);
    Image ref, coarse;
    double refSeconds = 0.0;
    if (!readPfm(refPath, ref, error) || !readPfm(coarsePath, coarse, error)) {
        const EmbreeScene embree(scene);
        reference::SingleScatteringSettings rs;
        rs.width = width;
        rs.height = height;
        const double t0 = nowMs();
        rs.strata = strata;
        ref = reference::renderSingleScattering(scene, embree, lights, scene.camera, rs);
        refSeconds = (nowMs() - t0) * 1e-3;
        // A second, independent estimate at a quarter of the strata (another seed): how far the
        // reference itself is from converged (its error falls about as 1/strata).
        rs.strata = std::max(4, strata / 4);
        rs.seed = 2;
        coarse = reference::renderSingleScattering(scene, embree, lights, scene.camera, rs);
        if (!writePfm(refPath, ref, error) || !writePfm(coarsePath, coarse, error)) {
            std::fprintf(stderr, "%s\n", error.c_str());
            return 1;
        }
        std::fprintf(stderr, "reference %dx%d, %d strata: %.1f s\n", width, height, strata, refSeconds);
    }
    writePng(std::filesystem::path(outDir) / "reference.png", ref, 4.0f, error);

    // Multiple scattering (Paper III's target): what the single-scattering passes leave out, as a
    // share of all in-scattered light, and their error against it.
    // The LPV's targets: light scattered two or more times in the medium, surfaces only ending paths
    // (the LPV without its RSM seed), and the same with diffuse surface bounces between medium events
    // (with the RSM seed, thesis §3.2): the path tracer minus its own single scattering at the same
    // sample keys, so every path's first-scattering prefix cancels (a path's first segment does not
    // depend on whether surfaces bounce).
    // "medium+direct bounce" is what the RSM seed carries (one diffuse bounce of the spot's direct light,
    // reference::SurfacePaths::DirectOnly): the LPV with its RSM seed is measured against it and against all
    // bounces.
    Image multipleMediumOnly, multipleNoise, multipleWithSurfaces, multipleDirectBounce;
    if (multipleSpp > 0) {
        const EmbreeScene embree(scene);
        double single = 0.0;
        for (const glm::vec3& p : ref.pixels) single += double(p.x) + p.y + p.z;
        for (const reference::SurfacePaths surfaces :
             {reference::SurfacePaths::None, reference::SurfacePaths::DirectOnly, reference::SurfacePaths::All}) {
            // File tag (kept for the two older targets, so their caches stay valid) and the name printed.
            const char* tag = surfaces == reference::SurfacePaths::All          ? "medium+surfaces"
                              : surfaces == reference::SurfacePaths::DirectOnly ? "medium+direct"
                                                                                : "medium";
            const char* what = surfaces == reference::SurfacePaths::DirectOnly ? "medium+direct bounce" : tag;
            Image& multiple = surfaces == reference::SurfacePaths::All          ? multipleWithSurfaces
                              : surfaces == reference::SurfacePaths::DirectOnly ? multipleDirectBounce
                                                                                : multipleMediumOnly;
            const std::filesystem::path msPath = std::filesystem::path(outDir) / fmt::format(
                "reference_multiple_{}_{}{}_{}x{}_spp{}.pfm", tag, scene.name, phaseTag, width, height, multipleSpp);
            if (!readPfm(msPath, multiple, error)) {
                reference::MediaPathSettings ms;
                ms.width = width;
                ms.height = height;
                ms.samplesPerPixel = multipleSpp;
                ms.surfaces = surfaces;
                const double t0 = nowMs();
                multiple = reference::renderMediaPaths(scene, embree, lights, scene.camera, ms);
                std::fprintf(stderr, "multiple-scattering reference (%s) %dx%d, %u spp: %.1f s\n", what, width, height, multipleSpp,
                             (nowMs() - t0) * 1e-3);
                if (!writePfm(msPath, multiple, error)) {
                    std::fprintf(stderr, "%s\n", error.c_str());
                    return 1;
                }
            }
            writePng(std::filesystem::path(outDir) / fmt::format("reference_multiple_{}.png", tag), multiple, 4.0f, error);
            double all = 0.0;
            for (const glm::vec3& p : multiple.pixels) all += double(p.x) + p.y + p.z;
            std::printf("multiple scattering, %s, %u spp: in-scattered light %.4g (single scattering %.4g): single "
                        "scattering leaves out %.1f%%; rel. L1 of the single-scattering reference against it %.4f\n",
                        what, multipleSpp, all, single, all > 0.0 ? 100.0 * (1.0 - single / all) : 0.0, relativeL1(ref, multiple));
        }
    }

    if (multipleSpp > 0) {
        const EmbreeScene embree(scene);
        // Seed 1 is the cached all-orders image above; seed 2 (all orders and single) is a second,
        // independent estimate of the multiple scattering: its distance from the first is the noise floor.
        for (const uint64_t seed : {uint64_t(1), uint64_t(2)}) {
            const std::filesystem::path p1 = std::filesystem::path(outDir) / fmt::format(
                "reference_pt_single_{}{}_{}x{}_spp{}_seed{}.pfm", scene.name, phaseTag, width, height, multipleSpp, seed);
            const std::filesystem::path pAll = std::filesystem::path(outDir) / fmt::format(
                "reference_pt_all_{}{}_{}x{}_spp{}_seed{}.pfm", scene.name, phaseTag, width, height, multipleSpp, seed);
            Image single, all = seed == 1 ? multipleMediumOnly : Image();
            reference::MediaPathSettings ms;
            ms.width = width;
            ms.height = height;
            ms.samplesPerPixel = multipleSpp;
            ms.surfaces = reference::SurfacePaths::None;
            ms.seed = seed;
            if (seed != 1 && !readPfm(pAll, all, error)) {
                all = reference::renderMediaPaths(scene, embree, lights, scene.camera, ms);
                writePfm(pAll, all, error);
            }
            if (!readPfm(p1, single, error)) {
                ms.maxScatterEvents = 1;
                single = reference::renderMediaPaths(scene, embree, lights, scene.camera, ms);
                writePfm(p1, single, error);
            }
            for (size_t i = 0; i < all.pixels.size(); ++i) all.pixels[i] -= single.pixels[i];
            (seed == 1 ? multipleMediumOnly : multipleNoise) = all;
            if (seed == 1)
                for (Image* withSurfaces : {&multipleWithSurfaces, &multipleDirectBounce})
                    for (size_t i = 0; i < withSurfaces->pixels.size(); ++i) withSurfaces->pixels[i] -= single.pixels[i];
        }
        writePng(std::filesystem::path(outDir) / "reference_multiple_only.png", multipleMediumOnly, 4.0f, error);
    }

    auto context = gl::EglContext::createHeadless(gl::Api::Gl45Core, error);
    if (!context) {
        std::fprintf(stderr, "no GL 4.5 core context: %s\n", error.c_str());
        return 1;
    }
    const std::string device = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
    const bool shaderStatistics = context->hasExtension("GL_ARB_pipeline_statistics_query");
    // Software rasterisers answer timer queries with numbers unrelated to the work (a 16-step march of
    // 19k pixels "in 0.07 ms" on llvmpipe): there, only the glFinish-bracketed wall time means anything.
    const bool software = device.find("llvmpipe") != std::string::npos || device.find("softpipe") != std::string::npos;
    media::VolumetricSettings vs;
    vs.shadowMapSize = shadowMap;
    vs.shadowBias = shadowBias;
    vs.lightVolumeGridSize = gridSize;
    vs.tessellationTolerance = tessTolerance;
    vs.tessellationPatchCells = patchCells;
    vs.tessellateInCompute = tessellateInCompute;
    vs.countHiddenBoundaries = !shadeHidden;
    vs.countInFrontOfSurface = countInFront;
    vs.airlightTable = !closedFormAirlight;
    auto renderer = media::VolumetricRenderer::create(scene, vs, error);
    if (!renderer) {
        std::fprintf(stderr, "volumetric renderer: %s\n", error.empty() ? "no volumetric light" : error.c_str());
        return 1;
    }
    gl::RenderTarget target = gl::RenderTarget::create(width, height, true, error);
    if (!target || !target.isFloat()) {
        std::fprintf(stderr, "RGBA32F target: %s\n", error.c_str());
        return 1;
    }
    const Camera& camera = scene.camera;
    const float zero[4] = {0, 0, 0, 0};
    auto shared = [&] {
        renderer->renderSceneDistance(camera, width, height);
        renderer->renderShadowMaps(lights);
    };
    shared();
    const Timing sharedTime = timePass(frames, !software, shared);

    const std::filesystem::path csvPath = std::filesystem::path(outDir) / "media_eval.csv";
    std::ofstream csv(csvPath);
    // The shadow map's own converged answer: ray marching at many steps. Error against it isolates
    // the sampling along the ray (what Paper II's light volumes remove) from the shadow map's
    // discretisation and bias, which both methods share and the reference column includes.
    glClearNamedFramebufferfv(target.framebuffer(), GL_COLOR, 0, zero);
    renderer->renderRayMarch(camera, target.framebuffer(), width, height, convergedSteps);
    const Image converged = target.readLinear();
    csv << "scene,device,method,steps,shadow_map,shadow_bias,width,height,ms,wall_ms,gpu_ms,shared_ms,rel_l1,rel_rmse,"
           "rel_l1_vs_shadowmap,first_ms,phase_g,triangles,samples_passed_per_pixel,shader_invocations_per_pixel\n";
    auto row = [&](const std::string& method, int n, const Timing& t, const Image& img, uint64_t triangles, const Fragments& f) {
        const double ms = t.gpuMs >= 0.0 ? t.gpuMs : t.wallMs;
        const double sharedMs = sharedTime.gpuMs >= 0.0 ? sharedTime.gpuMs : sharedTime.wallMs;
        const double l1 = relativeL1(img, ref), rmse = relativeRmse(img, ref), l1sm = relativeL1(img, converged);
        csv << fmt::format("{},\"{}\",{},{},{},{},{},{},{:.4f},{:.4f},{:.4f},{:.4f},{:.5f},{:.5f},{:.5f},{:.2f},{},{},{:.3f},{:.3f}\n", scene.name,
                           device, method, n, shadowMap, shadowBias, width, height, ms, t.wallMs, t.gpuMs, sharedMs, l1, rmse,
                           l1sm, t.firstMs, g, triangles, f.samplesPassed, f.shaderInvocations);
        std::printf("%-16s %4d steps  %9.3f ms (first call %.0f ms)  rel L1 %.4f  rel RMSE %.4f  rel L1 vs %d-step march %.4f",
                    method.c_str(), n, ms, t.firstMs, l1, rmse, convergedSteps, l1sm);
        if (triangles > 0) std::printf("  %llu triangles", static_cast<unsigned long long>(triangles));
        if (f.samplesPassed > 0.0) std::printf("  %.2f samples passed a pixel", f.samplesPassed);
        if (f.shaderInvocations > 0.0) std::printf(", %.2f shader invocations", f.shaderInvocations);
        std::printf("\n");
    };
    std::printf("%s, %dx%d, shadow map %d, phase g %g, %s; shared passes %.3f ms\n", scene.name.c_str(), width, height, shadowMap,
                double(g), device.c_str(), sharedTime.gpuMs >= 0.0 ? sharedTime.gpuMs : sharedTime.wallMs);
    if (!software) printPassBreakdown(frames, [&](gl::PassTimer& timer) {
        timer.begin("SceneDistance");
        renderer->renderSceneDistance(camera, width, height);
        timer.begin("ShadowMap");
        renderer->renderShadowMaps(lights);
        timer.end();
    });
    if (g != 0.0f)
        std::printf("phase g = %g: the reference and the ray march are Henyey-Greenstein, the light volume isotropic "
                    "(Paper II's closed form): its error includes the anisotropy; rel L1 vs the march is against an "
                    "HG march too\n",
                    double(g));
    row("reference", strata / 4, Timing{refSeconds * 1e3, -1.0}, coarse, 0, Fragments{});

    // `tessellate`: the light volume's dynamic tessellation (row "lightvolume") or its fixed grid
    // ("lightvolume-grid"); ignored by the ray march.
    auto evaluate = [&](media::VolumetricMethod method, int n, const std::string& name, bool tessellate) {
        if (method == media::VolumetricMethod::LightVolume && !renderer->setDynamicTessellation(tessellate, error)) {
            std::fprintf(stderr, "light volume, %s: %s\n", tessellate ? "dynamic tessellation" : "fixed grid", error.c_str());
            return false;
        }
        auto pass = [&] {
            if (method == media::VolumetricMethod::LightVolume) renderer->renderLightVolumes(camera, target.framebuffer(), width, height);
            else renderer->renderRayMarch(camera, target.framebuffer(), width, height, n);
        };
        // The first call compiles the driver's shader variant (llvmpipe JIT-compiles at the first draw):
        // kept out of the timing, reported apart as first_ms.
        glFinish();
        const double first0 = nowMs();
        pass();
        glFinish();
        const double firstMs = nowMs() - first0;
        Timing t = timePass(frames, !software, pass);
        t.firstMs = firstMs;
        glClearNamedFramebufferfv(target.framebuffer(), GL_COLOR, 0, zero);
        // What the pass drew (after tessellation): its triangles, the samples that passed the depth and
        // stencil tests (GL_SAMPLES_PASSED, one sample a pixel here: hidden boundaries counted in the
        // stencil are not among them) and, where the context counts them
        // (GL_ARB_pipeline_statistics_query), the fragment-shader invocations (helpers of partly covered
        // 2x2 quads included; llvmpipe counts them before the depth test).
        GLuint queries[3] = {};
        glGenQueries(3, queries);
        glBeginQuery(GL_PRIMITIVES_GENERATED, queries[0]);
        glBeginQuery(GL_SAMPLES_PASSED, queries[1]);
        if (shaderStatistics) glBeginQuery(GL_FRAGMENT_SHADER_INVOCATIONS_ARB, queries[2]);
        pass();
        if (shaderStatistics) glEndQuery(GL_FRAGMENT_SHADER_INVOCATIONS_ARB);
        glEndQuery(GL_SAMPLES_PASSED);
        glEndQuery(GL_PRIMITIVES_GENERATED);
        GLuint64 triangles = 0, samples = 0, invocations = 0;
        glGetQueryObjectui64v(queries[0], GL_QUERY_RESULT, &triangles);
        glGetQueryObjectui64v(queries[1], GL_QUERY_RESULT, &samples);
        if (shaderStatistics) glGetQueryObjectui64v(queries[2], GL_QUERY_RESULT, &invocations);
        glDeleteQueries(3, queries);
        const double pixels = double(width) * height;
        const Fragments fragments{double(samples) / pixels, shaderStatistics ? double(invocations) / pixels : -1.0};
        const Image img = target.readLinear();
        writePfm(std::filesystem::path(outDir) / (name + ".pfm"), img, error);
        writePng(std::filesystem::path(outDir) / (name + ".png"), img, 4.0f, error);
        const bool lightVolume = method == media::VolumetricMethod::LightVolume;
        row(!lightVolume ? "raymarch" : tessellate ? "lightvolume" : "lightvolume-grid", n, t, img, lightVolume ? triangles : 0,
            fragments);
        if (lightVolume && !software) printPassBreakdown(frames, [&](gl::PassTimer& timer) {
            renderer->renderLightVolumes(camera, target.framebuffer(), width, height, &timer);
        });
        return true;
    };
    // The light volume as it ships (dynamic tessellation), then its fixed grid: the same boundary at
    // the grid vertices, the difference is what the tessellation's flatness tolerance costs.
    if (!evaluate(media::VolumetricMethod::LightVolume, 0, "lightvolume", true)) return 1;
    if (!evaluate(media::VolumetricMethod::LightVolume, 0, "lightvolume_grid", false)) return 1;
    for (int n : steps) evaluate(media::VolumetricMethod::RayMarch, n, fmt::format("raymarch{}", n), false);

    // Multiple scattering in the medium from the LPV (thesis §3.2, Paper III) against the path-traced
    // multiple scattering: rel. L1 per pixel and over 8 x 8-pixel blocks (the LPV is low-frequency; the
    // blocks also average the reference's noise), time of seed, propagation and gather apart.
    if (multipleSpp > 0) {
        const std::filesystem::path lpvCsvPath = std::filesystem::path(outDir) / "media_eval_lpv.csv";
        std::ofstream lpvCsv(lpvCsvPath);
        std::ofstream md(std::filesystem::path(outDir) / "media_eval_lpv.md");
        auto blocks = [](const Image& image, int b) {
            Image out(image.width / b, image.height / b);
            for (int y = 0; y < out.height; ++y)
                for (int x = 0; x < out.width; ++x) {
                    glm::dvec3 sum(0.0);
                    for (int j = 0; j < b; ++j)
                        for (int i = 0; i < b; ++i) sum += glm::dvec3(image.at(x * b + i, y * b + j));
                    out.at(x, y) = glm::vec3(sum / double(b * b));
                }
            return out;
        };
        auto total = [](const Image& image) {
            double t = 0.0;
            for (const glm::vec3& p : image.pixels) t += double(p.x) + p.y + p.z;
            return t;
        };
        const Image refBlocks = blocks(multipleMediumOnly, 8), refSurfacesBlocks = blocks(multipleWithSurfaces, 8),
                    refDirectBlocks = blocks(multipleDirectBounce, 8);
        const double noiseBlocks = relativeL1(blocks(multipleNoise, 8), refBlocks);
        const double noisePixels = relativeL1(multipleNoise, multipleMediumOnly);
        lpvCsv << "scene,device,resolution,cells,iterations,rsm,target,width,height,ms,seed_ms,propagate_ms,gather_ms,rel_l1,"
                  "rel_l1_blocks8,total_ratio,ref_noise_rel_l1,ref_noise_rel_l1_blocks8,spp\n";
        md << fmt::format("{} ({}x{}, {}; reference: path tracer, {} spp, minus its single scattering, medium only or with "
                          "surface bounces; the medium-only one's noise: rel. L1 {:.3f}, {:.3f} over 8x8 blocks)\n\n",
                          scene.name, width, height, device, multipleSpp, noisePixels, noiseBlocks);
        md << "| LPV | steps | RSM seed | reference | seed ms | propagate ms | gather ms | total ms | rel. L1 | rel. L1 (8x8 blocks) | "
              "energy ratio |\n"
              "|---|---|---|---|---|---|---|---|---|---|---|\n";
        std::printf("multiple scattering reference noise: rel L1 %.4f (8x8 blocks %.4f)\n", noisePixels, noiseBlocks);
        // Four row sets: without the RSM seed against the medium-only reference (what the LPV carried
        // before the surface bounce) and against the reference with surface bounces (what it misses
        // without one); with the RSM seed against the one direct bounce it carries and against all bounces.
        struct Mode {
            bool rsm;
            reference::SurfacePaths surfaces;
        };
        using reference::SurfacePaths;
        for (const Mode mode : {Mode{false, SurfacePaths::None}, Mode{false, SurfacePaths::All}, Mode{true, SurfacePaths::DirectOnly},
                                Mode{true, SurfacePaths::All}}) {
            for (int res : lpvResolutions) {
                for (int iters : lpvIterations) {
                    const bool all = mode.surfaces == SurfacePaths::All, direct = mode.surfaces == SurfacePaths::DirectOnly;
                    const Image& expected = all ? multipleWithSurfaces : direct ? multipleDirectBounce : multipleMediumOnly;
                    const Image& targetBlocks = all ? refSurfacesBlocks : direct ? refDirectBlocks : refBlocks;
                    const char* targetName = all ? "medium+surfaces" : direct ? "medium+direct bounce" : "medium";
                    media::LpvSettings ls;
                    ls.resolution = res;
                    ls.iterations = iters;
                    ls.seedSamplesPerAxis = lpvSeedSamples;
                    ls.rsmSeed = mode.rsm;
                    auto lpv = media::LightPropagationVolume::create(scene, ls, error);
                    if (!lpv) {
                        std::fprintf(stderr, "LPV %d: %s\n", res, error.c_str());
                        return 1;
                    }
                    shared();
                    auto seedPass = [&] {
                        lpv->clear();
                        lpv->seedSingleScattering(*renderer);
                        if (mode.rsm) {
                            lpv->renderReflectiveShadowMaps(*renderer);
                            lpv->seedSurfaceBounce();
                        }
                    };
                    auto propagatePass = [&] { lpv->propagate(iters); };
                    auto gatherPass = [&] { lpv->renderMediumScattering(*renderer, camera, target.framebuffer(), width, height); };
                    // First calls (llvmpipe compiles at the first dispatch) outside the timing.
                    seedPass();
                    propagatePass();
                    gatherPass();
                    glFinish();
                    auto msOf = [](const Timing& t) { return t.gpuMs >= 0.0 ? t.gpuMs : t.wallMs; };
                    const Timing ts = timePass(frames, !software, seedPass);
                    // Propagation is timed from a fresh seed each frame, so every frame does the same work.
                    std::vector<double> prop;
                    for (int f = 0; f < frames; ++f) {
                        seedPass();
                        prop.push_back(msOf(timePass(1, !software, propagatePass)));
                    }
                    const double propMs = median(prop);
                    const Timing tg = timePass(frames, !software, gatherPass);
                    seedPass();
                    propagatePass();
                    glClearNamedFramebufferfv(target.framebuffer(), GL_COLOR, 0, zero);
                    gatherPass();
                    const Image img = target.readLinear();
                    const std::string name = fmt::format("lpv{}_it{}{}", res, iters, mode.rsm ? "_rsm" : "");
                    writePfm(std::filesystem::path(outDir) / (name + ".pfm"), img, error);
                    writePng(std::filesystem::path(outDir) / (name + ".png"), img, 4.0f, error);
                    const double seedMs = msOf(ts), gatherMs = msOf(tg), totalMs = seedMs + propMs + gatherMs;
                    const double l1 = relativeL1(img, expected), l1b = relativeL1(blocks(img, 8), targetBlocks);
                    const double ratio = total(img) / std::max(total(expected), 1e-30);
                    const glm::ivec3 d = lpv->dims();
                    lpvCsv << fmt::format("{},\"{}\",{},{}x{}x{},{},{},{},{},{},{:.4f},{:.4f},{:.4f},{:.4f},{:.5f},{:.5f},{:.4f},{:.5f},{:.5f},{}\n",
                                          scene.name, device, res, d.x, d.y, d.z, iters, mode.rsm ? 1 : 0, targetName, width, height,
                                          totalMs, seedMs, propMs, gatherMs, l1, l1b, ratio, noisePixels, noiseBlocks, multipleSpp);
                    md << fmt::format("| {}x{}x{} | {} | {} | {} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {:.3f} | {:.3f} | {:.3f} |\n", d.x, d.y,
                                      d.z, iters, mode.rsm ? "on" : "off", targetName, seedMs, propMs, gatherMs, totalMs, l1, l1b, ratio);
                    std::printf("lpv %3d^3 (%dx%dx%d) %3d steps  RSM %-3s vs %-15s  seed %.3f ms  propagate %.3f ms  gather %.3f ms  "
                                "rel L1 %.4f  (8x8 blocks %.4f)  energy ratio %.3f\n",
                                res, d.x, d.y, d.z, iters, mode.rsm ? "on" : "off", targetName, seedMs, propMs, gatherMs, l1, l1b, ratio);
                }
            }
        }
        std::printf("wrote %s\n", lpvCsvPath.string().c_str());
    }
    if (const GLenum e = glGetError(); e != GL_NO_ERROR) {
        std::fprintf(stderr, "GL error 0x%x\n", e);
        return 1;
    }
    std::printf("wrote %s\n", csvPath.string().c_str());
    return 0;
}

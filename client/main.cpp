// lightwire-client: renders a scene with the lights a lightwire-server streams (primary lights and
// VPLs of indirect light), headless through EGL or in a GLFW window; keeps rendering with what it
// last knew, plus a fallback ambient term, when the server is away (thesis §4.2).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <thread>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "client/cluster_grid_flags.h"
#include "client/gl/egl_context.h"
#include "client/gl/clustered_overlay.h"
#include "client/gl/clustered_renderer.h"
#include "client/gl/forward_renderer.h"
#include "client/gl/glfw_window.h"
#include "client/gl/render_target.h"
#include "client/net/net_client.h"
#include "shared/cluster.h"
#include "shared/cluster_heatmap.h"
#include "shared/image.h"
#include "shared/log.h"
#include "shared/scene.h"
#include "shared/scene_path.h"

#include <GLFW/glfw3.h>

namespace {

struct Options {
    std::string scene = "cornell";
    std::string server = "127.0.0.1:7447";
    bool noServer = false;
    bool requireServer = false;
    bool window = false;
    bool headless = false;
    int width = 640;
    int height = 480;
    int frames = 1;
    bool framesGiven = false;  // --window runs until closed unless --frames was given
    std::string screenshot;
    std::string out = "out/frame.png";
    std::string linearOut;
    double waitSeconds = 10.0;
    float exposure = 1.0f;
    float ambient = -1.0f;  // < 0: estimate from the scene
    std::string authToken;
    uint32_t lightBudget = 0;
    std::string logLevel = "info";
    std::string shading = "clustered";  // clustered | tiled | brute
    bool heatmap = false;
    bool noDepthOnlyPass = false;
    float heatmapMax = 0.0f;  // 0: auto
    std::string cameraPath;
    lw::ClusterConfig grid;  // the cluster grid (--cluster-tiles, --cascades, ...)
    unsigned threads = 0;  // assignment threads, 0: all cores
};

double mib(size_t bytes) { return static_cast<double>(bytes) / (1024.0 * 1024.0); }

// The headless summary line of the light-to-pixel mapping, e.g. "clustered: 894 clusters, ...".
std::string shadingSummary(const lw::gl::ClusteredRenderer& r) {
    const auto& s = r.stats();
    if (s.mode == lw::gl::ShadingMode::Brute) return fmt::format("brute force, light data {:.2f} MiB GPU", mib(s.lightGpuBytes));
    return fmt::format("{}: {} {}, {} light-cluster pairs{}, {} of the lights in view, {} thread(s); cluster structures {:.2f} MiB CPU + "
                       "{:.2f} MiB GPU, light data {:.2f} MiB GPU",
                       toString(s.mode), s.clusters, s.mode == lw::gl::ShadingMode::Tiled ? "tiles" : "clusters", s.pairs,
                       s.droppedPairs ? fmt::format(" ({} dropped to fit the GPU)", s.droppedPairs) : std::string(), s.lightsInView,
                       s.threads, mib(s.clusterCpuBytes), mib(s.clusterGpuBytes), mib(s.lightGpuBytes));
}

bool parseHostPort(const std::string& text, std::string& host, uint16_t& port) {
    const auto colon = text.rfind(':');
    if (colon == std::string::npos) return false;
    host = text.substr(0, colon);
    try {
        const unsigned long p = std::stoul(text.substr(colon + 1));
        if (p == 0 || p > 65535) return false;
        port = static_cast<uint16_t>(p);
    } catch (...) {
        return false;
    }
    return !host.empty();
}

// The fallback for indirect light while the server's VPLs are unknown (thesis §4.2: "indirect
// illumination can be disabled and replaced with reasonable fall-backs, e.g. increased ambient
// light"): the primary lights' flux, reflected once at half albedo, spread over all surfaces.
float estimateAmbient(const lw::Scene& scene) {
    double area = 0.0;
    for (const auto& m : scene.meshes)
        for (size_t t = 0; t + 2 < m.indices.size(); t += 3)
            area += 0.5 * glm::length(glm::cross(m.positions[m.indices[t + 1]] - m.positions[m.indices[t]],
                                                 m.positions[m.indices[t + 2]] - m.positions[m.indices[t]]));
    double flux = 0.0;
    for (const auto& l : scene.lights) {
        const double i = (l.light.intensity.r + l.light.intensity.g + l.light.intensity.b) / 3.0;
        if (l.light.type == lw::LightType::Directional) flux += i * area / 4.0;
        else if (l.light.type == lw::LightType::Spot) flux += i * 2.0 * M_PI * (1.0 - l.light.cosOuter);
        else flux += i * 4.0 * M_PI;
    }
    return area > 0.0 ? static_cast<float>(0.5 * flux / area / M_PI) : 0.0f;
}

struct LightSource {
    lw::LightTable table;
    std::unique_ptr<lw::NetClient> net;
    uint64_t generation = 0;
    bool haveServerLights = false;
};

// The lights for the next frame, taken at frame start; returns true when they changed.
bool nextLights(LightSource& src, const lw::Scene& scene, std::vector<lw::Light>& lights, glm::vec3& ambient, float fallbackAmbient,
                bool first) {
    if (src.table.snapshotIfChanged(src.generation, lights)) {
        src.haveServerLights = true;
        ambient = glm::vec3(0.0f);
        return true;
    }
    if (first && !src.haveServerLights) {
        lights = scene.lightsAt(0.0);
        ambient = glm::vec3(fallbackAmbient);
        return true;
    }
    return false;
}

int runHeadless(const Options& opt, const lw::Scene& scene, LightSource& src, float fallbackAmbient) {
    using namespace lw;
    std::string error;
    auto context = gl::EglContext::createHeadless(gl::Api::Gles3, error);
    if (!context) {
        log::error("cannot create a headless OpenGL ES 3.0 context: {}", error);
        return 1;
    }
    std::printf("context:  %s\n", context->description().c_str());
    auto target = gl::RenderTarget::create(opt.width, opt.height, true, error);
    if (!target) {
        log::error("cannot create a {}x{} render target: {}", opt.width, opt.height, error);
        return 1;
    }
    gl::ShadingMode mode = gl::ShadingMode::Clustered;
    gl::parseShadingMode(opt.shading, mode);
    auto renderer = gl::ClusteredRenderer::create(scene, error, opt.grid);
    if (!renderer) {
        log::error("{}", error);
        return 1;
    }
    if (opt.threads > 0) renderer->setAssignThreads(opt.threads);
    renderer->setDepthOnlyPass(!opt.noDepthOnlyPass);
    if (opt.heatmap && !target.isFloat()) {
        log::error("--heatmap needs a float render target (GL_EXT_color_buffer_float) to count lights per pixel");
        return 1;
    }
    std::vector<CameraKey> pathKeys;
    if (!opt.cameraPath.empty()) {
        const auto it = scene.cameraPaths.find(opt.cameraPath);
        if (it == scene.cameraPaths.end() || it->second.empty()) {
            std::string known;
            for (const auto& [name, keys] : scene.cameraPaths) known += (known.empty() ? "" : ", ") + name;
            log::error("--camera-path {}: scene {} has no such camera path (it has: {})", opt.cameraPath, scene.sourcePath.string(),
                       known.empty() ? "none" : known);
            return 2;
        }
        pathKeys = it->second;
        std::filesystem::create_directories(opt.out);
        if (!opt.linearOut.empty()) std::filesystem::create_directories(opt.linearOut);
    }
    if (src.net && !src.net->waitForLights(std::chrono::milliseconds(static_cast<int64_t>(opt.waitSeconds * 1000)))) {
        const std::string why = src.net->lastError().empty() ? lw::toString(src.net->state()) : src.net->lastError();
        if (opt.requireServer) {
            log::error("no lights from {} after {:.1f} s ({}), and --require-server was given", opt.server, opt.waitSeconds, why);
            return 3;
        }
        log::warn("no lights from {} after {:.1f} s ({}): rendering with the scene's primary lights and a fallback ambient term",
                  opt.server, opt.waitSeconds, why);
    }

    std::vector<Light> lights;
    glm::vec3 ambient(0.0f);
    double totalMs = 0.0;
    Image image;
    double evaluatedTotal = 0.0, contributingTotal = 0.0;
    const float pathSeconds = pathKeys.empty() ? 0.0f : pathKeys.back().timeSeconds - pathKeys.front().timeSeconds;
    // Writes the frame in `target` to `png` (and `pfm`): the image, or the heat map of lights evaluated.
    auto writeFrame = [&](const std::filesystem::path& png, const std::string& pfm) -> bool {
        if (opt.heatmap) {
            const std::vector<float> rgba = target.readRgba();
            std::vector<float> evaluated(static_cast<size_t>(opt.width) * opt.height);
            evaluatedTotal = contributingTotal = 0.0;
            float peak = 0.0f;
            for (size_t i = 0; i < evaluated.size(); ++i) {
                evaluated[i] = rgba[4 * i];
                evaluatedTotal += rgba[4 * i];
                contributingTotal += rgba[4 * i + 1];
                peak = std::max(peak, rgba[4 * i]);
            }
            const float maxCount = opt.heatmapMax > 0.0f ? opt.heatmapMax : std::max(1.0f, peak);
            return writeHeatmapPng(png, evaluated, opt.width, opt.height, maxCount, error);
        }
        image = target.readLinear();
        if (!writePng(png, image, target.isFloat() ? opt.exposure : 1.0f, error)) return false;
        return pfm.empty() || writePfm(pfm, image, error);
    };
    // Per-frame GPU time: the sum of the passes' timer queries (GL_EXT_disjoint_timer_query) where the
    // context has them for every frame, else (for the whole run, so frames stay comparable) the wall
    // time of the frame up to glFinish(), CPU passes included.
    std::vector<double> gpuFrameMs, wallFrameMs;
    bool gpuFromTimers = renderer->timer().gpuTimersAvailable();  // and every summarised frame has its GPU time
    const bool perFrame = !pathKeys.empty() || opt.frames > 1;
    if (perFrame) std::printf("timing:   %s\n", renderer->timer().gpuTimersAvailable() ? "GPU timer queries per pass (cpu/gpu ms)"
                                                                                    : "no GPU timer queries: frame time is the wall time up to glFinish()");
    for (int f = 0; f < opt.frames; ++f) {
        if (nextLights(src, scene, lights, ambient, fallbackAmbient, f == 0)) renderer->setLights(lights);
        glFinish();  // earlier work (uploads, the last frame) is not this frame's time
        const auto t0 = std::chrono::steady_clock::now();
        target.bind();
        gl::FrameParams params;
        params.camera = scene.camera;
        double seconds = 0.0;
        if (!pathKeys.empty()) {
            seconds = pathKeys.front().timeSeconds + (opt.frames > 1 ? pathSeconds * f / (opt.frames - 1) : 0.0);
            params.camera = cameraOnPath(scene, opt.cameraPath, seconds).value_or(scene.camera);
        }
        if (renderer->lightVolumes()) renderer->setVolumetricLights(scene.lightsAt(seconds));
        params.ambient = ambient;
        params.exposure = opt.exposure;
        params.displayOutput = !target.isFloat();
        renderer->render(params, mode, opt.heatmap ? gl::OutputMode::Counts : gl::OutputMode::Radiance, opt.width, opt.height);
        glFinish();
        const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        totalMs += ms;
        double frameGpuMs = -1.0;  // no GPU time for this frame
        if (perFrame) {
            renderer->timer().flush();
            double sum = 0.0;
            bool all = !renderer->timer().latest().empty();
            for (const auto& p : renderer->timer().latest()) {
                all = all && p.hasGpu;
                sum += p.gpuMs;
            }
            if (all) frameGpuMs = sum;
            if (f > 0 || opt.frames == 1) gpuFromTimers = gpuFromTimers && all;
            gpuFrameMs.push_back(frameGpuMs);
            wallFrameMs.push_back(ms);
        }
        const std::string gpuText = frameGpuMs >= 0.0 ? fmt::format("{:8.2f} ms", frameGpuMs) : std::string("       - ms");
        if (!pathKeys.empty()) {
            const std::filesystem::path png = std::filesystem::path(opt.out) / fmt::format("frame_{:04d}.png", f);
            const std::string pfm = opt.linearOut.empty() ? "" : (std::filesystem::path(opt.linearOut) / fmt::format("frame_{:04d}.pfm", f)).string();
            if (!writeFrame(png, pfm)) {
                log::error("{}", error);
                return 1;
            }
            std::printf("frame %4d  t=%6.2f s  %8.1f ms  gpu %s  [%s]  %s  %u clusters, %llu pairs%s\n", f, seconds, ms, gpuText.c_str(),
                        renderer->timer().report().c_str(),
                        toString(mode), renderer->stats().clusters, static_cast<unsigned long long>(renderer->stats().pairs),
                        opt.heatmap ? fmt::format(", {:.0f} lighting computations ({:.0f} contributing)", evaluatedTotal, contributingTotal).c_str() : "");
            std::fflush(stdout);
        }
        else if (perFrame) {
            std::printf("frame %4d  wall %8.2f ms  gpu %s  [%s]\n", f, ms, gpuText.c_str(), renderer->timer().report().c_str());
            std::fflush(stdout);
        }
        log::debug("frame {}: {:.1f} ms, {} lights", f, ms, renderer->lightCount());
    }
    if (pathKeys.empty()) {
        const std::filesystem::path out(opt.out);
        if (out.has_parent_path()) std::filesystem::create_directories(out.parent_path());
        if (!writeFrame(out, opt.linearOut)) {
            log::error("{}", error);
            return 1;
        }
    }
    renderer->timer().flush();

    size_t vpls = 0;
    for (const auto& l : lights) vpls += l.type == LightType::Vpl;
    std::printf("scene:    %s (%zu triangles, %zu primary lights)\n", scene.sourcePath.string().c_str(), scene.triangleCount(), scene.lights.size());
    if (src.net) {
        const NetStats s = src.net->stats();
        std::printf("server:   %s, link %s; %llu update(s), %llu light records, %llu bytes received\n", opt.server.c_str(),
                    toString(src.net->state()), static_cast<unsigned long long>(s.updatesApplied),
                    static_cast<unsigned long long>(s.lightsReceived), static_cast<unsigned long long>(s.bytesReceived));
    } else {
        std::printf("server:   none (--no-server)\n");
    }
    std::printf("lights:   %zu shaded (%zu primary, %zu VPLs)%s\n", lights.size(), lights.size() - vpls, vpls,
                src.haveServerLights ? "" : fmt::format(", fallback ambient {:.3g}", ambient.r).c_str());
    std::printf("frames:   %d at %dx%d, %.1f ms per frame (%s, %s target)\n", opt.frames, opt.width, opt.height, totalMs / opt.frames,
                toString(mode), target.isFloat() ? "RGBA32F" : "RGBA8");
    if (perFrame) {
        // The first frame builds textures and compiles lazily: left out when there are more.
        auto summary = [](const std::vector<double>& all, double& median, double& mean, double& min) {
            std::vector<double> t(all.begin() + (all.size() > 1 ? 1 : 0), all.end());
            std::sort(t.begin(), t.end());
            mean = 0.0;
            for (double v : t) mean += v;
            mean /= static_cast<double>(t.size());
            median = t[t.size() / 2];
            min = t.front();
            return t.size();
        };
        double median = 0.0, mean = 0.0, min = 0.0;
        const size_t n = summary(gpuFromTimers ? gpuFrameMs : wallFrameMs, median, mean, min);
        std::printf("gpu:      median %.3f ms, mean %.3f ms, min %.3f ms per frame over %zu frame(s), %s, %dx%d, %zu lights (%s)\n", median, mean,
                    min, n, toString(mode), opt.width, opt.height, lights.size(), gpuFromTimers ? "GPU timer queries" : "wall time to glFinish");
        summary(wallFrameMs, median, mean, min);
        std::printf("wall:     median %.3f ms, mean %.3f ms, min %.3f ms per frame (CPU passes, read-backs and GPU, to glFinish)\n", median, mean,
                    min);
    }
    std::printf("shading:  %s\n", shadingSummary(*renderer).c_str());
    if (renderer->lightVolumes()) std::printf("medium:   %s\n", renderer->lightVolumes()->summary().c_str());
    std::printf("passes:   %s\n", renderer->timer().report().c_str());
    if (opt.heatmap)
        std::printf("heatmap:  %.0f lighting computations (%.2f per pixel), %.0f light-pixel pairs that contribute (%.2f per pixel)\n",
                    evaluatedTotal, evaluatedTotal / (opt.width * opt.height), contributingTotal, contributingTotal / (opt.width * opt.height));
    std::printf("wrote:    %s%s%s\n", opt.out.c_str(), opt.linearOut.empty() ? "" : " and ", opt.linearOut.c_str());
    return 0;
}

int runWindow(const Options& opt, const lw::Scene& scene, LightSource& src, float fallbackAmbient) {
    using namespace lw;
    std::string error;
    auto window = gl::GlfwWindow::create(opt.width, opt.height, "lightwire", gl::Api::Gles3, error);
    if (!window) {
        log::error("{}", error);
        return 1;
    }
    auto renderer = gl::ClusteredRenderer::create(scene, error, opt.grid);
    if (!renderer) {
        log::error("{}", error);
        return 1;
    }
    if (opt.threads > 0) renderer->setAssignThreads(opt.threads);
    renderer->setDepthOnlyPass(!opt.noDepthOnlyPass);
    gl::ShadingMode mode = gl::ShadingMode::Clustered;
    gl::parseShadingMode(opt.shading, mode);
    bool heatmap = opt.heatmap;
    renderer->setHeatmapMax(opt.heatmapMax > 0.0f ? opt.heatmapMax : 32.0f);
    bool heatKeyWas = false;
    auto overlay = gl::Overlay::create(window->handle());
    gl::OverlayState ui;
    ui.heatmapMax = opt.heatmapMax > 0.0f ? opt.heatmapMax : 32.0f;
    uint64_t bytesAtSecondStart = src.net ? src.net->stats().bytesReceived : 0;
    double frameMsSmoothed = 0.0;
    std::vector<Light> lights;
    glm::vec3 ambient(0.0f);
    Camera camera = scene.camera;
    float yaw = 0.0f, pitch = 0.0f;
    {
        const glm::vec3 d = glm::normalize(camera.target - camera.position);
        yaw = std::atan2(d.x, -d.z);
        pitch = std::asin(glm::clamp(d.y, -1.0f, 1.0f));
    }
    const float speed = 0.25f * scene.bounds.diagonal();
    auto last = std::chrono::steady_clock::now();
    const auto start = last;
    bool first = true;
    int framesThisSecond = 0;
    int frame = 0;
    auto secondStart = last;
    gl::ShadingMode shownMode = mode;
    bool shownHeatmap = heatmap;
    std::printf("window:   %s\n", window->description().c_str());
    std::printf("overlay:  %s\n", overlay ? "Dear ImGui" : "none (built without libimgui-dev): numbers in the window title");
    while (!window->shouldClose()) {
        window->pollEvents();
        const auto now = std::chrono::steady_clock::now();
        const float dt = std::chrono::duration<float>(now - last).count();
        last = now;
        if (window->keyDown(GLFW_KEY_ESCAPE)) window->setShouldClose(true);
        // 1/2/3: clustered / tiled / brute force; H: heat map of lights evaluated per pixel.
        if (window->keyDown(GLFW_KEY_1)) mode = gl::ShadingMode::Clustered;
        if (window->keyDown(GLFW_KEY_2)) mode = gl::ShadingMode::Tiled;
        if (window->keyDown(GLFW_KEY_3)) mode = gl::ShadingMode::Brute;
        const bool heatKey = window->keyDown(GLFW_KEY_H);
        if (heatKey && !heatKeyWas) heatmap = !heatmap;
        heatKeyWas = heatKey;
        // Fly camera: WASD + QE, right mouse button to look around.
        if (window->mouseButtonDown(GLFW_MOUSE_BUTTON_RIGHT) && !(overlay && overlay->wantsInput())) {
            const glm::dvec2 delta = window->cursorDelta();
            yaw += 0.003f * static_cast<float>(delta.x);
            pitch = glm::clamp(pitch - 0.003f * static_cast<float>(delta.y), -1.5f, 1.5f);
        }
        const glm::vec3 forward(std::sin(yaw) * std::cos(pitch), std::sin(pitch), -std::cos(yaw) * std::cos(pitch));
        const glm::vec3 right = glm::normalize(glm::cross(forward, glm::vec3(0, 1, 0)));
        glm::vec3 move(0.0f);
        if (window->keyDown(GLFW_KEY_W)) move += forward;
        if (window->keyDown(GLFW_KEY_S)) move -= forward;
        if (window->keyDown(GLFW_KEY_D)) move += right;
        if (window->keyDown(GLFW_KEY_A)) move -= right;
        if (window->keyDown(GLFW_KEY_E)) move.y += 1.0f;
        if (window->keyDown(GLFW_KEY_Q)) move.y -= 1.0f;
        camera.position += move * speed * dt;
        camera.target = camera.position + forward;

        if (nextLights(src, scene, lights, ambient, fallbackAmbient, first)) renderer->setLights(lights);
        first = false;
        const glm::ivec2 size = window->framebufferSize();
        glBindFramebuffer(GL_FRAMEBUFFER, 0);
        gl::FrameParams params;
        params.camera = camera;
        params.ambient = ambient;
        params.exposure = opt.exposure;
        params.displayOutput = true;
        renderer->setHeatmapMax(ui.heatmapMax);
        renderer->render(params, mode, heatmap ? gl::OutputMode::Heatmap : gl::OutputMode::Radiance, std::max(1, size.x), std::max(1, size.y));
        frameMsSmoothed = frameMsSmoothed == 0.0 ? dt * 1000.0 : 0.9 * frameMsSmoothed + 0.1 * dt * 1000.0;
        if (overlay) {
            const auto& st = renderer->stats();
            ui.frameMs = frameMsSmoothed;
            ui.fps = frameMsSmoothed > 0.0 ? 1000.0 / frameMsSmoothed : 0.0;
            ui.lights = renderer->lightCount();
            ui.lightsInView = st.lightsInView;
            ui.clusters = st.clusters;
            ui.pairs = st.pairs;
            ui.clusterMiB = static_cast<double>(st.clusterCpuBytes + st.clusterGpuBytes) / (1024.0 * 1024.0);
            for (const auto& p : renderer->timer().latest())
                if (p.name == "ClusterAssign") ui.assignMs = p.cpuMs;
            ui.passes = renderer->timer().report();
            ui.connection = src.net ? fmt::format("{} ({})", opt.server, toString(src.net->state())) : "none (--no-server)";
            ui.shadingMode = static_cast<int>(mode);
            ui.heatmap = heatmap;
            glBindFramebuffer(GL_FRAMEBUFFER, 0);
            glViewport(0, 0, std::max(1, size.x), std::max(1, size.y));
            ui.droppedPairs = st.droppedPairs;
            ui.lightsDropped = st.lightsDropped;
            overlay->draw(ui);
            mode = static_cast<gl::ShadingMode>(ui.shadingMode);
            heatmap = ui.heatmap;
        }
        if (mode != shownMode || heatmap != shownHeatmap) {
            log::info("frame {}: shading {}{}", frame, toString(mode), heatmap ? " with heat map" : "");
            shownMode = mode;
            shownHeatmap = heatmap;
        }
        ++frame;
        const bool lastFrame = opt.framesGiven && frame >= opt.frames;
        if (lastFrame && !opt.screenshot.empty()) {
            if (!window->saveScreenshot(opt.screenshot, error)) {
                log::error("--screenshot: {}", error);
                return 1;
            }
        }
        window->swapBuffers();
        if (lastFrame) window->setShouldClose(true);
        ++framesThisSecond;
        if (now - secondStart >= std::chrono::seconds(1)) {
            const std::string link = src.net ? toString(src.net->state()) : "no server";
            glfwSetWindowTitle(window->handle(), fmt::format("lightwire — {} fps, {} lights, server: {}", framesThisSecond,
                                                             renderer->lightCount(), link).c_str());
            framesThisSecond = 0;
            secondStart = now;
            if (src.net) {
                const uint64_t bytes = src.net->stats().bytesReceived;
                ui.bytesPerSecond = static_cast<double>(bytes - bytesAtSecondStart);
                bytesAtSecondStart = bytes;
            }
        }
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("frames:   %d in %.1f s (%.1f ms per frame), last %s%s, %d lights\n", frame, seconds, frame > 0 ? 1000.0 * seconds / frame : 0.0,
                toString(mode), heatmap ? " with heat map" : "", renderer->lightCount());
    std::printf("shading:  %s\n", shadingSummary(*renderer).c_str());
    if (!opt.screenshot.empty() && opt.framesGiven) std::printf("wrote:    %s\n", opt.screenshot.c_str());
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    lw::log::setTag("lightwire-client");
    Options opt;
    CLI::App app{"lightwire-client: renders a scene with the lights a lightwire-server streams"};
    app.add_option("--scene", opt.scene, "glTF file, or the name of a built-in scene (cornell, atrium)")->capture_default_str();
    app.add_option("--server", opt.server, "lightwire-server to connect to, HOST:PORT")->capture_default_str();
    auto* noServer = app.add_flag("--no-server", opt.noServer, "render alone: the scene's primary lights and a fallback ambient term");
    app.add_flag("--require-server", opt.requireServer, "headless: fail (exit 3) unless the server's lights arrive within --wait")->excludes(noServer);
    auto* headless = app.add_flag("--headless", opt.headless, "render offscreen through EGL and write an image (the default)");
    app.add_flag("--window", opt.window, "open a window (GLFW, EGL context API) with a fly camera")->excludes(headless);
    app.add_option("--width", opt.width, "image width in pixels")->capture_default_str()->check(CLI::Range(1, 16384));
    app.add_option("--height", opt.height, "image height in pixels")->capture_default_str()->check(CLI::Range(1, 16384));
    auto* frames = app.add_option("--frames", opt.frames, "headless: frames to render (the last is written; more than one prints per-frame "
                                  "CPU/GPU timings); window: close after this many (default: when closed)")
                       ->capture_default_str()
                       ->check(CLI::Range(1, 100000));
    app.add_option("--screenshot", opt.screenshot, "window: save the last of --frames frames, overlay included, as PNG");
    app.add_option("--out", opt.out, "headless: PNG to write")->capture_default_str();
    app.add_option("--linear-out", opt.linearOut, "headless: also write linear radiance as PFM");
    app.add_option("--wait", opt.waitSeconds, "headless: seconds to wait for the server's lights")->capture_default_str()->check(CLI::Range(0.0, 3600.0));
    app.add_option("--exposure", opt.exposure, "exposure before tone mapping")->capture_default_str()->check(CLI::Range(1e-6f, 1e6f));
    app.add_option("--ambient", opt.ambient, "fallback ambient while no server lights are known (default: estimated from the scene)");
    app.add_option("--auth-token", opt.authToken, "token the server requires, if any");
    app.add_option("--light-budget", opt.lightBudget, "most lights this client wants (0: all)")->capture_default_str();
    app.add_option("--log-level", opt.logLevel, "debug, info, warn, error or off")->capture_default_str();
    app.add_option("--shading", opt.shading, "light-to-pixel mapping: clustered (CPU cascaded clusters), tiled (depth pre-pass + 2D tiles) "
                   "or brute (every light at every pixel)")->capture_default_str()->check(CLI::IsMember({"clustered", "tiled", "brute"}));
    app.add_flag("--heatmap", opt.heatmap, "headless: write a heat map of lights evaluated per pixel instead of the image, and print the "
                 "lighting computations");
    app.add_option("--heatmap-max", opt.heatmapMax, "lights per pixel drawn red in the heat map (default: the frame's maximum)");
    app.add_option("--camera-path", opt.cameraPath, "headless: render --frames frames along this camera path of the scene's sidecar; "
                   "--out (and --linear-out) then name directories");
    lw::addClusterGridFlags(app, opt.grid);
    app.add_option("--assign-threads", opt.threads, "threads for the cluster light assignment (default: all cores)");
    app.add_flag("--no-depth-pass", opt.noDepthOnlyPass, "clustered and tiled: no depth-only pass before the forward pass (each fragment "
                 "nearest so far in draw order runs the light loop)");
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e);
    }
    opt.framesGiven = frames->count() > 0;
    if (!opt.screenshot.empty() && !(opt.window && opt.framesGiven)) {
        std::fprintf(stderr, "lightwire-client: --screenshot needs --window and --frames N (headless runs write --out)\n");
        return 2;
    }
    lw::log::Level level;
    if (!lw::log::parseLevel(opt.logLevel, level)) {
        std::fprintf(stderr, "lightwire-client: --log-level %s: expected debug, info, warn, error or off\n", opt.logLevel.c_str());
        return 2;
    }
    lw::log::setLevel(level);

    lw::NetClientOptions net;
    if (!opt.noServer && !parseHostPort(opt.server, net.host, net.port)) {
        std::fprintf(stderr, "lightwire-client: --server %s: expected HOST:PORT, e.g. 127.0.0.1:7447\n", opt.server.c_str());
        return 2;
    }
    try {
        const lw::Scene scene = lw::loadScene(lw::resolveScenePath(opt.scene));
        const float fallbackAmbient = opt.ambient >= 0.0f ? opt.ambient : estimateAmbient(scene);
        LightSource src;
        if (!opt.noServer) {
            net.authToken = opt.authToken;
            net.lightBudget = opt.lightBudget;
            net.expectedSceneHash = scene.contentHash;
            src.net = std::make_unique<lw::NetClient>(net, src.table);
        }
        return opt.window ? runWindow(opt, scene, src, fallbackAmbient) : runHeadless(opt, scene, src, fallbackAmbient);
    } catch (const lw::SceneError& e) {
        lw::log::error("{}", e.what());
        return 2;
    }
}

// lightwire-client: renders a scene with the lights a lightwire-server streams (primary lights and
// VPLs of indirect light), headless through EGL or in a GLFW window; keeps rendering with what it
// last knew, plus a fallback ambient term, when the server is away (thesis §4.2).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <thread>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "client/gl/egl_context.h"
#include "client/gl/forward_renderer.h"
#include "client/gl/glfw_window.h"
#include "client/gl/render_target.h"
#include "client/net/net_client.h"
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
    std::string out = "out/frame.png";
    std::string linearOut;
    double waitSeconds = 10.0;
    float exposure = 1.0f;
    float ambient = -1.0f;  // < 0: estimate from the scene
    std::string authToken;
    uint32_t lightBudget = 0;
    std::string logLevel = "info";
};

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
    auto renderer = gl::ForwardRenderer::create(scene, error);
    if (!renderer) {
        log::error("{}", error);
        return 1;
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
    for (int f = 0; f < opt.frames; ++f) {
        if (nextLights(src, scene, lights, ambient, fallbackAmbient, f == 0)) renderer->setLights(lights);
        const auto t0 = std::chrono::steady_clock::now();
        target.bind();
        gl::FrameParams params;
        params.camera = scene.camera;
        params.ambient = ambient;
        params.exposure = opt.exposure;
        params.displayOutput = !target.isFloat();
        renderer->render(params, opt.width, opt.height);
        glFinish();
        const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        totalMs += ms;
        log::debug("frame {}: {:.1f} ms, {} lights", f, ms, renderer->lightCount());
    }
    Image image = target.readLinear();
    const std::filesystem::path out(opt.out);
    if (out.has_parent_path()) std::filesystem::create_directories(out.parent_path());
    if (!writePng(out, image, target.isFloat() ? opt.exposure : 1.0f, error)) {
        log::error("{}", error);
        return 1;
    }
    if (!opt.linearOut.empty() && !writePfm(opt.linearOut, image, error)) {
        log::error("{}", error);
        return 1;
    }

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
    std::printf("frames:   %d at %dx%d, %.1f ms per frame (forward, %s target)\n", opt.frames, opt.width, opt.height, totalMs / opt.frames,
                target.isFloat() ? "RGBA32F" : "RGBA8");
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
    auto renderer = gl::ForwardRenderer::create(scene, error);
    if (!renderer) {
        log::error("{}", error);
        return 1;
    }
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
    bool first = true;
    int framesThisSecond = 0;
    auto secondStart = last;
    while (!window->shouldClose()) {
        window->pollEvents();
        const auto now = std::chrono::steady_clock::now();
        const float dt = std::chrono::duration<float>(now - last).count();
        last = now;
        if (window->keyDown(GLFW_KEY_ESCAPE)) window->setShouldClose(true);
        // Fly camera: WASD + QE, right mouse button to look around.
        if (window->mouseButtonDown(GLFW_MOUSE_BUTTON_RIGHT)) {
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
        renderer->render(params, std::max(1, size.x), std::max(1, size.y));
        window->swapBuffers();
        ++framesThisSecond;
        if (now - secondStart >= std::chrono::seconds(1)) {
            const std::string link = src.net ? toString(src.net->state()) : "no server";
            glfwSetWindowTitle(window->handle(), fmt::format("lightwire — {} fps, {} lights, server: {}", framesThisSecond,
                                                             renderer->lightCount(), link).c_str());
            framesThisSecond = 0;
            secondStart = now;
        }
    }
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
    app.add_option("--frames", opt.frames, "headless: frames to render (the last is written)")->capture_default_str()->check(CLI::Range(1, 100000));
    app.add_option("--out", opt.out, "headless: PNG to write")->capture_default_str();
    app.add_option("--linear-out", opt.linearOut, "headless: also write linear radiance as PFM");
    app.add_option("--wait", opt.waitSeconds, "headless: seconds to wait for the server's lights")->capture_default_str()->check(CLI::Range(0.0, 3600.0));
    app.add_option("--exposure", opt.exposure, "exposure before tone mapping")->capture_default_str()->check(CLI::Range(1e-6f, 1e6f));
    app.add_option("--ambient", opt.ambient, "fallback ambient while no server lights are known (default: estimated from the scene)");
    app.add_option("--auth-token", opt.authToken, "token the server requires, if any");
    app.add_option("--light-budget", opt.lightBudget, "most lights this client wants (0: all)")->capture_default_str();
    app.add_option("--log-level", opt.logLevel, "debug, info, warn, error or off")->capture_default_str();
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e);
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

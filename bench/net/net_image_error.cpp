// net_image_error: what the wire costs in image quality (issue 4, "Adapting to the client" and
// "Benchmarks"). Prints one table per scene:
//   - quantisation alone: the ES 3.0 client renderer (client/gl) with the solution's lights as the
//     server holds them in float, against the same lights after the protocol's quantisation
//     (protocol::quantized, exactly what a client decodes);
//   - VPL error: the same renderer (brute-force mode) with the solution against one with 8x the VPLs (the instant-
//     radiosity discretisation error the quantisation must stay far below; a lower bound of the
//     error against a converged reference, which tools/eval measures);
//   - light budgets: a client that asks for B lights gets the B most important by contribution
//     (LightState::mostImportant, the server's own selection); in-process, and end to end with the
//     real lightwire-server and lightwire-client --light-budget B --linear-out, both against the
//     full set.
// Error is relative MSE (tools/eval's metric: per-pixel squared error over ref^2 + (0.1 mean)^2) and
// the relative bias of the mean.
// Usage: net_image_error [--scenes cornell,atrium] [--vpls 4096] [--width 160] [--height 120]
//                        [--budgets 64,256,1024] [--no-binaries]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "client/gl/clustered_renderer.h"
#include "client/gl/egl_context.h"
#include "client/gl/render_target.h"
#include "protocol/messages.h"
#include "server/light_state.h"
#include "server/lighting_solver.h"
#include "shared/image.h"
#include "shared/log.h"
#include "shared/scene.h"
#include "tests/integration/process.h"

namespace {

using namespace lw;

struct Options {
    std::vector<std::string> scenes{"cornell", "atrium"};
    uint32_t vpls = 4096;
    uint32_t denseFactor = 8;
    int width = 160;
    int height = 120;
    std::vector<size_t> budgets{64, 256, 1024};
    bool binaries = true;
};

std::vector<std::string> splitList(const std::string& text) {
    std::vector<std::string> out;
    std::stringstream in(text);
    for (std::string item; std::getline(in, item, ',');)
        if (!item.empty()) out.push_back(item);
    return out;
}


struct ImageError {
    double relMse = 0.0;
    double relBias = 0.0;
};

ImageError compare(const Image& img, const Image& ref) {
    double refMean = 0.0, imgMean = 0.0;
    for (size_t i = 0; i < ref.pixels.size(); ++i) {
        for (int c = 0; c < 3; ++c) refMean += ref.pixels[i][c], imgMean += img.pixels[i][c];
    }
    const double n = 3.0 * static_cast<double>(ref.pixels.size());
    refMean /= n;
    imgMean /= n;
    const double eps = std::max(0.1 * refMean, 1e-12) * std::max(0.1 * refMean, 1e-12);
    double sum = 0.0;
    for (size_t i = 0; i < ref.pixels.size(); ++i) {
        for (int c = 0; c < 3; ++c) {
            const double r = ref.pixels[i][c];
            const double d = static_cast<double>(img.pixels[i][c]) - r;
            sum += d * d / (r * r + eps);
        }
    }
    return {sum / n, imgMean / std::max(refMean, 1e-30) - 1.0};
}

class Renderer {
public:
    bool init(const Scene& scene, int width, int height, std::string& error) {
        width_ = width;
        height_ = height;
        context_ = gl::EglContext::createHeadless(gl::Api::Gles3, error);
        if (!context_) return false;
        target_ = gl::RenderTarget::create(width, height, true, error);
        if (!target_) return false;
        if (!target_.isFloat()) {
            error = "no float render target (GL_EXT_color_buffer_float): radiance cannot be read back";
            return false;
        }
        renderer_ = gl::ClusteredRenderer::create(scene, error);
        camera_ = scene.camera;
        return renderer_ != nullptr;
    }
    Image render(const std::vector<Light>& lights, gl::ShadingMode mode = gl::ShadingMode::Clustered) {
        renderer_->setLights(lights);
        target_.bind();
        gl::FrameParams params;
        params.camera = camera_;
        renderer_->render(params, mode, gl::OutputMode::Radiance, width_, height_);
        glFinish();
        return target_.readLinear();
    }
    std::string description() const { return context_->description(); }

private:
    std::unique_ptr<gl::EglContext> context_;
    gl::RenderTarget target_;
    std::unique_ptr<gl::ClusteredRenderer> renderer_;
    Camera camera_;
    int width_ = 0, height_ = 0;
};

std::vector<Light> solve(const Scene& scene, uint32_t vpls) {
    VplSettings settings;
    settings.vplCount = vpls;
    LightingSolver solver(scene, settings);
    TickStats stats;
    return solver.update(0.0, stats);
}

void row(const char* what, size_t lights, const char* against, const ImageError& e) {
    std::printf("  %-44s %7zu  %-26s %11.3e %+10.2e\n", what, lights, against, e.relMse, e.relBias);
}

// A real client against a real server: the image it writes with --light-budget `budget` (0: all).
bool clientImage(const std::string& scenePath, const std::string& server, size_t budget, const Options& opt, Image& out,
                 std::string& error) {
    const auto dir = test::scratchDir("net_image_error");
    const std::string pfm = (dir / ("budget" + std::to_string(budget) + ".pfm")).string();
    const test::RunResult r = test::runProcess({LW_CLIENT_BIN, "--headless", "--scene", scenePath, "--server", server, "--require-server",
                                                "--wait", "60", "--width", std::to_string(opt.width), "--height", std::to_string(opt.height),
                                                "--frames", "1", "--light-budget", std::to_string(budget), "--out", (dir / "image.png").string(),
                                                "--linear-out", pfm, "--log-level", "warn"},
                                               std::chrono::seconds(180));
    if (r.exitCode != 0) {
        error = "lightwire-client exited " + std::to_string(r.exitCode) + ": " + r.output;
        return false;
    }
    return readPfm(pfm, out, error);
}

int runScene(const std::string& name, const Options& opt) {
    const std::string path = std::string(LIGHTWIRE_SCENES_DIR) + "/" + name + "/" + name + ".gltf";
    Scene scene;
    try {
        scene = loadScene(path);
    } catch (const SceneError& e) {
        std::fprintf(stderr, "net_image_error: %s\n", e.what());
        return 2;
    }
    const protocol::QuantizationContext ctx{quantizationBoundsFor(scene)};

    const std::vector<Light> full = solve(scene, opt.vpls);
    const std::vector<Light> dense = solve(scene, opt.vpls * opt.denseFactor);
    std::vector<Light> quantizedFull;
    for (const Light& l : full) quantizedFull.push_back(protocol::quantized(l, ctx));

    std::string error;
    Renderer renderer;
    if (!renderer.init(scene, opt.width, opt.height, error)) {
        std::fprintf(stderr, "net_image_error: %s\n", error.c_str());
        return 1;
    }
    std::printf("\n%s at t = 0, %dx%d, ES 3.0 clustered renderer (%s)\n", name.c_str(), opt.width, opt.height, renderer.description().c_str());
    std::printf("  %-44s %7s  %-26s %11s %10s\n", "image", "lights", "against", "relMSE", "rel. bias");

    const Image imgFloat = renderer.render(full);
    const Image imgQuant = renderer.render(quantizedFull);
    // Brute force (every light at every pixel) for the VPL error: the dense set would overflow the
    // cluster lists' GPU capacity, and the dropped pairs would count as VPL error.
    const Image imgDense = renderer.render(dense, gl::ShadingMode::Brute);
    const Image imgFloatBrute = renderer.render(full, gl::ShadingMode::Brute);
    const ImageError quant = compare(imgQuant, imgFloat);
    const ImageError vpl = compare(imgFloatBrute, imgDense);
    row("quantised (what clients decode)", quantizedFull.size(), "same lights in float", quant);
    char label[96];
    std::snprintf(label, sizeof label, "%u VPLs (the solution served), brute force", opt.vpls);
    char dlabel[64];
    std::snprintf(dlabel, sizeof dlabel, "%u VPLs", opt.vpls * opt.denseFactor);
    row(label, full.size(), dlabel, vpl);
    std::printf("  -> quantisation error is %.2g of the VPL error\n", vpl.relMse > 0 ? quant.relMse / vpl.relMse : 0.0);

    LightState state(ctx);
    state.replace(full);
    std::vector<ImageError> inProcess;
    for (size_t budget : opt.budgets) {
        const std::vector<uint32_t> ids = state.mostImportant(budget);
        std::vector<Light> subset;
        for (const Light& l : quantizedFull)
            if (std::binary_search(ids.begin(), ids.end(), l.id)) subset.push_back(l);
        inProcess.push_back(compare(renderer.render(subset), imgQuant));
        std::snprintf(label, sizeof label, "budget %zu, most important (in-process)", budget);
        row(label, subset.size(), "full set (quantised)", inProcess.back());
    }

    if (!opt.binaries) return 0;
    // End to end: the real server with the same VPL count, the scene static (--tick-hz 0: the t = 0
    // solution), and one real client per budget; each compared with the client that takes everything.
    test::ServerProcess server({LW_SERVER_BIN, "--scene", path, "--vpls", std::to_string(opt.vpls), "--tick-hz", "0", "--log-level", "warn"});
    if (!server.running()) {
        std::fprintf(stderr, "net_image_error: lightwire-server did not start:\n%s\n", server.log().c_str());
        return 1;
    }
    Image clientFull;
    if (!clientImage(path, server.address(), 0, opt, clientFull, error)) {
        std::fprintf(stderr, "net_image_error: %s\n", error.c_str());
        return 1;
    }
    row("real client, all lights", quantizedFull.size(), "in-process quantised", compare(clientFull, imgQuant));
    for (size_t budget : opt.budgets) {
        Image img;
        if (!clientImage(path, server.address(), budget, opt, img, error)) {
            std::fprintf(stderr, "net_image_error: %s\n", error.c_str());
            return 1;
        }
        std::snprintf(label, sizeof label, "real client --light-budget %zu", budget);
        row(label, std::min(budget, quantizedFull.size()), "real client, all lights", compare(img, clientFull));
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    Options opt;
    for (int i = 1; i < argc; ++i) {
        const std::string arg = argv[i];
        const bool hasValue = i + 1 < argc;
        if (arg == "--no-binaries") opt.binaries = false;
        else if (arg == "--scenes" && hasValue) opt.scenes = splitList(argv[++i]);
        else if (arg == "--vpls" && hasValue) opt.vpls = static_cast<uint32_t>(std::stoul(argv[++i]));
        else if (arg == "--width" && hasValue) opt.width = std::stoi(argv[++i]);
        else if (arg == "--height" && hasValue) opt.height = std::stoi(argv[++i]);
        else if (arg == "--budgets" && hasValue) {
            opt.budgets.clear();
            for (const auto& b : splitList(argv[++i])) opt.budgets.push_back(std::stoul(b));
        } else {
            std::fprintf(stderr, "usage: net_image_error [--scenes a,b] [--vpls N] [--width W] [--height H] [--budgets 64,256,1024] [--no-binaries]\n");
            return 2;
        }
    }
    log::setLevel(log::Level::Warn);
    for (const auto& name : opt.scenes)
        if (int rc = runScene(name, opt)) return rc;
    return 0;
}

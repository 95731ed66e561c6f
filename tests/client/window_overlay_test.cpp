// The --window client's overlay (client/gl/clustered_overlay.h): Dear ImGui draws over a clustered
// frame on an ES 3.0 window context and the screenshot path reads it back. Needs a display
// (xvfb-run -a ./window_overlay_test); skipped without one or in a build without libimgui-dev.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

#include <stb_image.h>

#include "client/gl/clustered_overlay.h"
#include "client/gl/clustered_renderer.h"
#include "client/gl/glfw_window.h"
#include "shared/scene.h"
#include "shared/scene_path.h"

namespace lw::gl {
namespace {

TEST(WindowOverlay, DrawsOverTheFrameAndShowsInTheScreenshot) {
    const char* display = std::getenv("DISPLAY");
    if (display == nullptr || display[0] == '\0') GTEST_SKIP() << "DISPLAY not set (run under xvfb-run -a)";
    std::string error;
    auto window = GlfwWindow::create(320, 240, "overlay test", Api::Gles3, error);
    ASSERT_TRUE(window) << error;
    auto overlay = Overlay::create(window->handle());
    if (!overlay) GTEST_SKIP() << "built without Dear ImGui";
    const Scene scene = loadScene(resolveScenePath("cornell"));
    auto renderer = ClusteredRenderer::create(scene, error);
    ASSERT_TRUE(renderer) << error;
    renderer->setLights(scene.lightsAt(0.0));
    const std::filesystem::path shot = std::filesystem::temp_directory_path() / "lightwire_window_overlay_test.png";
    OverlayState state;
    state.lights = 1;
    state.connection = "none (test)";
    const glm::ivec2 size = window->framebufferSize();
    for (int frame = 0; frame < 3; ++frame) {  // ImGui lays the window out over the first frames
        window->pollEvents();
        FrameParams p;
        p.camera = scene.camera;
        p.displayOutput = true;
        renderer->render(p, static_cast<ShadingMode>(state.shadingMode), state.heatmap ? OutputMode::Heatmap : OutputMode::Radiance, size.x,
                         size.y);
        overlay->draw(state);
        if (frame == 2) {
            ASSERT_TRUE(window->saveScreenshot(shot, error)) << error;
        }
        window->swapBuffers();
    }
    int w = 0, h = 0, channels = 0;
    unsigned char* pixels = stbi_load(shot.string().c_str(), &w, &h, &channels, 3);
    ASSERT_NE(pixels, nullptr) << shot;
    EXPECT_EQ(w, size.x);
    EXPECT_EQ(h, size.y);
    // The overlay's title bar sits at the top left (ImGui's dark style: a blue bar), over the image.
    int titleBlue = 0;
    for (int y = 8; y < 24 && y < h; ++y)
        for (int x = 8; x < 120 && x < w; ++x) {
            const unsigned char* px = pixels + (static_cast<size_t>(y) * w + x) * 3;
            titleBlue += px[2] > px[0] + 20 && px[2] > 60;
        }
    stbi_image_free(pixels);
    std::filesystem::remove(shot);
    EXPECT_GT(titleBlue, 200) << "no overlay title bar in the screenshot";
}

}  // namespace
}  // namespace lw::gl

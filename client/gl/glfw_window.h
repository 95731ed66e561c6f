#pragma once
// A window with a GL context for interactive use: GLFW 3.3 with the EGL context API (so the same
// libEGL/libGLESv2 path as headless), ES 3.0 or GL 4.5 core. Keyboard and mouse state for a fly camera.
// GLFW is initialised with the first window and terminated with the last; use from the main thread.
#include <filesystem>
#include <memory>
#include <string>

#include <glm/glm.hpp>

#include "client/gl/api.h"

struct GLFWwindow;

namespace lw::gl {

class GlfwWindow {
public:
    // Creates the window and makes its context current (vsync on). Returns nullptr and sets error on
    // failure; without DISPLAY/WAYLAND_DISPLAY the error says "no display: use --headless, or run under
    // xvfb-run". GLFW's own error text is included otherwise.
    static std::unique_ptr<GlfwWindow> create(int width, int height, const std::string& title, Api api,
                                              std::string& error);
    ~GlfwWindow();
    GlfwWindow(const GlfwWindow&) = delete;
    GlfwWindow& operator=(const GlfwWindow&) = delete;

    bool shouldClose() const;
    void setShouldClose(bool close);
    void swapBuffers();
    // Processes events and updates the cursor delta.
    void pollEvents();
    void makeCurrent();
    // Pixels of the default framebuffer (differs from the window size on HiDPI).
    glm::ivec2 framebufferSize() const;

    bool keyDown(int glfwKey) const;
    bool mouseButtonDown(int glfwButton) const;
    // Cursor movement in screen coordinates between the last two pollEvents() calls.
    glm::dvec2 cursorDelta() const { return cursorDelta_; }
    // Hides and captures the cursor (unbounded deltas for mouse-look) or releases it.
    void captureCursor(bool capture);

    // Writes the default framebuffer's back buffer (what the next swapBuffers() shows, overlay included)
    // as an 8-bit RGB PNG. Call after drawing and before swapping. False and `error` naming the file on failure.
    bool saveScreenshot(const std::filesystem::path& path, std::string& error) const;

    GLFWwindow* handle() const { return window_; }
    Api api() const { return api_; }
    std::string description() const;

private:
    GlfwWindow() = default;

    GLFWwindow* window_ = nullptr;
    Api api_ = Api::Gles3;
    glm::dvec2 lastCursor_{0.0};
    glm::dvec2 cursorDelta_{0.0};
    bool haveCursor_ = false;
};

}  // namespace lw::gl

#include "client/gl/glfw_window.h"

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <cstdlib>
#include <vector>

#include <stb_image_write.h>

#include <fmt/format.h>

#include "client/gl/gl.h"
#include "client/gl/gl_caps.h"
#include "shared/log.h"

namespace lw::gl {

namespace {

// GLFW reports errors through one global callback; keep the latest so create() can quote it.
std::string gLastGlfwError;
int gWindowCount = 0;

void onGlfwError(int code, const char* description) {
    gLastGlfwError = fmt::format("{} (GLFW error 0x{:05X})", description ? description : "?", code);
    lw::log::debug("GLFW: {}", gLastGlfwError);
}

bool envSet(const char* name) {
    const char* v = std::getenv(name);
    return v != nullptr && v[0] != '\0';
}

}  // namespace

std::unique_ptr<GlfwWindow> GlfwWindow::create(int width, int height, const std::string& title, Api api,
                                               std::string& error) {
    error.clear();
    // GLFW 3.3 is built for X11 here; check first so the user gets advice rather than GLFW's wording.
    if (!envSet("DISPLAY") && !envSet("WAYLAND_DISPLAY")) {
        error = "no display: use --headless, or run under xvfb-run (DISPLAY is not set)";
        return nullptr;
    }
    glfwSetErrorCallback(&onGlfwError);
    if (gWindowCount == 0) {
        gLastGlfwError.clear();
        if (!glfwInit()) {
            error = "glfwInit failed: " + gLastGlfwError;
            return nullptr;
        }
    }
    glfwDefaultWindowHints();
    glfwWindowHint(GLFW_CONTEXT_CREATION_API, GLFW_EGL_CONTEXT_API);
    if (api == Api::Gles3) {
        glfwWindowHint(GLFW_CLIENT_API, GLFW_OPENGL_ES_API);
        glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
        glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 0);
    } else {
        glfwWindowHint(GLFW_CLIENT_API, GLFW_OPENGL_API);
        glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 4);
        glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 5);
        glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
        glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
    }
    // Ask for 8-8-8-8 explicitly: EGL lists 10-10-10-2 configs first.
    glfwWindowHint(GLFW_RED_BITS, 8);
    glfwWindowHint(GLFW_GREEN_BITS, 8);
    glfwWindowHint(GLFW_BLUE_BITS, 8);
    glfwWindowHint(GLFW_ALPHA_BITS, 8);
    glfwWindowHint(GLFW_DEPTH_BITS, 24);
    const char* debugEnv = std::getenv("LIGHTWIRE_GL_DEBUG");
    if (debugEnv != nullptr && debugEnv[0] != '\0' && debugEnv[0] != '0') {
        glfwWindowHint(GLFW_OPENGL_DEBUG_CONTEXT, GLFW_TRUE);
    }

    gLastGlfwError.clear();
    GLFWwindow* window = glfwCreateWindow(width, height, title.c_str(), nullptr, nullptr);
    if (window == nullptr) {
        error = fmt::format("glfwCreateWindow({}x{}, {}, EGL) failed: {}", width, height, apiName(api),
                            gLastGlfwError);
        if (gWindowCount == 0) glfwTerminate();
        return nullptr;
    }
    ++gWindowCount;
    std::unique_ptr<GlfwWindow> w(new GlfwWindow());
    w->window_ = window;
    w->api_ = api;
    glfwMakeContextCurrent(window);
    glfwSwapInterval(1);
    if (!installDebugOutput()) lw::log::debug("GL: no debug output on this context");
    return w;
}

GlfwWindow::~GlfwWindow() {
    if (window_ == nullptr) return;
    if (glfwGetCurrentContext() == window_) glfwMakeContextCurrent(nullptr);
    glfwDestroyWindow(window_);
    if (--gWindowCount == 0) glfwTerminate();
}

bool GlfwWindow::shouldClose() const { return glfwWindowShouldClose(window_) != 0; }
void GlfwWindow::setShouldClose(bool close) { glfwSetWindowShouldClose(window_, close ? GLFW_TRUE : GLFW_FALSE); }
void GlfwWindow::swapBuffers() { glfwSwapBuffers(window_); }
void GlfwWindow::makeCurrent() { glfwMakeContextCurrent(window_); }

void GlfwWindow::pollEvents() {
    glfwPollEvents();
    glm::dvec2 cursor;
    glfwGetCursorPos(window_, &cursor.x, &cursor.y);
    // No delta on the first poll: the initial position is arbitrary.
    cursorDelta_ = haveCursor_ ? cursor - lastCursor_ : glm::dvec2(0.0);
    lastCursor_ = cursor;
    haveCursor_ = true;
}

glm::ivec2 GlfwWindow::framebufferSize() const {
    glm::ivec2 size(0);
    glfwGetFramebufferSize(window_, &size.x, &size.y);
    return size;
}

bool GlfwWindow::keyDown(int glfwKey) const { return glfwGetKey(window_, glfwKey) == GLFW_PRESS; }
bool GlfwWindow::mouseButtonDown(int glfwButton) const {
    return glfwGetMouseButton(window_, glfwButton) == GLFW_PRESS;
}

void GlfwWindow::captureCursor(bool capture) {
    glfwSetInputMode(window_, GLFW_CURSOR, capture ? GLFW_CURSOR_DISABLED : GLFW_CURSOR_NORMAL);
    haveCursor_ = false;  // the jump when switching modes is not a movement
}

bool GlfwWindow::saveScreenshot(const std::filesystem::path& path, std::string& error) const {
    const glm::ivec2 size = framebufferSize();
    if (size.x <= 0 || size.y <= 0) {
        error = fmt::format("{}: the window has no pixels to save", path.string());
        return false;
    }
    GLint previous = 0;
    glGetIntegerv(GL_READ_FRAMEBUFFER_BINDING, &previous);
    glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
    // RGBA / UNSIGNED_BYTE is the one format-type pair ES 3.0 guarantees for glReadPixels.
    std::vector<unsigned char> rgba(static_cast<size_t>(size.x) * size.y * 4);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadPixels(0, 0, size.x, size.y, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data());
    glBindFramebuffer(GL_READ_FRAMEBUFFER, static_cast<GLuint>(previous));
    std::vector<unsigned char> rgb(static_cast<size_t>(size.x) * size.y * 3);
    for (int y = 0; y < size.y; ++y)  // GL rows start at the bottom, PNG rows at the top
        for (int x = 0; x < size.x; ++x)
            for (int c = 0; c < 3; ++c)
                rgb[(static_cast<size_t>(size.y - 1 - y) * size.x + x) * 3 + c] = rgba[(static_cast<size_t>(y) * size.x + x) * 4 + c];
    if (path.has_parent_path()) {
        std::error_code ec;
        std::filesystem::create_directories(path.parent_path(), ec);
    }
    if (!stbi_write_png(path.string().c_str(), size.x, size.y, 3, rgb.data(), size.x * 3)) {
        error = fmt::format("{}: cannot write PNG", path.string());
        return false;
    }
    return true;
}

std::string GlfwWindow::description() const {
    auto str = [](GLenum name) {
        const auto* s = reinterpret_cast<const char*>(glGetString(name));
        return std::string(s ? s : "?");
    };
    const glm::ivec2 fb = framebufferSize();
    return fmt::format("{} | renderer {} | GLSL {} | GLFW {} window {}x{} (EGL)", str(GL_VERSION),
                       str(GL_RENDERER), str(GL_SHADING_LANGUAGE_VERSION), glfwGetVersionString(), fb.x, fb.y);
}

}  // namespace lw::gl

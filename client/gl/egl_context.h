#pragma once
// Headless GL context through EGL, with no window system: the EGL device platform
// (EGL_EXT_platform_device, works on Mesa llvmpipe and on NVIDIA without X or /dev/dri), falling back to
// EGL_PLATFORM_SURFACELESS_MESA. The context is surfaceless (EGL_KHR_surfaceless_context) so all
// rendering goes to framebuffer objects (RenderTarget); where that extension is missing a 1x1 pbuffer
// is bound instead, and it still must not be drawn to.
#include <memory>
#include <set>
#include <string>

#include "client/gl/api.h"

namespace lw::gl {

class EglContext {
public:
    using Api = lw::gl::Api;  // so both gl::Api::Gles3 and EglContext::Api::Gles3 read well

    // Creates the context and makes it current on the calling thread. On failure returns nullptr and
    // fills `error` with the EGL call that failed and its error code (e.g. "eglCreateContext failed:
    // EGL_BAD_MATCH ..."), listing every display tried. Environment: LIGHTWIRE_GL_DEBUG=1 asks for a debug
    // context (more GL debug messages); LIGHTWIRE_EGL_PLATFORM=surfaceless skips the device platform.
    static std::unique_ptr<EglContext> createHeadless(Api api, std::string& error);

    ~EglContext();
    EglContext(const EglContext&) = delete;
    EglContext& operator=(const EglContext&) = delete;
    EglContext(EglContext&& other) noexcept;
    EglContext& operator=(EglContext&& other) noexcept;

    // Binds this context (and its API) to the calling thread. False (and an error logged) on failure.
    bool makeCurrent();
    // Unbinds whatever context is current on the calling thread.
    static void releaseCurrent();

    Api api() const { return api_; }
    // One line: "OpenGL ES 3.2 Mesa 22.3.6 | renderer llvmpipe (...) | GLSL OpenGL ES GLSL ES 3.20 | EGL
    // platform device, device extensions: EGL_MESA_device_software | surfaceless".
    std::string description() const;
    const std::string& glVersion() const { return glVersion_; }
    const std::string& glRenderer() const { return glRenderer_; }
    const std::string& glslVersion() const { return glslVersion_; }
    // GL extension of this context (cached at creation, so it needs no current context).
    bool hasExtension(const char* name) const;
    // True when rendering can only go to FBOs without a bound surface; false when a 1x1 pbuffer is used.
    bool surfaceless() const { return surface_ == nullptr; }
    // Raw EGL handles (EGLDisplay, EGLContext) for code that needs them, e.g. for a shared context.
    void* eglDisplay() const { return display_; }
    void* eglContext() const { return context_; }

private:
    EglContext() = default;
    void destroy();

    Api api_ = Api::Gles3;
    void* display_ = nullptr;  // EGLDisplay
    void* context_ = nullptr;  // EGLContext
    void* surface_ = nullptr;  // EGLSurface: pbuffer fallback only
    std::string platform_;     // "device" or "surfaceless (Mesa)"
    std::string deviceExtensions_;
    std::string glVersion_;
    std::string glRenderer_;
    std::string glslVersion_;
    std::set<std::string, std::less<>> extensions_;
};

// "EGL_BAD_MATCH" etc. for an eglGetError() value.
const char* eglErrorName(int error);

}  // namespace lw::gl

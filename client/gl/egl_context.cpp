#include "client/gl/egl_context.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>

#include <cstdlib>
#include <cstring>
#include <map>
#include <mutex>
#include <string_view>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "client/gl/gl.h"
#include "client/gl/gl_caps.h"
#include "shared/log.h"

namespace lw::gl {

const char* eglErrorName(int error) {
    switch (error) {
        case EGL_SUCCESS: return "EGL_SUCCESS";
        case EGL_NOT_INITIALIZED: return "EGL_NOT_INITIALIZED";
        case EGL_BAD_ACCESS: return "EGL_BAD_ACCESS";
        case EGL_BAD_ALLOC: return "EGL_BAD_ALLOC";
        case EGL_BAD_ATTRIBUTE: return "EGL_BAD_ATTRIBUTE";
        case EGL_BAD_CONFIG: return "EGL_BAD_CONFIG";
        case EGL_BAD_CONTEXT: return "EGL_BAD_CONTEXT";
        case EGL_BAD_CURRENT_SURFACE: return "EGL_BAD_CURRENT_SURFACE";
        case EGL_BAD_DISPLAY: return "EGL_BAD_DISPLAY";
        case EGL_BAD_MATCH: return "EGL_BAD_MATCH";
        case EGL_BAD_NATIVE_PIXMAP: return "EGL_BAD_NATIVE_PIXMAP";
        case EGL_BAD_NATIVE_WINDOW: return "EGL_BAD_NATIVE_WINDOW";
        case EGL_BAD_PARAMETER: return "EGL_BAD_PARAMETER";
        case EGL_BAD_SURFACE: return "EGL_BAD_SURFACE";
        case EGL_CONTEXT_LOST: return "EGL_CONTEXT_LOST";
        case EGL_BAD_DEVICE_EXT: return "EGL_BAD_DEVICE_EXT";
        default: return "unknown EGL error";
    }
}

namespace {

std::string eglFailure(std::string_view call) {
    const EGLint code = eglGetError();
    return fmt::format("{} failed: {} (0x{:04X})", call, eglErrorName(code), code);
}

bool hasWord(const char* list, std::string_view word) {
    if (list == nullptr) return false;
    std::string_view rest(list);
    while (!rest.empty()) {
        const size_t space = rest.find(' ');
        if (rest.substr(0, space) == word) return true;
        if (space == std::string_view::npos) break;
        rest.remove_prefix(space + 1);
    }
    return false;
}

// EGL displays are per (platform, device) and shared by everything in the process: eglTerminate on one
// would destroy every other EglContext's context on it. So terminate only when the last user goes.
std::mutex gDisplayMutex;
std::map<EGLDisplay, int> gDisplayUsers;

void retainDisplay(EGLDisplay display) {
    std::lock_guard lock(gDisplayMutex);
    ++gDisplayUsers[display];
}

void releaseDisplay(EGLDisplay display) {
    std::lock_guard lock(gDisplayMutex);
    auto it = gDisplayUsers.find(display);
    if (it == gDisplayUsers.end()) return;
    if (--it->second == 0) {
        gDisplayUsers.erase(it);
        eglTerminate(display);
    }
}

struct OpenedDisplay {
    EGLDisplay display = EGL_NO_DISPLAY;
    std::string platform;
    std::string deviceExtensions;
};

// Tries every EGL device in order (on a multi-GPU NVIDIA host some may refuse to initialise), then
// Mesa's surfaceless platform. Returns the first display that eglInitialize accepts.
OpenedDisplay openDisplay(std::string& error) {
    const char* clientExtensions = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    if (clientExtensions == nullptr) {
        error = eglFailure("eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS)") +
                " (EGL 1.5 or EGL_EXT_client_extensions is required)";
        return {};
    }
    auto getPlatformDisplay =
        reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
    if (getPlatformDisplay == nullptr) {
        error = "eglGetProcAddress(eglGetPlatformDisplayEXT) returned null (EGL_EXT_platform_base missing)";
        return {};
    }
    std::vector<std::string> attempts;

    // LIGHTWIRE_EGL_PLATFORM=surfaceless skips the device platform (to test the fallback, or to dodge a
    // broken device driver).
    const char* forced = std::getenv("LIGHTWIRE_EGL_PLATFORM");
    const bool skipDevices = forced != nullptr && std::strcmp(forced, "surfaceless") == 0;
    if (skipDevices) attempts.push_back("device platform skipped (LIGHTWIRE_EGL_PLATFORM=surfaceless)");
    const bool haveDevices = !skipDevices && hasWord(clientExtensions, "EGL_EXT_platform_device") &&
                             (hasWord(clientExtensions, "EGL_EXT_device_enumeration") ||
                              hasWord(clientExtensions, "EGL_EXT_device_base"));
    if (haveDevices) {
        auto queryDevices =
            reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
        auto queryDeviceString =
            reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(eglGetProcAddress("eglQueryDeviceStringEXT"));
        EGLint count = 0;
        if (queryDevices == nullptr || !queryDevices(0, nullptr, &count)) {
            attempts.push_back(eglFailure("eglQueryDevicesEXT"));
            count = 0;
        }
        std::vector<EGLDeviceEXT> devices(static_cast<size_t>(count));
        if (count > 0 && !queryDevices(count, devices.data(), &count)) {
            attempts.push_back(eglFailure("eglQueryDevicesEXT"));
            count = 0;
        }
        devices.resize(static_cast<size_t>(count));
        for (size_t i = 0; i < devices.size(); ++i) {
            const char* devExt = queryDeviceString ? queryDeviceString(devices[i], EGL_EXTENSIONS) : nullptr;
            std::string devDesc = devExt ? devExt : "";
            if (hasWord(devExt, "EGL_EXT_device_drm")) {
                if (const char* file = queryDeviceString(devices[i], EGL_DRM_DEVICE_FILE_EXT)) {
                    devDesc += fmt::format(" ({})", file);
                }
            }
            EGLDisplay display = getPlatformDisplay(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr);
            if (display == EGL_NO_DISPLAY) {
                attempts.push_back(fmt::format("device {}: {}", i, eglFailure("eglGetPlatformDisplayEXT")));
                continue;
            }
            EGLint major = 0;
            EGLint minor = 0;
            if (!eglInitialize(display, &major, &minor)) {
                attempts.push_back(fmt::format("device {} [{}]: {}", i, devDesc, eglFailure("eglInitialize")));
                continue;
            }
            return {display, fmt::format("EGL {}.{} device {} of {}", major, minor, i, devices.size()),
                    devDesc};
        }
        if (devices.empty()) attempts.push_back("eglQueryDevicesEXT found no devices");
    } else if (!skipDevices) {
        attempts.push_back("EGL_EXT_platform_device / EGL_EXT_device_enumeration not offered");
    }

    if (hasWord(clientExtensions, "EGL_MESA_platform_surfaceless")) {
        EGLDisplay display = getPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
        EGLint major = 0;
        EGLint minor = 0;
        if (display == EGL_NO_DISPLAY) {
            attempts.push_back("surfaceless: " + eglFailure("eglGetPlatformDisplayEXT"));
        } else if (!eglInitialize(display, &major, &minor)) {
            attempts.push_back("surfaceless: " + eglFailure("eglInitialize"));
        } else {
            return {display, fmt::format("EGL {}.{} Mesa surfaceless platform", major, minor), ""};
        }
    } else {
        attempts.push_back("EGL_MESA_platform_surfaceless not offered");
    }

    error = "no EGL display could be initialised:";
    for (const auto& a : attempts) error += "\n  " + a;
    return {};
}

// EGL sorts configs by total colour depth, so 10-10-10-2 comes before 8-8-8-8 and a float config may
// come before both: take the first with exactly 8 bits per channel.
EGLConfig chooseConfig(EGLDisplay display, Api api, std::string& error) {
    const EGLint renderable = api == Api::Gles3 ? EGL_OPENGL_ES3_BIT : EGL_OPENGL_BIT;
    const EGLint attribs[] = {EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_RENDERABLE_TYPE, renderable,
                              EGL_RED_SIZE, 8, EGL_GREEN_SIZE, 8, EGL_BLUE_SIZE, 8, EGL_ALPHA_SIZE, 8,
                              EGL_NONE};
    EGLint count = 0;
    if (!eglChooseConfig(display, attribs, nullptr, 0, &count)) {
        error = eglFailure("eglChooseConfig");
        return nullptr;
    }
    std::vector<EGLConfig> configs(static_cast<size_t>(count));
    if (count == 0 || !eglChooseConfig(display, attribs, configs.data(), count, &count)) {
        error = count == 0 ? fmt::format("eglChooseConfig found no RGBA8 pbuffer config for {}", apiName(api))
                           : eglFailure("eglChooseConfig");
        return nullptr;
    }
    for (EGLConfig config : configs) {
        EGLint r = 0, g = 0, b = 0, a = 0;
        eglGetConfigAttrib(display, config, EGL_RED_SIZE, &r);
        eglGetConfigAttrib(display, config, EGL_GREEN_SIZE, &g);
        eglGetConfigAttrib(display, config, EGL_BLUE_SIZE, &b);
        eglGetConfigAttrib(display, config, EGL_ALPHA_SIZE, &a);
        if (r == 8 && g == 8 && b == 8 && a == 8) return config;
    }
    lw::log::warn("EGL: no exact 8-8-8-8 config, using the first of {}", configs.size());
    return configs.front();
}

}  // namespace

std::unique_ptr<EglContext> EglContext::createHeadless(Api api, std::string& error) {
    error.clear();
    OpenedDisplay opened = openDisplay(error);
    if (opened.display == EGL_NO_DISPLAY) return nullptr;
    retainDisplay(opened.display);

    std::unique_ptr<EglContext> ctx(new EglContext());
    ctx->api_ = api;
    ctx->display_ = opened.display;
    ctx->platform_ = std::move(opened.platform);
    ctx->deviceExtensions_ = std::move(opened.deviceExtensions);
    EGLDisplay display = opened.display;

    const EGLenum eglApi = api == Api::Gles3 ? EGL_OPENGL_ES_API : EGL_OPENGL_API;
    if (!eglBindAPI(eglApi)) {
        error = eglFailure(api == Api::Gles3 ? "eglBindAPI(EGL_OPENGL_ES_API)" : "eglBindAPI(EGL_OPENGL_API)");
        return nullptr;
    }
    EGLConfig config = chooseConfig(display, api, error);
    if (config == nullptr) return nullptr;

    const char* debugEnv = std::getenv("LIGHTWIRE_GL_DEBUG");
    const bool debug = debugEnv != nullptr && debugEnv[0] != '\0' && debugEnv[0] != '0';
    std::vector<EGLint> attribs;
    if (api == Api::Gles3) {
        attribs = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 0};
    } else {
        attribs = {EGL_CONTEXT_MAJOR_VERSION, 4, EGL_CONTEXT_MINOR_VERSION, 5, EGL_CONTEXT_OPENGL_PROFILE_MASK,
                   EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT};
    }
    if (debug) attribs.insert(attribs.end(), {EGL_CONTEXT_OPENGL_DEBUG, EGL_TRUE});
    attribs.push_back(EGL_NONE);
    ctx->context_ = eglCreateContext(display, config, EGL_NO_CONTEXT, attribs.data());
    if (ctx->context_ == EGL_NO_CONTEXT) {
        ctx->context_ = nullptr;
        error = eglFailure(fmt::format("eglCreateContext({})", apiName(api)));
        return nullptr;
    }

    if (!hasWord(eglQueryString(display, EGL_EXTENSIONS), "EGL_KHR_surfaceless_context")) {
        const EGLint pbufferAttribs[] = {EGL_WIDTH, 1, EGL_HEIGHT, 1, EGL_NONE};
        ctx->surface_ = eglCreatePbufferSurface(display, config, pbufferAttribs);
        if (ctx->surface_ == EGL_NO_SURFACE) {
            ctx->surface_ = nullptr;
            error = eglFailure("eglCreatePbufferSurface(1x1) (no EGL_KHR_surfaceless_context either)");
            return nullptr;
        }
    }
    EGLSurface surface = ctx->surface_ != nullptr ? ctx->surface_ : EGL_NO_SURFACE;
    if (!eglMakeCurrent(display, surface, surface, ctx->context_)) {
        error = eglFailure(surface == EGL_NO_SURFACE ? "eglMakeCurrent(surfaceless)" : "eglMakeCurrent(pbuffer)");
        return nullptr;
    }

    auto str = [](GLenum name) {
        const auto* s = reinterpret_cast<const char*>(glGetString(name));
        return std::string(s ? s : "?");
    };
    ctx->glVersion_ = str(GL_VERSION);
    ctx->glRenderer_ = str(GL_RENDERER);
    ctx->glslVersion_ = str(GL_SHADING_LANGUAGE_VERSION);
    GLint count = 0;
    glGetIntegerv(GL_NUM_EXTENSIONS, &count);
    for (GLint i = 0; i < count; ++i) {
        if (const auto* e = reinterpret_cast<const char*>(glGetStringi(GL_EXTENSIONS, static_cast<GLuint>(i)))) {
            ctx->extensions_.emplace(e);
        }
    }
    // A context that ignored the version request would break every shader later: say so now.
    const bool isEs = currentIsEs();
    const int version = currentVersion();
    if (api == Api::Gles3 ? (!isEs || version < 30) : (isEs || version < 45)) {
        error = fmt::format("asked for {}, got \"{}\"", apiName(api), ctx->glVersion_);
        return nullptr;
    }
    if (!installDebugOutput()) lw::log::debug("GL: no debug output on this context");
    return ctx;
}

EglContext::~EglContext() { destroy(); }

EglContext::EglContext(EglContext&& other) noexcept { *this = std::move(other); }

EglContext& EglContext::operator=(EglContext&& other) noexcept {
    if (this != &other) {
        destroy();
        api_ = other.api_;
        display_ = std::exchange(other.display_, nullptr);
        context_ = std::exchange(other.context_, nullptr);
        surface_ = std::exchange(other.surface_, nullptr);
        platform_ = std::move(other.platform_);
        deviceExtensions_ = std::move(other.deviceExtensions_);
        glVersion_ = std::move(other.glVersion_);
        glRenderer_ = std::move(other.glRenderer_);
        glslVersion_ = std::move(other.glslVersion_);
        extensions_ = std::move(other.extensions_);
    }
    return *this;
}

void EglContext::destroy() {
    if (display_ == nullptr) return;
    if (context_ != nullptr) {
        if (eglGetCurrentContext() == context_) {
            eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
        }
        eglDestroyContext(display_, context_);
    }
    if (surface_ != nullptr) eglDestroySurface(display_, surface_);
    releaseDisplay(display_);
    display_ = context_ = surface_ = nullptr;
}

bool EglContext::makeCurrent() {
    // The current context is per client API on a thread: bind ours first, or eglMakeCurrent binds the
    // context while eglGetCurrentContext reports the other API's.
    eglBindAPI(api_ == Api::Gles3 ? EGL_OPENGL_ES_API : EGL_OPENGL_API);
    EGLSurface surface = surface_ != nullptr ? surface_ : EGL_NO_SURFACE;
    if (!eglMakeCurrent(display_, surface, surface, context_)) {
        lw::log::error("EGL: {}", eglFailure("eglMakeCurrent"));
        return false;
    }
    return true;
}

void EglContext::releaseCurrent() {
    EGLDisplay display = eglGetCurrentDisplay();
    if (display != EGL_NO_DISPLAY) eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
}

std::string EglContext::description() const {
    return fmt::format("{} | renderer {} | GLSL {} | {}, device extensions: {} | {}", glVersion_, glRenderer_,
                       glslVersion_, platform_, deviceExtensions_.empty() ? "(none)" : deviceExtensions_,
                       surface_ == nullptr ? "surfaceless" : "1x1 pbuffer");
}

bool EglContext::hasExtension(const char* name) const { return extensions_.find(std::string_view(name)) != extensions_.end(); }

void* procAddress(const char* name) { return reinterpret_cast<void*>(eglGetProcAddress(name)); }

}  // namespace lw::gl

#include "client/gl/gl_caps.h"

#include <cstring>
#include <string_view>

#include <fmt/format.h>

#include "shared/log.h"

namespace lw::gl {

bool currentIsEs() {
    const auto* version = reinterpret_cast<const char*>(glGetString(GL_VERSION));
    return version != nullptr && std::strncmp(version, "OpenGL ES", 9) == 0;
}

int currentVersion() {
    GLint major = 0;
    GLint minor = 0;
    glGetIntegerv(GL_MAJOR_VERSION, &major);
    glGetIntegerv(GL_MINOR_VERSION, &minor);
    return major * 10 + minor;
}

bool currentHasExtension(const char* name) {
    GLint count = 0;
    glGetIntegerv(GL_NUM_EXTENSIONS, &count);
    for (GLint i = 0; i < count; ++i) {
        const auto* ext = reinterpret_cast<const char*>(glGetStringi(GL_EXTENSIONS, static_cast<GLuint>(i)));
        if (ext != nullptr && std::strcmp(ext, name) == 0) return true;
    }
    return false;
}

std::string glErrorName(GLenum error) {
    switch (error) {
        case GL_NO_ERROR: return "GL_NO_ERROR";
        case GL_INVALID_ENUM: return "GL_INVALID_ENUM";
        case GL_INVALID_VALUE: return "GL_INVALID_VALUE";
        case GL_INVALID_OPERATION: return "GL_INVALID_OPERATION";
        case GL_INVALID_FRAMEBUFFER_OPERATION: return "GL_INVALID_FRAMEBUFFER_OPERATION";
        case GL_OUT_OF_MEMORY: return "GL_OUT_OF_MEMORY";
        default: return fmt::format("0x{:04X}", error);
    }
}

namespace {

// Values shared by GL 4.3 core and GL_KHR_debug (the KHR enums are the same numbers).
constexpr GLenum kDebugOutput = 0x92E0;             // GL_DEBUG_OUTPUT(_KHR)
constexpr GLenum kDebugSeverityHigh = 0x9146;       // GL_DEBUG_SEVERITY_HIGH(_KHR)
constexpr GLenum kDebugSeverityMedium = 0x9147;     // GL_DEBUG_SEVERITY_MEDIUM(_KHR)
constexpr GLenum kDebugSeverityLow = 0x9148;        // GL_DEBUG_SEVERITY_LOW(_KHR)
constexpr GLenum kDebugTypeError = 0x824C;          // GL_DEBUG_TYPE_ERROR(_KHR)
constexpr GLenum kDebugSourceShaderCompiler = 0x8248;  // GL_DEBUG_SOURCE_SHADER_COMPILER(_KHR)

using DebugProc = void(GL_APIENTRY*)(GLenum source, GLenum type, GLuint id, GLenum severity, GLsizei length,
                                     const GLchar* message, const void* userParam);
using DebugMessageCallbackFn = void(GL_APIENTRY*)(DebugProc callback, const void* userParam);

void GL_APIENTRY onDebugMessage(GLenum source, GLenum type, GLuint id, GLenum severity, GLsizei length,
                                const GLchar* message, const void* /*userParam*/) {
    const std::string_view text =
        length >= 0 ? std::string_view(message, static_cast<size_t>(length)) : std::string_view(message);
    // Compile errors come back in full through compileProgram's error string; logging them here too
    // would print each twice, once without the shader's name.
    if (source == kDebugSourceShaderCompiler) {
        lw::log::debug("GL shader compiler [{}]: {}", id, text);
    } else if (severity == kDebugSeverityHigh || type == kDebugTypeError) {
        lw::log::error("GL debug [{}]: {}", id, text);
    } else if (severity == kDebugSeverityMedium) {
        lw::log::warn("GL debug [{}]: {}", id, text);
    } else if (severity == kDebugSeverityLow) {
        lw::log::info("GL debug [{}]: {}", id, text);
    } else {
        // GL_DEBUG_SEVERITY_NOTIFICATION: shader-compile chatter and the like.
        lw::log::debug("GL debug [{}]: {}", id, text);
    }
}

}  // namespace

bool installDebugOutput() {
    const bool es = currentIsEs();
    // libGLESv2 exports no extension entry points, and glDebugMessageCallback is 4.3/3.2 core: take both
    // from the context's platform (procAddress) so one code path serves ES and desktop contexts.
    const char* entry = nullptr;
    if (es) {
        if (currentVersion() >= 32) {
            entry = "glDebugMessageCallback";
        } else if (currentHasExtension("GL_KHR_debug")) {
            entry = "glDebugMessageCallbackKHR";
        }
    } else if (currentVersion() >= 43 || currentHasExtension("GL_KHR_debug")) {
        entry = "glDebugMessageCallback";
    }
    if (entry == nullptr) return false;
    auto fn = reinterpret_cast<DebugMessageCallbackFn>(procAddress(entry));
    if (fn == nullptr) return false;
    fn(&onDebugMessage, nullptr);
    glEnable(kDebugOutput);
    return true;
}

}  // namespace lw::gl

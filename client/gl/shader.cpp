#include "client/gl/shader.h"

#include <vector>

#include <fmt/format.h>

#include "client/gl/gl_caps.h"
#include "shared/log.h"

namespace lw::gl {

namespace {

constexpr GLenum kComputeShader = 0x91B9;  // GL_COMPUTE_SHADER: GL 4.3 / ES 3.1, same value in both
constexpr GLenum kTessControlShader = 0x8E88;     // GL_TESS_CONTROL_SHADER: GL 4.0 / ES 3.2
constexpr GLenum kTessEvaluationShader = 0x8E87;  // GL_TESS_EVALUATION_SHADER

const char* stageName(GLenum stage) {
    switch (stage) {
        case GL_VERTEX_SHADER: return "vertex";
        case GL_FRAGMENT_SHADER: return "fragment";
        case kComputeShader: return "compute";
        case kTessControlShader: return "tessellation control";
        case kTessEvaluationShader: return "tessellation evaluation";
        default: return "unknown-stage";
    }
}

std::string shaderLog(GLuint shader) {
    GLint length = 0;
    glGetShaderiv(shader, GL_INFO_LOG_LENGTH, &length);
    if (length <= 1) return {};
    std::vector<char> text(static_cast<size_t>(length));
    glGetShaderInfoLog(shader, length, nullptr, text.data());
    return std::string(text.data());
}

std::string programLog(GLuint program) {
    GLint length = 0;
    glGetProgramiv(program, GL_INFO_LOG_LENGTH, &length);
    if (length <= 1) return {};
    std::vector<char> text(static_cast<size_t>(length));
    glGetProgramInfoLog(program, length, nullptr, text.data());
    return std::string(text.data());
}

Shader compileStage(GLenum stage, const std::string& source, const std::string& debugName, std::string& error) {
    Shader shader = Shader::create(stage);
    if (!shader) {
        error = fmt::format("{} shader '{}': glCreateShader failed ({})", stageName(stage), debugName,
                            glErrorName(glGetError()));
        return {};
    }
    const char* text = source.c_str();
    const auto length = static_cast<GLint>(source.size());
    glShaderSource(shader.handle(), 1, &text, &length);
    glCompileShader(shader.handle());
    GLint ok = GL_FALSE;
    glGetShaderiv(shader.handle(), GL_COMPILE_STATUS, &ok);
    if (ok != GL_TRUE) {
        std::string log = shaderLog(shader.handle());
        error = fmt::format("{} shader '{}' failed to compile:\n{}", stageName(stage), debugName,
                            log.empty() ? "(empty info log)" : log);
        return {};
    }
    return shader;
}

Program link(const std::vector<GLuint>& shaders, const std::string& debugName, std::string& error) {
    Program program = Program::create();
    if (!program) {
        error = fmt::format("program '{}': glCreateProgram failed ({})", debugName, glErrorName(glGetError()));
        return {};
    }
    for (GLuint s : shaders) glAttachShader(program.handle(), s);
    glLinkProgram(program.handle());
    // Detach so the shaders are freed when their RAII owners delete them, not when the program goes.
    for (GLuint s : shaders) glDetachShader(program.handle(), s);
    GLint ok = GL_FALSE;
    glGetProgramiv(program.handle(), GL_LINK_STATUS, &ok);
    std::string log = programLog(program.handle());
    if (ok != GL_TRUE) {
        error = fmt::format("program '{}' failed to link:\n{}", debugName, log.empty() ? "(empty info log)" : log);
        return {};
    }
    if (!log.empty()) lw::log::debug("program '{}' link log: {}", debugName, log);
    return program;
}

}  // namespace

Program compileProgram(const std::string& vertexSource, const std::string& fragmentSource,
                       const std::string& debugName, std::string& error) {
    error.clear();
    Shader vs = compileStage(GL_VERTEX_SHADER, vertexSource, debugName, error);
    if (!vs) return {};
    Shader fs = compileStage(GL_FRAGMENT_SHADER, fragmentSource, debugName, error);
    if (!fs) return {};
    return link({vs.handle(), fs.handle()}, debugName, error);
}

Program compileComputeProgram(const std::string& computeSource, const std::string& debugName,
                              std::string& error) {
    error.clear();
    const int version = currentVersion();
    if (currentIsEs() ? version < 31 : version < 43) {
        error = fmt::format("compute shader '{}': the current context ({}) has no compute shaders; a desktop "
                            "GL 4.3+ context (Api::Gl45Core) is needed",
                            debugName, reinterpret_cast<const char*>(glGetString(GL_VERSION)));
        return {};
    }
    Shader cs = compileStage(kComputeShader, computeSource, debugName, error);
    if (!cs) return {};
    return link({cs.handle()}, debugName, error);
}

Program compileTessellationProgram(const std::string& vertexSource, const std::string& controlSource,
                                   const std::string& evaluationSource, const std::string& fragmentSource,
                                   const std::string& debugName, std::string& error) {
    error.clear();
    const int version = currentVersion();
    if (currentIsEs() ? version < 32 : version < 40) {
        error = fmt::format("program '{}': the current context ({}) has no tessellation shaders; desktop GL 4.0+ or "
                            "ES 3.2 is needed",
                            debugName, reinterpret_cast<const char*>(glGetString(GL_VERSION)));
        return {};
    }
    Shader vs = compileStage(GL_VERTEX_SHADER, vertexSource, debugName, error);
    if (!vs) return {};
    Shader tcs = compileStage(kTessControlShader, controlSource, debugName, error);
    if (!tcs) return {};
    Shader tes = compileStage(kTessEvaluationShader, evaluationSource, debugName, error);
    if (!tes) return {};
    Shader fs = compileStage(GL_FRAGMENT_SHADER, fragmentSource, debugName, error);
    if (!fs) return {};
    return link({vs.handle(), tcs.handle(), tes.handle(), fs.handle()}, debugName, error);
}

GLint uniformLocation(const Program& program, const char* name) {
    const GLint location = glGetUniformLocation(program.handle(), name);
    if (location < 0) lw::log::warn("GL: uniform '{}' is not active in program {}", name, program.handle());
    return location;
}

}  // namespace lw::gl

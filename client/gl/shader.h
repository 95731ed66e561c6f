#pragma once
// Shader compilation and linking. Errors name the stage, the debugName (use the shader file name) and
// carry the driver's info log, so a bad shader reads like a compiler error.
#include <string>

#include "client/gl/gl_objects.h"

namespace lw::gl {

// Compiles and links a vertex + fragment program. On failure returns an empty Program (operator bool
// false) and sets `error`, e.g. "fragment shader 'forward.frag' failed to compile:\n0:3(1): error: ...".
// Link warnings are logged. The program is not bound.
Program compileProgram(const std::string& vertexSource, const std::string& fragmentSource,
                       const std::string& debugName, std::string& error);

// Compute program: needs a desktop GL 4.3+ context (the gl45 renderer) or ES 3.1+; on an ES 3.0
// client the check fails with a clear error instead of a driver GL_INVALID_ENUM.
Program compileComputeProgram(const std::string& computeSource, const std::string& debugName,
                              std::string& error);

// Vertex + tessellation control + tessellation evaluation + fragment program: desktop GL 4.0+ or ES 3.2;
// on an older context the check fails with a clear error naming it.
Program compileTessellationProgram(const std::string& vertexSource, const std::string& controlSource,
                                   const std::string& evaluationSource, const std::string& fragmentSource,
                                   const std::string& debugName, std::string& error);

// Uniform location by name, logging (once per call) when the name is not an active uniform: a typo'd or
// optimised-away uniform is the most common silent GL bug.
GLint uniformLocation(const Program& program, const char* name);

}  // namespace lw::gl

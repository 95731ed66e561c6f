#pragma once
// Queries about the *current* GL context (whichever created it: EglContext or GlfwWindow), and the debug
// output hook shared by both. Every function here needs a current context.
#include <string>

#include "client/gl/gl.h"

namespace lw::gl {

// True for an OpenGL ES context, false for desktop GL (from the GL_VERSION prefix "OpenGL ES").
// A GL entry point the link does not export (ES extensions, debug output), from the platform that made
// the context: eglGetProcAddress (egl_context.cpp) or OSMesaGetProcAddress (osmesa_context.cpp).
void* procAddress(const char* name);
bool currentIsEs();
// (major, minor) of the current context, e.g. 3.2 for Mesa's answer to an ES 3.0 request.
int currentVersion();  // major * 10 + minor
// GL extension lookup through glGetStringi (core in ES 3.0 and GL 3.0).
bool currentHasExtension(const char* name);
// "GL_INVALID_ENUM" etc.; "0x...." for unknown values.
std::string glErrorName(GLenum error);
// Registers glDebugMessageCallback(KHR) when the context has it (GL >= 4.3 or GL_KHR_debug) and routes
// messages to lw::log by severity. Returns false when the context has no debug output.
bool installDebugOutput();

}  // namespace lw::gl

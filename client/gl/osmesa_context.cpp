#include "client/gl/osmesa_context.h"

// gl.h first: its core-profile prototypes, then osmesa.h (which includes the legacy GL/gl.h).
#include "client/gl/gl.h"

#include <GL/osmesa.h>

#include <fmt/format.h>

#include "client/gl/gl_caps.h"

namespace lw::gl {

void* procAddress(const char* name) { return reinterpret_cast<void*>(OSMesaGetProcAddress(name)); }

std::unique_ptr<OsMesaContext> OsMesaContext::createGl45(std::string& error) {
    const int attribs[] = {OSMESA_FORMAT,       OSMESA_RGBA, OSMESA_DEPTH_BITS,  24, OSMESA_STENCIL_BITS, 8, OSMESA_PROFILE, OSMESA_CORE_PROFILE,
                           OSMESA_CONTEXT_MAJOR_VERSION, 4, OSMESA_CONTEXT_MINOR_VERSION, 5, 0};
    OSMesaContext ctx = OSMesaCreateContextAttribs(attribs, nullptr);
    if (ctx == nullptr) {
        error = "OSMesaCreateContextAttribs failed for OpenGL 4.5 core (is libOSMesa built with llvmpipe?)";
        return nullptr;
    }
    auto c = std::unique_ptr<OsMesaContext>(new OsMesaContext());
    c->context_ = ctx;
    c->buffer_.assign(4, 0);
    if (!c->makeCurrent()) {
        error = "OSMesaMakeCurrent failed for a 1x1 RGBA buffer";
        return nullptr;
    }
    auto text = [](GLenum what) {
        const auto* s = reinterpret_cast<const char*>(glGetString(what));
        return std::string(s ? s : "?");
    };
    c->glVersion_ = text(GL_VERSION);
    c->glRenderer_ = text(GL_RENDERER);
    c->glslVersion_ = text(GL_SHADING_LANGUAGE_VERSION);
    GLint n = 0;
    glGetIntegerv(GL_NUM_EXTENSIONS, &n);
    for (GLint i = 0; i < n; ++i) c->extensions_.emplace(reinterpret_cast<const char*>(glGetStringi(GL_EXTENSIONS, static_cast<GLuint>(i))));
    if (currentVersion() < 45) {
        error = fmt::format("OSMesa gave OpenGL {}, the gl45 path needs 4.5 core", c->glVersion_);
        return nullptr;
    }
    return c;
}

OsMesaContext::~OsMesaContext() {
    if (context_ != nullptr) OSMesaDestroyContext(static_cast<OSMesaContext>(context_));
}

bool OsMesaContext::makeCurrent() {
    return OSMesaMakeCurrent(static_cast<OSMesaContext>(context_), buffer_.data(), GL_UNSIGNED_BYTE, 1, 1) == GL_TRUE;
}

std::string OsMesaContext::description() const { return fmt::format("{} | renderer {} | GLSL {} | OSMesa", glVersion_, glRenderer_, glslVersion_); }

bool OsMesaContext::hasExtension(const char* name) const { return extensions_.find(std::string_view(name)) != extensions_.end(); }

}  // namespace lw::gl

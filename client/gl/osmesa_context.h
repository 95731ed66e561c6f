#pragma once
// Headless desktop GL 4.5 core context through Mesa's OSMesa: the fallback of the gl45 path where EGL
// gives none (no EGL library or device; issue 6 asks for "EGL, OSMesa fallback"). OSMesa renders in
// software (llvmpipe) into a client-memory buffer; like the EGL context, everything here draws into
// framebuffer objects and the buffer is only what makes the context current.
//
// libOSMesa exports the gl* entry points itself, and linked beside libOpenGL the calls go to whichever
// comes first (PLATFORM-NOTES.md: with libOpenGL first it silently renders zeros). So the OSMesa build is
// its own library, lightwire_gl45_osmesa (client/gl45/CMakeLists.txt), with LW_GL_OSMESA defined and
// only -lOSMesa linked; the EGL build never links it.
#include <memory>
#include <set>
#include <string>
#include <vector>

namespace lw::gl {

class OsMesaContext {
public:
    // A 4.5 core context (OSMesa offers no later one), current on the calling thread. Null and `error`
    // ("OSMesaCreateContextAttribs failed for OpenGL 4.5 core ...") on failure.
    static std::unique_ptr<OsMesaContext> createGl45(std::string& error);
    ~OsMesaContext();
    OsMesaContext(const OsMesaContext&) = delete;
    OsMesaContext& operator=(const OsMesaContext&) = delete;

    bool makeCurrent();
    // "4.5 (Core Profile) Mesa 22.3.6 | renderer llvmpipe (...) | GLSL 4.50 | OSMesa".
    std::string description() const;
    bool hasExtension(const char* name) const;

private:
    OsMesaContext() = default;
    void* context_ = nullptr;            // OSMesaContext
    std::vector<unsigned char> buffer_;  // the 1x1 RGBA colour buffer it is bound with
    std::string glVersion_, glRenderer_, glslVersion_;
    std::set<std::string, std::less<>> extensions_;
};

}  // namespace lw::gl

#pragma once
// The headless desktop GL 4.5 core context of the gl45 path: through EGL (the device platform, then
// Mesa's surfaceless one; client/gl/egl_context.h), or in the build against OSMesa (LW_GL_OSMESA:
// lightwire_gl45_osmesa and the *_osmesa binaries), through OSMesa, the fallback for hosts where EGL gives
// no GL 4.5 context. One binary cannot hold both: libOSMesa exports the gl* functions itself
// (client/gl/osmesa_context.h).
#include <memory>
#include <string>

#ifdef LW_GL_OSMESA
#include "client/gl/osmesa_context.h"
#else
#include "client/gl/egl_context.h"
#endif

namespace lw::gl45 {

#ifdef LW_GL_OSMESA
using Gl45Context = gl::OsMesaContext;
inline std::unique_ptr<Gl45Context> createGl45Context(std::string& error) { return gl::OsMesaContext::createGl45(error); }
#else
using Gl45Context = gl::EglContext;
inline std::unique_ptr<Gl45Context> createGl45Context(std::string& error) { return gl::EglContext::createHeadless(gl::Api::Gl45Core, error); }
#endif

}  // namespace lw::gl45

#pragma once
// The one place that picks the GL headers. Translation units of the ES 3.0 client (the default) get
// <GLES3/gl3.h> plus the extension enums of <GLES2/gl2ext.h>; the desktop renderer defines
// LW_GL_DESKTOP (for the whole TU, before any include) and gets <GL/glcorearb.h> with prototypes, which
// libOpenGL exports up to 4.5, so no loader is needed (PLATFORM-NOTES.md). Both sets of headers cannot
// be mixed in one TU: they redeclare the same functions.
#ifdef LW_GL_DESKTOP
#ifndef GL_GLEXT_PROTOTYPES
#define GL_GLEXT_PROTOTYPES 1
#endif
#include <GL/glcorearb.h>
// The ES headers' name for the calling convention, so code shared by both builds can use one.
#ifndef GL_APIENTRY
#define GL_APIENTRY APIENTRY
#endif
#else
#include <GLES3/gl3.h>
// gl2ext.h only gives enums and function-pointer types here (no GL_GLEXT_PROTOTYPES): libGLESv2 does not
// export extension entry points, they come from gl::procAddress (gl_caps.h).
#include <GLES2/gl2ext.h>
#endif

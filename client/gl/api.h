#pragma once

namespace lw::gl {

// Which client API a context speaks. Gles3 asks for ES 3.0 (Mesa returns 3.2; shaders must still be
// GLSL ES 3.00); Gl45Core is desktop OpenGL 4.5 core profile (compute, SSBOs).
enum class Api { Gles3, Gl45Core };

inline const char* apiName(Api api) { return api == Api::Gles3 ? "OpenGL ES 3.0" : "OpenGL 4.5 core"; }

}  // namespace lw::gl

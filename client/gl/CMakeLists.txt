# GL platform layer: every GL call of the client lives under client/gl/ (CONVENTIONS.md).
# Compiled against GLES 3.0 headers; desktop renderer TUs define LW_GL_DESKTOP (see gl.h) and link
# OpenGL::OpenGL themselves.
add_library(lightwire_gl STATIC
  egl_context.cpp
  gl_caps.cpp
  glfw_window.cpp
  render_target.cpp
  shader.cpp
  timer.cpp
)
target_link_libraries(lightwire_gl
  PUBLIC lightwire_shared OpenGL::EGL PkgConfig::GLES glfw fmt::fmt
  PRIVATE lightwire_warnings PkgConfig::STB)

include(gl/embed_shaders.cmake)
add_subdirectory(gl)

set(LIGHTWIRE_ES3_SHADERS
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/forward.vert
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/forward.frag
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/clustered.vert
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/clustered.frag
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/tiled_depth.frag
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/depth_only.frag
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/distance.vert
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/distance.frag
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/light_volume.vert
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/fullscreen_far.vert
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/airlight_background.frag
  ${CMAKE_BINARY_DIR}/generated/client/shaders/light_volume.frag
)
# The ES 3.0 light volumes' fragment shader shares the closed-form airlight with the GL 4.5 passes:
# airlight.glsl is version-less, so the ES file is assembled from a prelude (#version 300 es +
# precisions), that file and its own body, and validated and embedded as one file.
lightwire_assemble_shader(OUTPUT ${CMAKE_BINARY_DIR}/generated/client/shaders/light_volume.frag
  PARTS ${CMAKE_CURRENT_SOURCE_DIR}/shaders/es3_prelude.glsl
        ${CMAKE_CURRENT_SOURCE_DIR}/media/shaders/airlight.glsl
        ${CMAKE_CURRENT_SOURCE_DIR}/shaders/light_volume_body.frag)
set(LIGHTWIRE_ES3_SHADERS ${LIGHTWIRE_ES3_SHADERS} CACHE INTERNAL "GLSL ES 3.00 shaders of the client")

# Network side of the client: no GL, unit-testable.
add_library(lightwire_client_net STATIC
  net/light_table.cpp
  net/net_client.cpp
)
target_link_libraries(lightwire_client_net PUBLIC lightwire_protocol Threads::Threads PRIVATE lightwire_warnings)

# The ES 3.0 renderers.
add_library(lightwire_es3 STATIC
  gl/forward_renderer.cpp
  gl/scene_mesh.cpp
  gl/light_texture.cpp
  gl/clustered_renderer.cpp
  gl/clustered_textures.cpp
  gl/clustered_overlay.cpp
  gl/es3_light_volumes.cpp
)
target_link_libraries(lightwire_es3 PUBLIC lightwire_gl PRIVATE lightwire_warnings)

# Window overlay: Dear ImGui from Debian (libimgui-dev 1.86). libimgui.a carries the GLFW backend; its
# prebuilt OpenGL3 backend loads desktop GL through GLX, so the ES 3.0 build of that backend is compiled
# here from the source Debian ships beside it (not a vendored copy).
pkg_check_modules(IMGUI IMPORTED_TARGET imgui)
set(LIGHTWIRE_IMGUI_GLES3_BACKEND /usr/share/doc/libimgui-dev/examples/backends/imgui_impl_opengl3.cpp)
if(IMGUI_FOUND AND EXISTS ${LIGHTWIRE_IMGUI_GLES3_BACKEND})
  add_library(lightwire_imgui_gles3 STATIC ${LIGHTWIRE_IMGUI_GLES3_BACKEND})
  target_compile_definitions(lightwire_imgui_gles3 PUBLIC IMGUI_IMPL_OPENGL_ES3)
  target_compile_options(lightwire_imgui_gles3 PRIVATE -w)
  target_include_directories(lightwire_imgui_gles3 SYSTEM PRIVATE /usr/include/imgui/backends)
  target_link_libraries(lightwire_imgui_gles3 PUBLIC PkgConfig::IMGUI PkgConfig::GLES glfw)
  target_link_libraries(lightwire_es3 PRIVATE lightwire_imgui_gles3)
  target_compile_definitions(lightwire_es3 PRIVATE LW_HAVE_IMGUI)
else()
  message(STATUS "libimgui-dev not found: the --window overlay is off")
endif()
lightwire_embed_shaders(TARGET lightwire_es3
  OUTPUT_HEADER ${CMAKE_BINARY_DIR}/generated/client/shaders_embedded.h
  SOURCES ${LIGHTWIRE_ES3_SHADERS})

add_executable(lightwire-client main.cpp)
target_link_libraries(lightwire-client PRIVATE lightwire_es3 lightwire_client_net CLI11::CLI11 lightwire_warnings)
add_subdirectory(gl45)
add_subdirectory(media)

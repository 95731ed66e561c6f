# Desktop GL 4.5 compute techniques (DESIGN.md, gl45 path). Every TU here is a desktop one: LW_GL_DESKTOP
# makes client/gl/gl.h pick <GL/glcorearb.h> (libOpenGL exports the 4.5 entry points, no loader).
set(LIGHTWIRE_GL45_SHADERS
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/primitives.comp
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/gbuffer.vert
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/gbuffer.frag
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/depth_prepass.frag
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/cluster_keys.comp
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/cluster_bounds.comp
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/light_bvh.comp
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/light_assign.comp
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/deferred_shade.comp
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/clustered_forward.frag
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/cluster_dispatch.comp
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/cluster_pages.comp
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/cone_support.comp
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/transparent_flag.frag
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/transparent_forward.frag
)
set(LIGHTWIRE_GL45_SHADERS ${LIGHTWIRE_GL45_SHADERS} CACHE INTERNAL "GLSL 4.50 compute shaders of the gl45 path")

add_library(lightwire_gl45 STATIC
  gpu_primitives.cpp
  clustered_deferred.cpp
)
target_compile_definitions(lightwire_gl45 PUBLIC LW_GL_DESKTOP)
target_link_libraries(lightwire_gl45 PUBLIC lightwire_gl OpenGL::OpenGL PRIVATE lightwire_warnings)
lightwire_embed_shaders(TARGET lightwire_gl45
  OUTPUT_HEADER ${CMAKE_BINARY_DIR}/generated/client/gl45/gl45_shaders_embedded.h
  SOURCES ${LIGHTWIRE_GL45_SHADERS})

# The same path on OSMesa, for hosts where EGL gives no GL 4.5 context: its own library, because
# libOSMesa exports the gl* functions itself and must be the only GL library linked
# (client/gl/osmesa_context.h). The platform layer's context-independent files are compiled again here
# with desktop headers; the shaders come from lightwire_gl45's generated header.
add_library(lightwire_gl45_osmesa STATIC
  gpu_primitives.cpp
  clustered_deferred.cpp
  ../gl/osmesa_context.cpp
  ../gl/osmesa_entry_points.cpp
  ../gl/gl_caps.cpp
  ../gl/shader.cpp
  ../gl/timer.cpp
)
target_compile_definitions(lightwire_gl45_osmesa PUBLIC LW_GL_DESKTOP LW_GL_OSMESA)
target_include_directories(lightwire_gl45_osmesa PRIVATE ${CMAKE_BINARY_DIR}/generated/client/gl45)
add_dependencies(lightwire_gl45_osmesa lightwire_gl45)
target_link_libraries(lightwire_gl45_osmesa PUBLIC lightwire_shared PkgConfig::OSMESA fmt::fmt PRIVATE lightwire_warnings)

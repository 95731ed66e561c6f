# Participating media on desktop GL 4.5 (issue 7; thesis §3.1 Paper II): volumetric shadows from
# polygonal light volumes, and the shadow-map ray-marching baseline; thesis §3.2 Paper III: multiple
# scattering from a light propagation volume on compute (lpv.*). Desktop TUs: LW_GL_DESKTOP makes
# client/gl/gl.h pick <GL/glcorearb.h>. airlight.glsl and light_volume_grid.glsl are not stages of their
# own: they are prepended to the shaders that use them at run time (GLSL has no #include), so glslang
# validation of these files is left to the GL tests that compile every program.
set(LIGHTWIRE_MEDIA_SHADERS
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/airlight.glsl
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/scene.vert
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/distance.frag
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/light_volume_grid.glsl
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/light_volume.vert
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/light_volume_patch.vert
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/light_volume.tesc
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/light_volume.tese
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/light_volume_levels.comp
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/light_volume_mesh.comp
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/light_volume_eye.frag
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/light_volume_surface.vert
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/light_volume_surface.frag
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/light_volume.frag
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/fullscreen.vert
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/ray_march.frag
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/lpv_seed.comp
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/lpv_propagate.comp
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/lpv_gather.frag
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/lpv_surface.vert
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/lpv_rsm.frag
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/lpv_inject.vert
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/lpv_inject.frag
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/lpv_surface.frag
)

add_library(lightwire_media STATIC
  volumetric_renderer.cpp
  lpv.cpp
)
target_compile_definitions(lightwire_media PUBLIC LW_GL_DESKTOP)
target_link_libraries(lightwire_media PUBLIC lightwire_gl OpenGL::OpenGL PRIVATE lightwire_warnings)
lightwire_embed_shaders(TARGET lightwire_media
  OUTPUT_HEADER ${CMAKE_BINARY_DIR}/generated/client/media/media_shaders_embedded.h
  SOURCES ${LIGHTWIRE_MEDIA_SHADERS})

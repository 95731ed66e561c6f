include(gl/embed_shaders.cmake)
add_subdirectory(gl)

set(LIGHTWIRE_ES3_SHADERS
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/forward.vert
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/forward.frag
)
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
  gl/light_texture.cpp
)
target_link_libraries(lightwire_es3 PUBLIC lightwire_gl PRIVATE lightwire_warnings)
lightwire_embed_shaders(TARGET lightwire_es3
  OUTPUT_HEADER ${CMAKE_BINARY_DIR}/generated/client/shaders_embedded.h
  SOURCES ${LIGHTWIRE_ES3_SHADERS})

add_executable(lightwire-client main.cpp)
target_link_libraries(lightwire-client PRIVATE lightwire_es3 lightwire_client_net CLI11::CLI11 lightwire_warnings)

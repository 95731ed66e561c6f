# Scenes: the procedural scene generator, the build-time generated atrium and the committed Cornell box.
#
# Layout in the build tree (what the server, client, tests and benchmarks load):
#   ${CMAKE_BINARY_DIR}/scenes/cornell/cornell.{gltf,bin,lightwire.json}   copied from scenes/cornell/
#   ${CMAKE_BINARY_DIR}/scenes/atrium/atrium.{gltf,bin,lightwire.json}     generated at build time
#
# The Cornell box is committed (small, reviewed, stable); regenerate it with
#   lightwire-scenegen --scene cornell --out scenes/cornell
# after changing the generator, and commit the result. The atrium (~200k triangles, several MB) is
# only ever generated.

add_executable(lightwire-scenegen
  generator/main.cpp
  generator/geometry.cpp
  generator/gltf_writer.cpp
  generator/cornell.cpp
  generator/atrium.cpp
  generator/fog.cpp
)
target_link_libraries(lightwire-scenegen PRIVATE glm::glm nlohmann_json::nlohmann_json lightwire_warnings)
# Includes are written from the source root ("scenes/generator/geometry.h").
target_include_directories(lightwire-scenegen PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)

set(LIGHTWIRE_SCENES_DIR ${CMAKE_BINARY_DIR}/scenes CACHE INTERNAL "Where built scenes live")

# Atrium: regenerated whenever the generator binary changes.
set(_atrium_dir ${LIGHTWIRE_SCENES_DIR}/atrium)
set(_atrium_outputs
  ${_atrium_dir}/atrium.gltf
  ${_atrium_dir}/atrium.bin
  ${_atrium_dir}/atrium.lightwire.json
)
add_custom_command(
  OUTPUT ${_atrium_outputs}
  COMMAND lightwire-scenegen --scene atrium --out ${_atrium_dir}
  DEPENDS lightwire-scenegen
  COMMENT "Generating scene atrium"
  VERBATIM
)

# Cornell: copied from the source tree (configure_file re-copies when a committed file changes).
foreach(_file cornell.gltf cornell.bin cornell.lightwire.json)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cornell/${_file})
    configure_file(${CMAKE_CURRENT_SOURCE_DIR}/cornell/${_file} ${LIGHTWIRE_SCENES_DIR}/cornell/${_file} COPYONLY)
  else()
    message(WARNING "scenes/cornell/${_file} is missing: run lightwire-scenegen --scene cornell --out scenes/cornell")
  endif()
endforeach()

# Fog hall (participating media, issue 7): small, but generated like the atrium.
set(_fog_dir ${LIGHTWIRE_SCENES_DIR}/fog)
set(_fog_outputs ${_fog_dir}/fog.gltf ${_fog_dir}/fog.bin ${_fog_dir}/fog.lightwire.json)
add_custom_command(
  OUTPUT ${_fog_outputs}
  COMMAND lightwire-scenegen --scene fog --out ${_fog_dir}
  DEPENDS lightwire-scenegen
  COMMENT "Generating scene fog"
  VERBATIM
)

add_custom_target(lightwire-scenes ALL DEPENDS ${_atrium_outputs} ${_fog_outputs})

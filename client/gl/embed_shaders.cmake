# Shader embedding and validation for lightwire.
#
#   include(gl/embed_shaders.cmake)           # from client/CMakeLists.txt
#
#   lightwire_embed_shaders(TARGET lightwire-client
#       OUTPUT_HEADER ${CMAKE_BINARY_DIR}/generated/client/shaders_embedded.h
#       SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/shaders/forward.vert ${CMAKE_CURRENT_SOURCE_DIR}/shaders/forward.frag)
#   -> at build time writes the header with, per file,
#        inline constexpr const char* kShader_forward_vert = R"lwshader(...)lwshader";
#      plus kEmbeddedShaders[] {fileName, source} for lookup by name. The header is regenerated whenever a
#      source changes. Its directory is added to TARGET's PRIVATE include path, so include it by file name
#      (#include "shaders_embedded.h"), or add your own include dir and include it by a longer path.
#
#   lightwire_validate_shaders(TEST_NAME client_shaders_validate SOURCES <files...>)
#   -> a CTest running glslangValidator on each file (stage from the extension: .vert .frag .comp).
#      Files whose #version says "es" must say exactly "#version 300 es" (the ES 3.0 client must not use
#      ES 3.1+ features); desktop (gl45) shaders may use any desktop #version.

#   lightwire_assemble_shader(OUTPUT <file> PARTS <first part, starting with #version> <more parts...>)
#   -> at build time concatenates the parts into OUTPUT (GLSL has no #include), so version-less code can be
#      shared between the ES 3.0 and the GL 4.5 shaders; list OUTPUT in the SOURCES of the two functions
#      above, from the same directory (it is a custom command's output).

# The scripts are found through CMAKE_CURRENT_FUNCTION_LIST_DIR, not variables set here: a variable set
# when client/CMakeLists.txt includes this file is not in scope in tests/, so the validation tests
# registered there ran "cmake -P ''", which does nothing and passes.

function(lightwire_embed_shaders)
  cmake_parse_arguments(ARG "" "TARGET;OUTPUT_HEADER" "SOURCES" ${ARGN})
  if(NOT ARG_TARGET OR NOT ARG_OUTPUT_HEADER OR NOT ARG_SOURCES)
    message(FATAL_ERROR "lightwire_embed_shaders(TARGET <tgt> OUTPUT_HEADER <path> SOURCES <files...>)")
  endif()
  set(sources "")
  foreach(src IN LISTS ARG_SOURCES)
    get_filename_component(abs "${src}" ABSOLUTE BASE_DIR "${CMAKE_CURRENT_SOURCE_DIR}")
    list(APPEND sources "${abs}")
  endforeach()
  get_filename_component(header "${ARG_OUTPUT_HEADER}" ABSOLUTE BASE_DIR "${CMAKE_CURRENT_BINARY_DIR}")
  get_filename_component(header_dir "${header}" DIRECTORY)
  # A list cannot pass through -D unescaped; join with '|' (not a legal path character we use).
  string(REPLACE ";" "|" sources_arg "${sources}")
  add_custom_command(
    OUTPUT "${header}"
    COMMAND ${CMAKE_COMMAND} "-DOUTPUT=${header}" "-DSOURCES=${sources_arg}" -P "${CMAKE_CURRENT_FUNCTION_LIST_DIR}/embed_shaders_script.cmake"
    DEPENDS ${sources} "${CMAKE_CURRENT_FUNCTION_LIST_DIR}/embed_shaders_script.cmake"
    COMMENT "Embedding shaders into ${header}"
    VERBATIM)
  # Listing the generated header as a source makes the target's compiles wait for it.
  target_sources(${ARG_TARGET} PRIVATE "${header}")
  target_include_directories(${ARG_TARGET} PRIVATE "${header_dir}")
endfunction()

function(lightwire_validate_shaders)
  cmake_parse_arguments(ARG "" "TEST_NAME" "SOURCES" ${ARGN})
  if(NOT ARG_TEST_NAME OR NOT ARG_SOURCES)
    message(FATAL_ERROR "lightwire_validate_shaders(TEST_NAME <name> SOURCES <files...>)")
  endif()
  find_program(LIGHTWIRE_GLSLANG_VALIDATOR glslangValidator)
  if(NOT LIGHTWIRE_GLSLANG_VALIDATOR)
    message(WARNING "glslangValidator not found (apt-get install glslang-tools): test ${ARG_TEST_NAME} not added")
    return()
  endif()
  set(sources "")
  foreach(src IN LISTS ARG_SOURCES)
    get_filename_component(abs "${src}" ABSOLUTE BASE_DIR "${CMAKE_CURRENT_SOURCE_DIR}")
    list(APPEND sources "${abs}")
  endforeach()
  string(REPLACE ";" "|" sources_arg "${sources}")
  add_test(NAME ${ARG_TEST_NAME}
    COMMAND ${CMAKE_COMMAND} "-DVALIDATOR=${LIGHTWIRE_GLSLANG_VALIDATOR}" "-DSOURCES=${sources_arg}"
            -P "${CMAKE_CURRENT_FUNCTION_LIST_DIR}/validate_shaders_script.cmake")
endfunction()

function(lightwire_assemble_shader)
  cmake_parse_arguments(ARG "" "OUTPUT" "PARTS" ${ARGN})
  if(NOT ARG_OUTPUT OR NOT ARG_PARTS)
    message(FATAL_ERROR "lightwire_assemble_shader(OUTPUT <file> PARTS <files...>)")
  endif()
  set(parts "")
  foreach(part IN LISTS ARG_PARTS)
    get_filename_component(abs "${part}" ABSOLUTE BASE_DIR "${CMAKE_CURRENT_SOURCE_DIR}")
    list(APPEND parts "${abs}")
  endforeach()
  string(REPLACE ";" "|" parts_arg "${parts}")
  add_custom_command(
    OUTPUT "${ARG_OUTPUT}"
    COMMAND ${CMAKE_COMMAND} "-DOUTPUT=${ARG_OUTPUT}" "-DPARTS=${parts_arg}" "-DROOT=${CMAKE_SOURCE_DIR}" -P "${CMAKE_CURRENT_FUNCTION_LIST_DIR}/assemble_shader_script.cmake"
    DEPENDS ${parts} "${CMAKE_CURRENT_FUNCTION_LIST_DIR}/assemble_shader_script.cmake"
    COMMENT "Assembling ${ARG_OUTPUT}"
    VERBATIM)
endfunction()

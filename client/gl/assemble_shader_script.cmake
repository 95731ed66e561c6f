# cmake -DOUTPUT=<file> -DPARTS=<a|b|c> -DROOT=<source dir> -P assemble_shader_script.cmake
# (run by lightwire_assemble_shader)
# Concatenates shader parts into one stage file: GLSL has no #include, and the assembled file is what
# both the glslangValidator CTest and the embedding see, so nothing is stitched together at run time.
# The first part starts with the #version line, which must stay the file's first line; every later part
# is marked with its source path.
cmake_minimum_required(VERSION 3.25)
string(REPLACE "|" ";" parts "${PARTS}")
set(text "")
foreach(part IN LISTS parts)
  file(READ "${part}" part_text)
  if(NOT text STREQUAL "")
    file(RELATIVE_PATH shown "${ROOT}" "${part}")
    string(APPEND text "\n// ---- assembled from ${shown}\n")
  endif()
  string(APPEND text "${part_text}")
endforeach()
file(WRITE "${OUTPUT}" "${text}")

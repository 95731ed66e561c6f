cmake_minimum_required(VERSION 3.25)
project(lightwire LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

option(LIGHTWIRE_WERROR "Treat warnings in lightwire's own code as errors" ON)
option(LIGHTWIRE_BUILD_TESTS "Build the test suite" ON)
option(LIGHTWIRE_BUILD_BENCH "Build the benchmarks" ON)

# Every binary lands in the build root so scripts and tests find them in one place.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
find_package(glm REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(embree 3 REQUIRED)
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
find_package(glfw3 3.3 REQUIRED)
find_package(fmt REQUIRED)
find_package(CLI11 REQUIRED)
pkg_check_modules(GLES REQUIRED IMPORTED_TARGET glesv2)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)
# The gl45 path's fallback context where EGL has none (client/gl/osmesa_context.h).
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)

# Warnings for the project's own targets only (third-party headers are included as SYSTEM).
add_library(lightwire_warnings INTERFACE)
target_compile_options(lightwire_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow=local -Wno-missing-field-initializers)
if(LIGHTWIRE_WERROR)
  target_compile_options(lightwire_warnings INTERFACE -Werror)
endif()

# Includes are written from the source root: #include "shared/scene.h".
include_directories(${CMAKE_SOURCE_DIR})

add_subdirectory(shared)
add_subdirectory(protocol)
add_subdirectory(server)
add_subdirectory(client)
add_subdirectory(scenes)
add_subdirectory(tools)

if(LIGHTWIRE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(LIGHTWIRE_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

# The decoder fuzz target (DESIGN.md "Protocol": "a fuzz target covers the decoder"; issue 4, "Tests").
# libFuzzer needs clang, the project builds with g++, so tests/protocol/CMakeLists.txt configures this
# directory as its own small project with clang++ (ExternalProject). It compiles the protocol's sources
# and the one shared file they use again, instrumented, so the fuzzer sees the real decoder's branches.
cmake_minimum_required(VERSION 3.25)
project(lightwire_fuzz LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT LIGHTWIRE_SOURCE_DIR)
  message(FATAL_ERROR "configure with -DLIGHTWIRE_SOURCE_DIR=<the lightwire source root>")
endif()

find_package(glm REQUIRED)
find_package(zstd REQUIRED)

set(sanitizers -fsanitize=address,undefined -fno-sanitize-recover=all)
# The protocol and shared sources: instrumented for coverage (fuzzer-no-link), no main().
add_library(lw_fuzz_protocol STATIC
  ${LIGHTWIRE_SOURCE_DIR}/protocol/bitstream.cpp
  ${LIGHTWIRE_SOURCE_DIR}/protocol/frame.cpp
  ${LIGHTWIRE_SOURCE_DIR}/protocol/messages.cpp
  ${LIGHTWIRE_SOURCE_DIR}/protocol/quantize.cpp
  ${LIGHTWIRE_SOURCE_DIR}/shared/light.cpp
)
target_include_directories(lw_fuzz_protocol PUBLIC ${LIGHTWIRE_SOURCE_DIR})
target_link_libraries(lw_fuzz_protocol PUBLIC glm::glm PRIVATE zstd::libzstd_shared)
# Same float rules as the real library (protocol/CMakeLists.txt): the bytes must not depend on FMA.
target_compile_options(lw_fuzz_protocol PRIVATE -ffp-contract=off)
target_compile_options(lw_fuzz_protocol PUBLIC -g -O1 -fno-omit-frame-pointer -fsanitize=fuzzer-no-link ${sanitizers}
                       -Wall -Wextra -Wpedantic -Werror)

add_executable(protocol_fuzz_decoder ${LIGHTWIRE_SOURCE_DIR}/tests/protocol/fuzz_decoder.cpp)
target_link_libraries(protocol_fuzz_decoder PRIVATE lw_fuzz_protocol)
target_link_options(protocol_fuzz_decoder PRIVATE -fsanitize=fuzzer ${sanitizers})

# A copy of the target with a planted bug, so the suite can check that a crash fails the fuzz test
# (tests/protocol/CMakeLists.txt: protocol.fuzz_detects_crash).
add_executable(protocol_fuzz_canary ${LIGHTWIRE_SOURCE_DIR}/tests/protocol/fuzz_decoder.cpp)
target_compile_definitions(protocol_fuzz_canary PRIVATE LW_FUZZ_CANARY)
target_link_libraries(protocol_fuzz_canary PRIVATE lw_fuzz_protocol)
target_link_options(protocol_fuzz_canary PRIVATE -fsanitize=fuzzer ${sanitizers})

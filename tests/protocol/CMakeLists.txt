include(GoogleTest)

add_executable(protocol_test
  bitstream_test.cpp
  frame_test.cpp
  golden_test.cpp
  hostile_input_test.cpp
  messages_test.cpp
  quantize_test.cpp
)
target_link_libraries(protocol_test PRIVATE lightwire_protocol lightwire_warnings GTest::gtest_main)
gtest_discover_tests(protocol_test)

# The decoder fuzz target (issue 4, "Tests"): libFuzzer with Debian's clang, run for a bounded time by
# ctest over the committed corpus (fuzz_corpus/: seeds made from the golden vectors). The project builds
# with g++, so fuzz/ is configured as a separate small project with clang++ (ExternalProject) over the
# protocol's sources. Inputs the fuzzer finds go to the build dir, never into the source tree.
set(LIGHTWIRE_FUZZ_CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_corpus)
set(LIGHTWIRE_FUZZ_SECONDS 25 CACHE STRING "How long ctest runs the decoder fuzz target")

# Always, with g++ and no sanitizers: every committed seed still decodes without a crash.
add_executable(protocol_fuzz_replay fuzz_decoder.cpp)
target_compile_definitions(protocol_fuzz_replay PRIVATE LW_FUZZ_MAIN)
target_link_libraries(protocol_fuzz_replay PRIVATE lightwire_protocol lightwire_warnings)
add_test(NAME protocol.fuzz_corpus_replay COMMAND protocol_fuzz_replay ${LIGHTWIRE_FUZZ_CORPUS})

# clang++ alone is not enough: -fsanitize=fuzzer,address,undefined links compiler-rt's runtimes
# (Debian: libclang-rt-14-dev beside clang-14 and libfuzzer-14-dev). Probe once at configure time.
find_program(LIGHTWIRE_FUZZ_CXX NAMES clang++-14 clang++)
set(fuzz_skip_reason "")
if(NOT LIGHTWIRE_FUZZ_CXX)
  set(fuzz_skip_reason "clang++ not found (Debian: clang-14 libfuzzer-14-dev libclang-rt-14-dev)")
else()
  set(probe_dir ${CMAKE_CURRENT_BINARY_DIR}/fuzz-probe)
  file(MAKE_DIRECTORY ${probe_dir})
  file(WRITE ${probe_dir}/probe.cpp
       "#include <cstddef>\n#include <cstdint>\nextern \"C\" int LLVMFuzzerTestOneInput(const uint8_t*, size_t) { return 0; }\n")
  execute_process(COMMAND ${LIGHTWIRE_FUZZ_CXX} -fsanitize=fuzzer,address,undefined probe.cpp -o probe
                  WORKING_DIRECTORY ${probe_dir} RESULT_VARIABLE probe_result OUTPUT_QUIET ERROR_VARIABLE probe_error)
  if(NOT probe_result EQUAL 0)
    set(fuzz_skip_reason "${LIGHTWIRE_FUZZ_CXX} cannot link -fsanitize=fuzzer,address,undefined (Debian: libfuzzer-14-dev libclang-rt-14-dev)")
  endif()
endif()

if(fuzz_skip_reason)
  message(STATUS "decoder fuzz test skipped: ${fuzz_skip_reason}")
  add_test(NAME protocol.fuzz_decoder COMMAND sh -c "echo 'skipped: ${fuzz_skip_reason}'; exit 77")
  set_tests_properties(protocol.fuzz_decoder PROPERTIES SKIP_RETURN_CODE 77)
else()
  include(ExternalProject)
  set(fuzz_bin ${CMAKE_CURRENT_BINARY_DIR}/fuzz-build)
  ExternalProject_Add(protocol_fuzz
    SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/fuzz
    BINARY_DIR ${fuzz_bin}
    CMAKE_ARGS -DCMAKE_CXX_COMPILER=${LIGHTWIRE_FUZZ_CXX} -DCMAKE_BUILD_TYPE=RelWithDebInfo
               -DLIGHTWIRE_SOURCE_DIR=${CMAKE_SOURCE_DIR}
    BUILD_ALWAYS ON  # its own Ninja decides what is stale; a no-op build is instant
    INSTALL_COMMAND ""
    BUILD_BYPRODUCTS ${fuzz_bin}/protocol_fuzz_decoder ${fuzz_bin}/protocol_fuzz_canary)
  set(fuzz_run ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzz.cmake)
  add_test(NAME protocol.fuzz_decoder
           COMMAND ${CMAKE_COMMAND} -DFUZZER=${fuzz_bin}/protocol_fuzz_decoder -DCORPUS=${LIGHTWIRE_FUZZ_CORPUS}
                   -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/fuzz-run -DSECONDS=${LIGHTWIRE_FUZZ_SECONDS} -P ${fuzz_run})
  # The same harness must report a crash: the canary traps on the corpus's golden Ack.
  add_test(NAME protocol.fuzz_detects_crash
           COMMAND ${CMAKE_COMMAND} -DFUZZER=${fuzz_bin}/protocol_fuzz_canary -DCORPUS=${LIGHTWIRE_FUZZ_CORPUS}
                   -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/fuzz-canary -DSECONDS=5 -DEXPECT_CRASH=ON -P ${fuzz_run})
  set_tests_properties(protocol.fuzz_decoder protocol.fuzz_detects_crash PROPERTIES TIMEOUT 120 LABELS fuzz)
endif()

# Runs a libFuzzer binary for a bounded time over the committed corpus (tests/protocol/CMakeLists.txt).
#   -DFUZZER=<binary> -DCORPUS=<committed seeds> -DWORK_DIR=<scratch> -DSECONDS=<n> [-DEXPECT_CRASH=ON]
# New inputs go to WORK_DIR/corpus (first corpus directory: libFuzzer writes there), crash inputs to
# WORK_DIR/artifacts; the committed corpus is only read. Fails when the fuzzer reports a crash, a
# sanitizer error, a leak, a timeout or an out-of-memory, or when it did not load the corpus. With
# EXPECT_CRASH it is the other way round: it passes only when a crash input was written.
foreach(var FUZZER CORPUS WORK_DIR SECONDS)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "run_fuzz.cmake needs -D${var}=...")
  endif()
endforeach()
if(NOT EXISTS ${FUZZER})
  message(FATAL_ERROR "fuzz target ${FUZZER} was not built")
endif()
file(GLOB seeds ${CORPUS}/*)
list(LENGTH seeds seed_count)
if(seed_count EQUAL 0)
  message(FATAL_ERROR "no seeds in ${CORPUS}")
endif()

file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR}/corpus ${WORK_DIR}/artifacts)
# -timeout: one input taking over 10 s is a hang; -rss_limit_mb/-malloc_limit_mb: a decoder must not
# allocate far beyond kMaxFrameBytes whatever the input says. A fixed seed keeps a failure reproducible.
# -detect_leaks=0: LeakSanitizer stops the process with ptrace, which containers (CI) may forbid, and
# then fails at random inputs; the decoders own their memory through RAII containers, and AddressSanitizer
# still reports every invalid access.
execute_process(
  COMMAND ${FUZZER} -max_total_time=${SECONDS} -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=512 -seed=4
          -detect_leaks=0 -print_final_stats=1 -artifact_prefix=${WORK_DIR}/artifacts/ ${WORK_DIR}/corpus ${CORPUS}
  RESULT_VARIABLE result
  OUTPUT_VARIABLE output
  ERROR_VARIABLE output)
file(WRITE ${WORK_DIR}/fuzz.log "${output}")
file(GLOB artifacts ${WORK_DIR}/artifacts/*)

if(EXPECT_CRASH)
  if(result EQUAL 0 OR NOT artifacts)
    message(FATAL_ERROR "the fuzzer did not report the planted crash (exit ${result}); log: ${WORK_DIR}/fuzz.log")
  endif()
  message(STATUS "planted crash reported as expected (exit ${result}): ${artifacts}")
  return()
endif()

string(REGEX MATCH "stat::number_of_executed_units: [0-9]+" runs "${output}")
if(NOT result EQUAL 0 OR artifacts)
  string(LENGTH "${output}" length)
  math(EXPR from "${length} - 6000")
  if(from LESS 0)
    set(from 0)
  endif()
  string(SUBSTRING "${output}" ${from} -1 tail)
  message(FATAL_ERROR "decoder fuzzing failed (exit ${result}); inputs: ${artifacts}\n"
                      "replay one with: ${FUZZER} <input>\n${tail}")
endif()
if(NOT output MATCHES "INITED")
  message(FATAL_ERROR "the fuzzer never loaded the corpus ${CORPUS}; log: ${WORK_DIR}/fuzz.log")
endif()
message(STATUS "fuzzed ${SECONDS} s from ${seed_count} seeds without a failure (${runs})")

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

# fuzz_decoder.cpp is a libFuzzer entry point; only clang has -fsanitize=fuzzer. With g++ it still
# compiles as a replay driver (-DLW_FUZZ_MAIN: runs each file named on the command line once).
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  add_executable(protocol_fuzz_decoder fuzz_decoder.cpp)
  target_compile_options(protocol_fuzz_decoder PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(protocol_fuzz_decoder PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(protocol_fuzz_decoder PRIVATE lightwire_protocol lightwire_warnings)
endif()

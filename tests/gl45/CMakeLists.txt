# GPU tests of client/gl45 on a headless GL 4.5 core context (Mesa llvmpipe in CI, NVIDIA on the GPU
# machine). The 2^26-element test is DISABLED_ (llvmpipe's 128 MiB SSBO limit stops at 2^25 elements);
# run it on the GPU machine with --gtest_also_run_disabled_tests.
add_executable(gl45_primitives_test gpu_primitives_test.cpp)
target_link_libraries(gl45_primitives_test PRIVATE lightwire_gl45 GTest::gtest GTest::gtest_main lightwire_warnings)
gtest_discover_tests(gl45_primitives_test PROPERTIES LABELS gpu TIMEOUT 300 DISCOVERY_TIMEOUT 60)
# The single-pass configurations skip on a multi-threaded llvmpipe (GpuPrimitives falls back to the steps
# there); with one thread they run.
add_test(NAME gl45_primitives_single_pass_test COMMAND gl45_primitives_test --gtest_filter=*single*)
set_tests_properties(gl45_primitives_single_pass_test PROPERTIES LABELS gpu TIMEOUT 300 ENVIRONMENT LP_NUM_THREADS=1)

# The primitives again on the OSMesa fallback context (no EGL linked); test names get an Osmesa prefix.
add_executable(gl45_primitives_osmesa_test gpu_primitives_test.cpp)
target_compile_definitions(gl45_primitives_osmesa_test PRIVATE LW_GL_OSMESA)
target_link_libraries(gl45_primitives_osmesa_test PRIVATE lightwire_gl45_osmesa GTest::gtest GTest::gtest_main lightwire_warnings)
gtest_discover_tests(gl45_primitives_osmesa_test TEST_PREFIX Osmesa. PROPERTIES LABELS gpu TIMEOUT 300 DISCOVERY_TIMEOUT 60)

lightwire_validate_shaders(TEST_NAME gl45_shaders_validate SOURCES ${LIGHTWIRE_GL45_SHADERS})

# The gl45 clustered deferred path against CPU references at CI size (128x96, a few thousand lights).
add_executable(gl45_clustered_deferred_test clustered_deferred_test.cpp)
target_link_libraries(gl45_clustered_deferred_test PRIVATE lightwire_gl45 lightwire_shared GTest::gtest GTest::gtest_main lightwire_warnings)
gtest_discover_tests(gl45_clustered_deferred_test PROPERTIES LABELS gpu TIMEOUT 120 DISCOVERY_TIMEOUT 60)

add_executable(gl45_clustered_deferred_osmesa_test clustered_deferred_test.cpp)
target_compile_definitions(gl45_clustered_deferred_osmesa_test PRIVATE LW_GL_OSMESA)
target_link_libraries(gl45_clustered_deferred_osmesa_test PRIVATE lightwire_gl45_osmesa GTest::gtest GTest::gtest_main lightwire_warnings)
gtest_discover_tests(gl45_clustered_deferred_osmesa_test TEST_PREFIX Osmesa. PROPERTIES LABELS gpu TIMEOUT 120 DISCOVERY_TIMEOUT 60)

# The gl45 path against the ES 3.0 client's renderers on the same scene (two contexts in one process).
add_executable(gl45_es3_agreement_test es3_agreement_test.cpp)
target_link_libraries(gl45_es3_agreement_test PRIVATE lightwire_gl45 lightwire_es3 GTest::gtest GTest::gtest_main lightwire_warnings)
gtest_discover_tests(gl45_es3_agreement_test PROPERTIES LABELS gpu TIMEOUT 120 DISCOVERY_TIMEOUT 60)

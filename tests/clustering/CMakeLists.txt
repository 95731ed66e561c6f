# Cluster math and CPU light assignment (shared/cluster*): plain CPU, no GPU.
add_executable(cluster_test cluster_test.cpp)
target_link_libraries(cluster_test PRIVATE lightwire_shared GTest::gtest GTest::gtest_main lightwire_warnings)
gtest_discover_tests(cluster_test DISCOVERY_TIMEOUT 60)

# GPU: clustered / tiled / brute-force images agree (headless EGL, llvmpipe in CI).
add_executable(clustered_gl_test clustered_gl_test.cpp)
target_link_libraries(clustered_gl_test PRIVATE lightwire_es3 GTest::gtest GTest::gtest_main lightwire_warnings)
gtest_discover_tests(clustered_gl_test PROPERTIES LABELS gpu TIMEOUT 300 DISCOVERY_TIMEOUT 60)

# Client-server tests with the real binaries on loopback (headless EGL on llvmpipe in CI).
add_executable(pipeline_test pipeline_test.cpp process.cpp)
target_link_libraries(pipeline_test PRIVATE lightwire_protocol lightwire_shared GTest::gtest_main lightwire_warnings)
target_compile_definitions(pipeline_test PRIVATE
  LW_SERVER_BIN="$<TARGET_FILE:lightwire-server>"
  LW_CLIENT_BIN="$<TARGET_FILE:lightwire-client>")
add_dependencies(pipeline_test lightwire-server lightwire-client lightwire-scenes)
gtest_discover_tests(pipeline_test PROPERTIES LABELS "gpu;integration" TIMEOUT 300)

# bench/gpu_figures.sh at tiny sizes: its steps run and its summary parses every tool's table.
add_test(NAME integration.gpu_figures_quick
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/gpu_figures_quick_test.sh ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/gpu_figures_quick)
set_tests_properties(integration.gpu_figures_quick PROPERTIES LABELS "gpu;integration" TIMEOUT 600)

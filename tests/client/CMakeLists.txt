# GPU tests of the client's GL platform layer: need a headless EGL context (Mesa llvmpipe in CI).
# The window test runs only when DISPLAY is set: xvfb-run -a ./gl_platform_test
add_executable(gl_platform_test gl_platform_test.cpp)
# OpenGL::OpenGL (libOpenGL) is linked beside libGLESv2 on purpose: the gl45 renderer will do the same,
# and the GL 4.5 tests here check that both dispatch libraries coexist in one process (glvnd).
target_link_libraries(gl_platform_test PRIVATE lightwire_gl OpenGL::OpenGL GTest::gtest GTest::gtest_main
                      lightwire_warnings)
add_test(NAME gl_platform_test COMMAND gl_platform_test)
set_tests_properties(gl_platform_test PROPERTIES LABELS "gpu" TIMEOUT 120)

# Every ES shader of the client validates as GLSL ES 3.00 (nothing past ES 3.0 slips in).
lightwire_validate_shaders(TEST_NAME es3_shaders_glslang SOURCES ${LIGHTWIRE_ES3_SHADERS})

# The window overlay (Dear ImGui over a clustered frame, read back through the screenshot path); like
# the window test above it runs only when DISPLAY is set: xvfb-run -a ./window_overlay_test
add_executable(window_overlay_test window_overlay_test.cpp)
target_link_libraries(window_overlay_test PRIVATE lightwire_es3 PkgConfig::STB GTest::gtest GTest::gtest_main lightwire_warnings)
add_test(NAME window_overlay_test COMMAND window_overlay_test)
set_tests_properties(window_overlay_test PROPERTIES LABELS "gpu" TIMEOUT 120)

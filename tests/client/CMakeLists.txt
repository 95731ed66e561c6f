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

# The ES 3.0 light volumes (volumetric single scattering, issue 7; thesis §3.1 Paper II) on the fog
# scene, against the GL 4.5 light volumes and the ray-traced single-scattering reference. The GL 4.5
# image comes from its own library: a desktop translation unit (LW_GL_DESKTOP, which lightwire_media
# passes on PUBLIC) cannot share a TU, or a target's compile definitions, with ES code (client/gl/gl.h).
add_library(lightwire_test_gl45_light_volume_image STATIC gl45_light_volume_image.cpp)
target_link_libraries(lightwire_test_gl45_light_volume_image PUBLIC lightwire_shared PRIVATE lightwire_media lightwire_warnings)
add_executable(es3_light_volumes_test es3_light_volumes_test.cpp)
target_link_libraries(es3_light_volumes_test PRIVATE lightwire_es3 lightwire_test_gl45_light_volume_image lightwire_media_reference
                      OpenGL::OpenGL GTest::gtest GTest::gtest_main lightwire_warnings)
target_compile_definitions(es3_light_volumes_test PRIVATE LW_SCENES_DIR="${CMAKE_BINARY_DIR}/scenes")
add_dependencies(es3_light_volumes_test lightwire-scenes)
gtest_discover_tests(es3_light_volumes_test PROPERTIES LABELS gpu TIMEOUT 600 DISCOVERY_TIMEOUT 60)

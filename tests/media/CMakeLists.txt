# Participating media (issue 7): CPU tests of shared/medium.* (airlight closed form against brute-force
# quadrature, sidecar parsing) and shared/light_volume.* (the grid's concentric map), and GPU tests of
# client/media on a headless GL 4.5 core context.
add_executable(media_test medium_test.cpp light_volume_test.cpp)
target_link_libraries(media_test PRIVATE lightwire_shared GTest::gtest_main lightwire_warnings)
gtest_discover_tests(media_test)

add_executable(media_gpu_test volumetric_gpu_test.cpp)
target_link_libraries(media_gpu_test PRIVATE lightwire_media lightwire_media_reference GTest::gtest GTest::gtest_main lightwire_warnings)
target_compile_definitions(media_gpu_test PRIVATE LW_SCENES_DIR="${CMAKE_BINARY_DIR}/scenes")
add_dependencies(media_gpu_test lightwire-scenes)
gtest_discover_tests(media_gpu_test PROPERTIES LABELS gpu TIMEOUT 600 DISCOVERY_TIMEOUT 60)

# The converged single-scattering reference with ray-traced volumetric shadows (lightwire-media-eval).
add_executable(media_reference_test single_scattering_reference_test.cpp)
target_link_libraries(media_reference_test PRIVATE lightwire_media_reference GTest::gtest_main lightwire_warnings)
gtest_discover_tests(media_reference_test)

# Multiple scattering from the light propagation volume (thesis §3.2, Paper III), GL 4.5 compute.
add_executable(media_lpv_gpu_test lpv_gpu_test.cpp)
target_link_libraries(media_lpv_gpu_test PRIVATE lightwire_media lightwire_media_reference GTest::gtest GTest::gtest_main lightwire_warnings)
gtest_discover_tests(media_lpv_gpu_test PROPERTIES LABELS gpu TIMEOUT 120 DISCOVERY_TIMEOUT 60)

# The surface bounce of the LPV (reflective shadow maps, indirect light on surfaces; thesis §3.2,
# Paper III) against the surface path tracer (server/reference/path_tracer).
add_executable(media_lpv_rsm_gpu_test lpv_rsm_gpu_test.cpp)
target_link_libraries(media_lpv_rsm_gpu_test PRIVATE lightwire_media lightwire_reference GTest::gtest GTest::gtest_main lightwire_warnings)
gtest_discover_tests(media_lpv_rsm_gpu_test PROPERTIES LABELS gpu TIMEOUT 120 DISCOVERY_TIMEOUT 60)

# The Henyey-Greenstein phase (issue 7: "isotropic phase, optionally Henyey-Greenstein"): its
# normalisation, sampling and phase-weighted airlight (CPU), the references with it (CPU, Embree), and
# the ray-marching baseline against them (GPU).
# What the RSM seed carries, as the path tracer counts it: surfaces lit directly, one bounce.
add_executable(media_surface_paths_test surface_paths_test.cpp)
target_link_libraries(media_surface_paths_test PRIVATE lightwire_media_reference GTest::gtest_main lightwire_warnings)
gtest_discover_tests(media_surface_paths_test)

add_executable(media_phase_test phase_function_test.cpp)
target_link_libraries(media_phase_test PRIVATE lightwire_shared GTest::gtest_main lightwire_warnings)
gtest_discover_tests(media_phase_test)

add_executable(media_phase_reference_test phase_reference_test.cpp)
target_link_libraries(media_phase_reference_test PRIVATE lightwire_media_reference GTest::gtest_main lightwire_warnings)
gtest_discover_tests(media_phase_reference_test)

add_executable(media_phase_gpu_test phase_gpu_test.cpp)
target_link_libraries(media_phase_gpu_test PRIVATE lightwire_media lightwire_media_reference GTest::gtest GTest::gtest_main lightwire_warnings)
target_compile_definitions(media_phase_gpu_test PRIVATE LW_SCENES_DIR="${CMAKE_BINARY_DIR}/scenes")
add_dependencies(media_phase_gpu_test lightwire-scenes)
gtest_discover_tests(media_phase_gpu_test PROPERTIES LABELS gpu TIMEOUT 120 DISCOVERY_TIMEOUT 60)

# Reference renderer and instant radiosity tests: small scenes built in code, a few seconds in all.
add_executable(lightwire_reference_tests
  reference_test.cpp
  instant_radiosity_test.cpp
  animation_test.cpp
  numerics_test.cpp
)
target_link_libraries(lightwire_reference_tests PRIVATE lightwire_reference GTest::gtest_main lightwire_warnings)
target_compile_definitions(lightwire_reference_tests PRIVATE LIGHTWIRE_SCENES_DIR="${LIGHTWIRE_SCENES_DIR}")
gtest_discover_tests(lightwire_reference_tests DISCOVERY_TIMEOUT 30)

add_executable(shared_test
  light_test.cpp
  scene_test.cpp
  worker_pool_test.cpp
)
target_link_libraries(shared_test PRIVATE lightwire_shared GTest::gtest_main lightwire_warnings)
target_compile_definitions(shared_test PRIVATE LW_SCENES_DIR="${CMAKE_BINARY_DIR}/scenes")
add_dependencies(shared_test lightwire-scenes)
gtest_discover_tests(shared_test)

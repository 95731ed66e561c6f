# Wire cost of light updates (bytes per changed VPL, bytes/s per client, against naive float32) and
# server cost per client (CPU per update, clients per core at 10 Hz) on the built atrium. A harness
# that prints tables: run ./net_bench from the build dir.
add_executable(net_bench net_bench.cpp)
target_link_libraries(net_bench PRIVATE lightwire_net_test_util lightwire_raytrace lightwire_warnings)
target_compile_definitions(net_bench PRIVATE LIGHTWIRE_SCENES_DIR="${LIGHTWIRE_SCENES_DIR}")
add_dependencies(net_bench lightwire-scenes)

# Image error of the wire (issue 4): quantisation alone, VPL error, light budgets in-process and with
# the real server and client. Renders with the ES 3.0 client renderer on a headless EGL context.
add_executable(net_image_error net_image_error.cpp ${CMAKE_SOURCE_DIR}/tests/integration/process.cpp)
target_link_libraries(net_image_error PRIVATE lightwire_es3 lightwire_server_core lightwire_warnings)
target_compile_definitions(net_image_error PRIVATE LIGHTWIRE_SCENES_DIR="${LIGHTWIRE_SCENES_DIR}"
  LW_SERVER_BIN="$<TARGET_FILE:lightwire-server>" LW_CLIENT_BIN="$<TARGET_FILE:lightwire-client>")
add_dependencies(net_image_error lightwire-scenes lightwire-server lightwire-client)

# Server memory per client with the real binary (issue 4): N clients on a scene, and a slow client
# falling behind while the lights move.
add_executable(net_memory net_memory.cpp ${CMAKE_SOURCE_DIR}/tests/integration/process.cpp)
target_link_libraries(net_memory PRIVATE lightwire_net_test_util lightwire_warnings)
target_compile_definitions(net_memory PRIVATE LW_SERVER_BIN="$<TARGET_FILE:lightwire-server>")
add_dependencies(net_memory lightwire-server lightwire-scenes)

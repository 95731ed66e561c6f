# Wire cost of light updates (bytes per changed VPL, bytes/s per client, against naive float32) and
# server cost per client (CPU per update, clients per core at 10 Hz) on the built atrium. A harness
# that prints tables: run ./net_bench from the build dir.
add_executable(net_bench net_bench.cpp)
target_link_libraries(net_bench PRIVATE lightwire_net_test_util lightwire_raytrace lightwire_warnings)
target_compile_definitions(net_bench PRIVATE LIGHTWIRE_SCENES_DIR="${LIGHTWIRE_SCENES_DIR}")
add_dependencies(net_bench lightwire-scenes)

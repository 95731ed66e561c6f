# Instant radiosity (VPLs/s, rays/s, per-tick and per-light update times) and reference renderer
# (paths/s) on the built scenes; a server tick with and without the shared light state's diff.
add_executable(radiosity_bench radiosity_bench.cpp)
target_link_libraries(radiosity_bench PRIVATE lightwire_reference lightwire_server_core benchmark::benchmark TBB::tbb lightwire_warnings)
target_compile_definitions(radiosity_bench PRIVATE LIGHTWIRE_SCENES_DIR="${LIGHTWIRE_SCENES_DIR}")
add_dependencies(radiosity_bench lightwire-scenes)

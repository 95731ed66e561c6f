# gl45_primitives_bench: Paper I primitives on GL 4.5 compute, timed with GL_TIME_ELAPSED queries.
# Runs headless through EGL (device platform on NVIDIA). cub/ holds a CUDA twin for side-by-side figures
# on the GPU machine; it is not built here (no CUDA): see the nvcc line at its top.
add_executable(gl45_primitives_bench gl45_primitives_bench.cpp)
target_link_libraries(gl45_primitives_bench PRIVATE lightwire_gl45 CLI11::CLI11 lightwire_warnings)

# clustered_bench: the gl45 clustered deferred path vs tiled and brute force on a scene with N random
# lights (default scene path: scenes/atrium/atrium.gltf under the build tree, from lightwire-scenes).
add_executable(clustered_bench clustered_bench.cpp)
target_link_libraries(clustered_bench PRIVATE lightwire_gl45 lightwire_shared CLI11::CLI11 lightwire_warnings)
# The same on the OSMesa fallback context, for hosts where EGL gives no GL 4.5 context.
add_executable(clustered_bench_osmesa clustered_bench.cpp)
target_compile_definitions(clustered_bench_osmesa PRIVATE LW_GL_OSMESA)
target_link_libraries(clustered_bench_osmesa PRIVATE lightwire_gl45_osmesa CLI11::CLI11 lightwire_warnings)

# gl45_bandwidth_bench: the GB/s GL 4.5 compute streams by access pattern (tile order, lane layout, buffer
# storage flags): the yardstick of gl45_primitives_bench's rows.
add_executable(gl45_bandwidth_bench gl45_bandwidth_bench.cpp)
target_link_libraries(gl45_bandwidth_bench PRIVATE lightwire_gl45 CLI11::CLI11 fmt::fmt lightwire_warnings)

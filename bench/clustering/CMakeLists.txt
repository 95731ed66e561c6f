# Clustering benchmarks (Google Benchmark) and harnesses that print tables.
#   cluster_assign_bench     CPU assignment time, 1k/10k/100k lights at 1080p (one thread, all threads)
add_executable(cluster_assign_bench assign_bench.cpp)
target_link_libraries(cluster_assign_bench PRIVATE lightwire_shared benchmark::benchmark lightwire_warnings)

#   cluster_lighting_table   lighting computations (clustered / tiled / brute / exact) on atrium views with
#                            heat maps; --memory: bytes of the cluster structures; --frame-time: GPU frame time
add_executable(cluster_lighting_table lighting_table.cpp)
target_link_libraries(cluster_lighting_table PRIVATE lightwire_es3 CLI11::CLI11 lightwire_warnings)

#   gpu_frame_time.sh        (a script, nothing to build) GPU frame time through EGL ES, clustered / tiled /
#                            brute force, with lightwire-server's VPLs on atrium:
#                            bench/clustering/gpu_frame_time.sh BUILD_DIR [FRAMES] [WIDTH] [HEIGHT] [VPLS]

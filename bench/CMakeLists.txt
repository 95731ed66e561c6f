# Benchmarks: Google Benchmark or harnesses that print a table. Speed is measured here, never
# asserted in tests. One folder per subject.
add_subdirectory(protocol)
add_subdirectory(net)
add_subdirectory(radiosity)
add_subdirectory(clustering)
add_subdirectory(gl45)

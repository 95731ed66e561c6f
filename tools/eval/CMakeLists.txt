# Error against run time, one command (issue 3): `ninja -C <build> eval` (full sweep) or `eval-quick`,
# or run <build>/lightwire-eval --help. Writes <build>/eval/eval.csv, eval.png and prints the
# Pareto-optimal settings. Runs on Debian's /usr/bin/python3 with python3-numpy and python3-matplotlib.
add_executable(lightwire-vplgather vpl_gather.cpp)
target_link_libraries(lightwire-vplgather PRIVATE lightwire_reference CLI11::CLI11 lightwire_warnings)

configure_file(lightwire_eval.py ${CMAKE_BINARY_DIR}/lightwire-eval COPYONLY)
set(_eval_deps lightwire-server lightwire-client lightwire-reference lightwire-vplgather lightwire-scenes)
add_custom_target(eval
  COMMAND ${CMAKE_BINARY_DIR}/lightwire-eval --build ${CMAKE_BINARY_DIR}
  DEPENDS ${_eval_deps} USES_TERMINAL VERBATIM)
add_custom_target(eval-quick
  COMMAND ${CMAKE_BINARY_DIR}/lightwire-eval --build ${CMAKE_BINARY_DIR} --quick
  DEPENDS ${_eval_deps} USES_TERMINAL VERBATIM)

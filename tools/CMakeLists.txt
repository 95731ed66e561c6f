# Tools beside the binaries: evaluation (error against run time).
add_subdirectory(eval)
add_subdirectory(media_eval)

# The reference renderer: CPU path tracer on the server's Embree scene, ground truth for error figures.
find_package(tinyexr REQUIRED)

add_library(lightwire_reference STATIC
  path_tracer.cpp
  exr.cpp
  vpl_gather.cpp
)
target_link_libraries(lightwire_reference PUBLIC lightwire_raytrace PRIVATE tinyexr::tinyexr lightwire_warnings)

add_executable(lightwire-reference main.cpp)
target_link_libraries(lightwire-reference PRIVATE lightwire_reference CLI11::CLI11 TBB::tbb lightwire_warnings)

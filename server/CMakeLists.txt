find_package(TBB REQUIRED)

# Embree scene and light transport, shared by the server and the reference renderer.
add_library(lightwire_raytrace STATIC
  embree_scene.cpp
  instant_radiosity.cpp
  lighting_solver.cpp
)
target_link_libraries(lightwire_raytrace PUBLIC lightwire_shared embree TBB::tbb PRIVATE lightwire_warnings)

add_library(lightwire_server_core STATIC
  daemon.cpp
  light_state.cpp
  lighting_server.cpp
  metrics_server.cpp
  session.cpp
)
target_link_libraries(lightwire_server_core PUBLIC lightwire_raytrace lightwire_protocol Threads::Threads PRIVATE lightwire_warnings)

add_executable(lightwire-server main.cpp)
target_link_libraries(lightwire-server PRIVATE lightwire_server_core CLI11::CLI11 lightwire_warnings)
add_subdirectory(reference)

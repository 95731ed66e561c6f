add_library(lightwire_shared STATIC
  image.cpp
  light.cpp
  log.cpp
  scene.cpp
  scene_path.cpp
)
target_link_libraries(lightwire_shared
  PUBLIC glm::glm fmt::fmt
  PRIVATE lightwire_warnings TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json PkgConfig::STB)
# Cluster math and CPU light assignment (es3 clustered shading; threads for the assignment).
target_sources(lightwire_shared PRIVATE cluster.cpp cluster_assign.cpp cluster_heatmap.cpp worker_pool.cpp)
target_link_libraries(lightwire_shared PUBLIC Threads::Threads)
# Participating media: homogeneous medium and the closed-form airlight (thesis §3, Paper II).
target_sources(lightwire_shared PRIVATE medium.cpp airlight_table.cpp light_volume.cpp)

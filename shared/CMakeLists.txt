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

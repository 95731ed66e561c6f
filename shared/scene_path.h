#pragma once
// `--scene` takes a file or a scene name: "cornell" finds scenes/cornell/cornell.gltf beside the
// binaries (where the build puts generated scenes) or under the working directory.
#include <filesystem>
#include <string>

namespace lw {

// Returns the resolved path, or throws SceneError listing every place that was looked at.
std::filesystem::path resolveScenePath(const std::string& sceneOrName);

}  // namespace lw

#include "shared/scene_path.h"

#include <unistd.h>

#include <vector>

#include <fmt/format.h>

#include "shared/scene.h"

namespace lw {
namespace {

std::filesystem::path executableDir() {
    std::error_code ec;
    const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    return ec ? std::filesystem::current_path() : exe.parent_path();
}

}  // namespace

std::filesystem::path resolveScenePath(const std::string& sceneOrName) {
    std::error_code ec;
    const std::filesystem::path direct(sceneOrName);
    if (std::filesystem::is_regular_file(direct, ec)) return direct;
    if (sceneOrName.find('/') != std::string::npos || direct.has_extension())
        throw SceneError(fmt::format("{}: no such file", sceneOrName));
    const std::string file = sceneOrName + "/" + sceneOrName + ".gltf";
    const std::vector<std::filesystem::path> candidates = {executableDir() / "scenes" / file, std::filesystem::path("scenes") / file,
                                                           std::filesystem::path("build/scenes") / file};
    std::string tried;
    for (const auto& c : candidates) {
        if (std::filesystem::is_regular_file(c, ec)) return c;
        tried += (tried.empty() ? "" : ", ") + c.string();
    }
    throw SceneError(fmt::format("scene '{}' not found (looked at {})", sceneOrName, tried));
}

}  // namespace lw

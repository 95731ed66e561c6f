// Serialises a generated Scene as glTF 2.0 (text .gltf + external .bin, KHR_lights_punctual) and the
// lightwire sidecar (<name>.lightwire.json). Output is deterministic: same scene, same bytes.
#pragma once

#include <filesystem>
#include <string>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include "scenes/generator/scene_model.h"

namespace lightwire::scenegen {

// The rotation that turns a glTF node's local -Z (the forward axis of cameras, spot and directional
// lights) onto `forward`, keeping local +Y as close to `upHint` as possible. When `forward` is
// parallel to `upHint` another hint is used. The result is checked numerically (throws if the
// rotated -Z misses `forward`), so a sign slip cannot silently aim a light the wrong way.
glm::dquat orientationLookingAlong(const glm::dvec3& forward, const glm::dvec3& upHint = {0.0, 1.0, 0.0});

struct WrittenFiles {
    std::filesystem::path gltf, bin, sidecar;
};

// Writes DIR/<name>.gltf, DIR/<name>.bin and DIR/<name>.lightwire.json (creating DIR). Throws
// std::runtime_error with the failing path on I/O errors.
WrittenFiles writeScene(const Scene& scene, const std::filesystem::path& dir);

// One line: triangles, materials, lights by type, bounds.
std::string summarize(const Scene& scene);

}  // namespace lightwire::scenegen

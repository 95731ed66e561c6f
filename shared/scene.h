#pragma once
// The scene model every part works on: triangle meshes baked into world space, diffuse materials,
// primary lights, a camera, plus what glTF cannot say (the sidecar: light flags, animation, camera
// paths, medium). Loaded from glTF 2.0 + KHR_lights_punctual + `<name>.lightwire.json`.
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "shared/bounds.h"
#include "shared/light.h"
#include "shared/medium.h"

namespace lw {

// A user-caused loading problem. what() names the file and what was expected.
class SceneError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

struct Material {
    std::string name;
    glm::vec3 albedo{0.8f};    // diffuse reflectance, linear RGB in [0, 1]
    glm::vec3 emission{0.0f};  // emitted radiance [W/(m^2 sr)]
};

struct Mesh {
    std::string name;
    uint32_t material = 0;
    std::vector<glm::vec3> positions;  // world space
    std::vector<glm::vec3> normals;    // world space, unit length, one per position
    std::vector<uint32_t> indices;     // three per triangle
    size_t triangleCount() const { return indices.size() / 3; }
};

struct Camera {
    glm::vec3 position{0.0f, 1.0f, 4.0f};
    glm::vec3 target{0.0f, 1.0f, 0.0f};
    glm::vec3 up{0.0f, 1.0f, 0.0f};
    float yfovRadians = 0.7f;
    float nearMeters = 0.05f;
    float farMeters = 100.0f;

    glm::mat4 viewFromWorld() const;
    glm::mat4 clipFromView(float aspect) const;
};

struct CameraKey {
    float timeSeconds = 0.0f;
    glm::vec3 position{0.0f};
    glm::vec3 target{0.0f};
};

// A value of a light at a time, interpolated linearly between keys (sidecar "path" and "color").
struct LightKey {
    float timeSeconds = 0.0f;
    glm::vec3 value{0.0f};
};

// Motion of a primary light over time (sidecar "animation"). Absent parts leave the light as loaded.
struct LightAnimation {
    bool orbit = false;
    glm::vec3 orbitCenter{0.0f};
    float orbitRadius = 0.0f;
    float orbitPeriodSeconds = 0.0f;
    // "path": positions over time; replaces the orbit when both are given. Clamped at the ends, or
    // repeating with the last key's time as period when `pathLoop`.
    std::vector<LightKey> path;
    bool pathLoop = false;
    // "color": per-channel factors on the loaded intensity over time, clamped or looping.
    std::vector<LightKey> color;
    bool colorLoop = false;
    // "blink": on for blinkOnFraction of every blinkPeriodSeconds from blinkPhaseSeconds; off = 0 W.
    float blinkPeriodSeconds = 0.0f;
    float blinkOnFraction = 1.0f;
    float blinkPhaseSeconds = 0.0f;
    bool animated() const { return orbit || !path.empty() || !color.empty() || blinkPeriodSeconds > 0.0f; }
};

struct SceneLight {
    std::string name;
    Light light;
    bool castsIndirect = true;             // false: the server spends no VPLs on it
    bool castsVolumetricShadows = false;   // only meaningful with a medium
    LightAnimation animation;
};

struct Scene {
    std::string name;
    std::filesystem::path sourcePath;
    std::vector<Material> materials;
    std::vector<Mesh> meshes;
    std::vector<SceneLight> lights;
    Camera camera;
    std::map<std::string, std::vector<CameraKey>> cameraPaths;
    // Sidecar "medium": absent or null means no participating medium, and no volumetric pass runs.
    std::optional<Medium> medium;
    Bounds bounds;           // of all geometry
    uint64_t contentHash = 0;  // of geometry, materials and lights: client and server check they agree

    size_t triangleCount() const;
    // The light set at time `seconds` with animation applied; ids are the indices into `lights`.
    std::vector<Light> lightsAt(double seconds) const;
};

// Loads `path` (.gltf or .glb) and its sidecar `<stem>.lightwire.json` if present. Throws SceneError.
Scene loadScene(const std::filesystem::path& path);

// Camera at time `seconds` along a named path, interpolated linearly (clamped at the ends).
std::optional<Camera> cameraOnPath(const Scene& scene, const std::string& path, double seconds);

}  // namespace lw

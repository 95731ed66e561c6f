// The in-memory scene the generator builds and the writer serialises: named objects (one glTF mesh
// each), diffuse materials, KHR_lights_punctual lights, one camera and the lightwire sidecar data.
#pragma once

#include <deque>
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "scenes/generator/geometry.h"

namespace lightwire::scenegen {

struct Material {
    std::string name;
    glm::dvec3 albedo{0.73};    // linear RGB diffuse albedo -> baseColorFactor
    glm::dvec3 emissive{0.0};   // linear RGB -> emissiveFactor (only written when non-zero)
    bool doubleSided = false;   // cloth is seen from both sides
};

struct Object {
    std::string name;
    int material = 0;
    Mesh mesh;
};

enum class LightType { Point, Spot, Directional };

struct Light {
    std::string name;
    LightType type = LightType::Point;
    glm::dvec3 color{1.0};
    double intensity = 1.0;  // W/sr for point/spot, W/m^2 for directional
    double range = 10.0;     // metres; always written (lightwire requires a finite range)
    glm::dvec3 position{0.0};
    glm::dvec3 direction{0.0, -1.0, 0.0};  // spot/directional: where the light shines
    double innerConeAngle = 0.0;           // spot only, radians
    double outerConeAngle = 0.785398163397448;
    bool castsIndirect = true;
    bool castsVolumetricShadows = false;
};

struct Camera {
    glm::dvec3 position{0.0};
    glm::dvec3 target{0.0, 0.0, -1.0};
    glm::dvec3 up{0.0, 1.0, 0.0};
    double yfovDegrees = 40.0;
    double znear = 0.05;
    double zfar = 100.0;
};

// A light moving on a horizontal circle (about +Y) around `center`. The light's glTF node is placed
// at the t = 0 point, center + (radius, 0, 0).
struct OrbitAnimation {
    std::string light;
    glm::dvec3 center{0.0};
    double radius = 1.0;
    double periodSeconds = 10.0;
};

struct CameraKey {
    double time = 0.0;
    glm::dvec3 position{0.0};
    glm::dvec3 target{0.0};
};

struct CameraPath {
    std::string name;
    std::vector<CameraKey> keys;
};

// A homogeneous participating medium (sidecar "medium"): coefficients in 1/m per RGB channel.
struct Medium {
    glm::dvec3 absorption{0.0};
    glm::dvec3 scattering{0.0};
    double phaseG = 0.0;  // Henyey-Greenstein g; 0 = isotropic
};

struct Scene {
    std::string name;
    std::vector<Material> materials;
    // A deque so the Object& returned by addObject stays valid while more objects are added.
    std::deque<Object> objects;
    std::vector<Light> lights;
    Camera camera;
    std::vector<OrbitAnimation> animations;
    std::vector<CameraPath> cameraPaths;
    std::optional<Medium> medium;  // written as "medium": null when absent

    int addMaterial(const Material& m) {
        materials.push_back(m);
        return static_cast<int>(materials.size()) - 1;
    }
    Object& addObject(const std::string& objectName, int material) {
        objects.push_back(Object{objectName, material, {}});
        return objects.back();
    }
    std::size_t triangleCount() const {
        std::size_t n = 0;
        for (const Object& o : objects) n += o.mesh.triangleCount();
        return n;
    }
};

Scene buildCornell();
Scene buildAtrium();
Scene buildFog();

}  // namespace lightwire::scenegen

#include "shared/scene.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>

#include <fmt/format.h>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include "shared/log.h"

namespace lw {
namespace {

// The irradiance below which a light with no stated range is considered to end [W/m^2].
constexpr float kDefaultRangeThreshold = 1e-3f;

[[noreturn]] void fail(const std::filesystem::path& file, const std::string& what) {
    throw SceneError(fmt::format("{}: {}", file.string(), what));
}

uint64_t fnv1a(uint64_t hash, const void* data, size_t bytes) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < bytes; ++i) {
        hash ^= p[i];
        hash *= 1099511628211ull;
    }
    return hash;
}

bool finite(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

// Reads accessor `index` as `components` floats per element, checking every offset against the
// buffer: a malformed file must give an error naming it, never read out of bounds.
class AccessorReader {
public:
    AccessorReader(const tinygltf::Model& model, const std::filesystem::path& file) : model_(model), file_(file) {}

    std::vector<float> floats(int index, int type, const char* what) const {
        const auto& acc = accessor(index, what);
        if (acc.type != type) fail(file_, fmt::format("accessor {} ({}) has type {}, expected {}", index, what, acc.type, type));
        if (acc.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT)
            fail(file_, fmt::format("accessor {} ({}) must hold floats (componentType 5126), has {}", index, what,
                                    acc.componentType));
        const int components = tinygltf::GetNumComponentsInType(static_cast<uint32_t>(acc.type));
        const auto [base, stride] = span(acc, index, what, sizeof(float) * components);
        std::vector<float> out(acc.count * components);
        for (size_t i = 0; i < acc.count; ++i) std::memcpy(&out[i * components], base + i * stride, sizeof(float) * components);
        return out;
    }

    std::vector<uint32_t> indices(int index, size_t vertexCount) const {
        const auto& acc = accessor(index, "indices");
        if (acc.type != TINYGLTF_TYPE_SCALAR) fail(file_, fmt::format("index accessor {} must be SCALAR", index));
        size_t size = 0;
        switch (acc.componentType) {
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: size = 1; break;
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: size = 2; break;
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: size = 4; break;
            default: fail(file_, fmt::format("index accessor {} has componentType {}, expected 5121, 5123 or 5125", index, acc.componentType));
        }
        const auto [base, stride] = span(acc, index, "indices", size);
        std::vector<uint32_t> out(acc.count);
        for (size_t i = 0; i < acc.count; ++i) {
            uint32_t v = 0;
            std::memcpy(&v, base + i * stride, size);  // little-endian host, as glTF
            if (v >= vertexCount)
                fail(file_, fmt::format("index accessor {} element {} is {}, but the primitive has {} vertices", index, i, v, vertexCount));
            out[i] = v;
        }
        return out;
    }

private:
    const tinygltf::Accessor& accessor(int index, const char* what) const {
        if (index < 0 || static_cast<size_t>(index) >= model_.accessors.size())
            fail(file_, fmt::format("{} refers to accessor {}, but the file has {}", what, index, model_.accessors.size()));
        const auto& acc = model_.accessors[index];
        if (acc.sparse.isSparse) fail(file_, fmt::format("accessor {} ({}) is sparse, which lightwire does not support", index, what));
        return acc;
    }

    std::pair<const unsigned char*, size_t> span(const tinygltf::Accessor& acc, int index, const char* what, size_t elementBytes) const {
        if (acc.bufferView < 0 || static_cast<size_t>(acc.bufferView) >= model_.bufferViews.size())
            fail(file_, fmt::format("accessor {} ({}) has no valid bufferView", index, what));
        const auto& view = model_.bufferViews[acc.bufferView];
        if (view.buffer < 0 || static_cast<size_t>(view.buffer) >= model_.buffers.size())
            fail(file_, fmt::format("bufferView {} refers to missing buffer {}", acc.bufferView, view.buffer));
        const auto& buffer = model_.buffers[view.buffer];
        const size_t stride = view.byteStride ? view.byteStride : elementBytes;
        const size_t begin = view.byteOffset + acc.byteOffset;
        const size_t needed = acc.count == 0 ? 0 : stride * (acc.count - 1) + elementBytes;
        if (acc.byteOffset + needed > view.byteLength || begin + needed > buffer.data.size())
            fail(file_, fmt::format("accessor {} ({}) needs {} bytes from offset {}, but buffer {} holds {}", index, what, needed,
                                    begin, view.buffer, buffer.data.size()));
        return {buffer.data.data() + begin, stride};
    }

    const tinygltf::Model& model_;
    const std::filesystem::path& file_;
};

glm::mat4 localTransform(const tinygltf::Node& node) {
    if (node.matrix.size() == 16) return glm::make_mat4(node.matrix.data());
    glm::mat4 m(1.0f);
    if (node.translation.size() == 3) m = glm::translate(m, glm::vec3(node.translation[0], node.translation[1], node.translation[2]));
    if (node.rotation.size() == 4) {
        // glTF stores quaternions as (x, y, z, w); glm's constructor takes (w, x, y, z).
        const glm::quat q(float(node.rotation[3]), float(node.rotation[0]), float(node.rotation[1]), float(node.rotation[2]));
        m *= glm::mat4_cast(glm::normalize(q));
    }
    if (node.scale.size() == 3) m = glm::scale(m, glm::vec3(node.scale[0], node.scale[1], node.scale[2]));
    return m;
}

glm::vec3 readVec3(const nlohmann::json& j, const std::filesystem::path& file, const char* key) {
    if (!j.is_array() || j.size() != 3 || !j[0].is_number() || !j[1].is_number() || !j[2].is_number())
        fail(file, fmt::format("\"{}\" must be an array of 3 numbers", key));
    return {j[0].get<float>(), j[1].get<float>(), j[2].get<float>()};
}

class GltfLoader {
public:
    GltfLoader(const tinygltf::Model& model, const std::filesystem::path& file, Scene& scene)
        : model_(model), file_(file), scene_(scene), reader_(model, file) {}

    void load() {
        for (const auto& m : model_.materials) {
            Material mat;
            mat.name = m.name;
            const auto& bc = m.pbrMetallicRoughness.baseColorFactor;
            if (bc.size() >= 3) mat.albedo = glm::clamp(glm::vec3(bc[0], bc[1], bc[2]), 0.0f, 1.0f);
            if (m.emissiveFactor.size() == 3) mat.emission = glm::vec3(m.emissiveFactor[0], m.emissiveFactor[1], m.emissiveFactor[2]);
            if (m.pbrMetallicRoughness.baseColorTexture.index >= 0)
                log::warn("{}: material '{}' has a base colour texture; lightwire uses its baseColorFactor only", file_.string(), m.name);
            if (!finite(mat.albedo) || !finite(mat.emission)) fail(file_, fmt::format("material '{}' has a non-finite factor", m.name));
            scene_.materials.push_back(mat);
        }
        defaultMaterial_ = static_cast<uint32_t>(scene_.materials.size());
        scene_.materials.push_back(Material{"default", glm::vec3(0.8f), glm::vec3(0.0f)});

        std::vector<int> roots;
        const int sceneIndex = model_.defaultScene >= 0 ? model_.defaultScene : (model_.scenes.empty() ? -1 : 0);
        if (sceneIndex >= 0) {
            if (static_cast<size_t>(sceneIndex) >= model_.scenes.size()) fail(file_, fmt::format("default scene {} does not exist", sceneIndex));
            roots = model_.scenes[sceneIndex].nodes;
        } else {
            for (size_t i = 0; i < model_.nodes.size(); ++i) roots.push_back(static_cast<int>(i));
        }
        visited_.assign(model_.nodes.size(), false);
        for (int root : roots) visit(root, glm::mat4(1.0f), 0);
    }

private:
    void visit(int index, const glm::mat4& parent, int depth) {
        if (index < 0 || static_cast<size_t>(index) >= model_.nodes.size())
            fail(file_, fmt::format("node {} does not exist (the file has {})", index, model_.nodes.size()));
        if (visited_[index] || depth > 256) fail(file_, fmt::format("node {} is reached twice: the node graph has a cycle", index));
        visited_[index] = true;
        const auto& node = model_.nodes[index];
        const glm::mat4 worldFromNode = parent * localTransform(node);
        if (node.mesh >= 0) addMesh(node, worldFromNode);
        if (auto it = node.extensions.find("KHR_lights_punctual"); it != node.extensions.end()) addLight(it->second, node, worldFromNode);
        if (node.camera >= 0) addCamera(node, worldFromNode);
        for (int child : node.children) visit(child, worldFromNode, depth + 1);
    }

    void addMesh(const tinygltf::Node& node, const glm::mat4& worldFromNode) {
        if (static_cast<size_t>(node.mesh) >= model_.meshes.size())
            fail(file_, fmt::format("node '{}' refers to mesh {}, but the file has {}", node.name, node.mesh, model_.meshes.size()));
        const auto& gm = model_.meshes[node.mesh];
        const glm::mat3 normalFromNode = glm::transpose(glm::inverse(glm::mat3(worldFromNode)));
        for (const auto& prim : gm.primitives) {
            if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != -1)
                fail(file_, fmt::format("mesh '{}' has a primitive of mode {}; lightwire supports triangles (mode 4) only", gm.name, prim.mode));
            auto pos = prim.attributes.find("POSITION");
            if (pos == prim.attributes.end()) fail(file_, fmt::format("mesh '{}' has a primitive without POSITION", gm.name));
            Mesh mesh;
            mesh.name = gm.name;
            if (prim.material >= 0 && static_cast<size_t>(prim.material) >= model_.materials.size())
                fail(file_, fmt::format("mesh '{}' refers to material {}, but the file has {}", gm.name, prim.material, model_.materials.size()));
            mesh.material = prim.material >= 0 ? static_cast<uint32_t>(prim.material) : defaultMaterial_;
            const auto p = reader_.floats(pos->second, TINYGLTF_TYPE_VEC3, "POSITION");
            const size_t n = p.size() / 3;
            mesh.positions.resize(n);
            for (size_t i = 0; i < n; ++i) {
                mesh.positions[i] = glm::vec3(worldFromNode * glm::vec4(p[3 * i], p[3 * i + 1], p[3 * i + 2], 1.0f));
                if (!finite(mesh.positions[i])) fail(file_, fmt::format("mesh '{}' has a non-finite position at vertex {}", gm.name, i));
            }
            if (prim.indices >= 0) {
                mesh.indices = reader_.indices(prim.indices, n);
            } else {
                mesh.indices.resize(n);
                for (size_t i = 0; i < n; ++i) mesh.indices[i] = static_cast<uint32_t>(i);
            }
            if (mesh.indices.size() % 3 != 0)
                fail(file_, fmt::format("mesh '{}' has {} indices, not a multiple of 3", gm.name, mesh.indices.size()));
            if (auto nrm = prim.attributes.find("NORMAL"); nrm != prim.attributes.end()) {
                const auto nv = reader_.floats(nrm->second, TINYGLTF_TYPE_VEC3, "NORMAL");
                if (nv.size() != p.size()) fail(file_, fmt::format("mesh '{}' has {} normals for {} positions", gm.name, nv.size() / 3, n));
                mesh.normals.resize(n);
                for (size_t i = 0; i < n; ++i) {
                    const glm::vec3 wn = normalFromNode * glm::vec3(nv[3 * i], nv[3 * i + 1], nv[3 * i + 2]);
                    const float len = glm::length(wn);
                    mesh.normals[i] = (std::isfinite(len) && len > 0.0f) ? wn / len : glm::vec3(0.0f, 1.0f, 0.0f);
                }
            } else {
                computeNormals(mesh);
            }
            for (const auto& v : mesh.positions) scene_.bounds.extend(v);
            scene_.meshes.push_back(std::move(mesh));
        }
    }

    // Area-weighted vertex normals for files that omit NORMAL; degenerate triangles add nothing.
    static void computeNormals(Mesh& mesh) {
        mesh.normals.assign(mesh.positions.size(), glm::vec3(0.0f));
        for (size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
            const uint32_t a = mesh.indices[t], b = mesh.indices[t + 1], c = mesh.indices[t + 2];
            const glm::vec3 fn = glm::cross(mesh.positions[b] - mesh.positions[a], mesh.positions[c] - mesh.positions[a]);
            mesh.normals[a] += fn;
            mesh.normals[b] += fn;
            mesh.normals[c] += fn;
        }
        for (auto& nrm : mesh.normals) {
            const float len = glm::length(nrm);
            nrm = len > 0.0f ? nrm / len : glm::vec3(0.0f, 1.0f, 0.0f);
        }
    }

    void addLight(const tinygltf::Value& ext, const tinygltf::Node& node, const glm::mat4& worldFromNode) {
        if (!ext.Has("light") || !ext.Get("light").IsNumber())
            fail(file_, fmt::format("node '{}' has KHR_lights_punctual without a \"light\" index", node.name));
        const int index = ext.Get("light").GetNumberAsInt();
        if (index < 0 || static_cast<size_t>(index) >= model_.lights.size())
            fail(file_, fmt::format("node '{}' refers to light {}, but the file has {}", node.name, index, model_.lights.size()));
        const auto& gl = model_.lights[index];
        SceneLight sl;
        sl.name = gl.name.empty() ? fmt::format("light{}", index) : gl.name;
        Light& light = sl.light;
        if (gl.type == "point") light.type = LightType::Point;
        else if (gl.type == "spot") light.type = LightType::Spot;
        else if (gl.type == "directional") light.type = LightType::Directional;
        else fail(file_, fmt::format("light '{}' has type \"{}\"; expected point, spot or directional", sl.name, gl.type));
        glm::vec3 color(1.0f);
        if (gl.color.size() == 3) color = glm::vec3(gl.color[0], gl.color[1], gl.color[2]);
        light.intensity = color * static_cast<float>(gl.intensity);
        if (!finite(light.intensity) || glm::any(glm::lessThan(light.intensity, glm::vec3(0.0f))))
            fail(file_, fmt::format("light '{}' has a negative or non-finite intensity", sl.name));
        light.position = glm::vec3(worldFromNode * glm::vec4(0, 0, 0, 1));
        const glm::vec3 axis = glm::mat3(worldFromNode) * glm::vec3(0, 0, -1);  // lights point along local -Z
        light.direction = glm::length(axis) > 0.0f ? glm::normalize(axis) : glm::vec3(0, 0, -1);
        if (light.type == LightType::Spot) {
            const double inner = std::clamp(gl.spot.innerConeAngle, 0.0, M_PI / 2);
            const double outer = std::clamp(gl.spot.outerConeAngle, inner, M_PI / 2);
            light.cosInner = static_cast<float>(std::cos(inner));
            light.cosOuter = static_cast<float>(std::cos(outer));
        }
        if (gl.range > 0.0) {
            light.rangeMeters = static_cast<float>(gl.range);
        } else if (light.isLocal()) {
            // glTF's "no range" means infinite; every lightwire light needs a finite one.
            light.rangeMeters = std::max(rangeForThreshold(light.intensity, kDefaultRangeThreshold), 1e-3f);
            log::warn("{}: light '{}' has no range; using {:.3g} m, where its irradiance falls to {} W/m^2", file_.string(),
                      sl.name, light.rangeMeters, kDefaultRangeThreshold);
        }
        light.id = static_cast<uint32_t>(scene_.lights.size());
        scene_.lights.push_back(sl);
    }

    void addCamera(const tinygltf::Node& node, const glm::mat4& worldFromNode) {
        if (static_cast<size_t>(node.camera) >= model_.cameras.size())
            fail(file_, fmt::format("node '{}' refers to camera {}, but the file has {}", node.name, node.camera, model_.cameras.size()));
        if (haveCamera_) return;  // the first camera is the scene's camera
        haveCamera_ = true;
        const auto& gc = model_.cameras[node.camera];
        Camera& cam = scene_.camera;
        cam.position = glm::vec3(worldFromNode * glm::vec4(0, 0, 0, 1));
        cam.target = cam.position + glm::normalize(glm::mat3(worldFromNode) * glm::vec3(0, 0, -1));
        cam.up = glm::normalize(glm::mat3(worldFromNode) * glm::vec3(0, 1, 0));
        if (gc.type == "perspective") {
            cam.yfovRadians = static_cast<float>(gc.perspective.yfov);
            cam.nearMeters = static_cast<float>(gc.perspective.znear);
            if (gc.perspective.zfar > 0) cam.farMeters = static_cast<float>(gc.perspective.zfar);
        }
    }

    const tinygltf::Model& model_;
    const std::filesystem::path& file_;
    Scene& scene_;
    AccessorReader reader_;
    std::vector<bool> visited_;
    uint32_t defaultMaterial_ = 0;
    bool haveCamera_ = false;
};

void loadSidecar(const std::filesystem::path& file, Scene& scene) {
    std::ifstream in(file);
    if (!in) fail(file, "cannot be opened");
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception& e) {
        fail(file, fmt::format("is not valid JSON: {}", e.what()));
    }
    try {
        if (!j.is_object() || !j.contains("lightwire")) fail(file, "expected an object with \"lightwire\": 1");
        if (j["lightwire"] != 1) fail(file, fmt::format("has sidecar version {}, this lightwire reads version 1", j["lightwire"].dump()));
        if (j.contains("camera") && !j["camera"].is_null()) {
            const auto& c = j["camera"];
            Camera& cam = scene.camera;
            if (c.contains("position")) cam.position = readVec3(c["position"], file, "camera.position");
            if (c.contains("target")) cam.target = readVec3(c["target"], file, "camera.target");
            if (c.contains("up")) cam.up = readVec3(c["up"], file, "camera.up");
            if (c.contains("yfovDegrees")) cam.yfovRadians = glm::radians(c["yfovDegrees"].get<float>());
            if (c.contains("near")) cam.nearMeters = c["near"].get<float>();
            if (c.contains("far")) cam.farMeters = c["far"].get<float>();
            if (!(cam.yfovRadians > 0.0f && cam.yfovRadians < 3.1f)) fail(file, "camera.yfovDegrees must lie in (0, 178)");
            if (!(cam.nearMeters > 0.0f && cam.farMeters > cam.nearMeters)) fail(file, "camera needs 0 < near < far");
        }
        auto findLight = [&](const std::string& name, const char* section) -> SceneLight& {
            for (auto& l : scene.lights)
                if (l.name == name) return l;
            fail(file, fmt::format("{} names light '{}', which the glTF file does not have", section, name));
        };
        if (j.contains("lights") && j["lights"].is_object()) {
            for (const auto& [name, v] : j["lights"].items()) {
                SceneLight& l = findLight(name, "\"lights\"");
                l.castsIndirect = v.value("castsIndirect", true);
                l.castsVolumetricShadows = v.value("castsVolumetricShadows", false);
            }
        }
        if (j.contains("animation") && j["animation"].is_object()) {
            for (const auto& [name, v] : j["animation"].items()) {
                SceneLight& l = findLight(name, "\"animation\"");
                if (v.contains("orbit")) {
                    const auto& o = v["orbit"];
                    l.animation.orbit = true;
                    l.animation.orbitCenter = readVec3(o.at("center"), file, "orbit.center");
                    l.animation.orbitRadius = o.at("radius").get<float>();
                    l.animation.orbitPeriodSeconds = o.at("periodSeconds").get<float>();
                    if (!(l.animation.orbitPeriodSeconds > 0.0f)) fail(file, fmt::format("orbit of '{}' needs periodSeconds > 0", name));
                }
                auto readKeys = [&](const char* section, const char* field, std::vector<LightKey>& keys, bool& loop) {
                    if (!v.contains(section)) return;
                    const auto& o = v[section];
                    loop = o.value("loop", false);
                    for (const auto& k : o.at("keys")) {
                        const LightKey key{k.at("time").get<float>(), readVec3(k.at(field), file, field)};
                        if (!std::isfinite(key.timeSeconds) || !finite(key.value))
                            fail(file, fmt::format("{} of '{}' has a non-finite key", section, name));
                        keys.push_back(key);
                    }
                    if (keys.empty()) fail(file, fmt::format("{} of '{}' needs at least one key", section, name));
                    std::sort(keys.begin(), keys.end(), [](const LightKey& a, const LightKey& b) { return a.timeSeconds < b.timeSeconds; });
                };
                readKeys("path", "position", l.animation.path, l.animation.pathLoop);
                readKeys("color", "color", l.animation.color, l.animation.colorLoop);
                if (v.contains("blink")) {
                    const auto& b = v["blink"];
                    l.animation.blinkPeriodSeconds = b.at("periodSeconds").get<float>();
                    l.animation.blinkOnFraction = b.value("onFraction", 0.5f);
                    l.animation.blinkPhaseSeconds = b.value("phaseSeconds", 0.0f);
                    if (!(l.animation.blinkPeriodSeconds > 0.0f) || !(l.animation.blinkOnFraction >= 0.0f && l.animation.blinkOnFraction <= 1.0f))
                        fail(file, fmt::format("blink of '{}' needs periodSeconds > 0 and onFraction in [0, 1]", name));
                }
            }
        }
        if (j.contains("medium") && !j["medium"].is_null()) {
            // Homogeneous medium (thesis §3): {"absorption": [r,g,b], "scattering": [r,g,b], "phase": {"g": 0}}.
            const auto& m = j["medium"];
            if (!m.is_object()) fail(file, "\"medium\" must be null or an object with \"absorption\" and \"scattering\"");
            Medium medium;
            if (!m.contains("absorption") || !m.contains("scattering"))
                fail(file, "\"medium\" needs both \"absorption\" and \"scattering\" ([r, g, b] in 1/m)");
            medium.absorption = readVec3(m["absorption"], file, "medium.absorption");
            medium.scattering = readVec3(m["scattering"], file, "medium.scattering");
            if (m.contains("phase")) {
                const auto& ph = m["phase"];
                if (!ph.is_object() || (ph.contains("g") && !ph["g"].is_number()))
                    fail(file, "\"medium.phase\" must be an object {\"g\": number}");
                medium.phaseG = ph.value("g", 0.0f);
            }
            if (const std::string bad = validateMedium(medium); !bad.empty()) fail(file, "medium." + bad);
            scene.medium = medium;
        }
        if (j.contains("cameraPaths") && j["cameraPaths"].is_object()) {
            for (const auto& [name, keys] : j["cameraPaths"].items()) {
                auto& path = scene.cameraPaths[name];
                for (const auto& k : keys) {
                    path.push_back(CameraKey{k.at("time").get<float>(), readVec3(k.at("position"), file, "position"),
                                             readVec3(k.at("target"), file, "target")});
                }
                std::sort(path.begin(), path.end(), [](const CameraKey& a, const CameraKey& b) { return a.timeSeconds < b.timeSeconds; });
            }
        }
    } catch (const nlohmann::json::exception& e) {
        fail(file, fmt::format("has a field of the wrong kind: {}", e.what()));
    }
}

uint64_t hashScene(const Scene& scene) {
    uint64_t h = 14695981039346656037ull;
    for (const auto& m : scene.meshes) {
        h = fnv1a(h, m.positions.data(), m.positions.size() * sizeof(glm::vec3));
        h = fnv1a(h, m.indices.data(), m.indices.size() * sizeof(uint32_t));
        h = fnv1a(h, &m.material, sizeof(m.material));
    }
    for (const auto& mat : scene.materials) h = fnv1a(h, &mat.albedo, sizeof(mat.albedo));
    for (const auto& l : scene.lights) h = fnv1a(h, &l.light, sizeof(l.light));
    return h;
}

}  // namespace

glm::mat4 Camera::viewFromWorld() const { return glm::lookAt(position, target, up); }

glm::mat4 Camera::clipFromView(float aspect) const { return glm::perspective(yfovRadians, aspect, nearMeters, farMeters); }

size_t Scene::triangleCount() const {
    size_t n = 0;
    for (const auto& m : meshes) n += m.triangleCount();
    return n;
}

namespace {

// Linear interpolation of keys sorted by time; clamped at the ends, or repeating when `loop`.
glm::vec3 sampleKeys(const std::vector<LightKey>& keys, bool loop, double seconds) {
    if (keys.size() == 1) return keys[0].value;
    const double period = keys.back().timeSeconds;
    if (loop && period > 0.0) seconds = seconds - period * std::floor(seconds / period);
    if (seconds <= keys.front().timeSeconds) return keys.front().value;
    for (size_t i = 1; i < keys.size(); ++i) {
        if (seconds <= keys[i].timeSeconds) {
            const double span = keys[i].timeSeconds - keys[i - 1].timeSeconds;
            const float t = span > 0.0 ? static_cast<float>((seconds - keys[i - 1].timeSeconds) / span) : 1.0f;
            return glm::mix(keys[i - 1].value, keys[i].value, t);
        }
    }
    return keys.back().value;
}

}  // namespace

std::vector<Light> Scene::lightsAt(double seconds) const {
    std::vector<Light> out;
    out.reserve(lights.size());
    for (const auto& sl : lights) {
        Light l = sl.light;
        const LightAnimation& a = sl.animation;
        if (!a.path.empty()) {
            l.position = sampleKeys(a.path, a.pathLoop, seconds);
        } else if (a.orbit) {
            const double phase = 2.0 * M_PI * seconds / a.orbitPeriodSeconds;
            l.position = a.orbitCenter + a.orbitRadius * glm::vec3(std::cos(phase), 0.0f, std::sin(phase));
        }
        if (!a.color.empty()) l.intensity *= glm::max(sampleKeys(a.color, a.colorLoop, seconds), glm::vec3(0.0f));
        if (a.blinkPeriodSeconds > 0.0f) {
            const double local = seconds - a.blinkPhaseSeconds;
            const double phase = local / a.blinkPeriodSeconds - std::floor(local / a.blinkPeriodSeconds);
            if (phase >= a.blinkOnFraction) l.intensity = glm::vec3(0.0f);
        }
        out.push_back(l);
    }
    return out;
}

Scene loadScene(const std::filesystem::path& path) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) fail(path, "no such file");
    tinygltf::Model model;
    tinygltf::TinyGLTF gltf;
    std::string err, warn;
    const std::string ext = path.extension().string();
    bool ok = false;
    if (ext == ".gltf") ok = gltf.LoadASCIIFromFile(&model, &err, &warn, path.string());
    else if (ext == ".glb") ok = gltf.LoadBinaryFromFile(&model, &err, &warn, path.string());
    else fail(path, "expected a .gltf or .glb file");
    if (!warn.empty()) log::warn("{}: {}", path.string(), warn);
    if (!ok) fail(path, fmt::format("is not a valid glTF 2.0 file: {}", err.empty() ? "unknown error" : err));
    for (const auto& required : model.extensionsRequired) {
        if (required != "KHR_lights_punctual")
            fail(path, fmt::format("requires extension {}, which lightwire does not support", required));
    }

    Scene scene;
    scene.name = path.stem().string();
    scene.sourcePath = path;
    GltfLoader(model, path, scene).load();
    if (scene.triangleCount() == 0) fail(path, "holds no triangles");

    std::filesystem::path sidecar = path;
    sidecar.replace_extension(".lightwire.json");
    if (std::filesystem::exists(sidecar, ec)) loadSidecar(sidecar, scene);
    scene.contentHash = hashScene(scene);
    return scene;
}

std::optional<Camera> cameraOnPath(const Scene& scene, const std::string& path, double seconds) {
    auto it = scene.cameraPaths.find(path);
    if (it == scene.cameraPaths.end() || it->second.empty()) return std::nullopt;
    const auto& keys = it->second;
    Camera cam = scene.camera;
    if (seconds <= keys.front().timeSeconds || keys.size() == 1) {
        cam.position = keys.front().position;
        cam.target = keys.front().target;
        return cam;
    }
    for (size_t i = 1; i < keys.size(); ++i) {
        if (seconds <= keys[i].timeSeconds) {
            const float t = static_cast<float>((seconds - keys[i - 1].timeSeconds) /
                                               std::max(1e-6f, keys[i].timeSeconds - keys[i - 1].timeSeconds));
            cam.position = glm::mix(keys[i - 1].position, keys[i].position, t);
            cam.target = glm::mix(keys[i - 1].target, keys[i].target, t);
            return cam;
        }
    }
    cam.position = keys.back().position;
    cam.target = keys.back().target;
    return cam;
}

}  // namespace lw

#include "scenes/generator/gltf_writer.h"

#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

namespace lightwire::scenegen {

namespace {

// ordered_json keeps keys in insertion order, so the files read naturally (asset first) and are
// still byte-stable.
using Json = nlohmann::ordered_json;

static_assert(std::endian::native == std::endian::little, "the .bin is written in native byte order; glTF wants little-endian");

constexpr int kFloat = 5126;         // GL_FLOAT
constexpr int kUnsignedInt = 5125;   // GL_UNSIGNED_INT
constexpr int kArrayBuffer = 34962;  // GL_ARRAY_BUFFER
constexpr int kElementArrayBuffer = 34963;

// Scalars we compute (angles, quaternions, colours) are rounded to 1e-9 before they are written, so
// a last-bit difference in sin/cos between C libraries cannot change the text, and -0 prints as 0.
double clean(double v) {
    const double r = std::round(v * 1e9) / 1e9;
    return r == 0.0 ? 0.0 : r;
}

Json vec(const glm::dvec3& v) { return Json::array({clean(v.x), clean(v.y), clean(v.z)}); }

const char* typeName(LightType t) {
    switch (t) {
        case LightType::Point: return "point";
        case LightType::Spot: return "spot";
        case LightType::Directional: return "directional";
    }
    return "point";
}

template <typename T>
void appendBytes(std::vector<unsigned char>& out, const std::vector<T>& data) {
    const std::size_t bytes = data.size() * sizeof(T);
    const std::size_t at = out.size();
    out.resize(at + bytes);
    if (bytes != 0) {
        std::memcpy(out.data() + at, data.data(), bytes);
    }
}

void writeFile(const std::filesystem::path& path, const void* data, std::size_t size) {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    if (!f) {
        throw std::runtime_error("cannot open " + path.string() + " for writing");
    }
    f.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
    f.close();
    if (!f) {
        throw std::runtime_error("failed writing " + path.string());
    }
}

void writeJson(const std::filesystem::path& path, const Json& j) {
    const std::string text = j.dump(2) + "\n";
    writeFile(path, text.data(), text.size());
}

Json quatJson(const glm::dquat& q) {
    // glTF stores rotations as [x, y, z, w]; glm's storage order is an implementation detail, so
    // spell the components out.
    return Json::array({clean(q.x), clean(q.y), clean(q.z), clean(q.w)});
}

Json buildGltf(const Scene& scene, const std::string& binName, std::vector<unsigned char>& bin) {
    Json gltf;
    gltf["asset"] = {{"version", "2.0"}, {"generator", "lightwire-scenegen"}};
    gltf["extensionsUsed"] = Json::array({"KHR_lights_punctual"});
    gltf["scene"] = 0;

    Json materials = Json::array();
    for (const Material& m : scene.materials) {
        Json jm;
        jm["name"] = m.name;
        jm["pbrMetallicRoughness"] = {
            {"baseColorFactor", Json::array({clean(m.albedo.x), clean(m.albedo.y), clean(m.albedo.z), 1.0})},
            {"metallicFactor", 0.0},
            {"roughnessFactor", 1.0}};
        if (m.emissive != glm::dvec3(0.0)) {
            jm["emissiveFactor"] = vec(m.emissive);
        }
        if (m.doubleSided) {
            jm["doubleSided"] = true;
        }
        materials.push_back(jm);
    }

    Json bufferViews = Json::array();
    Json accessors = Json::array();
    Json meshes = Json::array();
    Json nodes = Json::array();
    auto addView = [&](std::size_t offset, std::size_t length, int target) {
        bufferViews.push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", length}, {"target", target}});
        return bufferViews.size() - 1;
    };

    for (const Object& o : scene.objects) {
        const Mesh& m = o.mesh;
        if (m.indices.empty()) {
            throw std::logic_error("object '" + o.name + "' has no triangles");
        }
        if (o.material < 0 || static_cast<std::size_t>(o.material) >= scene.materials.size()) {
            throw std::logic_error("object '" + o.name + "' has no valid material");
        }
        // Every section is a multiple of 4 bytes, so all views stay 4-byte aligned as glTF requires.
        const std::size_t posOffset = bin.size();
        appendBytes(bin, m.positions);
        const std::size_t nrmOffset = bin.size();
        appendBytes(bin, m.normals);
        const std::size_t idxOffset = bin.size();
        appendBytes(bin, m.indices);

        glm::vec3 lo(std::numeric_limits<float>::max());
        glm::vec3 hi(std::numeric_limits<float>::lowest());
        for (const glm::vec3& p : m.positions) {
            lo = glm::min(lo, p);
            hi = glm::max(hi, p);
        }
        // min/max must be the exact float values stored, so they are not rounded.
        const std::size_t posView = addView(posOffset, nrmOffset - posOffset, kArrayBuffer);
        accessors.push_back({{"bufferView", posView},
                             {"componentType", kFloat},
                             {"count", m.positions.size()},
                             {"type", "VEC3"},
                             {"min", Json::array({lo.x, lo.y, lo.z})},
                             {"max", Json::array({hi.x, hi.y, hi.z})}});
        const std::size_t posAccessor = accessors.size() - 1;
        const std::size_t nrmView = addView(nrmOffset, idxOffset - nrmOffset, kArrayBuffer);
        accessors.push_back({{"bufferView", nrmView}, {"componentType", kFloat}, {"count", m.normals.size()}, {"type", "VEC3"}});
        const std::size_t nrmAccessor = accessors.size() - 1;
        const std::size_t idxView = addView(idxOffset, bin.size() - idxOffset, kElementArrayBuffer);
        accessors.push_back({{"bufferView", idxView}, {"componentType", kUnsignedInt}, {"count", m.indices.size()}, {"type", "SCALAR"}});
        const std::size_t idxAccessor = accessors.size() - 1;

        Json primitive = {{"attributes", {{"POSITION", posAccessor}, {"NORMAL", nrmAccessor}}},
                          {"indices", idxAccessor},
                          {"material", o.material},
                          {"mode", 4}};
        meshes.push_back({{"name", o.name}, {"primitives", Json::array({primitive})}});
        nodes.push_back({{"name", o.name}, {"mesh", meshes.size() - 1}});
    }

    Json lights = Json::array();
    for (const Light& l : scene.lights) {
        Json jl;
        jl["name"] = l.name;
        jl["type"] = typeName(l.type);
        jl["color"] = vec(l.color);
        jl["intensity"] = clean(l.intensity);
        jl["range"] = clean(l.range);
        if (l.type == LightType::Spot) {
            jl["spot"] = {{"innerConeAngle", clean(l.innerConeAngle)}, {"outerConeAngle", clean(l.outerConeAngle)}};
        }
        lights.push_back(jl);

        Json node;
        node["name"] = l.name;
        node["translation"] = vec(l.position);
        if (l.type != LightType::Point) {
            node["rotation"] = quatJson(orientationLookingAlong(l.direction));
        }
        node["extensions"] = {{"KHR_lights_punctual", {{"light", lights.size() - 1}}}};
        nodes.push_back(node);
    }

    const Camera& c = scene.camera;
    Json cameras = Json::array({{{"name", "camera"},
                                 {"type", "perspective"},
                                 {"perspective",
                                  {{"aspectRatio", 1.0},
                                   {"yfov", clean(glm::radians(c.yfovDegrees))},
                                   {"znear", clean(c.znear)},
                                   {"zfar", clean(c.zfar)}}}}});
    nodes.push_back({{"name", "camera"},
                     {"camera", 0},
                     {"translation", vec(c.position)},
                     {"rotation", quatJson(orientationLookingAlong(c.target - c.position, c.up))}});

    Json sceneNodes = Json::array();
    for (std::size_t i = 0; i < nodes.size(); ++i) {
        sceneNodes.push_back(i);
    }
    gltf["scenes"] = Json::array({{{"name", scene.name}, {"nodes", sceneNodes}}});
    gltf["nodes"] = nodes;
    gltf["meshes"] = meshes;
    gltf["materials"] = materials;
    gltf["cameras"] = cameras;
    gltf["accessors"] = accessors;
    gltf["bufferViews"] = bufferViews;
    gltf["buffers"] = Json::array({{{"uri", binName}, {"byteLength", bin.size()}}});
    gltf["extensions"] = {{"KHR_lights_punctual", {{"lights", lights}}}};
    return gltf;
}

Json buildSidecar(const Scene& scene) {
    Json j;
    j["lightwire"] = 1;
    const Camera& c = scene.camera;
    j["camera"] = {{"position", vec(c.position)},
                   {"target", vec(c.target)},
                   {"up", vec(c.up)},
                   {"yfovDegrees", clean(c.yfovDegrees)},
                   {"near", clean(c.znear)},
                   {"far", clean(c.zfar)}};
    Json lights = Json::object();
    for (const Light& l : scene.lights) {
        lights[l.name] = {{"castsIndirect", l.castsIndirect}, {"castsVolumetricShadows", l.castsVolumetricShadows}};
    }
    j["lights"] = lights;
    Json animation = Json::object();
    for (const OrbitAnimation& a : scene.animations) {
        animation[a.light] = {{"orbit", {{"center", vec(a.center)}, {"radius", clean(a.radius)}, {"periodSeconds", clean(a.periodSeconds)}}}};
    }
    j["animation"] = animation;
    Json paths = Json::object();
    for (const CameraPath& p : scene.cameraPaths) {
        Json keys = Json::array();
        for (const CameraKey& k : p.keys) {
            keys.push_back({{"time", clean(k.time)}, {"position", vec(k.position)}, {"target", vec(k.target)}});
        }
        paths[p.name] = keys;
    }
    j["cameraPaths"] = paths;
    if (scene.medium) {
        const Medium& m = *scene.medium;
        j["medium"] = {{"absorption", vec(m.absorption)}, {"scattering", vec(m.scattering)}, {"phase", {{"g", clean(m.phaseG)}}}};
    } else {
        j["medium"] = nullptr;
    }
    return j;
}

// Catches authoring mistakes before anything is written: duplicate names would make the sidecar
// ambiguous, and an animation must name a light that exists.
void validate(const Scene& scene) {
    for (std::size_t i = 0; i < scene.lights.size(); ++i) {
        const Light& l = scene.lights[i];
        if (!(l.range > 0.0)) throw std::logic_error("light '" + l.name + "' needs a positive range");
        if (l.type == LightType::Spot && !(l.innerConeAngle >= 0.0 && l.innerConeAngle < l.outerConeAngle &&
                                           l.outerConeAngle <= std::numbers::pi / 2)) {
            throw std::logic_error("light '" + l.name + "' has invalid cone angles");
        }
        for (std::size_t k = 0; k < i; ++k) {
            if (scene.lights[k].name == l.name) throw std::logic_error("duplicate light name '" + l.name + "'");
        }
    }
    for (const OrbitAnimation& a : scene.animations) {
        bool found = false;
        for (const Light& l : scene.lights) found = found || l.name == a.light;
        if (!found) throw std::logic_error("animation refers to unknown light '" + a.light + "'");
    }
}

}  // namespace

glm::dquat orientationLookingAlong(const glm::dvec3& forward, const glm::dvec3& upHint) {
    const double len = glm::length(forward);
    if (!(len > 0.0)) {
        throw std::logic_error("cannot orient along a zero vector");
    }
    const glm::dvec3 f = forward / len;
    glm::dvec3 up = glm::normalize(upHint);
    if (std::abs(glm::dot(f, up)) > 0.999) {
        // Looking straight along the hint (a light pointing down): use -Z as "up" instead, which
        // makes straight down exactly a -90 degree turn about +X.
        up = std::abs(f.z) < 0.999 ? glm::dvec3(0.0, 0.0, -1.0) : glm::dvec3(0.0, 1.0, 0.0);
    }
    const glm::dvec3 right = glm::normalize(glm::cross(f, up));
    const glm::dvec3 trueUp = glm::cross(right, f);
    // Columns are where the local axes go: +X -> right, +Y -> up, +Z -> -forward.
    const glm::dmat3 basis(right, trueUp, -f);
    const glm::dquat q = glm::normalize(glm::quat_cast(basis));
    const glm::dvec3 check = q * glm::dvec3(0.0, 0.0, -1.0);
    if (glm::length(check - f) > 1e-9) {
        throw std::logic_error("orientation check failed: rotated -Z does not match the requested direction");
    }
    return q;
}

WrittenFiles writeScene(const Scene& scene, const std::filesystem::path& dir) {
    validate(scene);
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) {
        throw std::runtime_error("cannot create output directory " + dir.string() + ": " + ec.message());
    }
    WrittenFiles files{dir / (scene.name + ".gltf"), dir / (scene.name + ".bin"), dir / (scene.name + ".lightwire.json")};
    std::vector<unsigned char> bin;
    const Json gltf = buildGltf(scene, files.bin.filename().string(), bin);
    writeFile(files.bin, bin.data(), bin.size());
    writeJson(files.gltf, gltf);
    writeJson(files.sidecar, buildSidecar(scene));
    return files;
}

std::string summarize(const Scene& scene) {
    glm::vec3 lo(std::numeric_limits<float>::max());
    glm::vec3 hi(std::numeric_limits<float>::lowest());
    for (const Object& o : scene.objects) {
        for (const glm::vec3& p : o.mesh.positions) {
            lo = glm::min(lo, p);
            hi = glm::max(hi, p);
        }
    }
    int points = 0, spots = 0, directionals = 0;
    for (const Light& l : scene.lights) {
        points += l.type == LightType::Point;
        spots += l.type == LightType::Spot;
        directionals += l.type == LightType::Directional;
    }
    char line[512];
    std::snprintf(line, sizeof line,
                  "%s: %zu triangles, %zu objects, %zu materials, %zu lights (%d point, %d spot, %d directional), "
                  "bounds [%.2f, %.2f, %.2f] .. [%.2f, %.2f, %.2f]",
                  scene.name.c_str(), scene.triangleCount(), scene.objects.size(), scene.materials.size(),
                  scene.lights.size(), points, spots, directionals, lo.x, lo.y, lo.z, hi.x, hi.y, hi.z);
    return line;
}

}  // namespace lightwire::scenegen

#include "shared/light_volume.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <glm/gtc/matrix_transform.hpp>

#include "shared/log.h"

namespace lw {

SpotShadowFrame spotShadowFrame(const Light& light) {
    SpotShadowFrame f;
    f.axis = glm::normalize(light.direction);
    const glm::vec3 helper = std::abs(f.axis.y) < 0.9f ? glm::vec3(0, 1, 0) : glm::vec3(1, 0, 0);
    f.u = glm::normalize(glm::cross(f.axis, helper));
    f.v = glm::cross(f.u, f.axis);  // u x v = -axis: a right-handed view basis looking down +axis
    glm::mat4 view(1.0f);
    for (int c = 0; c < 3; ++c) {
        view[c][0] = f.u[c];
        view[c][1] = f.v[c];
        view[c][2] = -f.axis[c];
    }
    view[3][0] = -glm::dot(f.u, light.position);
    view[3][1] = -glm::dot(f.v, light.position);
    view[3][2] = glm::dot(f.axis, light.position);
    f.halfAngleRadians = std::min(std::acos(std::clamp(light.cosOuter, 0.0f, 1.0f)), kLightVolumeMaxHalfAngleRadians);
    f.tanOuter = std::tan(f.halfAngleRadians);
    f.farDistanceMeters = light.rangeMeters * kLightVolumeFarSlack;
    const glm::mat4 proj = glm::perspective(2.0f * f.halfAngleRadians, 1.0f, std::max(1e-3f, 1e-3f * light.rangeMeters),
                                            light.rangeMeters * kLightVolumeFarSlack * 1.5f);
    f.shadowClipFromWorld = proj * view;
    return f;
}

glm::dvec2 concentricDisk(glm::dvec2 s) {
    if (s.x == 0.0 && s.y == 0.0) return glm::dvec2(0.0);
    const double q = std::numbers::pi / 4.0;
    double r, phi;
    if (std::abs(s.x) > std::abs(s.y)) {
        r = s.x;
        phi = q * (s.y / s.x);
    } else {
        r = s.y;
        phi = 2.0 * q - q * (s.x / s.y);
    }
    return r * glm::dvec2(std::cos(phi), std::sin(phi));
}

// The winding is decided per triangle on the undisplaced unit directions (cap: away from the light;
// fan: away from the axis), so it does not depend on the disk map's handedness, only on the world frame
// the directions are expressed in (which must be the one light_volume.vert uses); displacement cannot
// flip it, because every triangle stays a radial graph over its directions (the surface is star-shaped
// around the light).
glm::dvec2 concentricSquare(glm::dvec2 d) {
    const double r = glm::length(d);
    if (r == 0.0) return glm::dvec2(0.0);
    const double q = std::numbers::pi / 4.0;
    const double theta = std::atan2(d.y, d.x);
    if (std::abs(d.x) >= std::abs(d.y)) {
        // concentricDisk's |s.x| > |s.y| branch: radius s.x, angle q s.y / s.x (shifted by pi for s.x < 0)
        const double sx = d.x > 0.0 ? r : -r;
        const double phi = d.x > 0.0 ? theta : (theta > 0.0 ? theta - std::numbers::pi : theta + std::numbers::pi);
        return glm::dvec2(sx, sx * phi / q);
    }
    const double sy = d.y > 0.0 ? r : -r;
    const double phi = d.y > 0.0 ? theta : theta + std::numbers::pi;
    return glm::dvec2(sy * (2.0 * q - phi) / q, sy);
}

GridRows lightVolumeRowsAround(const SpotShadowFrame& frame, const glm::vec3& dir, int n) {
    const double z = glm::dot(glm::dvec3(dir), glm::dvec3(frame.axis));
    if (z <= 0.0 || n < 2) return {};
    // light_volume_grid.glsl: direction = normalize(axis + tanOuter (disk.x u + disk.y v))
    glm::dvec2 disk(glm::dot(glm::dvec3(dir), glm::dvec3(frame.u)), glm::dot(glm::dvec3(dir), glm::dvec3(frame.v)));
    disk /= z * double(frame.tanOuter);
    const double r = glm::length(disk);
    if (r > 1.0 + 1e-3) return {};
    if (r > 1.0) disk /= r;
    const double row = (concentricSquare(disk).y + 1.0) * 0.5 * double(n - 1);
    const int j = std::clamp(int(std::floor(row)), 0, n - 2);
    return GridRows{std::max(j - 1, 0), std::min(j + 1, n - 2)};
}

namespace {

// Grid vertex ij's undisplaced unit direction in the frame light_volume.vert uses: it maps (x, y) to
// axis + x u + y v, and spotShadowFrame builds u, v with u x v = -axis; in the right-handed frame
// (u, v, u x v) that direction is (x, y, -1). A +1 here would mirror the frame and wind every face
// inward, negating the whole image (tan(outer) = 1: only orientation matters).
glm::dvec3 gridDirection(int n, int i, int j) {
    const glm::dvec2 d = concentricDisk(glm::dvec2(i, j) / double(n - 1) * 2.0 - 1.0);
    return glm::normalize(glm::dvec3(d.x, d.y, -1.0));
}

}  // namespace

std::vector<uint32_t> lightVolumeFanIndices(int n) {
    // Rim, walked around the square's border once; fan each edge to the apex.
    std::vector<uint32_t> rim;
    for (int i = 0; i < n - 1; ++i) rim.push_back(uint32_t(i));                       // bottom row
    for (int j = 0; j < n - 1; ++j) rim.push_back(uint32_t(j * n + n - 1));           // right column
    for (int i = n - 1; i > 0; --i) rim.push_back(uint32_t((n - 1) * n + i));         // top row
    for (int j = n - 1; j > 0; --j) rim.push_back(uint32_t(j * n));                   // left column
    auto dirOf = [n](uint32_t vertex) { return gridDirection(n, int(vertex % uint32_t(n)), int(vertex / uint32_t(n))); };
    std::vector<uint32_t> idx;
    idx.reserve(rim.size() * 3);
    const uint32_t apex = uint32_t(n) * uint32_t(n);
    for (size_t k = 0; k < rim.size(); ++k) {
        const uint32_t p = rim[k], q = rim[(k + 1) % rim.size()];
        const glm::dvec3 P = dirOf(p), Q = dirOf(q);
        glm::dvec3 out = 0.5 * (P + Q);
        out.z = 0.0;  // away from the axis
        if (glm::dot(glm::cross(P, Q), out) >= 0.0) idx.insert(idx.end(), {apex, p, q});
        else idx.insert(idx.end(), {apex, q, p});
    }
    return idx;
}

std::vector<uint32_t> lightVolumeIndices(int n) {
    std::vector<glm::dvec3> dirs(size_t(n) * n);
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) dirs[size_t(j) * n + i] = gridDirection(n, i, j);
    std::vector<uint32_t> idx;
    idx.reserve(size_t(n - 1) * (n - 1) * 6 + size_t(4) * (n - 1) * 3);
    auto emitCap = [&](uint32_t a, uint32_t b, uint32_t c) {
        const glm::dvec3 &A = dirs[a], &B = dirs[b], &C = dirs[c];
        if (glm::dot(glm::cross(B - A, C - A), A + B + C) >= 0.0) idx.insert(idx.end(), {a, b, c});
        else idx.insert(idx.end(), {a, c, b});
    };
    for (int j = 0; j + 1 < n; ++j) {
        for (int i = 0; i + 1 < n; ++i) {
            const uint32_t a = uint32_t(j * n + i), b = a + 1, c = a + uint32_t(n), d = c + 1;
            emitCap(a, b, d);
            emitCap(a, d, c);
        }
    }
    const std::vector<uint32_t> fan = lightVolumeFanIndices(n);
    idx.insert(idx.end(), fan.begin(), fan.end());
    return idx;
}

std::vector<uint32_t> lightVolumeLights(const Scene& scene) {
    std::vector<uint32_t> marked;
    if (!scene.medium) return marked;
    for (uint32_t i = 0; i < scene.lights.size(); ++i) {
        const SceneLight& sl = scene.lights[i];
        if (!sl.castsVolumetricShadows) continue;
        if (sl.light.type != LightType::Spot) {
            log::warn("{}: light '{}' casts volumetric shadows but is a {} light; Paper II light volumes need "
                      "a spot light's single shadow-map frustum, so it gets none",
                      scene.name, sl.name, toString(sl.light.type));
            continue;
        }
        marked.push_back(i);
    }
    return marked;
}

}  // namespace lw

#pragma once
// The CPU side of Paper II's polygonal light volumes (thesis §3.1), shared by the GL 4.5 renderer
// (client/media/volumetric_renderer.*) and the ES 3.0 one (client/gl/es3_light_volumes.*), so that both
// draw the same volume: the spot light's shadow-map frame and the index buffer of the closed grid-plus-
// fan surface whose vertices the light_volume.vert shaders place from gl_VertexID and the shadow map.
// (The GL 4.5 renderer's dynamic tessellation draws the same surface from patches instead:
// client/media/shaders/light_volume.tesc.)
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "shared/light.h"
#include "shared/scene.h"

namespace lw {

// One shadow map covers a frustum, so a cone wider than this is cut to it (a point light or a wider
// spot would need a cube map, which Paper II does not describe).
inline constexpr float kLightVolumeMaxHalfAngleRadians = 1.3963f;  // 80 degrees
// The unoccluded part of the volume closes a little outside the range sphere, so its flat triangles
// (which sag inward between vertices) still enclose the sphere; the airlight itself is cut at the range.
inline constexpr float kLightVolumeFarSlack = 1.05f;

// The frame a spot light's shadow map and light volume share.
struct SpotShadowFrame {
    glm::vec3 axis{0, 0, -1};
    glm::vec3 u{1, 0, 0}, v{0, 1, 0};  // basis across the axis: the shadow map's x and y, u x v = -axis
    float halfAngleRadians = 0.0f;     // cone half angle, cut at kLightVolumeMaxHalfAngleRadians
    float tanOuter = 0.0f;
    float farDistanceMeters = 0.0f;    // where an unoccluded direction's boundary sits (range * slack)
    // tan(fovy / 2) = tan(outer): the shadow map's NDC is exactly the light volume's disk point.
    glm::mat4 shadowClipFromWorld{1.0f};
};
SpotShadowFrame spotShadowFrame(const Light& light);

// The scene lights that get a light volume: those marked castsVolumetricShadows that are spot lights
// (indices into scene.lights). Others marked are skipped with a warning naming them: one shadow map
// covers one frustum. Empty without a medium (DESIGN.md "Scenes decide the work").
std::vector<uint32_t> lightVolumeLights(const Scene& scene);

// Square [-1, 1]^2 onto the unit disk, border onto the circle (Shirley-Chiu), as light_volume.vert maps.
glm::dvec2 concentricDisk(glm::dvec2 s);
// Its inverse: the square point whose disk point is d (|d| <= 1).
glm::dvec2 concentricSquare(glm::dvec2 d);
// The rows of grid cells [first, last] of an N x N light-volume grid that the ray from the light in
// direction `dir` may meet (one row either side of the one it lands in, for the flat triangles' sag),
// in the frame of `frame`; none (first > last) when it leaves the spot's cone.
struct GridRows {
    int first = 0, last = -1;
};
GridRows lightVolumeRowsAround(const SpotShadowFrame& frame, const glm::vec3& dir, int n);

// Index buffer of the light volume for an N x N grid plus the apex (vertex N*N), every triangle wound
// so that its normal points out of the lit volume. 2 (N-1)^2 grid + 4 (N-1) fan triangles.
std::vector<uint32_t> lightVolumeIndices(int n);
// The fan part alone (the last 4 (N-1) triangles of lightVolumeIndices): the apex to the grid's border.
std::vector<uint32_t> lightVolumeFanIndices(int n);

}  // namespace lw

#pragma once
// Lights as an RGBA32F texture the fragment shader reads with texelFetch: no uniform-array cap on
// the light count (thesis §5.2: ES 2.0 packed lights into textures; ES 3.0 takes floats directly).
#include <vector>

#include "client/gl/gl_objects.h"
#include "shared/light.h"

namespace lw::gl {

// 4 texels per light, kLightsPerRow lights per row: 2048 texels wide, the smallest
// GL_MAX_TEXTURE_SIZE ES 3.0 guarantees, so 2048 rows hold 1,048,576 lights on any ES 3.0 device.
inline constexpr int kTexelsPerLight = 4;
inline constexpr int kLightsPerRow = 512;
inline constexpr int kLightTextureWidth = kTexelsPerLight * kLightsPerRow;
static_assert(kLightTextureWidth == 2048);

struct PackedLight {
    float t0[4];  // position.xyz, range
    float t1[4];  // direction.xyz, type
    float t2[4];  // intensity.rgb, cosOuter
    float t3[4];  // cosInner, minDistance (1/d^2 clamp), 0, 0
};
static_assert(sizeof(PackedLight) == kTexelsPerLight * 4 * sizeof(float), "one light is 4 RGBA32F texels");

PackedLight pack(const Light& light, float minDistance);

class LightTexture {
public:
    // Uploads `lights`; primary lights clamp 1/d^2 at `primaryMinDistance`, VPLs at `vplMinDistance`.
    void upload(const std::vector<Light>& lights, float primaryMinDistance, float vplMinDistance);
    GLuint handle() const { return texture_.handle(); }
    int count() const { return count_; }
    size_t gpuBytes() const { return gpuBytes_; }

private:
    Texture texture_;
    int count_ = 0;
    int rows_ = 0;
    size_t gpuBytes_ = 0;
    std::vector<PackedLight> staging_;
};

}  // namespace lw::gl

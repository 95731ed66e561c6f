#include "client/gl/light_texture.h"

#include <algorithm>

namespace lw::gl {

PackedLight pack(const Light& l, float minDistance) {
    return PackedLight{{l.position.x, l.position.y, l.position.z, l.rangeMeters},
                       {l.direction.x, l.direction.y, l.direction.z, static_cast<float>(l.type)},
                       {l.intensity.r, l.intensity.g, l.intensity.b, l.cosOuter},
                       {l.cosInner, minDistance, 0.0f, 0.0f}};
}

void LightTexture::upload(const std::vector<Light>& lights, float primaryMinDistance, float vplMinDistance) {
    count_ = static_cast<int>(lights.size());
    const int rows = std::max(1, (count_ + kLightsPerRow - 1) / kLightsPerRow);
    staging_.assign(static_cast<size_t>(rows) * kLightsPerRow, PackedLight{});
    for (size_t i = 0; i < lights.size(); ++i)
        staging_[i] = pack(lights[i], lights[i].type == LightType::Vpl ? vplMinDistance : primaryMinDistance);
    if (!texture_) texture_ = Texture::create();
    glBindTexture(GL_TEXTURE_2D, texture_.handle());
    if (rows != rows_) {
        // Float textures are not filterable in ES 3.0 without an extension: nearest only.
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
        glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, kLightTextureWidth, rows, 0, GL_RGBA, GL_FLOAT, staging_.data());
        rows_ = rows;
    } else {
        glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, kLightTextureWidth, rows, GL_RGBA, GL_FLOAT, staging_.data());
    }
    gpuBytes_ = static_cast<size_t>(rows) * kLightTextureWidth * 4 * sizeof(float);
}

}  // namespace lw::gl

#include "client/gl/clustered_textures.h"

#include <algorithm>
#include <cstring>

namespace lw::gl {

ClusterTextures::ClusterTextures() {
    GLint maxSize = 2048;
    glGetIntegerv(GL_MAX_TEXTURE_SIZE, &maxSize);
    maxRows_ = std::max(2048, static_cast<int>(maxSize));
}

void ClusterTextures::uploadInto(Storage& s, GLenum internalFormat, GLenum format, int texelBytes, const void* data, size_t texels) {
    const int rows = static_cast<int>(std::min<size_t>((std::max<size_t>(texels, 1) + kIntTextureWidth - 1) / kIntTextureWidth,
                                                       static_cast<size_t>(maxRows_)));
    if (!s.texture) s.texture = Texture::create();
    glBindTexture(GL_TEXTURE_2D, s.texture.handle());
    if (rows > s.rows) {
        // Integer textures are incomplete with any filter but NEAREST.
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
        s.rows = std::min(maxRows_, std::max(rows, s.rows + s.rows / 4));
        glTexImage2D(GL_TEXTURE_2D, 0, static_cast<GLint>(internalFormat), kIntTextureWidth, s.rows, 0, format, GL_UNSIGNED_INT, nullptr);
    }
    // Whole rows, the last one padded from a staging copy (the source may end mid-row).
    const size_t fullRows = texels / kIntTextureWidth;
    glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
    if (fullRows > 0)
        glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, kIntTextureWidth, static_cast<GLsizei>(std::min<size_t>(fullRows, s.rows)), format,
                        GL_UNSIGNED_INT, data);
    const size_t rest = texels - fullRows * kIntTextureWidth;
    if (rest > 0 && fullRows < static_cast<size_t>(s.rows)) {
        const size_t words = static_cast<size_t>(texelBytes / 4);
        padding_.assign(kIntTextureWidth * words, 0u);
        std::memcpy(padding_.data(), static_cast<const uint8_t*>(data) + fullRows * kIntTextureWidth * texelBytes, rest * texelBytes);
        glTexSubImage2D(GL_TEXTURE_2D, 0, 0, static_cast<GLint>(fullRows), kIntTextureWidth, 1, format, GL_UNSIGNED_INT, padding_.data());
    }
}

void ClusterTextures::upload(const ClusterLists& lists) {
    uploadInto(rangesStore_, GL_RG32UI, GL_RG_INTEGER, 8, lists.ranges.data(), lists.ranges.size());
    uploadInto(indicesStore_, GL_R32UI, GL_RED_INTEGER, 4, lists.indices.data(), lists.indices.size());
}

size_t ClusterTextures::gpuBytes() const {
    return static_cast<size_t>(kIntTextureWidth) * (static_cast<size_t>(rangesStore_.rows) * 8 + static_cast<size_t>(indicesStore_.rows) * 4);
}

}  // namespace lw::gl

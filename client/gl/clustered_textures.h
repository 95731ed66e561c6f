#pragma once
// The cluster structure on the GPU (thesis §4.2, Paper V: per-cluster data and light lists as
// textures, since ES 3.0 fragment shaders have no SSBOs): per-cluster (offset, count) as RG32UI, the
// light-number list as R32UI. Both are kIntTextureWidth texels wide, rows as the frame needs them;
// storage grows by a quarter when it must (no per-frame reallocation) and is never sized for a worst case.
#include <cstdint>

#include "client/gl/gl_objects.h"
#include "shared/cluster_assign.h"

namespace lw::gl {

// ES 3.0 guarantees GL_MAX_TEXTURE_SIZE >= 2048: width fixed at the guarantee, height up to the
// context's limit, so the index list holds 2048 * GL_MAX_TEXTURE_SIZE entries (>= 4,194,304 on any ES 3.0).
inline constexpr int kIntTextureWidth = 2048;
static_assert(sizeof(ClusterRange) == 2 * sizeof(uint32_t), "RG32UI texel");

class ClusterTextures {
public:
    // Needs a current context (reads GL_MAX_TEXTURE_SIZE).
    ClusterTextures();
    void upload(const ClusterLists& lists);
    GLuint ranges() const { return rangesStore_.texture.handle(); }
    GLuint indices() const { return indicesStore_.texture.handle(); }
    // What the index texture can hold at most on this context: ClusterAssigner's capacity.
    uint64_t indexCapacity() const { return static_cast<uint64_t>(kIntTextureWidth) * maxRows_; }
    size_t gpuBytes() const;

private:
    struct Storage {
        Texture texture;
        int rows = 0;
    };
    void uploadInto(Storage& s, GLenum internalFormat, GLenum format, int texelBytes, const void* data, size_t texels);

    Storage rangesStore_;
    Storage indicesStore_;
    int maxRows_ = 2048;
    std::vector<uint32_t> padding_;
};

}  // namespace lw::gl

// The scene's triangles as one vertex array for the ES 3.0 renderers: position, normal and the
// material's albedo baked per vertex (attributes 0, 1, 2), so the whole scene is one draw call.
#pragma once

#include <cstddef>
#include <string>

#include "client/gl/gl_objects.h"
#include "shared/scene.h"

namespace lw::gl {

class SceneMesh {
public:
    static SceneMesh upload(const Scene& scene);

    void draw() const;  // glDrawElements of every triangle with the current program
    size_t gpuBytes() const { return bytes_; }

private:
    VertexArray vao_;
    Buffer vertices_;
    Buffer indices_;
    GLsizei indexCount_ = 0;
    size_t bytes_ = 0;
};

}  // namespace lw::gl

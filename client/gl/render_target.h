#pragma once
// Offscreen colour + depth target: where headless rendering goes, and what tests read back.
//
// Colour is RGBA32F when asked for and renderable (ES: GL_EXT_color_buffer_float; desktop GL: core),
// so shaders write linear radiance and readLinear() returns it exactly. Otherwise it is RGBA8: values are
// clamped to [0, 1] and quantised to 1/255, so the shader must output *display* values (tone-mapped,
// sRGB-encoded) and readLinear() then returns those display values as floats (v / 255), not radiance.
// Check isFloat() to know which contract holds.
// Depth is a DEPTH_COMPONENT24 renderbuffer (guaranteed renderable in ES 3.0).
#include <string>

#include "client/gl/gl_objects.h"
#include "shared/image.h"

namespace lw::gl {

class RenderTarget {
public:
    RenderTarget() = default;
    // Needs a current context. On failure returns an empty target (operator bool false) and sets error
    // (incomplete framebuffer status, GL error, or a size over GL_MAX_RENDERBUFFER_SIZE).
    static RenderTarget create(int width, int height, bool wantFloat, std::string& error);

    RenderTarget(RenderTarget&&) noexcept = default;
    RenderTarget& operator=(RenderTarget&&) noexcept = default;

    explicit operator bool() const { return static_cast<bool>(framebuffer_); }
    // Binds the framebuffer for drawing and sets the viewport to the whole target.
    void bind() const;
    // Reads colour back as RGB (alpha dropped); rows are flipped so Image row 0 is the top row
    // (GL's row 0 is the bottom). Blocks until rendering finished: for tests and captures, not per frame.
    lw::Image readLinear() const;
    // Same, keeping alpha: RGBA floats, row 0 at the top, width*height*4 values.
    std::vector<float> readRgba() const;

    bool isFloat() const { return float_; }
    int width() const { return width_; }
    int height() const { return height_; }
    GLuint framebuffer() const { return framebuffer_.handle(); }
    // The colour texture (NEAREST filtered: RGBA32F is not filterable in ES 3.0), for sampling later.
    GLuint colorTexture() const { return color_.handle(); }

private:
    Framebuffer framebuffer_;
    Texture color_;
    Renderbuffer depth_;
    int width_ = 0;
    int height_ = 0;
    bool float_ = false;
};

}  // namespace lw::gl

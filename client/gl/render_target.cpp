#include "client/gl/render_target.h"

#include <algorithm>

#include <fmt/format.h>

#include "client/gl/gl_caps.h"
#include "shared/log.h"

namespace lw::gl {

namespace {

const char* framebufferStatusName(GLenum status) {
    switch (status) {
        case GL_FRAMEBUFFER_COMPLETE: return "GL_FRAMEBUFFER_COMPLETE";
        case GL_FRAMEBUFFER_INCOMPLETE_ATTACHMENT: return "GL_FRAMEBUFFER_INCOMPLETE_ATTACHMENT";
        case GL_FRAMEBUFFER_INCOMPLETE_MISSING_ATTACHMENT: return "GL_FRAMEBUFFER_INCOMPLETE_MISSING_ATTACHMENT";
        case GL_FRAMEBUFFER_UNSUPPORTED: return "GL_FRAMEBUFFER_UNSUPPORTED";
        case GL_FRAMEBUFFER_INCOMPLETE_MULTISAMPLE: return "GL_FRAMEBUFFER_INCOMPLETE_MULTISAMPLE";
        default: return "unknown framebuffer status";
    }
}

}  // namespace

RenderTarget RenderTarget::create(int width, int height, bool wantFloat, std::string& error) {
    error.clear();
    GLint maxSize = 0;
    glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &maxSize);
    if (width <= 0 || height <= 0 || width > maxSize || height > maxSize) {
        error = fmt::format("render target {}x{}: size must be in 1..{} (GL_MAX_RENDERBUFFER_SIZE)", width, height,
                            maxSize);
        return {};
    }
    while (glGetError() != GL_NO_ERROR) {
    }

    RenderTarget rt;
    rt.width_ = width;
    rt.height_ = height;
    // Desktop GL 3.0+ renders to float textures in core; ES 3.0 only with EXT_color_buffer_float.
    const bool floatRenderable = !currentIsEs() || currentHasExtension("GL_EXT_color_buffer_float");
    rt.float_ = wantFloat && floatRenderable;
    if (wantFloat && !floatRenderable) {
        lw::log::warn("GL: GL_EXT_color_buffer_float missing, render target falls back to RGBA8 "
                      "(shaders must output display values)");
    }

    rt.color_ = Texture::create();
    glBindTexture(GL_TEXTURE_2D, rt.color_.handle());
    // Immutable storage (ES 3.0 core): one level, no mipmaps.
    glTexStorage2D(GL_TEXTURE_2D, 1, rt.float_ ? GL_RGBA32F : GL_RGBA8, width, height);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    glBindTexture(GL_TEXTURE_2D, 0);

    rt.depth_ = Renderbuffer::create();
    glBindRenderbuffer(GL_RENDERBUFFER, rt.depth_.handle());
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, width, height);
    glBindRenderbuffer(GL_RENDERBUFFER, 0);

    rt.framebuffer_ = Framebuffer::create();
    glBindFramebuffer(GL_FRAMEBUFFER, rt.framebuffer_.handle());
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, rt.color_.handle(), 0);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, rt.depth_.handle());
    const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    const GLenum glError = glGetError();
    if (status != GL_FRAMEBUFFER_COMPLETE || glError != GL_NO_ERROR) {
        error = fmt::format("render target {}x{} {}: framebuffer {} ({}), GL error {}", width, height,
                            rt.float_ ? "RGBA32F" : "RGBA8", framebufferStatusName(status), status,
                            glErrorName(glError));
        return {};
    }
    return rt;
}

void RenderTarget::bind() const {
    glBindFramebuffer(GL_FRAMEBUFFER, framebuffer_.handle());
    glViewport(0, 0, width_, height_);
}

std::vector<float> RenderTarget::readRgba() const {
    const size_t count = static_cast<size_t>(width_) * static_cast<size_t>(height_) * 4;
    std::vector<float> bottomUp(count);
    glBindFramebuffer(GL_READ_FRAMEBUFFER, framebuffer_.handle());
    glReadBuffer(GL_COLOR_ATTACHMENT0);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    if (float_) {
        // ES 3.0 §4.3.2: RGBA/FLOAT is the always-accepted read format of a floating-point buffer.
        glReadPixels(0, 0, width_, height_, GL_RGBA, GL_FLOAT, bottomUp.data());
    } else {
        std::vector<unsigned char> bytes(count);
        glReadPixels(0, 0, width_, height_, GL_RGBA, GL_UNSIGNED_BYTE, bytes.data());
        for (size_t i = 0; i < count; ++i) bottomUp[i] = static_cast<float>(bytes[i]) / 255.0f;
    }
    glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);

    std::vector<float> topDown(count);
    const size_t row = static_cast<size_t>(width_) * 4;
    for (int y = 0; y < height_; ++y) {
        const size_t src = static_cast<size_t>(height_ - 1 - y) * row;
        std::copy_n(bottomUp.begin() + static_cast<std::ptrdiff_t>(src), row,
                    topDown.begin() + static_cast<std::ptrdiff_t>(static_cast<size_t>(y) * row));
    }
    return topDown;
}

lw::Image RenderTarget::readLinear() const {
    lw::Image image(width_, height_);
    const std::vector<float> rgba = readRgba();
    for (size_t i = 0; i < image.pixels.size(); ++i) {
        image.pixels[i] = glm::vec3(rgba[i * 4 + 0], rgba[i * 4 + 1], rgba[i * 4 + 2]);
    }
    return image;
}

}  // namespace lw::gl

#pragma once
// One move-only RAII class per kind of GL name. GL names are not reference-counted, so there are no
// copies; the destructor deletes the name in whatever context is current, which must be the one (or one
// sharing with the one) that created it: destroy GL objects before their EglContext / GlfwWindow.
//
// Usable from ES translation units (the default) and desktop ones (LW_GL_DESKTOP, see gl.h): every call
// below exists with the same signature in GLES 3.0 and GL 3.3 core.
#include <utility>

#include "client/gl/gl.h"

namespace lw::gl {

namespace detail {

// Policy-based base: Traits::create() returns a fresh name (0 on failure), Traits::destroy(name) frees it.
template <class Traits>
class GlName {
public:
    GlName() = default;
    explicit GlName(GLuint name) : name_(name) {}
    ~GlName() { reset(); }
    GlName(const GlName&) = delete;
    GlName& operator=(const GlName&) = delete;
    GlName(GlName&& other) noexcept : name_(std::exchange(other.name_, 0)) {}
    GlName& operator=(GlName&& other) noexcept {
        if (this != &other) {
            reset();
            name_ = std::exchange(other.name_, 0);
        }
        return *this;
    }

    explicit operator bool() const { return name_ != 0; }
    GLuint handle() const { return name_; }
    // Gives up ownership without deleting.
    GLuint release() { return std::exchange(name_, 0); }
    void reset() {
        if (name_ != 0) Traits::destroy(name_);
        name_ = 0;
    }

private:
    GLuint name_ = 0;
};

struct BufferTraits {
    static GLuint create() { GLuint n = 0; glGenBuffers(1, &n); return n; }
    static void destroy(GLuint n) { glDeleteBuffers(1, &n); }
};
struct TextureTraits {
    static GLuint create() { GLuint n = 0; glGenTextures(1, &n); return n; }
    static void destroy(GLuint n) { glDeleteTextures(1, &n); }
};
struct FramebufferTraits {
    static GLuint create() { GLuint n = 0; glGenFramebuffers(1, &n); return n; }
    static void destroy(GLuint n) { glDeleteFramebuffers(1, &n); }
};
struct RenderbufferTraits {
    static GLuint create() { GLuint n = 0; glGenRenderbuffers(1, &n); return n; }
    static void destroy(GLuint n) { glDeleteRenderbuffers(1, &n); }
};
struct VertexArrayTraits {
    static GLuint create() { GLuint n = 0; glGenVertexArrays(1, &n); return n; }
    static void destroy(GLuint n) { glDeleteVertexArrays(1, &n); }
};
struct QueryTraits {
    static GLuint create() { GLuint n = 0; glGenQueries(1, &n); return n; }
    static void destroy(GLuint n) { glDeleteQueries(1, &n); }
};
struct ProgramTraits {
    static GLuint create() { return glCreateProgram(); }
    static void destroy(GLuint n) { glDeleteProgram(n); }
};

}  // namespace detail

// glGen* reserves a name; the object itself comes to exist on first bind (glBindBuffer etc.).
class Buffer : public detail::GlName<detail::BufferTraits> {
public:
    using GlName::GlName;
    static Buffer create() { return Buffer(detail::BufferTraits::create()); }
};
class Texture : public detail::GlName<detail::TextureTraits> {
public:
    using GlName::GlName;
    static Texture create() { return Texture(detail::TextureTraits::create()); }
};
class Framebuffer : public detail::GlName<detail::FramebufferTraits> {
public:
    using GlName::GlName;
    static Framebuffer create() { return Framebuffer(detail::FramebufferTraits::create()); }
};
class Renderbuffer : public detail::GlName<detail::RenderbufferTraits> {
public:
    using GlName::GlName;
    static Renderbuffer create() { return Renderbuffer(detail::RenderbufferTraits::create()); }
};
class VertexArray : public detail::GlName<detail::VertexArrayTraits> {
public:
    using GlName::GlName;
    static VertexArray create() { return VertexArray(detail::VertexArrayTraits::create()); }
};
class Query : public detail::GlName<detail::QueryTraits> {
public:
    using GlName::GlName;
    static Query create() { return Query(detail::QueryTraits::create()); }
};
class Program : public detail::GlName<detail::ProgramTraits> {
public:
    using GlName::GlName;
    static Program create() { return Program(detail::ProgramTraits::create()); }
};

// Shaders need a stage, so create() takes it (GL_VERTEX_SHADER, GL_FRAGMENT_SHADER, GL_COMPUTE_SHADER).
class Shader {
public:
    Shader() = default;
    explicit Shader(GLuint name) : name_(name) {}
    ~Shader() { reset(); }
    Shader(const Shader&) = delete;
    Shader& operator=(const Shader&) = delete;
    Shader(Shader&& other) noexcept : name_(std::exchange(other.name_, 0)) {}
    Shader& operator=(Shader&& other) noexcept {
        if (this != &other) {
            reset();
            name_ = std::exchange(other.name_, 0);
        }
        return *this;
    }
    static Shader create(GLenum stage) { return Shader(glCreateShader(stage)); }

    explicit operator bool() const { return name_ != 0; }
    GLuint handle() const { return name_; }
    GLuint release() { return std::exchange(name_, 0); }
    void reset() {
        if (name_ != 0) glDeleteShader(name_);
        name_ = 0;
    }

private:
    GLuint name_ = 0;
};

}  // namespace lw::gl

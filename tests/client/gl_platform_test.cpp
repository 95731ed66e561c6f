// GPU tests of client/gl on a headless EGL context (llvmpipe in CI, NVIDIA through the EGL device
// platform on the GPU machine). Images are compared with tolerances, not byte equality, except where
// the format makes exactness a property (an RGBA32F clear must read back bit-exact).
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <string>

#include "client/gl/egl_context.h"
#include "client/gl/gl_caps.h"
#include "client/gl/gl_objects.h"
#include "client/gl/glfw_window.h"
#include "client/gl/render_target.h"
#include "client/gl/shader.h"
#include "client/gl/timer.h"
#include "shared/log.h"

// ES 3.1 declarations for the GL 4.5 compute check only (glDispatchCompute, SSBO enums): the same
// entry points exist in libGLESv2 and libOpenGL, and glvnd dispatches them to the current context.
#include <GLES3/gl31.h>

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

namespace lw::gl {
namespace {

constexpr const char* kFullScreenVs = R"(#version 300 es
// One triangle that covers the viewport: vertices (-1,-1), (3,-1), (-1,3) from gl_VertexID.
void main() {
    vec2 p = vec2(float((gl_VertexID & 1) << 2) - 1.0, float((gl_VertexID & 2) << 1) - 1.0);
    gl_Position = vec4(p, 0.0, 1.0);
}
)";

constexpr const char* kColourFs = R"(#version 300 es
precision highp float;
uniform vec4 uColour;
out vec4 fragColour;
void main() {
    // Top half (window y grows upwards in GL) gets the uniform, bottom half its reverse: checks the flip.
    fragColour = gl_FragCoord.y >= 8.0 ? uColour : uColour.abgr;
}
)";

std::unique_ptr<EglContext> makeContext(Api api) {
    std::string error;
    auto ctx = EglContext::createHeadless(api, error);
    EXPECT_TRUE(ctx) << error;
    return ctx;
}

TEST(EglContext, Es3HeadlessDescribesItself) {
    const auto start = std::chrono::steady_clock::now();
    auto ctx = makeContext(Api::Gles3);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    ASSERT_TRUE(ctx);
    const std::string desc = ctx->description();
    std::printf("ES3 context (%.1f ms): %s\n", ms, desc.c_str());
    EXPECT_NE(desc.find("OpenGL ES 3."), std::string::npos) << desc;
    EXPECT_NE(ctx->glslVersion().find("ES 3."), std::string::npos) << ctx->glslVersion();
    EXPECT_TRUE(currentIsEs());
    EXPECT_GE(currentVersion(), 30);
    EXPECT_FALSE(ctx->hasExtension("GL_LW_no_such_extension"));

    // A second context on the same display must survive the first one's destruction (the display is
    // shared and reference-counted, not terminated by whoever goes first).
    const auto start2 = std::chrono::steady_clock::now();
    auto second = makeContext(Api::Gles3);
    const double ms2 = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start2).count();
    std::printf("second ES3 context: %.1f ms\n", ms2);
    ASSERT_TRUE(second);
    second.reset();
    ASSERT_TRUE(ctx->makeCurrent());
    EXPECT_EQ(glGetError(), static_cast<GLenum>(GL_NO_ERROR));
    EXPECT_NE(glGetString(GL_VERSION), nullptr);
}

TEST(RenderTarget, FloatClearReadsBackExactly) {
    auto ctx = makeContext(Api::Gles3);
    ASSERT_TRUE(ctx);
    std::string error;
    RenderTarget rt = RenderTarget::create(32, 16, true, error);
    ASSERT_TRUE(rt) << error;
    ASSERT_EQ(rt.isFloat(), ctx->hasExtension("GL_EXT_color_buffer_float"));
    ASSERT_TRUE(rt.isFloat()) << "llvmpipe offers GL_EXT_color_buffer_float; the float path is the one to test";
    rt.bind();
    // Values beyond [0, 1] and below 1/255 steps: only a float target keeps them.
    const GLfloat clear[4] = {0.1234567f, 2.5f, -0.75f, 1.0f};
    glClearBufferfv(GL_COLOR, 0, clear);
    const lw::Image image = rt.readLinear();
    ASSERT_EQ(image.width, 32);
    ASSERT_EQ(image.height, 16);
    for (const glm::vec3& p : image.pixels) {
        ASSERT_EQ(p.x, clear[0]);
        ASSERT_EQ(p.y, clear[1]);
        ASSERT_EQ(p.z, clear[2]);
    }
    EXPECT_EQ(glGetError(), static_cast<GLenum>(GL_NO_ERROR));
}

TEST(RenderTarget, Rgba8FallbackQuantises) {
    auto ctx = makeContext(Api::Gles3);
    ASSERT_TRUE(ctx);
    std::string error;
    RenderTarget rt = RenderTarget::create(8, 8, false, error);
    ASSERT_TRUE(rt) << error;
    EXPECT_FALSE(rt.isFloat());
    rt.bind();
    glClearColor(0.5f, 2.0f, 0.0f, 1.0f);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    const lw::Image image = rt.readLinear();
    EXPECT_NEAR(image.at(3, 3).x, 0.5f, 1.0f / 255.0f);
    EXPECT_EQ(image.at(3, 3).y, 1.0f);  // clamped: RGBA8 holds display values only
}

TEST(Shader, FullScreenTriangleDrawsUniformColour) {
    auto ctx = makeContext(Api::Gles3);
    ASSERT_TRUE(ctx);
    std::string error;
    Program program = compileProgram(kFullScreenVs, kColourFs, "test_fullscreen", error);
    ASSERT_TRUE(program) << error;
    RenderTarget rt = RenderTarget::create(16, 16, true, error);
    ASSERT_TRUE(rt) << error;

    PassTimer timer;
    VertexArray vao = VertexArray::create();  // ES 3.0 draws need a bound VAO only by convention; core GL needs one
    rt.bind();
    const auto wall0 = std::chrono::steady_clock::now();
    timer.begin("Clear");
    glClearColor(0.0f, 0.0f, 0.0f, 0.0f);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    timer.end();
    timer.begin("Triangle");
    glUseProgram(program.handle());
    glUniform4f(uniformLocation(program, "uColour"), 0.25f, 0.5f, 0.75f, 1.0f);
    glBindVertexArray(vao.handle());
    glDrawArrays(GL_TRIANGLES, 0, 3);
    timer.end();
    timer.flush();
    const double wallMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - wall0).count();
    ASSERT_EQ(timer.latest().size(), 2u);
    EXPECT_EQ(timer.latest()[1].name, "Triangle");
    EXPECT_GE(timer.latest()[1].cpuMs, 0.0);
    if (timer.gpuTimersAvailable()) {
        // llvmpipe loses the begin of a query whose pass starts with a full-target clear (the clear resets
        // the binned scene), so "Clear" may come back without a GPU time; the draw must have one.
        EXPECT_TRUE(timer.latest()[1].hasGpu);
        for (const PassTiming& t : timer.latest()) {
            // Plausible, not fast: a pass's GPU time lies within the wall time that contains it
            // (llvmpipe can answer a query with garbage, which PassTimer must drop).
            if (t.hasGpu) {
                EXPECT_LE(t.gpuMs, wallMs + 1.0) << t.name;
            }
        }
    }
    std::printf("timers (gpu %s): %s\n", timer.gpuTimersAvailable() ? "yes" : "no", timer.report().c_str());

    const lw::Image image = rt.readLinear();
    EXPECT_EQ(glGetError(), static_cast<GLenum>(GL_NO_ERROR));
    // Image row 0 is the top: GL rows 8..15 (gl_FragCoord.y >= 8) land in image rows 0..7.
    for (int y = 0; y < 16; ++y) {
        for (int x = 0; x < 16; ++x) {
            const glm::vec3 want = y < 8 ? glm::vec3(0.25f, 0.5f, 0.75f) : glm::vec3(1.0f, 0.75f, 0.5f);
            const glm::vec3 got = image.at(x, y);
            ASSERT_NEAR(got.x, want.x, 1e-6f) << "x = " << x << ", y = " << y;
            ASSERT_NEAR(got.y, want.y, 1e-6f) << "x = " << x << ", y = " << y;
            ASSERT_NEAR(got.z, want.z, 1e-6f) << "x = " << x << ", y = " << y;
        }
    }
}

TEST(Shader, BrokenShaderReportsStageNameAndLog) {
    auto ctx = makeContext(Api::Gles3);
    ASSERT_TRUE(ctx);
    const std::string broken = "#version 300 es\nprecision highp float;\nout vec4 c;\nvoid main() { c = vec4(undefinedThing); }\n";
    std::string error;
    Program program = compileProgram(kFullScreenVs, broken, "broken_test.frag", error);
    EXPECT_FALSE(program);
    EXPECT_NE(error.find("fragment"), std::string::npos) << error;
    EXPECT_NE(error.find("broken_test.frag"), std::string::npos) << error;
    // The info log names the offending identifier (Mesa: "'undefinedThing' undeclared").
    EXPECT_NE(error.find("undefinedThing"), std::string::npos) << error;

    // ES 3.0 rejects desktop-only syntax even where the driver could do it.
    Program es31 = compileComputeProgram("#version 310 es\nlayout(local_size_x = 1) in;\nvoid main() {}\n",
                                         "compute_on_es", error);
    // Mesa hands back ES 3.2, so compute may well compile here; either way no crash, and a failure
    // must name the shader.
    if (!es31) {
        EXPECT_NE(error.find("compute_on_es"), std::string::npos) << error;
    }
}

TEST(GlObjects, MoveTransfersOwnership) {
    auto ctx = makeContext(Api::Gles3);
    ASSERT_TRUE(ctx);
    Buffer a = Buffer::create();
    ASSERT_TRUE(a);
    const GLuint name = a.handle();
    glBindBuffer(GL_ARRAY_BUFFER, name);  // glGen* names become objects on first bind
    glBindBuffer(GL_ARRAY_BUFFER, 0);
    Buffer b = std::move(a);
    EXPECT_FALSE(a);  // NOLINT(bugprone-use-after-move): the moved-from state is what is tested
    EXPECT_EQ(b.handle(), name);
    EXPECT_TRUE(glIsBuffer(name));
    b.reset();
    EXPECT_FALSE(glIsBuffer(name));
    Texture t = Texture::create();
    Framebuffer f = Framebuffer::create();
    Renderbuffer r = Renderbuffer::create();
    Query q = Query::create();
    Shader s = Shader::create(GL_VERTEX_SHADER);
    EXPECT_TRUE(t && f && r && q && s);
}

TEST(EglContext, Gl45CoreComputeInSameProcess) {
    const auto start = std::chrono::steady_clock::now();
    auto ctx = makeContext(Api::Gl45Core);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    ASSERT_TRUE(ctx);
    std::printf("GL 4.5 context (%.1f ms): %s\n", ms, ctx->description().c_str());
    EXPECT_FALSE(currentIsEs());
    EXPECT_GE(currentVersion(), 45);

    std::string error;
    Program program = compileComputeProgram(R"(#version 450
layout(local_size_x = 64) in;
layout(std430, binding = 0) buffer Data { uint values[]; };
void main() { values[gl_GlobalInvocationID.x] = gl_GlobalInvocationID.x * 3u + 1u; }
)",
                                            "square_test.comp", error);
    ASSERT_TRUE(program) << error;
    constexpr int kCount = 256;
    Buffer ssbo = Buffer::create();
    glBindBuffer(GL_SHADER_STORAGE_BUFFER, ssbo.handle());
    glBufferData(GL_SHADER_STORAGE_BUFFER, kCount * sizeof(GLuint), nullptr, GL_DYNAMIC_READ);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, ssbo.handle());
    glUseProgram(program.handle());
    glDispatchCompute(kCount / 64, 1, 1);
    glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
    const auto* values = static_cast<const GLuint*>(
        glMapBufferRange(GL_SHADER_STORAGE_BUFFER, 0, kCount * sizeof(GLuint), GL_MAP_READ_BIT));
    ASSERT_NE(values, nullptr);
    for (int i = 0; i < kCount; ++i) ASSERT_EQ(values[i], static_cast<GLuint>(i) * 3u + 1u) << "i = " << i;
    glUnmapBuffer(GL_SHADER_STORAGE_BUFFER);

    // The shared pieces work on desktop GL too: float target (core) + the ES-side timer code path.
    RenderTarget rt = RenderTarget::create(4, 4, true, error);
    ASSERT_TRUE(rt) << error;
    EXPECT_TRUE(rt.isFloat());
    PassTimer timer;
    EXPECT_TRUE(timer.gpuTimersAvailable());
    rt.bind();
    timer.begin("Clear");
    const GLfloat clear[4] = {3.0f, 0.5f, 1e-3f, 1.0f};
    glClearBufferfv(GL_COLOR, 0, clear);
    timer.end();
    timer.flush();
    EXPECT_EQ(rt.readLinear().at(1, 2), glm::vec3(3.0f, 0.5f, 1e-3f));
    EXPECT_EQ(glGetError(), static_cast<GLenum>(GL_NO_ERROR));
}

TEST(EglContext, EsAndGlContextsAlternate) {
    auto es = makeContext(Api::Gles3);
    auto core = makeContext(Api::Gl45Core);
    ASSERT_TRUE(es && core);
    ASSERT_TRUE(es->makeCurrent());
    EXPECT_TRUE(currentIsEs());
    ASSERT_TRUE(core->makeCurrent());
    EXPECT_FALSE(currentIsEs());
    ASSERT_TRUE(es->makeCurrent());
    EXPECT_TRUE(currentIsEs());
}

TEST(GlfwWindow, OpensUnderDisplay) {
    const char* display = std::getenv("DISPLAY");
    std::string error;
    if (display == nullptr || display[0] == '\0') {
        auto none = GlfwWindow::create(64, 64, "lightwire test", Api::Gles3, error);
        EXPECT_FALSE(none);
        EXPECT_NE(error.find("xvfb-run"), std::string::npos) << error;
        GTEST_SKIP() << "DISPLAY not set (run under xvfb-run -a to test the window)";
    }
    auto window = GlfwWindow::create(64, 48, "lightwire test", Api::Gles3, error);
    ASSERT_TRUE(window) << error;
    std::printf("window: %s\n", window->description().c_str());
    EXPECT_TRUE(currentIsEs());
    EXPECT_EQ(window->framebufferSize(), glm::ivec2(64, 48));
    EXPECT_FALSE(window->shouldClose());
    EXPECT_FALSE(window->keyDown(GLFW_KEY_W));
    glClearColor(1.0f, 0.0f, 0.0f, 1.0f);
    glClear(GL_COLOR_BUFFER_BIT);
    unsigned char pixel[4] = {};
    glReadPixels(10, 10, 1, 1, GL_RGBA, GL_UNSIGNED_BYTE, pixel);
    EXPECT_EQ(pixel[0], 255);
    EXPECT_EQ(pixel[1], 0);
    window->swapBuffers();
    window->pollEvents();
    window->pollEvents();
    EXPECT_EQ(window->cursorDelta(), glm::dvec2(0.0));

    // An offscreen target works in the window's context as in a headless one.
    RenderTarget rt = RenderTarget::create(8, 8, true, error);
    ASSERT_TRUE(rt) << error;

    // A desktop GL 4.5 core window beside it (GLFW stays initialised while any window lives).
    auto core = GlfwWindow::create(32, 32, "lightwire gl45", Api::Gl45Core, error);
    ASSERT_TRUE(core) << error;
    EXPECT_FALSE(currentIsEs());
    EXPECT_GE(currentVersion(), 45);
    std::printf("gl45 window: %s\n", core->description().c_str());
    core.reset();
    window->makeCurrent();
    rt = RenderTarget();  // delete its GL names in the context that made them
}

}  // namespace
}  // namespace lw::gl

// One headless desktop GL 4.5 core context for a whole GPU test binary (Mesa llvmpipe in CI, NVIDIA on
// the GPU machine): creating one costs tens of milliseconds and the tests are many. Null, with the
// reason on stderr, where there is none; tests then skip or fail as they see fit.
#pragma once

#include <cstdio>
#include <memory>
#include <string>

#include "client/gl/egl_context.h"

namespace lw::test {

inline gl::EglContext* headlessGl45() {
    static std::unique_ptr<gl::EglContext> ctx = [] {
        std::string error;
        auto c = gl::EglContext::createHeadless(gl::Api::Gl45Core, error);
        if (!c) std::fprintf(stderr, "no GL 4.5 context: %s\n", error.c_str());
        return c;
    }();
    return ctx.get();
}

}  // namespace lw::test

// One headless desktop GL 4.5 core context for a whole GPU test binary (Mesa llvmpipe in CI, NVIDIA on
// the GPU machine): creating one costs tens of milliseconds and the tests are many. Through EGL, or through
// OSMesa where the test is built against the OSMesa fallback (client/gl45/gl45_context.h). Null, with the
// reason on stderr, where there is none; tests then skip or fail as they see fit.
#pragma once

#include <cstdio>
#include <memory>
#include <string>

#include "client/gl45/gl45_context.h"

namespace lw::test {

using HeadlessGl45Context = gl45::Gl45Context;

inline HeadlessGl45Context* headlessGl45() {
    static std::unique_ptr<HeadlessGl45Context> ctx = [] {
        std::string error;
        auto c = gl45::createGl45Context(error);
        if (!c) std::fprintf(stderr, "no GL 4.5 context: %s\n", error.c_str());
        else std::fprintf(stderr, "GL 4.5 context: %s\n", c->description().c_str());
        return c;
    }();
    return ctx.get();
}

}  // namespace lw::test

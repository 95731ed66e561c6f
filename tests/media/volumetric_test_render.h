// One volumetric pass of client/media's GL 4.5 renderer into a cleared float target, read back linear:
// what the media GPU tests compare against their references.
#pragma once

#include <string>

#include <gtest/gtest.h>

#include "client/gl/render_target.h"
#include "client/media/volumetric_renderer.h"
#include "shared/image.h"
#include "shared/scene.h"
#include "tests/support/test_image_dump.h"

namespace lw::test {

inline Image renderVolumetric(media::VolumetricRenderer& r, const Scene& scene, const Camera& camera, media::VolumetricMethod method, int steps,
                              int width, int height, const std::string& name) {
    std::string error;
    gl::RenderTarget target = gl::RenderTarget::create(width, height, true, error);
    EXPECT_TRUE(target && target.isFloat()) << error;
    const float zero[4] = {0, 0, 0, 0};
    glClearNamedFramebufferfv(target.framebuffer(), GL_COLOR, 0, zero);
    r.render(camera, scene.lightsAt(0.0), target.framebuffer(), width, height, method, steps);
    EXPECT_EQ(glGetError(), GLenum(GL_NO_ERROR));
    Image image = target.readLinear();
    dump(image, name);
    return image;
}

}  // namespace lw::test

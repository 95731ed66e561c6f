// What the media GPU tests share: an unoccluded spot-light scene, and one volumetric pass of client/media's
// GL 4.5 renderer into a cleared float target, read back linear, to compare against their references.
#pragma once

#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "client/gl/render_target.h"
#include "client/media/volumetric_renderer.h"
#include "shared/image.h"
#include "shared/scene.h"
#include "tests/support/test_image_dump.h"

namespace lw::test {

// A spot light in a medium of extinction beta (a quarter absorbed, three quarters scattered, phase g)
// and nothing else: nothing occludes it, so a light volume must equal the analytic airlight of its cone.
inline Scene openSpotScene(const glm::vec3& beta = glm::vec3(0.1f), float g = 0.0f) {
    Scene s;
    s.name = "open-spot";
    SceneLight sl;
    sl.name = "spot";
    sl.castsVolumetricShadows = true;
    sl.light.type = LightType::Spot;
    sl.light.position = {0.0f, 4.0f, 0.0f};
    sl.light.direction = glm::normalize(glm::vec3(0.2f, -1.0f, 0.1f));
    sl.light.intensity = glm::vec3(50.0f, 40.0f, 30.0f);
    sl.light.rangeMeters = 8.0f;
    sl.light.cosOuter = std::cos(0.4f);
    sl.light.cosInner = std::cos(0.35f);
    s.lights.push_back(sl);
    s.medium = Medium{beta * 0.25f, beta * 0.75f, g};
    s.camera.position = {5.0f, 1.5f, 6.0f};
    s.camera.target = {0.0f, 2.0f, 0.0f};
    s.camera.yfovRadians = 0.9f;
    return s;
}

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

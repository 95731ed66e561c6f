#include "tests/client/gl45_light_volume_image.h"

#include "client/gl/render_target.h"
#include "client/media/volumetric_renderer.h"
#include "tests/support/headless_gl45.h"

namespace lw::test {

Image gl45LightVolumeImage(const Scene& scene, const Camera& camera, int width, int height, int shadowMapSize, std::string& error) {
    gl::EglContext* context = headlessGl45();
    if (!context || !context->makeCurrent()) {
        error = "no GL 4.5 core context";
        return Image();
    }
    media::VolumetricSettings settings;
    settings.shadowMapSize = shadowMapSize;
    // The fixed grid: the same mesh as the ES 3.0 path draws (it has no tessellation shaders).
    settings.dynamicTessellation = false;
    auto renderer = media::VolumetricRenderer::create(scene, settings, error);
    if (!renderer) {
        if (error.empty()) error = "the GL 4.5 renderer found no volumetric light";
        return Image();
    }
    gl::RenderTarget target = gl::RenderTarget::create(width, height, true, error);
    if (!target || !target.isFloat()) return Image();
    const float zero[4] = {0, 0, 0, 0};
    glClearNamedFramebufferfv(target.framebuffer(), GL_COLOR, 0, zero);
    renderer->render(camera, scene.lightsAt(0.0), target.framebuffer(), width, height, media::VolumetricMethod::LightVolume, 0);
    return target.readLinear();
}

}  // namespace lw::test

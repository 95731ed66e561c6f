#pragma once
// The GL 4.5 renderer's light-volume airlight image (client/media/volumetric_renderer.h), behind a
// header without GL types: the ES 3.0 test compares against it, and one translation unit cannot see
// both the GLES 3 and the desktop GL headers (client/gl/gl.h). Makes the shared headless GL 4.5 context
// current and leaves it current; the caller makes its ES context current again.
#include <string>

#include "shared/image.h"
#include "shared/scene.h"

namespace lw::test {

// Empty image (0 x 0) with `error` set when there is no GL 4.5 context or the renderer fails.
Image gl45LightVolumeImage(const Scene& scene, const Camera& camera, int width, int height, int shadowMapSize, std::string& error);

}  // namespace lw::test

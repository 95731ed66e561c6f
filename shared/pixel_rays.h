// Rays from a camera through pixel centres, in double precision, as the rasteriser samples the image
// (row 0 at the top): what CPU references compare with GPU images pixel for pixel.
#pragma once

#include <glm/glm.hpp>

#include "shared/scene.h"

namespace lw {

class PixelCentreRays {
public:
    PixelCentreRays(const Camera& camera, int width, int height)
        : worldFromClip_(glm::inverse(glm::dmat4(camera.clipFromView(float(width) / float(height)) * camera.viewFromWorld()))),
          eye_(camera.position),
          width_(width),
          height_(height) {}

    glm::dvec3 origin() const { return eye_; }

    // Unit direction through the centre of pixel (x, y).
    glm::dvec3 direction(int x, int y) const {
        const glm::dvec2 ndc((x + 0.5) / width_ * 2.0 - 1.0, 1.0 - (y + 0.5) / height_ * 2.0);
        const glm::dvec4 far = worldFromClip_ * glm::dvec4(ndc, 1.0, 1.0);
        return glm::normalize(glm::dvec3(far) / far.w - eye_);
    }

private:
    glm::dmat4 worldFromClip_;
    glm::dvec3 eye_;
    int width_, height_;
};

}  // namespace lw

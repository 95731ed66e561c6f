// Image comparisons the GPU tests share: images are compared with tolerances on relative errors,
// never byte for byte (DESIGN.md).
#pragma once

#include <cmath>
#include <cstddef>

#include <glm/glm.hpp>

#include "shared/image.h"

namespace lw::test {

inline bool allFinite(const Image& image) {
    for (const glm::vec3& p : image.pixels)
        if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) return false;
    return true;
}

// Sum over pixels and channels.
inline double total(const Image& image) {
    double s = 0.0;
    for (const glm::vec3& p : image.pixels) s += double(p.x) + p.y + p.z;
    return s;
}

// sum |a - reference| / sum reference, over pixels and channels (the absolute sum where the reference is black).
inline double relativeL1(const Image& a, const Image& reference) {
    double num = 0.0, den = 0.0;
    for (size_t i = 0; i < a.pixels.size(); ++i) {
        const glm::vec3 d = glm::abs(a.pixels[i] - reference.pixels[i]);
        num += double(d.x) + d.y + d.z;
        den += double(reference.pixels[i].x) + reference.pixels[i].y + reference.pixels[i].z;
    }
    return den > 0.0 ? num / den : num;
}

// Means over b x b pixel blocks: for low-frequency estimates (an LPV) against a noisy reference,
// whose noise averages out over a block.
inline Image blockMeans(const Image& image, int b) {
    Image out(image.width / b, image.height / b);
    for (int y = 0; y < out.height; ++y)
        for (int x = 0; x < out.width; ++x) {
            glm::dvec3 s(0.0);
            for (int j = 0; j < b; ++j)
                for (int i = 0; i < b; ++i) s += glm::dvec3(image.at(x * b + i, y * b + j));
            out.at(x, y) = glm::vec3(s / double(b * b));
        }
    return out;
}

}  // namespace lw::test

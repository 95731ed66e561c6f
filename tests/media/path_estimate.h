// Mean and standard error of n samples of the volumetric path tracer along one ray
// (server/reference/media_path_tracer.h), for the tests that hold it to a closed form within a few
// standard errors.
#pragma once

#include <cstdint>

#include <glm/glm.hpp>

#include "server/embree_scene.h"
#include "server/reference/media_path_tracer.h"
#include "shared/scene.h"

namespace lw::reference::test {

struct Estimate {
    glm::dvec3 mean{0.0}, standardError{0.0};
};

inline Estimate estimate(const Scene& scene, const EmbreeScene& embree, const glm::dvec3& eye, const glm::dvec3& dir,
                         const MediaPathSettings& settings, int n) {
    const auto lights = scene.lightsAt(0.0);
    glm::dvec3 s(0.0), s2(0.0);
    for (int i = 0; i < n; ++i) {
        const glm::dvec3 v = mediaPathSample(scene, embree, lights, eye, dir, settings, uint64_t(i) + 1);
        s += v;
        s2 += v * v;
    }
    Estimate e;
    e.mean = s / double(n);
    e.standardError = glm::sqrt(glm::max(s2 / double(n) - e.mean * e.mean, glm::dvec3(0.0)) / double(n));
    return e;
}

}  // namespace lw::reference::test

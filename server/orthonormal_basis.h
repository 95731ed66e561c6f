#pragma once
// The frame that turns directions sampled about +z into directions about a normal or a light's axis,
// for instant radiosity's emission and bounces and for the reference path tracer alike.
#include <cmath>

#include <glm/glm.hpp>

namespace lw {

// An orthonormal basis (t, b, n) around unit `n`, branchless and continuous except where n.z changes
// sign (Duff et al. 2017, "Building an Orthonormal Basis, Revisited").
inline void orthonormalBasis(const glm::vec3& n, glm::vec3& t, glm::vec3& b) {
    const float sign = std::copysign(1.0f, n.z);
    const float a = -1.0f / (sign + n.z);
    const float bb = n.x * n.y * a;
    t = glm::vec3(1.0f + sign * n.x * n.x * a, sign * bb, -sign * n.x);
    b = glm::vec3(bb, sign + n.y * n.y * a, -n.y);
}

}  // namespace lw

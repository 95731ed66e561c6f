#pragma once
// The client's shading on the CPU (client/shaders/forward.frag, line for line in effect): one ray
// through each pixel centre, albedo/pi times the unshadowed irradiance of every light with
// shared/light.h's model, primary lights clamped at 1e-4 of the scene diagonal, VPLs at a chosen
// fraction. It lets the evaluation sweep settings the client has no flag for, and tests compare
// instant radiosity with the reference without a GPU.
#include <vector>

#include "server/embree_scene.h"
#include "shared/image.h"
#include "shared/light.h"
#include "shared/scene.h"

namespace lw::reference {

// One image per entry of `vplMinDistanceFractions` (VPL 1/d^2 clamp / scene diagonal), all from
// one pass over the lights.
std::vector<Image> gatherVpls(const Scene& scene, const EmbreeScene& embree, const std::vector<Light>& lights, const Camera& camera,
                              int width, int height, const std::vector<float>& vplMinDistanceFractions);

}  // namespace lw::reference

#pragma once
// Primary lights plus their VPLs at a point in time. Each tick re-solves only the primary lights
// whose quantities changed (DESIGN.md "Scenes decide the work": a static scene is solved once).
#include <vector>

#include "server/embree_scene.h"
#include "server/instant_radiosity.h"
#include "shared/scene.h"

namespace lw {

struct TickStats {
    uint32_t lightsResolved = 0;
    uint32_t lightsRescaled = 0;  // colour or brightness changed only: VPLs scaled, no rays
    uint32_t vplCount = 0;
    VplStats vpl;
};

class LightingSolver {
public:
    LightingSolver(const Scene& scene, VplSettings settings);

    // All lights at `seconds`: primary lights keep their scene index as id, VPLs use vplId().
    std::vector<Light> update(double seconds, TickStats& stats);
    bool dynamic() const;
    const EmbreeScene& embree() const { return embree_; }
    const InstantRadiosity& radiosity() const { return radiosity_; }

private:
    const Scene& scene_;
    EmbreeScene embree_;
    InstantRadiosity radiosity_;
    std::vector<Light> primaries_;            // as of the last update
    std::vector<std::vector<Light>> vpls_;  // per primary light, then the emissive surfaces'
    bool solvedOnce_ = false;
};

}  // namespace lw

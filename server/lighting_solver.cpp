#include "server/lighting_solver.h"

#include <cstring>

namespace lw {
namespace {

bool sameLight(const Light& a, const Light& b) {
    return a.type == b.type && a.position == b.position && a.direction == b.direction && a.intensity == b.intensity &&
           a.rangeMeters == b.rangeMeters && a.cosInner == b.cosInner && a.cosOuter == b.cosOuter;
}

}  // namespace

LightingSolver::LightingSolver(const Scene& scene, VplSettings settings)
    : scene_(scene), embree_(scene), radiosity_(scene, embree_, settings), vpls_(scene.lights.size()) {}

bool LightingSolver::dynamic() const {
    for (const auto& l : scene_.lights)
        if (l.animation.animated()) return true;
    return false;
}

std::vector<Light> LightingSolver::update(double seconds, TickStats& stats) {
    const std::vector<Light> now = scene_.lightsAt(seconds);
    for (uint32_t i = 0; i < now.size(); ++i) {
        if (solvedOnce_ && sameLight(now[i], primaries_[i])) continue;
        vpls_[i] = radiosity_.solveLight(i, now[i], &stats.vpl);
        stats.lightsResolved++;
    }
    primaries_ = now;
    solvedOnce_ = true;
    std::vector<Light> all = primaries_;
    for (const auto& v : vpls_) all.insert(all.end(), v.begin(), v.end());
    stats.vplCount = static_cast<uint32_t>(all.size() - primaries_.size());
    return all;
}

}  // namespace lw

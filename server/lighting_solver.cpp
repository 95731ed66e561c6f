#include "server/lighting_solver.h"

#include <cstring>

namespace lw {
namespace {

bool sameGeometry(const Light& a, const Light& b) {
    return a.type == b.type && a.position == b.position && a.direction == b.direction && a.rangeMeters == b.rangeMeters &&
           a.cosInner == b.cosInner && a.cosOuter == b.cosOuter;
}

bool sameLight(const Light& a, const Light& b) { return sameGeometry(a, b) && a.intensity == b.intensity; }

// A change of colour or brightness alone scales every VPL of the light by the same per-channel
// ratio, exactly, as long as no channel is zero before or after (a light switched off or on is
// solved again, so it holds no VPLs while off).
bool onlyIntensityChanged(const Light& before, const Light& now) {
    return sameGeometry(before, now) && glm::all(glm::greaterThan(before.intensity, glm::vec3(0.0f))) &&
           glm::all(glm::greaterThan(now.intensity, glm::vec3(0.0f)));
}

}  // namespace

LightingSolver::LightingSolver(const Scene& scene, VplSettings settings)
    : scene_(scene), embree_(scene), radiosity_(scene, embree_, settings), vpls_(scene.lights.size() + 1) {}

bool LightingSolver::dynamic() const {
    for (const auto& l : scene_.lights)
        if (l.animation.animated()) return true;
    return false;
}

std::vector<Light> LightingSolver::update(double seconds, TickStats& stats) {
    const std::vector<Light> now = scene_.lightsAt(seconds);
    for (uint32_t i = 0; i < now.size(); ++i) {
        if (solvedOnce_ && sameLight(now[i], primaries_[i])) continue;
        if (solvedOnce_ && onlyIntensityChanged(primaries_[i], now[i])) {
            vpls_[i] = radiosity_.rescaled(vpls_[i], now[i].intensity / primaries_[i].intensity);
            stats.lightsRescaled++;
            continue;
        }
        vpls_[i] = radiosity_.solveLight(i, now[i], &stats.vpl);
        stats.lightsResolved++;
    }
    if (!solvedOnce_) vpls_.back() = radiosity_.solveEmissive(&stats.vpl);  // emission is static
    primaries_ = now;
    solvedOnce_ = true;
    // One allocation for the whole set: growing it light by light copied the 16k-VPL atrium about
    // twice over per tick (radiosity_bench tick/atrium).
    size_t total = primaries_.size();
    for (const auto& v : vpls_) total += v.size();
    std::vector<Light> all;
    all.reserve(total);
    all.insert(all.end(), primaries_.begin(), primaries_.end());
    for (const auto& v : vpls_) all.insert(all.end(), v.begin(), v.end());
    stats.vplCount = static_cast<uint32_t>(all.size() - primaries_.size());
    return all;
}

}  // namespace lw

#include "server/reference/vpl_gather.h"

#include <algorithm>
#include <cmath>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace lw::reference {

std::vector<Image> gatherVpls(const Scene& scene, const EmbreeScene& embree, const std::vector<Light>& lights, const Camera& camera,
                              int width, int height, const std::vector<float>& vplMinDistanceFractions) {
    constexpr float kPi = 3.14159265358979f;
    const float diagonal = scene.bounds.diagonal();
    const float primaryMin = 1e-4f * diagonal;  // client/gl/forward_renderer.cpp
    const size_t clamps = vplMinDistanceFractions.size();
    std::vector<float> vplMin(clamps);
    for (size_t c = 0; c < clamps; ++c) vplMin[c] = vplMinDistanceFractions[c] * diagonal;
    const glm::mat3 worldFromView = glm::transpose(glm::mat3(camera.viewFromWorld()));
    const float tanHalf = std::tan(0.5f * camera.yfovRadians), aspect = static_cast<float>(width) / static_cast<float>(height);
    std::vector<Image> images(clamps, Image(width, height));
    tbb::parallel_for(tbb::blocked_range<int>(0, height), [&](const tbb::blocked_range<int>& rows) {
        std::vector<glm::vec3> e(clamps);
        for (int y = rows.begin(); y != rows.end(); ++y) {
            for (int x = 0; x < width; ++x) {
                const float nx = 2.0f * (x + 0.5f) / width - 1.0f, ny = 1.0f - 2.0f * (y + 0.5f) / height;
                const glm::vec3 dir = glm::normalize(worldFromView * glm::vec3(nx * tanHalf * aspect, ny * tanHalf, -1.0f));
                SurfaceHit hit;
                if (!embree.intersect(camera.position, dir, 4.0f * diagonal + 1.0f, hit)) continue;
                std::fill(e.begin(), e.end(), glm::vec3(0.0f));
                for (const Light& l : lights) {
                    if (l.type != LightType::Vpl) {
                        const glm::vec3 irr = irradianceAt(l, hit.position, hit.normal, primaryMin);
                        for (auto& v : e) v += irr;
                        continue;
                    }
                    // irradianceAt with the clamp factored out, so each clamp costs one division.
                    const glm::vec3 toLight = l.position - hit.position;
                    const float d2 = glm::dot(toLight, toLight);
                    if (d2 >= l.rangeMeters * l.rangeMeters || d2 <= 0.0f) continue;
                    const float d = std::sqrt(d2);
                    const glm::vec3 dl = toLight / d;
                    const float lobe = std::max(0.0f, -glm::dot(dl, l.direction)) * std::max(0.0f, glm::dot(hit.normal, dl));
                    if (lobe <= 0.0f) continue;
                    const float xr = d / l.rangeMeters, x2 = xr * xr;
                    const float window = glm::clamp(1.0f - x2 * x2, 0.0f, 1.0f);
                    const glm::vec3 base = l.intensity * (lobe * window * window);
                    for (size_t c = 0; c < clamps; ++c) {
                        const float dc = std::max(d, vplMin[c]);
                        e[c] += base / (dc * dc);
                    }
                }
                const glm::vec3 albedo = scene.materials[hit.material].albedo;
                for (size_t c = 0; c < clamps; ++c) images[c].at(x, y) = albedo * e[c] / kPi;
            }
        }
    });
    return images;
}

}  // namespace lw::reference

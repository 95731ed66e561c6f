#include "shared/cluster_heatmap.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <stb_image_write.h>

namespace lw {

glm::vec3 heatColor(float count, float maxCount) {
    if (!(count > 0.0f)) return glm::vec3(0.0f);
    const float t = std::clamp(count / std::max(maxCount, 1e-6f), 0.0f, 1.0f) * 4.0f;
    const glm::vec3 stops[5] = {{0, 0, 1}, {0, 1, 1}, {0, 1, 0}, {1, 1, 0}, {1, 0, 0}};
    const int i = std::min(3, static_cast<int>(t));
    return glm::mix(stops[i], stops[i + 1], t - static_cast<float>(i));
}

bool writeHeatmapPng(const std::filesystem::path& path, const std::vector<float>& counts, int width, int height, float maxCount,
                     std::string& error) {
    std::vector<unsigned char> bytes(static_cast<size_t>(width) * height * 3);
    const int legendRows = height >= 24 ? 6 : 0;
    for (int y = 0; y < height; ++y) {
        for (int x = 0; x < width; ++x) {
            const size_t i = static_cast<size_t>(y) * width + x;
            const float count = y >= height - legendRows ? maxCount * (static_cast<float>(x) + 0.5f) / static_cast<float>(width) : counts[i];
            const glm::vec3 c = heatColor(count, maxCount);
            for (int k = 0; k < 3; ++k) bytes[3 * i + k] = static_cast<unsigned char>(std::lround(c[k] * 255.0f));
        }
    }
    if (!stbi_write_png(path.string().c_str(), width, height, 3, bytes.data(), width * 3)) {
        error = fmt::format("{}: cannot write PNG", path.string());
        return false;
    }
    return true;
}

}  // namespace lw

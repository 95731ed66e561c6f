#pragma once
// Heat maps of per-pixel light counts (DESIGN.md: the hardware-independent figure of merit is lighting
// computations, light-sample pairs evaluated). Same ramp as client/shaders/clustered.frag's heat():
// black = no light, then blue - cyan - green - yellow - red at `maxCount` and above.
#include <filesystem>
#include <string>
#include <vector>

#include <glm/glm.hpp>

namespace lw {

glm::vec3 heatColor(float count, float maxCount);

// counts: width * height values, row 0 at the top. Writes display colours as they are (no tone map),
// with a legend strip along the bottom 6 rows. False and `error` (naming the file) on failure.
bool writeHeatmapPng(const std::filesystem::path& path, const std::vector<float>& counts, int width, int height, float maxCount,
                     std::string& error);

}  // namespace lw

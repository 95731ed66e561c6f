#pragma once
// Linear RGB float images and their files: PNG (tone-mapped, sRGB, for people) and PFM (linear
// float, for error metrics). Row 0 is the top row in memory and in every file.
#include <filesystem>
#include <string>
#include <vector>

#include <glm/glm.hpp>

namespace lw {

struct Image {
    int width = 0;
    int height = 0;
    std::vector<glm::vec3> pixels;  // linear radiance, row-major, top row first

    Image() = default;
    Image(int w, int h) : width(w), height(h), pixels(static_cast<size_t>(w) * h, glm::vec3(0.0f)) {}
    glm::vec3& at(int x, int y) { return pixels[static_cast<size_t>(y) * width + x]; }
    const glm::vec3& at(int x, int y) const { return pixels[static_cast<size_t>(y) * width + x]; }
    // Mean over the rectangle [x0, x1) x [y0, y1) given in fractions of the image size.
    glm::vec3 mean(float x0, float y0, float x1, float y1) const;
};

// Each returns false and fills `error` (naming the file) when the file cannot be written or read.
bool writePng(const std::filesystem::path& path, const Image& image, float exposure, std::string& error);
bool writePfm(const std::filesystem::path& path, const Image& image, std::string& error);
bool readPfm(const std::filesystem::path& path, Image& image, std::string& error);

// Linear -> display: exposure, Reinhard on luminance-preserving max channel, sRGB transfer.
glm::vec3 toneMap(const glm::vec3& linear, float exposure);

}  // namespace lw

#include "shared/image.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>

#include <fmt/format.h>
#include <stb_image_write.h>

namespace lw {
namespace {

float srgbFromLinear(float c) {
    c = std::clamp(c, 0.0f, 1.0f);
    return c <= 0.0031308f ? 12.92f * c : 1.055f * std::pow(c, 1.0f / 2.4f) - 0.055f;
}

}  // namespace

glm::vec3 Image::mean(float x0, float y0, float x1, float y1) const {
    const int ax = std::clamp(static_cast<int>(x0 * width), 0, width), bx = std::clamp(static_cast<int>(x1 * width), 0, width);
    const int ay = std::clamp(static_cast<int>(y0 * height), 0, height), by = std::clamp(static_cast<int>(y1 * height), 0, height);
    glm::dvec3 sum(0.0);
    for (int y = ay; y < by; ++y)
        for (int x = ax; x < bx; ++x) sum += glm::dvec3(at(x, y));
    const int n = (bx - ax) * (by - ay);
    return n > 0 ? glm::vec3(sum / double(n)) : glm::vec3(0.0f);
}

glm::vec3 toneMap(const glm::vec3& linear, float exposure) {
    glm::vec3 c = glm::max(linear * exposure, glm::vec3(0.0f));
    if (!std::isfinite(c.r) || !std::isfinite(c.g) || !std::isfinite(c.b)) c = glm::vec3(0.0f);
    const float peak = std::max({c.r, c.g, c.b});
    // Reinhard on the largest channel keeps hue where a per-channel curve would wash colours out.
    if (peak > 0.0f) c *= (peak / (1.0f + peak)) / peak;
    return {srgbFromLinear(c.r), srgbFromLinear(c.g), srgbFromLinear(c.b)};
}

bool writePng(const std::filesystem::path& path, const Image& image, float exposure, std::string& error) {
    std::vector<unsigned char> bytes(static_cast<size_t>(image.width) * image.height * 3);
    for (size_t i = 0; i < image.pixels.size(); ++i) {
        const glm::vec3 c = toneMap(image.pixels[i], exposure);
        for (int k = 0; k < 3; ++k) bytes[3 * i + k] = static_cast<unsigned char>(std::lround(c[k] * 255.0f));
    }
    if (!stbi_write_png(path.string().c_str(), image.width, image.height, 3, bytes.data(), image.width * 3)) {
        error = fmt::format("{}: cannot write PNG", path.string());
        return false;
    }
    return true;
}

bool writePfm(const std::filesystem::path& path, const Image& image, std::string& error) {
    std::ofstream out(path, std::ios::binary);
    if (!out) {
        error = fmt::format("{}: cannot open for writing", path.string());
        return false;
    }
    // PFM stores rows bottom to top; a negative scale marks little-endian floats.
    out << "PF\n" << image.width << " " << image.height << "\n-1.0\n";
    for (int y = image.height - 1; y >= 0; --y) out.write(reinterpret_cast<const char*>(&image.at(0, y)), sizeof(glm::vec3) * image.width);
    if (!out) {
        error = fmt::format("{}: write failed", path.string());
        return false;
    }
    return true;
}

bool readPfm(const std::filesystem::path& path, Image& image, std::string& error) {
    std::ifstream in(path, std::ios::binary);
    if (!in) {
        error = fmt::format("{}: cannot open", path.string());
        return false;
    }
    std::string magic;
    int w = 0, h = 0;
    float scale = 0.0f;
    in >> magic >> w >> h >> scale;
    in.get();
    if (magic != "PF" || w <= 0 || h <= 0 || w > 65536 || h > 65536 || scale >= 0.0f) {
        error = fmt::format("{}: not a little-endian RGB PFM file", path.string());
        return false;
    }
    image = Image(w, h);
    for (int y = h - 1; y >= 0; --y) in.read(reinterpret_cast<char*>(&image.at(0, y)), sizeof(glm::vec3) * w);
    if (!in) {
        error = fmt::format("{}: truncated", path.string());
        return false;
    }
    return true;
}

}  // namespace lw

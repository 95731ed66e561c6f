#include "server/reference/exr.h"

#include <tinyexr.h>

#include <fmt/format.h>

namespace lw::reference {

// SaveEXR reads interleaved RGB floats: glm::vec3 must be exactly three packed floats.
static_assert(sizeof(glm::vec3) == 3 * sizeof(float));

bool writeExr(const std::filesystem::path& path, const Image& image, std::string& error) {
    if (image.width <= 0 || image.height <= 0) {
        error = fmt::format("{}: cannot write an empty image", path.string());
        return false;
    }
    const char* message = nullptr;
    const int rc = SaveEXR(&image.pixels[0].x, image.width, image.height, 3, /*save_as_fp16=*/0, path.string().c_str(), &message);
    if (rc != TINYEXR_SUCCESS) {
        error = fmt::format("{}: cannot write EXR: {}", path.string(), message ? message : "unknown error");
        if (message) FreeEXRErrorMessage(message);
        return false;
    }
    return true;
}

}  // namespace lw::reference

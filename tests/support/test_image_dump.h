// Test images for a person to look at: with LW_MEDIA_TEST_OUT set, the GPU tests write the images they
// compare as PFM (linear) and PNG (exposure 4) into that folder; without it, nothing is written.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <string>

#include "shared/image.h"

namespace lw::test {

inline void dump(const Image& image, const std::string& name) {
    const char* dir = std::getenv("LW_MEDIA_TEST_OUT");
    if (!dir) return;
    std::filesystem::create_directories(dir);
    std::string error;
    writePfm(std::filesystem::path(dir) / (name + ".pfm"), image, error);
    writePng(std::filesystem::path(dir) / (name + ".png"), image, 4.0f, error);
}

}  // namespace lw::test

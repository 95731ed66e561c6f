#pragma once
// Linear float EXR output for reference images (tinyexr, the Debian package's prebuilt library).
#include <filesystem>
#include <string>

#include "shared/image.h"

namespace lw::reference {

// 32-bit float RGB, row 0 on top as everywhere in lightwire. False with `error` naming the file.
bool writeExr(const std::filesystem::path& path, const Image& image, std::string& error);

}  // namespace lw::reference

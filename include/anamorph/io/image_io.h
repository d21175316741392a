// Image files (PNG, JPEG, ... through OpenCV's imgcodecs).
#pragma once

#include <filesystem>

#include "anamorph/core/image.h"

namespace anamorph {

// Reads an image as RGBA (channels = 4) or as it is stored when keep_channels is set.
Image read_image(const std::filesystem::path& path, bool keep_channels = false);
// Writes atomically; the format follows the extension. Throws InputError for an empty image.
void write_image(const std::filesystem::path& path, const Image& image);

}  // namespace anamorph

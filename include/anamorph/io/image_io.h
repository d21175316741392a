// Image files (PNG, JPEG, BMP, TIFF, ... through OpenCV's imgcodecs). Images are 8-bit, row 0 at the
// top, channels RGB(A) (not OpenCV's BGR). 16-bit files are reduced to 8 bits on reading.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "anamorph/core/image.h"

namespace anamorph {

// Reads an image as RGBA (channels = 4; grey and RGB get an opaque alpha) or, when keep_channels is
// set, with the channels it is stored with (1 grey, 3 RGB or 4 RGBA). Throws IoError when the file
// cannot be opened, FormatError when it is empty or not a decodable image.
Image read_image(const std::filesystem::path& path, bool keep_channels = false);

// Writes atomically; the format follows the extension: .png, .jpg/.jpeg (alpha dropped, quality 95),
// .bmp, .tif/.tiff. Throws InputError for an empty or inconsistent image, FormatError for an
// extension that names no supported format, IoError when the file cannot be written.
void write_image(const std::filesystem::path& path, const Image& image);

// In-memory forms of the above (for textures embedded in glTF binaries and the like).
// `what` names the source in error messages. `extension` is ".png", ".jpg", ... as for write_image.
Image decode_image(const uint8_t* bytes, size_t size, const std::string& what, bool keep_channels = false);
std::vector<uint8_t> encode_image(const Image& image, std::string_view extension, const std::string& what);

}  // namespace anamorph

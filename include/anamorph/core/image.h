// A plain 8-bit image (row-major, row 0 at the top, channels interleaved) used across the library
// without pulling OpenCV or GL into public headers. Reading and writing files: anamorph/io/image_io.h.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace anamorph {

struct Image {
  int width = 0;
  int height = 0;
  int channels = 0;           // 1 (mask/grey), 3 (RGB) or 4 (RGBA)
  std::vector<uint8_t> data;  // width * height * channels bytes

  Image() = default;
  Image(int w, int h, int c, uint8_t fill = 0)
      : width(w), height(h), channels(c), data(static_cast<size_t>(w) * h * c, fill) {}

  bool empty() const { return width <= 0 || height <= 0 || data.empty(); }
  uint8_t* pixel(int x, int y) { return data.data() + (static_cast<size_t>(y) * width + x) * channels; }
  const uint8_t* pixel(int x, int y) const {
    return data.data() + (static_cast<size_t>(y) * width + x) * channels;
  }
};

}  // namespace anamorph

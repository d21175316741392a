// Image files through OpenCV imgcodecs. Files are read into memory and decoded with cv::imdecode (so
// the same path serves embedded textures); writes encode to memory and go through
// write_file_atomically, so a failed write never leaves a half-written image.
#include "anamorph/io/image_io.h"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <system_error>
#include <utility>

#include "anamorph/core/error.h"
#include "anamorph/io/atomic_file.h"

namespace anamorph {

namespace fs = std::filesystem;

namespace {

std::string lower_extension(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

// OpenCV Mat (any depth, 1–4 channels, BGR order) → Image (8-bit, RGB order).
Image mat_to_image(cv::Mat mat, bool keep_channels, const std::string& what) {
  if (mat.empty() || mat.cols <= 0 || mat.rows <= 0)
    throw FormatError("'" + what + "' is not a decodable image (empty, corrupt or unsupported format)");
  if (mat.depth() != CV_8U) {
    cv::Mat converted;
    double scale = 1.0;
    if (mat.depth() == CV_16U)
      scale = 1.0 / 257.0;
    else if (mat.depth() == CV_32F || mat.depth() == CV_64F)
      scale = 255.0;
    mat.convertTo(converted, CV_MAKETYPE(CV_8U, mat.channels()), scale);
    mat = converted;
  }
  // Channel shuffles by hand (OpenCV BGR(A) → RGB(A)): keeps io off opencv_imgproc.
  const int in_ch = mat.channels();
  if (in_ch < 1 || in_ch > 4)
    throw FormatError("'" + what + "' has " + std::to_string(in_ch) + " channels; only 1 to 4 are supported");
  const int channels = keep_channels ? (in_ch == 2 ? 4 : in_ch) : 4;
  Image img(mat.cols, mat.rows, channels);
  for (int y = 0; y < mat.rows; ++y) {
    const uint8_t* src = mat.ptr<uint8_t>(y);
    uint8_t* dst = img.pixel(0, y);
    for (int x = 0; x < mat.cols; ++x, src += in_ch, dst += channels) {
      uint8_t rgba[4];
      switch (in_ch) {
        case 1:
          rgba[0] = rgba[1] = rgba[2] = src[0], rgba[3] = 255;
          break;
        case 2:
          rgba[0] = rgba[1] = rgba[2] = src[0], rgba[3] = src[1];
          break;  // grey + alpha
        case 3:
          rgba[0] = src[2], rgba[1] = src[1], rgba[2] = src[0], rgba[3] = 255;
          break;
        default:
          rgba[0] = src[2], rgba[1] = src[1], rgba[2] = src[0], rgba[3] = src[3];
          break;
      }
      std::memcpy(dst, rgba, static_cast<size_t>(channels));
    }
  }
  return img;
}

// Width and height from a PNG or JPEG header (0, 0 when the format is another or the header is cut),
// so that a lying header is refused before the decoder allocates for it.
std::pair<uint32_t, uint32_t> peek_dimensions(const uint8_t* b, size_t n) {
  auto be32 = [&](size_t i) {
    return (uint32_t(b[i]) << 24) | (uint32_t(b[i + 1]) << 16) | (uint32_t(b[i + 2]) << 8) | b[i + 3];
  };
  if (n >= 24 && std::memcmp(b, "\x89PNG\r\n\x1a\n", 8) == 0 && std::memcmp(b + 12, "IHDR", 4) == 0)
    return {be32(16), be32(20)};
  if (n >= 4 && b[0] == 0xFF && b[1] == 0xD8) {  // JPEG: walk the markers to the first SOFn
    size_t i = 2;
    while (i + 9 < n) {
      if (b[i] != 0xFF) return {0, 0};
      const uint8_t marker = b[i + 1];
      if (marker == 0xFF) {
        ++i;
        continue;
      }
      const size_t len = (size_t(b[i + 2]) << 8) | b[i + 3];
      const bool sof = marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
      if (sof) return {(uint32_t(b[i + 7]) << 8) | b[i + 8], (uint32_t(b[i + 5]) << 8) | b[i + 6]};
      if (len < 2) return {0, 0};
      i += 2 + len;
    }
  }
  return {0, 0};
}

constexpr uint64_t kMaxPixels = uint64_t{1} << 28;  // 16384 × 16384; 1 GiB as RGBA
constexpr uint32_t kMaxSide = 65535;

}  // namespace

Image decode_image(const uint8_t* bytes, size_t size, const std::string& what, bool keep_channels) {
  if (size == 0) throw FormatError("'" + what + "' is empty (0 bytes), not an image");
  const auto [w, h] = peek_dimensions(bytes, size);
  if (w > kMaxSide || h > kMaxSide || uint64_t{w} * h > kMaxPixels)
    throw FormatError("'" + what + "' claims " + std::to_string(w) + "×" + std::to_string(h) +
                      " pixels, more than the " + std::to_string(kMaxPixels) + " this reader accepts");
  cv::Mat decoded;
  try {
    const cv::Mat buf(1, static_cast<int>(std::min<size_t>(size, INT32_MAX)), CV_8U,
                      const_cast<uint8_t*>(bytes));
    decoded = cv::imdecode(buf, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw FormatError("'" + what + "' could not be decoded as an image: " + e.what());
  }
  return mat_to_image(decoded, keep_channels, what);
}

Image read_image(const fs::path& path, bool keep_channels) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw IoError("cannot read image '" + path.string() + "': no such file");
  if (fs::is_directory(path, ec)) throw IoError("cannot read image '" + path.string() + "': it is a folder");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot open image '" + path.string() + "' for reading");
  const auto size = fs::file_size(path, ec);
  if (ec) throw IoError("cannot read image '" + path.string() + "': " + ec.message());
  std::vector<uint8_t> bytes(size);
  if (size > 0 && !in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(size)))
    throw IoError("cannot read image '" + path.string() + "'");
  return decode_image(bytes.data(), bytes.size(), path.string(), keep_channels);
}

std::vector<uint8_t> encode_image(const Image& image, std::string_view extension, const std::string& what) {
  if (image.empty())
    throw InputError("cannot write '" + what + "': the image is empty (" + std::to_string(image.width) + "×" +
                     std::to_string(image.height) + ")");
  if (image.channels != 1 && image.channels != 3 && image.channels != 4)
    throw InputError("cannot write '" + what + "': " + std::to_string(image.channels) +
                     " channels (1, 3 or 4 expected)");
  const size_t expected = static_cast<size_t>(image.width) * image.height * image.channels;
  if (image.data.size() != expected)
    throw InputError("cannot write '" + what + "': image holds " + std::to_string(image.data.size()) +
                     " bytes but " + std::to_string(image.width) + "×" + std::to_string(image.height) + "×" +
                     std::to_string(image.channels) + " needs " + std::to_string(expected));
  std::string ext(extension);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  std::vector<int> params;
  bool drop_alpha = false;
  if (ext == ".png") {
    params = {cv::IMWRITE_PNG_COMPRESSION, 6};
  } else if (ext == ".jpg" || ext == ".jpeg") {
    params = {cv::IMWRITE_JPEG_QUALITY, 95};
    drop_alpha = true;
  } else if (ext == ".bmp" || ext == ".tif" || ext == ".tiff") {
  } else {
    throw FormatError("cannot write '" + what + "': unknown image extension '" + ext +
                      "' (supported: .png, .jpg, .jpeg, .bmp, .tif, .tiff)");
  }
  const int out_ch = image.channels == 4 && drop_alpha ? 3 : image.channels;
  cv::Mat bgr(image.height, image.width, CV_8UC(out_ch));
  for (int y = 0; y < image.height; ++y) {
    const uint8_t* src = image.pixel(0, y);
    uint8_t* dst = bgr.ptr<uint8_t>(y);
    for (int x = 0; x < image.width; ++x, src += image.channels, dst += out_ch) {
      if (out_ch == 1) {
        dst[0] = src[0];
        continue;
      }
      dst[0] = src[2], dst[1] = src[1], dst[2] = src[0];
      if (out_ch == 4) dst[3] = src[3];
    }
  }
  std::vector<uint8_t> out;
  try {
    if (!cv::imencode(ext, bgr, out, params))
      throw FormatError("cannot write '" + what + "': OpenCV could not encode " + ext);
  } catch (const cv::Exception& e) {
    throw FormatError("cannot write '" + what + "': encoding failed: " + e.what());
  }
  return out;
}

void write_image(const fs::path& path, const Image& image) {
  const std::vector<uint8_t> bytes = encode_image(image, lower_extension(path), path.string());
  write_file_atomically(path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

}  // namespace anamorph

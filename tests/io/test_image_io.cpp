// Image files: RGBA conversion checked against a hand-written PPM, PNG/JPEG round trips, errors.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/io/image_io.h"

namespace fs = std::filesystem;
using namespace anamorph;

namespace {

class ImageIo : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        fs::temp_directory_path() /
        ("anamorph_image_io_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) +
         "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

Image gradient(int w, int h, int channels) {
  Image img(w, h, channels);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      uint8_t* p = img.pixel(x, y);
      const uint8_t v[4] = {static_cast<uint8_t>(x * 255 / (w - 1)), static_cast<uint8_t>(y * 255 / (h - 1)),
                            static_cast<uint8_t>((x + y) * 127 / (w + h - 2)), static_cast<uint8_t>(200 - x)};
      for (int c = 0; c < channels; ++c) p[c] = v[c];
    }
  return img;
}

void write_bytes(const fs::path& p, const std::string& s) {
  std::ofstream out(p, std::ios::binary);
  out << s;
}

size_t file_count(const fs::path& dir) {
  size_t n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++n;
  return n;
}

}  // namespace

TEST_F(ImageIo, ChannelOrderIsRgbAgainstHandWrittenPpm) {
  // PPM (P6) stores RGB in file order: an independent reference for the BGR → RGB conversion.
  std::string ppm = "P6\n3 1\n255\n";
  ppm += std::string("\xff\x00\x00", 3) + std::string("\x00\xff\x00", 3) + std::string("\x00\x00\xff", 3);
  write_bytes(dir_ / "rgb.ppm", ppm);
  const Image img = read_image(dir_ / "rgb.ppm");
  ASSERT_EQ(img.width, 3);
  ASSERT_EQ(img.height, 1);
  ASSERT_EQ(img.channels, 4);
  for (int x = 0; x < 3; ++x)
    for (int c = 0; c < 3; ++c) EXPECT_EQ(img.pixel(x, 0)[c], c == x ? 255 : 0) << "pixel " << x;
  EXPECT_EQ(img.pixel(0, 0)[3], 255);
  const Image rgb = read_image(dir_ / "rgb.ppm", true);
  EXPECT_EQ(rgb.channels, 3);
  EXPECT_EQ(rgb.pixel(2, 0)[2], 255);
}

TEST_F(ImageIo, GreyExpandsToOpaqueRgba) {
  write_bytes(dir_ / "grey.pgm", std::string("P5\n2 1\n255\n") + std::string("\x10\xf0", 2));
  const Image img = read_image(dir_ / "grey.pgm");
  ASSERT_EQ(img.channels, 4);
  EXPECT_EQ(img.pixel(0, 0)[0], 0x10);
  EXPECT_EQ(img.pixel(0, 0)[1], 0x10);
  EXPECT_EQ(img.pixel(0, 0)[2], 0x10);
  EXPECT_EQ(img.pixel(0, 0)[3], 255);
  EXPECT_EQ(img.pixel(1, 0)[2], 0xf0);
  EXPECT_EQ(read_image(dir_ / "grey.pgm", true).channels, 1);
}

TEST_F(ImageIo, PngRoundTripIsExactForEveryChannelCount) {
  for (int channels : {1, 3, 4}) {
    const Image img = gradient(37, 21, channels);
    const fs::path p = dir_ / ("img" + std::to_string(channels) + ".png");
    write_image(p, img);
    const Image back = read_image(p, true);
    EXPECT_EQ(back.channels, channels);
    EXPECT_EQ(back.width, 37);
    EXPECT_EQ(back.height, 21);
    EXPECT_EQ(back.data, img.data) << channels << " channels";
  }
  EXPECT_EQ(file_count(dir_), 3u) << "no temporaries left behind";
}

TEST_F(ImageIo, JpegRoundTripIsCloseAndOpaque) {
  const Image img = gradient(64, 48, 4);
  write_image(dir_ / "img.jpg", img);
  const Image back = read_image(dir_ / "img.jpg");
  ASSERT_EQ(back.width, 64);
  ASSERT_EQ(back.height, 48);
  double err = 0;
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) {
      for (int c = 0; c < 3; ++c) err += std::abs(back.pixel(x, y)[c] - img.pixel(x, y)[c]);
      EXPECT_EQ(back.pixel(x, y)[3], 255);
    }
  EXPECT_LT(err / (64 * 48 * 3), 3.0) << "mean absolute error in 8-bit levels";
}

TEST_F(ImageIo, ReadErrorsAreTyped) {
  EXPECT_THROW(read_image(dir_ / "missing.png"), IoError);
  write_bytes(dir_ / "empty.png", "");
  try {
    read_image(dir_ / "empty.png");
    FAIL() << "empty file accepted";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("empty.png"), std::string::npos) << e.what();
  }
  write_bytes(dir_ / "text.png", "this is not a PNG file at all, just words\n");
  EXPECT_THROW(read_image(dir_ / "text.png"), FormatError);
  write_bytes(dir_ / "cut.png", std::string("\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16));
  EXPECT_THROW(read_image(dir_ / "cut.png"), FormatError);
}

TEST_F(ImageIo, WriteErrorsAreTypedAndLeaveNothing) {
  EXPECT_THROW(write_image(dir_ / "empty.png", Image()), InputError);
  Image bad(4, 4, 4);
  bad.data.resize(10);
  EXPECT_THROW(write_image(dir_ / "bad.png", bad), InputError);
  try {
    write_image(dir_ / "img.xyz", gradient(4, 4, 3));
    FAIL() << "unknown extension accepted";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find(".png"), std::string::npos) << "lists supported: " << e.what();
  }
  EXPECT_THROW(write_image(dir_ / "no_such_folder" / "img.png", gradient(4, 4, 3)), IoError);
  EXPECT_EQ(file_count(dir_), 0u);
}

TEST_F(ImageIo, DecodeAndEncodeInMemory) {
  const Image img = gradient(9, 7, 4);
  const std::vector<uint8_t> png = encode_image(img, ".png", "memory");
  ASSERT_GT(png.size(), 8u);
  EXPECT_EQ(png[1], 'P');
  const Image back = decode_image(png.data(), png.size(), "memory");
  EXPECT_EQ(back.data, img.data);
  EXPECT_THROW(decode_image(png.data(), 0, "memory"), FormatError);
}

TEST_F(ImageIo, LyingHeaderIsRefusedBeforeDecoding) {
  // A valid PNG whose IHDR is patched to claim 100000 × 100000 pixels (40 GB as RGBA).
  std::vector<uint8_t> png = encode_image(gradient(4, 4, 4), ".png", "memory");
  for (int k : {16, 20}) png[k] = 0, png[k + 1] = 0x01, png[k + 2] = 0x86, png[k + 3] = 0xA0;
  try {
    decode_image(png.data(), png.size(), "liar.png");
    FAIL() << "lying header accepted";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("100000"), std::string::npos) << e.what();
  }
  // JPEG: the same through its SOF marker.
  std::vector<uint8_t> jpg = encode_image(gradient(8, 8, 3), ".jpg", "memory");
  size_t i = 2;
  while (i + 9 < jpg.size() && !(jpg[i + 1] >= 0xC0 && jpg[i + 1] <= 0xC2))
    i += 2 + ((jpg[i + 2] << 8) | jpg[i + 3]);
  ASSERT_LT(i + 9, jpg.size());
  jpg[i + 5] = jpg[i + 6] = jpg[i + 7] = jpg[i + 8] = 0xFF;
  EXPECT_THROW(decode_image(jpg.data(), jpg.size(), "liar.jpg"), FormatError);
}

// Video export: GIF frames and colours read back with giflib, MP4 decoded with OpenCV, PNG folders;
// nothing is left behind by an export that does not finish.
#include <gif_lib.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/videoio.hpp>

#include "anamorph/core/error.h"
#include "anamorph/io/image_io.h"
#include "anamorph/io/video_io.h"

namespace fs = std::filesystem;
using namespace anamorph;

namespace {
fs::path temp_dir(const char* name) {
  const fs::path d =
      fs::temp_directory_path() / (std::string("anamorph_video_") + name + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}
// Frame i: left half red, right half a grey level that changes with i.
Image frame(int i, int w = 64, int h = 48) {
  Image f(w, h, 4, 255);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      uint8_t* p = f.pixel(x, y);
      if (x < w / 2) {
        p[0] = 255, p[1] = 0, p[2] = 0;
      } else {
        p[0] = p[1] = p[2] = static_cast<uint8_t>(40 * i);
      }
    }
  return f;
}
}  // namespace

TEST(VideoIo, KindFromPath) {
  EXPECT_EQ(video_kind_for("a.mp4"), VideoKind::kMp4);
  EXPECT_EQ(video_kind_for("a.GIF"), VideoKind::kGif);
  EXPECT_EQ(video_kind_for("frames/"), VideoKind::kFolder);
  EXPECT_THROW(video_kind_for("a.avi"), InputError);
}

TEST(VideoIo, GifHoldsEveryFrameWithItsColours) {
  const fs::path d = temp_dir("gif");
  const fs::path f = d / "t.gif";
  {
    VideoWriter w(f, 10);
    for (int i = 0; i < 4; ++i) w.add_frame(frame(i));
    w.finish();
  }
  int err = 0;
  GifFileType* g = DGifOpenFileName(f.c_str(), &err);
  ASSERT_NE(g, nullptr);
  ASSERT_EQ(DGifSlurp(g), GIF_OK);
  EXPECT_EQ(g->ImageCount, 4);
  EXPECT_EQ(g->SWidth, 64);
  EXPECT_EQ(g->SHeight, 48);
  for (int i = 0; i < g->ImageCount; ++i) {
    const SavedImage& im = g->SavedImages[i];
    const ColorMapObject* map = im.ImageDesc.ColorMap ? im.ImageDesc.ColorMap : g->SColorMap;
    const GifColorType left = map->Colors[im.RasterBits[10 * 64 + 5]];
    const GifColorType right = map->Colors[im.RasterBits[10 * 64 + 50]];
    EXPECT_GT(left.Red, 240);
    EXPECT_LT(left.Green, 16);
    EXPECT_NEAR(right.Red, 40 * i, 8);
  }
  DGifCloseFile(g, &err);
  EXPECT_NE(fs::status(f).permissions() & fs::perms::others_read, fs::perms::none);  // not owner-only
  EXPECT_EQ(std::distance(fs::directory_iterator(d), fs::directory_iterator{}), 1);
  fs::remove_all(d);
}

TEST(VideoIo, Mp4DecodesToTheFrameCount) {
  const fs::path d = temp_dir("mp4");
  const fs::path f = d / "t.mp4";
  {
    VideoWriter w(f, 10);
    for (int i = 0; i < 6; ++i) w.add_frame(frame(i, 65, 47));  // odd sizes are padded
    w.finish();
  }
  cv::VideoCapture cap(f.string(), cv::CAP_FFMPEG);
  ASSERT_TRUE(cap.isOpened());
  int n = 0;
  cv::Mat m;
  while (cap.read(m)) {
    EXPECT_EQ(m.cols, 66);
    EXPECT_EQ(m.rows, 48);
    const cv::Vec3b left = m.at<cv::Vec3b>(20, 5);  // BGR
    EXPECT_GT(left[2], 200);
    ++n;
  }
  EXPECT_EQ(n, 6);
  fs::remove_all(d);
}

TEST(VideoIo, FolderOfPngs) {
  const fs::path d = temp_dir("dir");
  VideoWriter w(d / "frames/", 24);
  for (int i = 0; i < 3; ++i) w.add_frame(frame(i));
  w.finish();
  const Image back = read_image(d / "frames" / "frame_00002.png");
  EXPECT_EQ(back.width, 64);
  EXPECT_EQ(back.pixel(50, 10)[0], 80);
  fs::remove_all(d);
}

TEST(VideoIo, UnfinishedOrBadExportLeavesNothing) {
  const fs::path d = temp_dir("bad");
  {
    VideoWriter w(d / "t.gif", 10);
    w.add_frame(frame(0));
    EXPECT_THROW(w.add_frame(frame(1, 32, 32)), InputError);
  }
  EXPECT_TRUE(fs::is_empty(d));
  EXPECT_THROW(VideoWriter(d / "t.gif", 0.0), InputError);
  EXPECT_THROW(VideoWriter(d / "missing" / "t.gif", 10), IoError);
  VideoWriter empty(d / "e.gif", 10);
  EXPECT_THROW(empty.finish(), InputError);
  fs::remove_all(d);
}

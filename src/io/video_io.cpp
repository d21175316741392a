// MP4 / GIF / PNG-folder writers behind anamorph::VideoWriter.
#include "anamorph/io/video_io.h"

#include <gif_lib.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstring>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <system_error>
#include <vector>

#include "anamorph/core/error.h"
#include "anamorph/io/image_io.h"

namespace anamorph {

namespace fs = std::filesystem;

VideoKind video_kind_for(const fs::path& path) {
  const std::string s = path.string();
  std::error_code ec;
  if (!s.empty() && (s.back() == '/' || fs::is_directory(path, ec))) return VideoKind::kFolder;
  std::string ext = path.extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".mp4") return VideoKind::kMp4;
  if (ext == ".gif") return VideoKind::kGif;
  throw InputError("cannot write a video to '" + s + "': use a .mp4 or .gif file, or a folder ending in '/'");
}

namespace {
// RGB bytes of a frame (alpha dropped), width × height × 3.
std::vector<uint8_t> to_rgb(const Image& f) {
  if (f.channels != 3 && f.channels != 4) throw InputError("video frames must be RGB or RGBA");
  std::vector<uint8_t> rgb(static_cast<size_t>(f.width) * f.height * 3);
  for (size_t i = 0, n = static_cast<size_t>(f.width) * f.height; i < n; ++i)
    std::memcpy(&rgb[3 * i], &f.data[i * f.channels], 3);
  return rgb;
}
}  // namespace

struct VideoWriter::Impl {
  fs::path path, tmp;
  VideoKind kind;
  double fps;
  int width = 0, height = 0;
  size_t count = 0;
  bool finished = false;
  cv::VideoWriter mp4;
  GifFileType* gif = nullptr;

  void open(int w, int h) {
    width = w;
    height = h;
    if (kind == VideoKind::kMp4) {
      // H.264 wants even sizes; frames are padded by one pixel when needed.
      const cv::Size size(w + (w & 1), h + (h & 1));
      for (int fcc :
           {cv::VideoWriter::fourcc('a', 'v', 'c', '1'), cv::VideoWriter::fourcc('m', 'p', '4', 'v')}) {
        if (mp4.open(tmp.string(), cv::CAP_FFMPEG, fcc, fps, size)) return;
      }
      throw IoError("cannot write MP4 '" + path.string() +
                    "': no H.264/MPEG-4 encoder in OpenCV's FFmpeg backend");
    }
    if (kind == VideoKind::kGif) {
      int err = 0;
      gif = EGifOpenFileName(tmp.c_str(), false, &err);
      if (!gif) throw IoError("cannot write GIF '" + path.string() + "': " + GifErrorString(err));
      EGifSetGifVersion(gif, true);
      if (EGifPutScreenDesc(gif, w, h, 8, 0, nullptr) == GIF_ERROR)
        throw IoError("cannot write GIF '" + path.string() + "': " + GifErrorString(gif->Error));
      // NETSCAPE2.0 application extension: loop forever.
      const unsigned char app[] = "NETSCAPE2.0";
      const unsigned char loop[] = {1, 0, 0};
      if (EGifPutExtensionLeader(gif, APPLICATION_EXT_FUNC_CODE) == GIF_ERROR ||
          EGifPutExtensionBlock(gif, 11, app) == GIF_ERROR ||
          EGifPutExtensionBlock(gif, 3, loop) == GIF_ERROR || EGifPutExtensionTrailer(gif) == GIF_ERROR)
        throw IoError("cannot write GIF '" + path.string() + "': " + GifErrorString(gif->Error));
    }
  }

  void add_gif(const Image& f) {
    const std::vector<uint8_t> rgb = to_rgb(f);
    const size_t n = static_cast<size_t>(f.width) * f.height;
    std::vector<GifByteType> r(n), g(n), b(n), out(n);
    for (size_t i = 0; i < n; ++i) {
      r[i] = rgb[3 * i];
      g[i] = rgb[3 * i + 1];
      b[i] = rgb[3 * i + 2];
    }
    int colors = 256;
    GifColorType palette[256];
    if (GifQuantizeBuffer(f.width, f.height, &colors, r.data(), g.data(), b.data(), out.data(), palette) ==
        GIF_ERROR)
      throw IoError("cannot write GIF '" + path.string() + "': colour quantisation failed");
    int bits = 1;
    while ((1 << bits) < colors) ++bits;
    ColorMapObject* map = GifMakeMapObject(1 << bits, nullptr);
    for (int i = 0; i < (1 << bits); ++i) map->Colors[i] = i < colors ? palette[i] : GifColorType{0, 0, 0};
    GraphicsControlBlock gcb{};
    gcb.DelayTime = static_cast<int>(std::lround(100.0 / fps));
    gcb.TransparentColor = NO_TRANSPARENT_COLOR;
    GifByteType ext[4];
    const size_t len = EGifGCBToExtension(&gcb, ext);
    bool ok = EGifPutExtension(gif, GRAPHICS_EXT_FUNC_CODE, static_cast<int>(len), ext) != GIF_ERROR &&
              EGifPutImageDesc(gif, 0, 0, f.width, f.height, false, map) != GIF_ERROR;
    for (int y = 0; ok && y < f.height; ++y)
      ok = EGifPutLine(gif, out.data() + static_cast<size_t>(y) * f.width, f.width) != GIF_ERROR;
    GifFreeMapObject(map);
    if (!ok) throw IoError("cannot write GIF '" + path.string() + "': " + GifErrorString(gif->Error));
  }

  void close_gif() {
    if (!gif) return;
    int err = 0;
    const bool ok = EGifCloseFile(gif, &err) != GIF_ERROR;
    gif = nullptr;
    if (!ok) throw IoError("cannot write GIF '" + path.string() + "': " + GifErrorString(err));
  }
};

VideoWriter::VideoWriter(const fs::path& path, double fps) : impl_(std::make_unique<Impl>()) {
  if (!(fps > 0) || !std::isfinite(fps))
    throw InputError("frame rate must be positive, got " + std::to_string(fps));
  impl_->path = path;
  impl_->kind = video_kind_for(path);
  impl_->fps = fps;
  std::error_code ec;
  if (impl_->kind == VideoKind::kFolder) {
    fs::create_directories(path, ec);
    if (ec) throw IoError("cannot create folder '" + path.string() + "': " + ec.message());
  } else {
    const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
    if (!fs::is_directory(dir, ec))
      throw IoError("cannot write '" + path.string() + "': folder '" + dir.string() + "' does not exist");
    impl_->tmp =
        dir / ("." + path.stem().string() + ".tmp-" + std::to_string(::getpid()) + path.extension().string());
  }
}

VideoWriter::~VideoWriter() {
  if (impl_->finished) return;
  impl_->mp4.release();
  if (impl_->gif) {
    int err = 0;
    EGifCloseFile(impl_->gif, &err);
  }
  std::error_code ec;
  if (!impl_->tmp.empty()) fs::remove(impl_->tmp, ec);
}

void VideoWriter::add_frame(const Image& f) {
  if (f.empty()) throw InputError("video frame is empty");
  if (impl_->count == 0) impl_->open(f.width, f.height);
  if (f.width != impl_->width || f.height != impl_->height)
    throw InputError("video frame " + std::to_string(impl_->count) + " is " + std::to_string(f.width) + "x" +
                     std::to_string(f.height) + ", the first was " + std::to_string(impl_->width) + "x" +
                     std::to_string(impl_->height));
  switch (impl_->kind) {
    case VideoKind::kFolder: {
      char name[32];
      std::snprintf(name, sizeof name, "frame_%05zu.png", impl_->count);
      write_image(impl_->path / name, f);
      break;
    }
    case VideoKind::kMp4: {
      std::vector<uint8_t> rgb = to_rgb(f);
      cv::Mat m(f.height, f.width, CV_8UC3, rgb.data()), bgr;
      cv::cvtColor(m, bgr, cv::COLOR_RGB2BGR);
      if (bgr.cols & 1 || bgr.rows & 1)
        cv::copyMakeBorder(bgr, bgr, 0, bgr.rows & 1, 0, bgr.cols & 1, cv::BORDER_REPLICATE);
      impl_->mp4.write(bgr);
      break;
    }
    case VideoKind::kGif:
      impl_->add_gif(f);
      break;
  }
  ++impl_->count;
}

void VideoWriter::finish() {
  if (impl_->finished) return;
  if (impl_->count == 0) throw InputError("no frames to write to '" + impl_->path.string() + "'");
  impl_->mp4.release();
  impl_->close_gif();
  if (!impl_->tmp.empty()) {
    std::error_code ec;
    if (!fs::exists(impl_->tmp, ec) || fs::file_size(impl_->tmp, ec) == 0)
      throw IoError("writing '" + impl_->path.string() + "' produced no data");
    // giflib creates its file owner-only (0600); give it the usual permissions (0666 less umask).
    const mode_t mask = ::umask(0);
    ::umask(mask);
    fs::permissions(impl_->tmp, static_cast<fs::perms>(0666 & ~mask), ec);
    fs::rename(impl_->tmp, impl_->path, ec);
    if (ec) throw IoError("cannot write '" + impl_->path.string() + "': " + ec.message());
  }
  impl_->finished = true;
}

size_t VideoWriter::frames() const { return impl_->count; }

}  // namespace anamorph

// Writing image sequences: MP4 (H.264 through OpenCV's FFmpeg backend, MPEG-4 part 2 as a fallback),
// animated GIF (giflib, a median-cut palette per frame), or a folder of numbered PNGs.
// MP4 and GIF go to a temporary file renamed on finish(), so an interrupted export leaves nothing.
#pragma once

#include <filesystem>
#include <memory>

#include "anamorph/core/image.h"

namespace anamorph {

enum class VideoKind { kMp4, kGif, kFolder };

// ".mp4" → kMp4, ".gif" → kGif, a path ending in '/' or an existing folder → kFolder; anything else
// is an InputError listing the choices.
VideoKind video_kind_for(const std::filesystem::path& path);

class VideoWriter {
 public:
  // fps > 0. Frames must all have the size of the first one (RGB or RGBA; alpha is dropped).
  VideoWriter(const std::filesystem::path& path, double fps);
  ~VideoWriter();  // without finish(): removes the temporary, the destination is untouched
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;

  void add_frame(const Image& frame);
  // Completes the file (renames the temporary into place). Throws IoError.
  void finish();
  size_t frames() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace anamorph

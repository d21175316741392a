// Fuzz target: image files as used for masks and references (decode_image, the in-memory decoder that
// read_image reads files into). The first byte chooses RGBA or the stored channels (masks).
#include "anamorph/io/image_io.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace anamorph;
  if (size < 1) return 0;
  const bool keep_channels = data[0] & 1;
  fuzz::expect_clean("image", [&] {
    const Image im = decode_image(data + 1, size - 1, "fuzz image", keep_channels);
    const bool channels_ok =
        keep_channels ? (im.channels == 1 || im.channels == 3 || im.channels == 4) : im.channels == 4;
    if (im.width <= 0 || im.height <= 0 || !channels_ok ||
        im.data.size() != static_cast<size_t>(im.width) * im.height * im.channels)
      fuzz::fail("image", "a decoded image with inconsistent size or channels");
  });
  return 0;
}

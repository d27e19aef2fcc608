// libFuzzer target: decode_image (image.hpp, what cmnd reads every map image with) on arbitrary
// bytes must either throw MapIoError or return a consistent image; an 8-bit grey or RGB one must
// survive encoding and decoding again unchanged. Any other exception, a sanitizer report or a
// difference is a bug. libpng runs with its error handler here, so a longjmp that skips a
// destructor or leaks shows up under ASan.

#include <cstdint>
#include <cstdlib>
#include <string_view>
#include <vector>

#include "estimators/map_io/image.hpp"
#include "estimators/map_io/map_io_error.hpp"

namespace {

bool consistent(const cmn::Image& image) {
  if (image.width < 1 || image.height < 1 || image.width > cmn::kMaxImageSidePx || image.height > cmn::kMaxImageSidePx) {
    return false;
  }
  if (image.channels < 1 || image.channels > 4 || (image.bit_depth != 8 && image.bit_depth != 16)) return false;
  const std::size_t n = static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height) *
                        static_cast<std::size_t>(image.channels);
  if (image.samples.size() != n) return false;
  if (image.bit_depth == 8) {
    for (const std::uint16_t s : image.samples) {
      if (s > 255) return false;
    }
  }
  return true;
}

// A PNG compresses well enough that a few bytes can declare 20000 x 20000 px RGBA of 16 bits,
// which decode_image rightly accepts but which is over libFuzzer's memory limit: skipped.
bool huge_png(const std::uint8_t* data, std::size_t size) {
  if (size < 24 || std::string_view(reinterpret_cast<const char*>(data), 8) != "\x89PNG\r\n\x1a\n") return false;
  const auto u32 = [&](std::size_t at) {
    return (std::uint64_t{data[at]} << 24) | (std::uint64_t{data[at + 1]} << 16) | (std::uint64_t{data[at + 2]} << 8) |
           data[at + 3];
  };
  return u32(16) * u32(20) > (std::uint64_t{1} << 22);
}

void check_round_trip(const cmn::Image& image) {
  if (image.bit_depth != 8 || (image.channels != 1 && image.channels != 3)) return;
  const std::vector<std::uint8_t> narrow(image.samples.begin(), image.samples.end());
  std::vector<std::uint8_t> png;
  if (image.channels == 1) {
    png = cmn::encode_grey_png(image.width, image.height, narrow);
  } else {
    cmn::Canvas canvas(image.width, image.height);
    canvas.rgb = narrow;
    png = cmn::encode_png(canvas);
  }
  const cmn::Image back =
      cmn::decode_image(std::string_view(reinterpret_cast<const char*>(png.data()), png.size()), "re-encoded.png");
  if (back.channels != image.channels || back.bit_depth != 8 || back.samples != image.samples) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (huge_png(data, size)) return 0;
  cmn::Image image;
  try {
    image = cmn::decode_image(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.img");
  } catch (const cmn::MapIoError&) {
    return 0;
  }
  if (!consistent(image)) std::abort();
  check_round_trip(image);
  return 0;
}

#pragma once
// Images without OpenCV, so that cmnd can read its maps and draw its snapshot with libpng alone
// (issue 14: OpenCV brings Mesa and LLVM onto a robot's disk, docs/packaging.md).
//
//  - Image: what a decoder returns. 8- or 16-bit samples, 1..4 channels interleaved row-major
//    (1 grey, 2 grey + alpha, 3 RGB, 4 RGBA), every sample held as a uint16 (8-bit ones 0..255).
//  - Canvas: what the renderers draw on. 8-bit RGB, row-major, 3 bytes a pixel.
//
// Decoding reads PNG (libpng: any bit depth, palette, grey, alpha, interlace) and Netpbm PGM / PPM
// (P2, P3, P5, P6; maxval up to 65535). Other formats (JPEG, BMP, ...) are refused by name: cmn-map,
// which links OpenCV, imports photos (estimators/map_io/photo.hpp).

#include <cstdint>
#include <filesystem>
#include <string_view>
#include <vector>

namespace cmn {

inline constexpr int kMaxImageSidePx = 20000;

struct Image {
  int width = 0;
  int height = 0;
  int channels = 1;   // 1..4
  int bit_depth = 8;  // 8 or 16
  std::vector<std::uint16_t> samples;  // width * height * channels

  bool empty() const { return width == 0 || height == 0; }
  std::uint16_t at(int x, int y, int channel = 0) const {
    return samples[(static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x)) *
                       static_cast<std::size_t>(channels) + static_cast<std::size_t>(channel)];
  }
};

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
  friend bool operator==(const Rgb&, const Rgb&) = default;
};

struct Canvas {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;  // width * height * 3

  Canvas() = default;
  Canvas(int w, int h, Rgb fill = {255, 255, 255});
  bool empty() const { return width == 0 || height == 0; }
  bool contains(int x, int y) const { return x >= 0 && y >= 0 && x < width && y < height; }
  Rgb at(int x, int y) const {
    const std::size_t i = index(x, y);
    return {rgb[i], rgb[i + 1], rgb[i + 2]};
  }
  // Out-of-bounds writes are clipped (dropped), so drawing code need not clip.
  void set(int x, int y, Rgb c) {
    if (!contains(x, y)) return;
    const std::size_t i = index(x, y);
    rgb[i] = c.r;
    rgb[i + 1] = c.g;
    rgb[i + 2] = c.b;
  }

 private:
  std::size_t index(int x, int y) const {
    return (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x)) * 3;
  }
};

// Decodes the bytes of a PNG or PGM / PPM file. Throws MapIoError naming `path` (used only for the
// message): empty, unknown or unsupported format, truncated, corrupt, or over kMaxImageSidePx a
// side (checked from the header, before decoding).
Image decode_image(std::string_view bytes, const std::filesystem::path& path);
// Reads and decodes a file; MapIoError also when it cannot be read.
Image read_image(const std::filesystem::path& path);

// PNG bytes of a canvas (8-bit RGB) or of an 8-bit grey image (`grey.size() == width * height`).
std::vector<std::uint8_t> encode_png(const Canvas& canvas);
std::vector<std::uint8_t> encode_grey_png(int width, int height, const std::vector<std::uint8_t>& grey);
// Writes the canvas as a PNG, atomically; MapIoError, also when `path` does not end in .png.
void write_png(const std::filesystem::path& path, const Canvas& canvas);

}  // namespace cmn

#pragma once
// PNG through libpng, for image.cpp (which dispatches on the format); not for other callers.
//
// libpng reports errors by calling an error function that must not return. Ours records the
// message and longjmps back to the one setjmp of the step that called libpng; the steps hold no
// C++ object that the jump could skip, so every error becomes a MapIoError and libpng prints
// nothing (its warnings are dropped, as OpenCV drops them).

#include <cstdint>
#include <filesystem>
#include <string_view>
#include <vector>

#include "estimators/map_io/image.hpp"

namespace cmn::png_codec {

inline constexpr std::string_view kSignature("\x89PNG\r\n\x1a\n", 8);

// Decodes `bytes` (which start with kSignature) as image.hpp's decode_image does: palette to RGB,
// tRNS to alpha, grey of 1, 2 or 4 bits to 8, 16 bits kept, interlacing undone, no gamma applied.
// Throws MapIoError naming `path`: truncated, an IHDR over kMaxImageSidePx a side (checked before
// anything is allocated), a CRC or zlib error, too little image data.
Image decode(std::string_view bytes, const std::filesystem::path& path);

// PNG bytes of 8-bit interleaved samples, `channels` 1 (grey) or 3 (RGB), rows top to bottom.
// Throws std::invalid_argument for a bad size and std::runtime_error if libpng fails.
std::vector<std::uint8_t> encode(int width, int height, int channels, const std::uint8_t* samples);

}  // namespace cmn::png_codec

#pragma once
// Netpbm greymaps and pixmaps, for image.cpp (which dispatches on the format); not for other callers.

#include <filesystem>
#include <string_view>

#include "estimators/map_io/image.hpp"

namespace cmn::netpbm {

// True when `bytes` start like a PGM or PPM this reader decodes: P2 / P5 (grey) or P3 / P6 (RGB).
bool is_greymap_or_pixmap(std::string_view bytes);

// Decodes a P2, P3, P5 or P6 file: header fields separated by whitespace and `#` comments, maxval
// 1..65535; binary samples are bytes up to maxval 255 and big-endian pairs above. Samples are
// scaled to the full range of the image's depth (0..255 up to maxval 255, else 0..65535), so a
// maxval of 255 or 65535 keeps them as stored. Throws MapIoError naming `path`: malformed header,
// 0 or over kMaxImageSidePx a side (checked before allocating), truncated body, a sample over maxval.
Image decode(std::string_view bytes, const std::filesystem::path& path);

}  // namespace cmn::netpbm

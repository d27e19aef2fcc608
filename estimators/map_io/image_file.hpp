#pragma once
// Reading an image file for any map reader: PNG, JPEG, PGM/PPM, BMP, with alpha, 8 or 16 bit.
// Truncated files are recognised before decoding, so no decoder prints its own complaint, and
// every failure is one MapIoError naming the file.

#include <filesystem>
#include <opencv2/core.hpp>

namespace cmn {

inline constexpr int kMaxImageSidePx = 20000;

// cv::IMREAD_UNCHANGED semantics, except that a JPEG is read as 3-channel colour turned upright
// per its EXIF orientation. Throws MapIoError: no such file, empty, unknown format, truncated,
// undecodable, or over kMaxImageSidePx a side (checked from the header, before decoding).
cv::Mat read_image(const std::filesystem::path& path);

// Writes `image` (8-bit, 1/3/4 channels) as a PNG, atomically (nothing left behind on failure).
// Throws MapIoError, also when `path` does not end in .png.
void write_png(const std::filesystem::path& path, const cv::Mat& image);

}  // namespace cmn

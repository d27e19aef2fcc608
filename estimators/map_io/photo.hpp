#pragma once
// Photos and scans, for the tools that link OpenCV (cmn-map imports drawn maps from photos; cmn-map
// and cmn-sim draw their pictures with it). Part of cmn_map_io_cv: cmnd reads its maps with
// image.hpp alone.

#include <filesystem>
#include <opencv2/core.hpp>

#include "estimators/map_io/image.hpp"

namespace cmn {

// Reads a PNG, JPEG, PGM / PPM / PBM or BMP with cv::IMREAD_UNCHANGED semantics, except that a
// JPEG is read as 3-channel colour turned upright per its EXIF orientation (a phone stores the
// sensor's pixels and a tag saying how to turn them). PNG and PGM / PPM go through image.hpp's
// decoder (to_mat of read_image), the others through OpenCV. Throws MapIoError: no such file,
// empty, unknown format, truncated, undecodable, or over kMaxImageSidePx a side (checked from the
// header, before decoding).
cv::Mat read_photo(const std::filesystem::path& path);

// An Image in OpenCV's layout, as cv::imdecode(IMREAD_UNCHANGED) gives the same file: CV_8U or
// CV_16U by bit depth; grey stays one channel, RGB becomes BGR, RGBA and grey + alpha become BGRA.
// An empty Image gives an empty Mat. Throws std::invalid_argument for an inconsistent Image.
cv::Mat to_mat(const Image& image);
// A canvas as CV_8UC3, BGR.
cv::Mat to_mat(const Canvas& canvas);

// An 8-bit BGR image as a canvas; grey (CV_8UC1) is accepted too, and BGRA with its alpha dropped.
// Throws std::invalid_argument for any other type.
Canvas from_mat(const cv::Mat& bgr);
// The inverse of to_mat(Image) for 1-, 3- and 4-channel CV_8U / CV_16U images (grey, BGR, BGRA
// become grey, RGB, RGBA). Throws std::invalid_argument for any other type.
Image to_image(const cv::Mat& mat);

}  // namespace cmn

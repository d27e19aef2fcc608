#pragma once
// Pure conversions for the RealSense D4xx streams: a Z16 depth image to a point cloud in the robot
// frame, and a YUYV (4:2:2) image to 8-bit RGB. No device, no clock, no threads: the driver
// (realsense_camera.hpp) stamps the output; tests and the bench call these directly.
//
// Frames, mount pose and depth units: estimators/depth_camera.hpp, whose types these are.
//
// Allocation: project() and yuyv_to_rgb() reuse the output's storage and allocate only when the
// output must grow beyond what it held before.

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "estimators/depth_camera.hpp"
#include "hal/types.hpp"

namespace cmn::hal::realsense {

using DepthIntrinsics = cmn::DepthIntrinsics;
using MountPose = cmn::MountPose;

struct ProjectionParams {
  DepthIntrinsics intrinsics;
  MountPose mount;
  double depth_units_m = 0.001;  // metres per Z16 count, > 0
  int decimation = 1;            // use every Nth pixel in both axes, >= 1
  float min_depth_m = 0.1f;      // depths outside [min, max] are dropped
  float max_depth_m = 10.0f;
};

using Z16View = cmn::Z16View;

// A YUYV image: Y0 U Y1 V per pair of pixels, rows `stride_bytes` apart (>= 2 * width_px); width
// even.
struct YuyvView {
  const std::uint8_t* data = nullptr;
  int width_px = 0;
  int height_px = 0;
  std::size_t stride_bytes = 0;
};

// Projects Z16 images of one size with fixed parameters. Construction precomputes the per-column
// and per-row ray slopes for that size (it allocates); project() does not, beyond growing `out`.
class DepthProjector {
 public:
  // Throws std::invalid_argument on non-positive focal lengths, depth units or decimation, a
  // min depth above the max, or a non-positive image size.
  DepthProjector(const ProjectionParams& params, int width_px, int height_px);

  // Replaces out.points_m with the frame's valid points in the robot frame and sets
  // out.stamp_ns = stamp_ns. Throws std::invalid_argument if the view's size differs from the
  // constructor's or its stride is too small.
  void project(const Z16View& image, TimeNs stamp_ns, PointCloudSample& out) const;

  int width_px() const noexcept { return width_; }
  int height_px() const noexcept { return height_; }
  const ProjectionParams& params() const noexcept { return params_; }
  // Row-major 3x3 rotation from the optical frame to the robot frame (mount included).
  const std::array<double, 9>& rotation() const noexcept { return rot_; }

 private:
  ProjectionParams params_;
  int width_ = 0;
  int height_ = 0;
  std::array<double, 9> rot_{};
  std::array<float, 9> rot_f_{};
  std::array<float, 3> trans_f_{};
  std::vector<float> col_slope_;  // (u - ppx) / fx for the decimated columns
  std::vector<float> row_slope_;  // (v - ppy) / fy for the decimated rows
  std::uint16_t min_raw_ = 1;     // Z16 range accepted, from min/max depth and the units
  std::uint16_t max_raw_ = 0xFFFF;
};

// YUYV to RGB with the BT.601 Y'CbCr encoding at limited range (Y' 16..235, Cb/Cr 16..240 around
// 128), the default of V4L2_COLORSPACE_SMPTE170M and of UVC's bMatrixCoefficients. Resizes `out`
// to width*height*3 (allocating only when it grows) and sets its size and stamp. Throws
// std::invalid_argument on an odd width or a short stride.
void yuyv_to_rgb(const YuyvView& image, TimeNs stamp_ns, ColorImage& out);

}  // namespace cmn::hal::realsense

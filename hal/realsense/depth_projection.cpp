#include "hal/realsense/depth_projection.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

namespace cmn::hal::realsense {
namespace {

std::uint16_t depth_to_raw(double depth_m, double units_m, bool round_up) {
  const double counts = depth_m / units_m;
  const double r = round_up ? std::ceil(counts) : std::floor(counts);
  return static_cast<std::uint16_t>(std::clamp(r, 0.0, 65535.0));
}

std::uint8_t clamp_u8(int v) { return static_cast<std::uint8_t>(std::clamp(v, 0, 255)); }

}  // namespace

DepthProjector::DepthProjector(const ProjectionParams& params, int width_px, int height_px)
    : params_(params), width_(width_px), height_(height_px) {
  const auto& in = params.intrinsics;
  if (!(in.fx_px > 0.0) || !(in.fy_px > 0.0)) throw std::invalid_argument("depth projection: fx and fy must be > 0");
  if (!(params.depth_units_m > 0.0)) throw std::invalid_argument("depth projection: depth_units_m must be > 0");
  if (params.decimation < 1) throw std::invalid_argument("depth projection: decimation must be >= 1");
  if (!(params.min_depth_m >= 0.0f) || !(params.max_depth_m >= params.min_depth_m)) {
    throw std::invalid_argument("depth projection: need 0 <= min_depth_m <= max_depth_m");
  }
  if (width_px <= 0 || height_px <= 0) throw std::invalid_argument("depth projection: image size must be > 0");

  rot_ = optical_to_robot_rotation(params.mount);
  for (std::size_t i = 0; i < 9; ++i) rot_f_[i] = static_cast<float>(rot_[i]);
  trans_f_ = {static_cast<float>(params.mount.x_m), static_cast<float>(params.mount.y_m),
              static_cast<float>(params.mount.z_m)};

  // Pixel (u, v) is the centre of the u-th column and v-th row, the convention librealsense's
  // rs2_deproject_pixel_to_point uses with integer pixel coordinates.
  const auto step = static_cast<std::size_t>(params.decimation);
  for (std::size_t u = 0; u < static_cast<std::size_t>(width_px); u += step) {
    col_slope_.push_back(static_cast<float>((static_cast<double>(u) - in.ppx_px) / in.fx_px));
  }
  for (std::size_t v = 0; v < static_cast<std::size_t>(height_px); v += step) {
    row_slope_.push_back(static_cast<float>((static_cast<double>(v) - in.ppy_px) / in.fy_px));
  }
  min_raw_ = std::max<std::uint16_t>(1, depth_to_raw(params.min_depth_m, params.depth_units_m, true));
  max_raw_ = depth_to_raw(params.max_depth_m, params.depth_units_m, false);
}

void DepthProjector::project(const Z16View& image, TimeNs stamp_ns, PointCloudSample& out) const {
  if (image.width_px != width_ || image.height_px != height_) {
    throw std::invalid_argument("depth projection: frame is " + std::to_string(image.width_px) + "x" +
                                std::to_string(image.height_px) + ", projector expects " +
                                std::to_string(width_) + "x" + std::to_string(height_));
  }
  if (image.stride_bytes < static_cast<std::size_t>(width_) * 2 || image.data == nullptr) {
    throw std::invalid_argument("depth projection: stride shorter than a row of Z16");
  }
  out.stamp_ns = stamp_ns;
  out.points_m.clear();  // keeps the capacity: push_back allocates only past it
  const auto step = static_cast<std::size_t>(params_.decimation);
  const float units = static_cast<float>(params_.depth_units_m);
  const auto& r = rot_f_;
  for (std::size_t iv = 0; iv < row_slope_.size(); ++iv) {
    const std::uint8_t* row = image.data + iv * step * image.stride_bytes;
    const float sy = row_slope_[iv];
    for (std::size_t iu = 0; iu < col_slope_.size(); ++iu) {
      const std::uint8_t* px = row + iu * step * 2;
      const auto raw = static_cast<std::uint16_t>(px[0] | (px[1] << 8));  // little-endian
      if (raw < min_raw_ || raw > max_raw_) continue;  // includes 0 = no data
      const float z = static_cast<float>(raw) * units;
      const float x = col_slope_[iu] * z;
      const float y = sy * z;
      out.points_m.push_back({r[0] * x + r[1] * y + r[2] * z + trans_f_[0],
                              r[3] * x + r[4] * y + r[5] * z + trans_f_[1],
                              r[6] * x + r[7] * y + r[8] * z + trans_f_[2]});
    }
  }
}

void yuyv_to_rgb(const YuyvView& image, TimeNs stamp_ns, ColorImage& out) {
  if (image.width_px <= 0 || image.height_px <= 0 || image.width_px % 2 != 0) {
    throw std::invalid_argument("yuyv: width must be even and > 0, height > 0");
  }
  if (image.stride_bytes < static_cast<std::size_t>(image.width_px) * 2 || image.data == nullptr) {
    throw std::invalid_argument("yuyv: stride shorter than a row");
  }
  const auto w = static_cast<std::size_t>(image.width_px);
  const auto h = static_cast<std::size_t>(image.height_px);
  out.stamp_ns = stamp_ns;
  out.width_px = image.width_px;
  out.height_px = image.height_px;
  out.rgb.resize(w * h * 3);  // no reallocation while the size stays within the capacity
  // Inverse of BT.601 limited range in 8.8 fixed point: 255/219 = 1.1644 -> 298,
  // 1.402*255/224 = 1.5960 -> 409, 0.3441*255/224 = 0.3918 -> 100, 0.7141*255/224 = 0.8130 -> 208,
  // 1.772*255/224 = 2.0172 -> 516 (each times 256, rounded).
  std::uint8_t* dst = out.rgb.data();
  for (std::size_t y = 0; y < h; ++y) {
    const std::uint8_t* src = image.data + y * image.stride_bytes;
    for (std::size_t x = 0; x < w; x += 2, src += 4) {
      const int d = src[1] - 128;
      const int e = src[3] - 128;
      for (int k = 0; k < 2; ++k) {
        const int c = 298 * (src[k * 2] - 16) + 128;
        *dst++ = clamp_u8((c + 409 * e) >> 8);
        *dst++ = clamp_u8((c - 100 * d - 208 * e) >> 8);
        *dst++ = clamp_u8((c + 516 * d) >> 8);
      }
    }
  }
}

}  // namespace cmn::hal::realsense

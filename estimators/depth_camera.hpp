#pragma once
// A depth camera as the pure cores see it: pinhole intrinsics, where it is mounted on the robot,
// and a Z16 image in the memory layout a V4L2 buffer has. The RealSense driver
// (hal/realsense/depth_projection.hpp) and the simulator's camera use these same types.
//
// Frames. The camera's optical frame is the pinhole convention of the D4xx depth stream: z along
// the optical axis (forward), x right, y down in the image. The robot frame is x forward, y left,
// z up. A mount pose says where the camera's body frame (x forward, y left, z up, i.e. the optical
// frame with its axes renamed) sits in the robot frame: translation (x, y, z) in metres and roll,
// pitch, yaw in radians applied as R = Rz(yaw) * Ry(pitch) * Rx(roll) (the ROS/URDF fixed-axis
// convention). A positive pitch turns the forward axis down (towards -z).
//
// Depth: depth_m = z16 * depth_units_m; a Z16 value of 0 means "no data". Depth is the distance
// along the optical axis (z), not along the ray; the intrinsics carry no distortion (the D4xx
// depth stream reports none).

#include <array>
#include <cstddef>
#include <cstdint>

namespace cmn {

struct DepthIntrinsics {
  double fx_px = 0.0;   // focal lengths in pixels, > 0
  double fy_px = 0.0;
  double ppx_px = 0.0;  // principal point in pixels, pixel (u, v)'s centre at (u, v) (librealsense's)
  double ppy_px = 0.0;
};

// The intrinsics of a stream decimated by d (>= 1: librealsense's decimation filter, one output
// pixel per d x d block): output pixel u's centre is native d u + (d - 1) / 2.
inline DepthIntrinsics decimated_intrinsics(const DepthIntrinsics& in, int d) {
  const double k = d;
  return {in.fx_px / k, in.fy_px / k, (in.ppx_px - 0.5 * (k - 1)) / k, (in.ppy_px - 0.5 * (k - 1)) / k};
}

struct MountPose {
  double x_m = 0.0;
  double y_m = 0.0;
  double z_m = 0.0;
  double roll_rad = 0.0;
  double pitch_rad = 0.0;
  double yaw_rad = 0.0;
};

// Row-major 3x3 rotation from the optical frame (x right, y down, z forward) to the robot frame
// (x forward, y left, z up) for a camera mounted at `mount`.
std::array<double, 9> optical_to_robot_rotation(const MountPose& mount);

// A Z16 image as it sits in a V4L2 buffer: little-endian u16 per pixel, rows `stride_bytes` apart
// (bytesperline, >= 2 * width_px).
struct Z16View {
  const std::uint8_t* data = nullptr;
  int width_px = 0;
  int height_px = 0;
  std::size_t stride_bytes = 0;

  std::uint16_t at(int u, int v) const {
    const std::uint8_t* p = data + static_cast<std::size_t>(v) * stride_bytes + 2 * static_cast<std::size_t>(u);
    return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
  }
};

}  // namespace cmn

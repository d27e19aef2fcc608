#include "estimators/depth_camera.hpp"

#include <cmath>

namespace cmn {
namespace {

using Mat3 = std::array<double, 9>;

Mat3 multiply(const Mat3& a, const Mat3& b) {
  Mat3 r{};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      double s = 0.0;
      for (int k = 0; k < 3; ++k) s += a[static_cast<std::size_t>(i * 3 + k)] * b[static_cast<std::size_t>(k * 3 + j)];
      r[static_cast<std::size_t>(i * 3 + j)] = s;
    }
  }
  return r;
}

// Rz(yaw) * Ry(pitch) * Rx(roll): the camera body's axes in the robot frame.
Mat3 body_to_robot(const MountPose& m) {
  const double cr = std::cos(m.roll_rad), sr = std::sin(m.roll_rad);
  const double cp = std::cos(m.pitch_rad), sp = std::sin(m.pitch_rad);
  const double cy = std::cos(m.yaw_rad), sy = std::sin(m.yaw_rad);
  const Mat3 rz{cy, -sy, 0, sy, cy, 0, 0, 0, 1};
  const Mat3 ry{cp, 0, sp, 0, 1, 0, -sp, 0, cp};
  const Mat3 rx{1, 0, 0, 0, cr, -sr, 0, sr, cr};
  return multiply(rz, multiply(ry, rx));
}

// The optical frame's axes in the camera body frame: optical z (forward) is body x, optical x
// (right) is body -y, optical y (down) is body -z. Columns are the optical axes.
constexpr Mat3 kOpticalToBody{0, 0, 1, -1, 0, 0, 0, -1, 0};

}  // namespace

std::array<double, 9> optical_to_robot_rotation(const MountPose& mount) {
  return multiply(body_to_robot(mount), kOpticalToBody);
}

}  // namespace cmn

#pragma once
// The values that cross the HAL: stamped samples from the devices and the twist sent to the base.
// Every sample carries a CLOCK_MONOTONIC stamp in nanoseconds so a consumer can tell a stale
// sample from a fresh one; a stamp of 0 means "no sample yet". The types the control thread
// copies (Twist, BaseState, ScanSample) are fixed-size: copying them never allocates.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "estimators/depth_camera.hpp"
#include "estimators/scan.hpp"

namespace cmn::hal {

using TimeNs = std::int64_t;  // CLOCK_MONOTONIC, nanoseconds

struct Twist {
  double linear_mps = 0.0;     // forward positive
  double angular_radps = 0.0;  // counter-clockwise positive
  friend bool operator==(const Twist&, const Twist&) = default;
};

// Wheel odometry in the base's own frame (where it was when the device started, or the last
// reset): x forward, y left, yaw counter-clockwise.
struct OdometrySample {
  TimeNs stamp_ns = 0;
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
  double linear_mps = 0.0;
  double angular_radps = 0.0;
};

// Contact and floor sensors. Any of them set means the base must not move (seed §2.6; Kobuki
// reports all three, a CAN base may report none).
struct SafetyFlags {
  bool bumper = false;
  bool cliff = false;
  bool wheel_drop = false;
  bool any() const { return bumper || cliff || wheel_drop; }
  friend bool operator==(const SafetyFlags&, const SafetyFlags&) = default;
};

struct BaseState {
  OdometrySample odom;
  SafetyFlags safety;
};

// A LiDAR scan with a fixed capacity so the control thread can copy the latest one without
// allocating. Angles are in the robot frame (0 = forward, counter-clockwise positive); a range of
// 0, NaN, inf or outside [range_min_m, range_max_m] is no return.
inline constexpr std::size_t kMaxScanBeams = 2048;
struct ScanSample {
  TimeNs stamp_ns = 0;
  float range_min_m = 0.05f;
  float range_max_m = 12.0f;
  std::uint32_t beams = 0;  // <= kMaxScanBeams
  std::array<float, kMaxScanBeams> angles_rad{};
  std::array<float, kMaxScanBeams> ranges_m{};
};

// Cold-path conversions (they allocate): the estimators take a cmn::Scan. Beams past
// kMaxScanBeams are dropped by to_sample.
Scan to_scan(const ScanSample& s);
ScanSample to_sample(const Scan& scan, TimeNs stamp_ns);

// A depth camera's point cloud in the robot frame (x forward, y left, z up), metres.
struct PointCloudSample {
  TimeNs stamp_ns = 0;
  std::vector<std::array<float, 3>> points_m;
};

// A depth frame as the camera streams it: Z16 (little-endian u16 counts of depth_units_m, 0 = no
// depth), rows stride_bytes apart, and where it was taken from.
struct DepthFrameSample {
  TimeNs stamp_ns = 0;
  int width_px = 0;
  int height_px = 0;
  std::size_t stride_bytes = 0;
  std::vector<std::uint8_t> z16;  // stride_bytes * height_px bytes
  Z16View view() const { return {z16.data(), width_px, height_px, stride_bytes}; }
};

// What a depth frame means: the intrinsics at the frame's size, the camera's mount on the robot,
// metres per count. Fixed while the camera is open.
struct DepthGeometry {
  int width_px = 0;
  int height_px = 0;
  DepthIntrinsics intrinsics;
  MountPose mount;
  double depth_units_m = 0.001;
};

// A colour image, 8-bit RGB, row-major.
struct ColorImage {
  TimeNs stamp_ns = 0;
  int width_px = 0;
  int height_px = 0;
  std::vector<std::uint8_t> rgb;
};

// Where a device is in its lifecycle, as any thread may read it.
enum class DeviceState : std::uint8_t {
  kClosed,   // constructed or closed
  kOpen,     // open() succeeded; not streaming
  kRunning,  // start() succeeded and samples arrive
  kStale,    // running, but no sample within the device's timeout
  kFailed,   // an I/O error or a protocol fault; stop() and close() are still legal
};
const char* device_state_name(DeviceState s);

}  // namespace cmn::hal

#pragma once
// The RealSense D4xx depth camera (and its colour stream) over plain V4L2 — no librealsense,
// which Debian 12 does not ship. Depth is streamed as UVC Z16 from the node found by USB
// identity (node_finder.hpp), projected to a point cloud in the robot frame with the configured
// intrinsics and mount (depth_projection.hpp); colour is YUYV converted to RGB.
//
// Lifecycle (hal/devices.hpp): open() finds the node and negotiates the stream (HalError with the
// reason: no camera, wrong serial, the node lacks the format or size); start() turns streaming on
// and starts the reader thread; stop() / close() never throw.
//
// The reader thread polls the node, dequeues each frame, stamps it CLOCK_MONOTONIC on arrival,
// converts it into its own scratch buffer and swaps that in as the latest sample (a short
// mutex: the consumers are the worker and status threads, never the control thread).
//
// Failure handling:
//  - No frame for silence_timeout_s while the node is open (a D4xx that stops streaming, a known
//    failure mode): kStale, then ONE USB reset (params.usb_reset, the daemon's
//    libusb_reset_device), the node is found again and the stream restarted. Frames within
//    reset_recovery_s: kRunning again (and a later stall may be reset again). None: kFailed with
//    the reason, latched until close(). A reset that reports failure is kFailed at once. Without
//    a usb_reset function the stream is only closed and reopened, under the same rule.
//  - The node disappears (ENODEV, POLLHUP: an unplug): kStale at once with the reason, then the
//    node is searched for again with back-off (0.1 s doubling to 2 s) until it is back.
//
// Threads: lifecycle from the owner thread; latest_depth / latest_cloud / latest_image from the worker thread
// (they allocate); state(), name() and status() from any thread.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "hal/devices.hpp"
#include "hal/realsense/depth_projection.hpp"
#include "hal/realsense/node_finder.hpp"
#include "hal/realsense/v4l2_capture.hpp"
#include "hal/realsense/v4l2_ops.hpp"

namespace cmn::hal::realsense {

struct RealsenseParams {
  std::string serial;            // USB serial of the camera; "" = the only one attached
  std::vector<UsbId> usb_ids;    // VID:PID hints; empty = default_realsense_ids()
  int width_px = 848;            // depth: 848x480 or 640x480
  int height_px = 480;
  int fps = 30;                  // 15 or 30
  double depth_units_m = 0.001;  // metres per Z16 count (D4xx default; D405 0.0001)
  DepthIntrinsics intrinsics;    // of the depth stream at width x height (no distortion)
  MountPose mount;               // camera body in the robot frame
  int decimation = 4;            // every Nth pixel in both axes
  float min_depth_m = 0.2f;
  float max_depth_m = 6.0f;
  double silence_timeout_s = 1.0;  // no frame this long -> kStale and one USB reset
  double reset_recovery_s = 5.0;   // frames must be back this long after the reset, else kFailed
  std::function<bool(std::string& why)> usb_reset;  // false + why if the reset failed; empty: none
  // Node finding: sysfs and /dev roots (tests point them at a fake tree and the emulator), or a
  // fixed node path that skips the search (bring-up only: numbers change between boots).
  std::string sysfs_root = "/sys";
  std::string dev_dir = "/dev";
  std::string node_path;
  V4l2Ops ops = real_v4l2_ops();
  std::function<void()> on_thread_start;  // the reader's thread spec (rt/thread_table.hpp)
};

struct RealsenseStatus {
  DeviceState state = DeviceState::kClosed;
  std::string node;         // /dev/videoN in use ("" when none)
  std::string serial;
  std::string format;       // e.g. "Z16 848x480"
  double fps_requested = 0.0;
  double fps_measured = 0.0;  // over the last second or so of frames
  std::uint64_t frames = 0;
  std::uint64_t short_frames = 0;  // fewer bytes than the format needs, or V4L2_BUF_FLAG_ERROR
  std::uint64_t resets = 0;        // USB resets done
  std::uint64_t reconnects = 0;    // times the node was opened again after a loss or reset
  std::string fault;               // why the state is not kRunning
};

// The stream machinery shared by the depth and colour cameras.
class RealsenseStream {
 public:
  using FrameFn = std::function<bool(const CapturedFrame& frame, const CaptureFormat& format, TimeNs stamp_ns)>;
  RealsenseStream(std::string kind, RealsenseParams params, std::uint32_t pixelformat, int width_px,
                  int height_px, FrameFn on_frame);
  ~RealsenseStream();
  RealsenseStream(const RealsenseStream&) = delete;
  RealsenseStream& operator=(const RealsenseStream&) = delete;

  void open();
  void start();
  void stop() noexcept;
  void close() noexcept;
  DeviceState state() const noexcept { return state_.load(std::memory_order_acquire); }
  std::string name() const;
  RealsenseStatus status() const;
  // Any thread (a hot-plug monitor, hal/usb): the camera left or re-enumerated. The reader drops
  // the node within one poll slice (50 ms), reports kStale with `why` and searches again.
  void request_reconnect(const std::string& why);

 private:
  void connect();  // find + open + negotiate; throws HalError
  void run() noexcept;
  bool try_reconnect(std::string& why) noexcept;
  void set_state(DeviceState s, const std::string& fault);
  void on_frame_arrived(TimeNs now);
  bool wait_stop_for(double seconds);

  std::string kind_;
  RealsenseParams params_;
  std::uint32_t pixelformat_;
  int width_px_, height_px_;
  FrameFn on_frame_;
  V4l2Capture capture_;  // owner thread, or the reader thread while it runs

  std::thread thread_;
  std::atomic<bool> stop_requested_{false};
  std::atomic<bool> reconnect_requested_{false};
  std::atomic<DeviceState> state_{DeviceState::kClosed};
  mutable std::mutex mutex_;  // status fields below; cold
  std::condition_variable stop_cv_;
  RealsenseStatus status_;
  TimeNs fps_window_start_ns_ = 0;  // reader thread
  std::uint64_t fps_window_frames_ = 0;
  std::string reconnect_why_;  // guarded by mutex_
};

class RealsenseDepth final : public DepthCamera {
 public:
  // Throws std::invalid_argument on bad parameters (size, rate, projection parameters).
  explicit RealsenseDepth(RealsenseParams params);
  void open() override { stream_.open(); }
  void start() override { stream_.start(); }
  void stop() noexcept override { stream_.stop(); }
  void close() noexcept override { stream_.close(); }
  DeviceState state() const noexcept override { return stream_.state(); }
  std::string name() const override { return stream_.name(); }
  std::string fault() const override { return stream_.status().fault; }
  // Worker thread: a copy of the newest frame, as streamed; false before the first one.
  bool latest_depth(DepthFrameSample& out) override;
  DepthGeometry geometry() const override { return geometry_; }
  // Worker thread: a copy of the newest frame projected to a point cloud in the robot frame (the
  // thesis's path, decimated by params.decimation); false before the first frame.
  bool latest_cloud(PointCloudSample& out);
  RealsenseStatus status() const { return stream_.status(); }
  void request_reconnect(const std::string& why) { stream_.request_reconnect(why); }

 private:
  bool on_frame(const CapturedFrame& frame, const CaptureFormat& format, TimeNs stamp_ns);

  DepthProjector projector_;
  DepthGeometry geometry_;
  PointCloudSample scratch_;  // reader thread
  DepthFrameSample frame_scratch_;  // reader thread
  std::mutex latest_mutex_;
  PointCloudSample latest_;
  DepthFrameSample latest_frame_;
  bool has_latest_ = false;
  RealsenseStream stream_;  // last: its thread uses the members above
};

class RealsenseColor final : public ColorCamera {
 public:
  // Uses width_px, height_px and fps of the params as the colour stream's (any size the node
  // offers, even width); the depth-only fields are ignored.
  explicit RealsenseColor(RealsenseParams params);
  void open() override { stream_.open(); }
  void start() override { stream_.start(); }
  void stop() noexcept override { stream_.stop(); }
  void close() noexcept override { stream_.close(); }
  DeviceState state() const noexcept override { return stream_.state(); }
  std::string name() const override { return stream_.name(); }
  std::string fault() const override { return stream_.status().fault; }
  bool latest_image(ColorImage& out) override;
  RealsenseStatus status() const { return stream_.status(); }
  void request_reconnect(const std::string& why) { stream_.request_reconnect(why); }

 private:
  bool on_frame(const CapturedFrame& frame, const CaptureFormat& format, TimeNs stamp_ns);

  ColorImage scratch_;
  std::mutex latest_mutex_;
  ColorImage latest_;
  bool has_latest_ = false;
  RealsenseStream stream_;
};

}  // namespace cmn::hal::realsense

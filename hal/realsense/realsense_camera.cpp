#include "hal/realsense/realsense_camera.hpp"

#include <linux/videodev2.h>

#include <algorithm>
#include <chrono>
#include <stdexcept>
#include <utility>

#include "hal/io/device_link.hpp"  // monotonic_now_ns

namespace cmn::hal::realsense {
namespace {

constexpr int kPollSliceMs = 50;  // the reader notices stop() within this
constexpr double kBackoffMin_s = 0.1;
constexpr double kBackoffMax_s = 2.0;

double seconds_between(TimeNs a, TimeNs b) { return static_cast<double>(b - a) * 1e-9; }

void check_rate(const RealsenseParams& p, const char* kind) {
  if (p.fps != 15 && p.fps != 30) {
    throw std::invalid_argument(std::string("realsense ") + kind + ": fps must be 15 or 30, got " + std::to_string(p.fps));
  }
  if (!(p.silence_timeout_s > 0.0) || !(p.reset_recovery_s > 0.0)) {
    throw std::invalid_argument(std::string("realsense ") + kind + ": silence_timeout_s and reset_recovery_s must be > 0");
  }
}

ProjectionParams projection_of(const RealsenseParams& p) {
  const bool size_ok = (p.width_px == 848 && p.height_px == 480) || (p.width_px == 640 && p.height_px == 480);
  if (!size_ok) {
    throw std::invalid_argument("realsense depth: size must be 848x480 or 640x480, got " + std::to_string(p.width_px) +
                                "x" + std::to_string(p.height_px));
  }
  check_rate(p, "depth");
  ProjectionParams pp;
  pp.intrinsics = p.intrinsics;
  pp.mount = p.mount;
  pp.depth_units_m = p.depth_units_m;
  pp.decimation = p.decimation;
  pp.min_depth_m = p.min_depth_m;
  pp.max_depth_m = p.max_depth_m;
  return pp;
}

}  // namespace

// ---- RealsenseStream ----

RealsenseStream::RealsenseStream(std::string kind, RealsenseParams params, std::uint32_t pixelformat, int width_px,
                                 int height_px, FrameFn on_frame)
    : kind_(std::move(kind)),
      params_(std::move(params)),
      pixelformat_(pixelformat),
      width_px_(width_px),
      height_px_(height_px),
      on_frame_(std::move(on_frame)),
      capture_(params_.ops) {
  status_.serial = params_.serial;
  status_.fps_requested = params_.fps;
  status_.format = fourcc_name(pixelformat_) + " " + std::to_string(width_px_) + "x" + std::to_string(height_px_);
}

RealsenseStream::~RealsenseStream() { close(); }

std::string RealsenseStream::name() const {
  std::lock_guard lock(mutex_);
  return "realsense " + kind_ + " " + (status_.node.empty() ? (params_.serial.empty() ? "(any)" : params_.serial) : status_.node);
}

RealsenseStatus RealsenseStream::status() const {
  std::lock_guard lock(mutex_);
  RealsenseStatus s = status_;
  s.state = state();
  return s;
}

void RealsenseStream::set_state(DeviceState s, const std::string& fault) {
  {
    std::lock_guard lock(mutex_);
    status_.fault = fault;
  }
  state_.store(s, std::memory_order_release);
}

void RealsenseStream::connect() {
  std::string path = params_.node_path;
  std::string serial = params_.serial;
  if (path.empty()) {
    NodeQuery q;
    q.ids = params_.usb_ids;
    q.serial = params_.serial;
    q.pixelformat = pixelformat_;
    const NodeMatch m = find_video_node(params_.ops, params_.sysfs_root, params_.dev_dir, q);
    if (!m.found) throw HalError("realsense " + kind_ + ": " + m.why);
    path = m.node.dev_path;
    serial = m.node.serial;
  }
  CaptureConfig c;
  c.path = path;
  c.pixelformat = pixelformat_;
  c.width_px = width_px_;
  c.height_px = height_px_;
  c.fps = params_.fps;
  try {
    capture_.open(c);
  } catch (const HalError& e) {
    throw HalError("realsense " + kind_ + ": " + e.what());
  }
  std::lock_guard lock(mutex_);
  status_.node = path;
  status_.serial = serial;
}

void RealsenseStream::open() {
  if (state() != DeviceState::kClosed) return;
  connect();
  set_state(DeviceState::kOpen, "");
}

void RealsenseStream::start() {
  if (state() == DeviceState::kClosed) open();
  if (thread_.joinable()) return;
  if (!capture_.is_open()) connect();
  try {
    capture_.start();
  } catch (const HalError& e) {
    throw HalError("realsense " + kind_ + ": " + e.what());
  }
  stop_requested_.store(false);
  fps_window_start_ns_ = monotonic_now_ns();
  fps_window_frames_ = 0;
  set_state(DeviceState::kStale, "started, no frame yet");
  thread_ = std::thread([this] { run(); });
}

void RealsenseStream::stop() noexcept {
  if (thread_.joinable()) {
    {
      std::lock_guard lock(mutex_);
      stop_requested_.store(true);
    }
    stop_cv_.notify_all();
    thread_.join();
  }
  capture_.close();
  if (state() != DeviceState::kClosed && state() != DeviceState::kFailed) set_state(DeviceState::kOpen, "");
}

void RealsenseStream::close() noexcept {
  stop();
  capture_.close();
  std::lock_guard lock(mutex_);
  status_.node.clear();
  status_.fault.clear();
  state_.store(DeviceState::kClosed, std::memory_order_release);
}

void RealsenseStream::request_reconnect(const std::string& why) {
  {
    std::lock_guard lock(mutex_);
    reconnect_why_ = why;
  }
  reconnect_requested_.store(true, std::memory_order_release);
}

bool RealsenseStream::wait_stop_for(double seconds) {
  std::unique_lock lock(mutex_);
  return stop_cv_.wait_for(lock, std::chrono::duration<double>(seconds), [this] { return stop_requested_.load(); });
}

bool RealsenseStream::try_reconnect(std::string& why) noexcept {
  try {
    capture_.close();
    connect();
    capture_.start();
    std::lock_guard lock(mutex_);
    ++status_.reconnects;
    return true;
  } catch (const std::exception& e) {
    why = e.what();
    capture_.close();
    return false;
  }
}

void RealsenseStream::on_frame_arrived(TimeNs now) {
  ++fps_window_frames_;
  const double window_s = seconds_between(fps_window_start_ns_, now);
  std::lock_guard lock(mutex_);
  ++status_.frames;
  if (window_s >= 1.0) {
    status_.fps_measured = static_cast<double>(fps_window_frames_) / window_s;
    fps_window_start_ns_ = now;
    fps_window_frames_ = 0;
  }
}

void RealsenseStream::run() noexcept {
  if (params_.on_thread_start) params_.on_thread_start();
  TimeNs last_frame_ns = monotonic_now_ns();
  bool reset_pending = false;     // a USB reset was done in this stall; frames must come back
  TimeNs reset_ns = 0;
  double backoff_s = kBackoffMin_s;
  std::string lost_why;

  auto fail = [this](const std::string& why) {
    capture_.close();
    set_state(DeviceState::kFailed, why);
  };

  while (!stop_requested_.load()) {
    if (reconnect_requested_.exchange(false, std::memory_order_acq_rel) && capture_.is_open()) {
      std::string why;
      {
        std::lock_guard lock(mutex_);
        why = reconnect_why_;
      }
      capture_.close();
      lost_why = why;
      set_state(DeviceState::kStale, "lost: " + why);
      backoff_s = kBackoffMin_s;
    }
    const TimeNs now = monotonic_now_ns();
    if (reset_pending && seconds_between(reset_ns, now) > params_.reset_recovery_s) {
      fail("no frames " + std::to_string(params_.reset_recovery_s) + " s after a USB reset" +
           (lost_why.empty() ? std::string() : " (" + lost_why + ")"));
      return;
    }
    if (!capture_.is_open()) {  // lost, or re-enumerating after the reset
      if (try_reconnect(lost_why)) {
        backoff_s = kBackoffMin_s;
        last_frame_ns = monotonic_now_ns();
        continue;
      }
      if (wait_stop_for(backoff_s)) return;
      backoff_s = std::min(kBackoffMax_s, backoff_s * 2);
      continue;
    }

    CapturedFrame frame;
    std::string why;
    switch (capture_.wait_frame(kPollSliceMs, frame, why)) {
      case WaitResult::kFrame: {
        const TimeNs stamp = monotonic_now_ns();  // on arrival, as the interface requires
        bool complete = false;
        try {
          complete = !frame.error_flag && on_frame_(frame, capture_.format(), stamp);
        } catch (const std::exception&) {
          complete = false;  // a frame the converter refuses counts as short, never ends the thread
        }
        std::string qwhy;
        const bool requeued = capture_.requeue(frame, qwhy);
        if (complete) {
          last_frame_ns = stamp;
          reset_pending = false;
          lost_why.clear();
          on_frame_arrived(stamp);
          if (state() != DeviceState::kRunning) set_state(DeviceState::kRunning, "");
        } else {
          std::lock_guard lock(mutex_);
          ++status_.short_frames;
        }
        if (!requeued) {
          capture_.close();
          set_state(DeviceState::kStale, "lost: " + qwhy);
        }
        break;
      }
      case WaitResult::kLost:
        lost_why = why;
        capture_.close();
        set_state(DeviceState::kStale, "lost: " + why);
        backoff_s = kBackoffMin_s;
        break;
      case WaitResult::kTimeout: {
        const double silent_s = seconds_between(last_frame_ns, monotonic_now_ns());
        if (silent_s < params_.silence_timeout_s || reset_pending) break;
        const std::string stall = "no frame for " + std::to_string(silent_s) + " s";
        set_state(DeviceState::kStale, stall);
        std::string rwhy;
        if (params_.usb_reset) {
          const bool ok = params_.usb_reset(rwhy);
          {
            std::lock_guard lock(mutex_);
            ++status_.resets;
          }
          if (!ok) {
            fail(stall + "; USB reset failed: " + rwhy);
            return;
          }
        }
        // The reset re-enumerates the camera: the open node is dead. Find it again.
        capture_.close();
        reset_pending = true;
        reset_ns = monotonic_now_ns();
        lost_why = stall;
        break;
      }
    }
  }
}

// ---- RealsenseDepth ----

RealsenseDepth::RealsenseDepth(RealsenseParams params)
    : projector_(projection_of(params), params.width_px, params.height_px),
      geometry_{params.width_px, params.height_px, params.intrinsics, params.mount, params.depth_units_m},
      stream_("depth", params, V4L2_PIX_FMT_Z16, params.width_px, params.height_px,
              [this](const CapturedFrame& f, const CaptureFormat& fmt, TimeNs t) { return on_frame(f, fmt, t); }) {}

bool RealsenseDepth::on_frame(const CapturedFrame& frame, const CaptureFormat& format, TimeNs stamp_ns) {
  const std::size_t need = format.bytesperline * static_cast<std::size_t>(format.height_px);
  if (frame.bytesused < need) return false;
  projector_.project(Z16View{frame.data, format.width_px, format.height_px, format.bytesperline}, stamp_ns, scratch_);
  frame_scratch_.stamp_ns = stamp_ns;
  frame_scratch_.width_px = format.width_px;
  frame_scratch_.height_px = format.height_px;
  frame_scratch_.stride_bytes = format.bytesperline;
  frame_scratch_.z16.assign(frame.data, frame.data + need);
  std::lock_guard lock(latest_mutex_);
  // The old latest become the next scratch: no allocation once warm.
  std::swap(scratch_, latest_);
  std::swap(frame_scratch_, latest_frame_);
  has_latest_ = true;
  return true;
}

bool RealsenseDepth::latest_depth(DepthFrameSample& out) {
  std::lock_guard lock(latest_mutex_);
  if (!has_latest_) return false;
  out = latest_frame_;
  return true;
}

bool RealsenseDepth::latest_cloud(PointCloudSample& out) {
  std::lock_guard lock(latest_mutex_);
  if (!has_latest_) return false;
  out = latest_;
  return true;
}

// ---- RealsenseColor ----

RealsenseColor::RealsenseColor(RealsenseParams params)
    : stream_("color", [&] {
        check_rate(params, "color");
        if (params.width_px <= 0 || params.height_px <= 0 || params.width_px % 2 != 0) {
          throw std::invalid_argument("realsense color: width must be even and > 0, height > 0");
        }
        return params;
      }(),
              V4L2_PIX_FMT_YUYV, params.width_px, params.height_px,
              [this](const CapturedFrame& f, const CaptureFormat& fmt, TimeNs t) { return on_frame(f, fmt, t); }) {}

bool RealsenseColor::on_frame(const CapturedFrame& frame, const CaptureFormat& format, TimeNs stamp_ns) {
  const std::size_t need = format.bytesperline * static_cast<std::size_t>(format.height_px);
  if (frame.bytesused < need) return false;
  yuyv_to_rgb(YuyvView{frame.data, format.width_px, format.height_px, format.bytesperline}, stamp_ns, scratch_);
  std::lock_guard lock(latest_mutex_);
  std::swap(scratch_, latest_);
  has_latest_ = true;
  return true;
}

bool RealsenseColor::latest_image(ColorImage& out) {
  std::lock_guard lock(latest_mutex_);
  if (!has_latest_) return false;
  out = latest_;
  return true;
}

}  // namespace cmn::hal::realsense

#pragma once
// cmnd's control thread (docs/DESIGN.md §3: SCHED_FIFO 80, 100 Hz by default): every period it
// reads the latest odometry and scan, runs the active controller and the obstacle stop
// (rt::ControlStep), sends the twist and pushes the events. Every period it also asks each watched
// device (the base, the LiDAR and any other device motion depends on) for its state: one that is
// not kRunning (stale, failed, reconnecting) stops the robot within that period (fault
// kDeviceFault), however fresh its last sample looks. The body allocates, locks, logs and
// blocks nothing; the loop sleeps to absolute deadlines and skips missed periods.
//
// Threads: construction, start() and stop() from the daemon's main thread; the rest is the
// control thread's own (or, with rt_run_ticks, the caller's). heartbeat() and read_stats() from any thread.

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <span>
#include <stdexcept>
#include <cstdint>
#include <optional>
#include <string>
#include <thread>

#include "daemon/runtime/queues.hpp"
#include "hal/devices.hpp"
#include "rt/control_step.hpp"
#include "rt/periodic_loop.hpp"
#include "rt/rt_setup.hpp"
#include "rt/thread_table.hpp"

namespace cmn::daemon {

template <rt::LoopClock Clock>
class ControlThread {
 public:
  static constexpr std::size_t kMaxWatched = 4;

  // `extra_watched`: devices beside the base and the LiDAR whose state gates motion (at most
  // kMaxWatched - 2; state() must be safe to call from the control thread: lock-free, no
  // allocation), e.g. a depth camera.
  ControlThread(Clock& clock, double rate_hz, const rt::ControlStepParams& params, hal::Base& base,
                hal::Lidar& lidar, ControlChannels& channels,
                std::span<const hal::Device* const> extra_watched = {})
      : loop_(clock, static_cast<hal::TimeNs>(1e9 / rate_hz)),
        clock_(clock),
        step_(params),
        base_(base),
        lidar_(lidar),
        channels_(channels) {
    watched_[watched_count_++] = &base;
    watched_[watched_count_++] = &lidar;
    for (const hal::Device* d : extra_watched) {
      if (watched_count_ == kMaxWatched) throw std::invalid_argument("ControlThread: too many watched devices");
      watched_[watched_count_++] = d;
    }
  }
  ~ControlThread() { stop(); }
  ControlThread(const ControlThread&) = delete;
  ControlThread& operator=(const ControlThread&) = delete;

  // Starts the thread; it applies the control row of the thread table to itself first and leaves
  // what it could (not) get in rt_report() once running() is true.
  void start(rt::RtSystem& system) {
    thread_ = std::thread([this, &system] {
      rt_report_ = rt::apply_thread_spec(rt::thread_spec(rt::ThreadRole::kControl), system);
      running_.store(true, std::memory_order_release);
      loop_.rt_run([this](rt::LoopTick<Clock>& tick) { rt_tick(tick); }, stop_);
      base_.rt_send_twist(hal::Twist{});  // whatever happened, the base is left still
    });
  }

  // Stops the loop (within one period) and joins; the base is sent a zero twist.
  void stop() {
    stop_.store(true, std::memory_order_release);
    if (thread_.joinable()) thread_.join();
  }

  // Lockstep, instead of start(): runs `n` periods on the calling thread (which is then the
  // control thread), e.g. on a ManualClock in tests and simulations.
  void rt_run_ticks(std::uint64_t n) {
    for (std::uint64_t i = 0; i < n; ++i) loop_.rt_step([this](rt::LoopTick<Clock>& tick) { rt_tick(tick); });
  }

  bool running() const { return running_.load(std::memory_order_acquire); }
  const rt::RtReport& rt_report() const { return rt_report_; }  // after running()
  const std::atomic<std::uint64_t>& heartbeat() const { return heartbeat_; }
  rt::SlotRead read_stats(rt::LoopStats& out, std::uint64_t& version) const { return loop_.read_stats(out, version); }

 private:
  // One period: read inputs, run the controller with the safety rules, write the twist, publish.
  void rt_tick(rt::LoopTick<Clock>& tick) {
    const hal::TimeNs now = clock_.now_ns();
    // A failed read keeps the last good sample: its stamp's age decides whether it still counts
    // (ControlStepParams::max_odom_age_s), so one glitch is not a fault and a dead base is.
    hal::BaseState fresh;
    if (base_.rt_read(fresh)) base_state_ = fresh;
    have_scan_ = lidar_.rt_latest_scan(scan_) || have_scan_;
    (void)channels_.camera_obstacles.read(camera_, camera_version_);  // kept until a newer one
    std::optional<rt::Command> command;
    rt::Command popped;
    if (channels_.commands.try_pop(popped)) command = popped;
    tick.rt_end_phase(rt::LoopPhase::kRead);

    const std::uint32_t stop_flags = channels_.stop.flags() | rt_device_flags();
    const rt::StepOutput out = step_.rt_step(now, base_state_, have_scan_ ? rt_scan_with_camera(now) : nullptr, command, stop_flags);
    tick.rt_end_phase(rt::LoopPhase::kCompute);

    base_.rt_send_twist(out.twist);
    tick.rt_end_phase(rt::LoopPhase::kWrite);

    for (const rt::Event& e : out.event_list()) (void)channels_.events.try_push(e);  // counted when full
    report_.controller = step_.state();
    report_.commands_rejected = channels_.commands.rejected();
    report_.events_rejected = channels_.events.rejected();
    report_.scans_seen += have_scan_ ? 1 : 0;
    channels_.report.write(report_);
    heartbeat_.fetch_add(1, std::memory_order_release);
    tick.rt_end_phase(rt::LoopPhase::kPublish);
  }

  // The LiDAR's scan, with the camera's obstacles added as returns from where the robot now
  // stands (controllers' odometry pose) while they are valid. A return nearer than the scan's
  // range_min_m could not be told from no return: it is put at range_min_m, still in the way.
  const hal::ScanSample* rt_scan_with_camera(hal::TimeNs now) {
    if (camera_.count == 0 || now > camera_.valid_until_ns) return &scan_;
    // The scan's header and beams only (not its whole 16 KiB capacity).
    with_camera_.stamp_ns = scan_.stamp_ns;
    with_camera_.range_min_m = scan_.range_min_m;
    with_camera_.range_max_m = scan_.range_max_m;
    with_camera_.beams = std::min<std::uint32_t>(scan_.beams, static_cast<std::uint32_t>(hal::kMaxScanBeams));
    std::copy_n(scan_.angles_rad.begin(), with_camera_.beams, with_camera_.angles_rad.begin());
    std::copy_n(scan_.ranges_m.begin(), with_camera_.beams, with_camera_.ranges_m.begin());
    const rt::PlanarPose p = step_.state().pose;
    const double c = std::cos(p.yaw_rad), s = std::sin(p.yaw_rad);
    for (std::uint32_t i = 0; i < camera_.count && with_camera_.beams < hal::kMaxScanBeams; ++i) {
      const double dx = camera_.x_m[i] - p.x_m, dy = camera_.y_m[i] - p.y_m;
      const double fx = c * dx + s * dy, fy = -s * dx + c * dy;  // robot frame: forward, left
      const double r = std::hypot(fx, fy);
      if (!(r <= with_camera_.range_max_m)) continue;
      with_camera_.angles_rad[with_camera_.beams] = static_cast<float>(std::atan2(fy, fx));
      with_camera_.ranges_m[with_camera_.beams] = static_cast<float>(std::max(r, static_cast<double>(with_camera_.range_min_m)));
      ++with_camera_.beams;
    }
    ++report_.camera_merged_periods;
    return &with_camera_;
  }

  // kDeviceFault when any watched device is not running (and then which one, for the report).
  std::uint32_t rt_device_flags() {
    for (std::size_t i = 0; i < watched_count_; ++i) {
      if (watched_[i]->state() != hal::DeviceState::kRunning) {
        ++report_.device_fault_periods;
        return rt::fault::kDeviceFault;
      }
    }
    return rt::fault::kNone;
  }

  rt::PeriodicLoop<Clock> loop_;
  Clock& clock_;
  rt::ControlStep step_;
  hal::Base& base_;
  hal::Lidar& lidar_;
  ControlChannels& channels_;
  std::array<const hal::Device*, kMaxWatched> watched_{};
  std::size_t watched_count_ = 0;

  // Control thread only.
  hal::BaseState base_state_;
  hal::ScanSample scan_;  // 16 KiB: a member, not on the control thread's stack
  bool have_scan_ = false;
  CameraObstacles camera_;     // the latest the worker published
  std::uint64_t camera_version_ = hal::LatestSlot<CameraObstacles>::kNoVersion;
  hal::ScanSample with_camera_;  // scan_ with camera_ added
  ControlReport report_;

  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> running_{false};
  std::atomic<std::uint64_t> heartbeat_{0};
  rt::RtReport rt_report_;
};

}  // namespace cmn::daemon

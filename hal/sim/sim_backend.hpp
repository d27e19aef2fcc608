#pragma once
// The simulator behind the HAL: a SimRobot owns a WorldSim (physics, LiDAR) and WheelOdometry and
// steps them at the physics rate; SimBase and SimLidar are hal::Base / hal::Lidar views of it, so
// the daemon runs unchanged on `hal: sim`.
//
// Two modes:
//  - threaded: a physics thread steps the world on absolute deadlines (CLOCK_MONOTONIC) at
//    physics_rate_hz, time_scale times faster than real time. It runs while at least one view
//    is started. A late thread skips the missed deadlines (counted in overruns()) and the world
//    stands still for the skipped time; it never bursts to catch up.
//  - lockstep: no thread; the caller steps the world with advance(dt_s), deterministically.
//    The threaded mode calls the same step on its schedule.
//
// The sim clock (now_ns(), and every stamp the views publish):
//  - threaded: anchor + (CLOCK_MONOTONIC - anchor) x time_scale, with the anchor taken at
//    construction. With time_scale = 1 this IS CLOCK_MONOTONIC; otherwise it is SIM time in ns
//    and the daemon must use now_ns() as its clock (its staleness checks compare stamps with it).
//  - lockstep: the simulated time, 0 at construction, advanced only by advance().
// Each physics step is stamped with the sim time it ends at; a scan is taken at the end of the
// first step at or past each LiDAR deadline (every 1 / lidar_rate_hz of sim time from the start).
//
// The deadman (hal/devices.hpp, hal/deadman.hpp): each twist is stamped on the sim clock when it
// is sent; a physics step drives with it only if it is at most twist_timeout_s old at the step's
// end, else with zero (counted in deadman_trips()). So the robot never moves under a twist older
// than the timeout, in both modes, whatever happened to the control thread.
//
// Threads: construction, the views' lifecycle, set_true_pose, advance and the test hooks come
// from one owner thread; rt_send_twist from one control thread; rt_read / rt_latest_scan,
// state(), now_ns(), true_pose(), applied_twist() and the counters from any thread. The rt calls
// only touch atomics and latest-value slots (hal/latest_slot.hpp): they never allocate, lock,
// block or throw, and a read that cannot get a complete value leaves `out` as it was.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "estimators/map_io/world_map.hpp"
#include "estimators/pose.hpp"
#include "estimators/scan.hpp"
#include "hal/deadman.hpp"
#include "hal/devices.hpp"
#include "hal/latest_slot.hpp"
#include "hal/sim/depth_camera_sim.hpp"
#include "hal/sim/wheel_odometry.hpp"
#include "hal/sim/world_sim.hpp"
#include "hal/types.hpp"

namespace cmn::hal::sim {

enum class SimMode : std::uint8_t { kThreaded, kLockstep };

struct SimRobotParams {
  SimParams world;               // WorldSim: robot, LiDAR, discrete noise, continuous physics
  OdometryNoiseParams odometry;  // the odometry's own errors
  SimMode mode = SimMode::kThreaded;
  double physics_rate_hz = 200.0;  // [10, 10000], sim time
  double lidar_rate_hz = 10.0;     // (0, physics_rate_hz], sim time
  double time_scale = 1.0;         // [0.01, 1000]: 1 = real time, 10 = ten times faster
  // > 0, sim seconds: a started view whose newest sample is older than this reports kStale.
  double base_timeout_s = 0.1;
  double lidar_timeout_s = 0.5;
  // [0.02, 0.5] sim seconds (hal/deadman.hpp): a twist older than this drives with zero.
  double twist_timeout_s = kDefaultTwistTimeoutS;
};

// The robot's true pose in the world with the sim time it holds at (for tests and status).
struct TruePose {
  TimeNs stamp_ns = 0;
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
};

// The twist the physics drove with in its latest step, and why.
struct AppliedTwist {
  TimeNs stamp_ns = 0;   // the end of the step (0: no step yet)
  Twist twist;           // what the wheels were commanded
  TimeNs sent_ns = 0;    // when the twist it obeyed (or found lapsed) was sent; 0: none this session
  bool lapsed = false;   // that twist was older than twist_timeout_s: `twist` is the deadman's zero
};

class SimRobot {
 public:
  // Throws std::invalid_argument naming the key (SimRobotParams or WorldSim's) and the reason.
  // The robot starts at the world's origin: place it with set_true_pose before starting.
  SimRobot(const WorldMap& world, const SimRobotParams& params, std::uint64_t seed);
  ~SimRobot();  // joins the physics thread
  SimRobot(const SimRobot&) = delete;
  SimRobot& operator=(const SimRobot&) = delete;

  // Any thread: the sim clock (see the file comment). The daemon's clock source on `hal: sim`.
  TimeNs now_ns() const noexcept;

  // Owner thread, lockstep mode only (throws HalError otherwise): steps the world by dt_s of sim
  // time in physics steps of at most 1 / physics_rate_hz, publishing odometry every step and a
  // scan at each LiDAR deadline. dt_s is rounded to whole nanoseconds; <= 0 does nothing.
  void advance(double dt_s);

  // Owner thread, while the physics thread is not running (throws HalError otherwise): moves the
  // robot (the odometry does not see a teleport) and publishes its true pose.
  void set_true_pose(const Pose2& pose);
  // Any thread: the latest published true pose (published from construction on, after every
  // step and by set_true_pose; the stamp is the sim time it holds at).
  TruePose true_pose() const noexcept;
  // Owner thread, while the physics thread is not running: the world, e.g. for fits().
  const WorldSim& world() const;

  // Any thread: the latest step's twist (published after every step).
  AppliedTwist applied_twist() const noexcept;

  // Counters (any thread). steps(): physics steps taken; scans(): scans published;
  // overruns(): deadlines the physics thread missed and skipped; deadman_trips(): non-zero
  // twists that lapsed (hal::Deadman), last_deadman_trip_ns() the end of the step that found the
  // latest one lapsed (0: never).
  std::uint64_t steps() const noexcept;
  std::uint64_t scans() const noexcept;
  std::uint64_t overruns() const noexcept;
  std::uint64_t deadman_trips() const noexcept;
  TimeNs last_deadman_trip_ns() const noexcept;
  double twist_timeout_s() const noexcept;
  bool failed() const noexcept;
  const char* fault() const noexcept;  // why it failed, "" if it has not

  // Test hooks (owner thread, any time). pause: the physics stops producing while the clock
  // runs on (so the views go stale); on resume the paused time is skipped, not replayed.
  // inject_fault: the next step fails as an internal error would (latched kFailed).
  // inject_safety: flags OR-ed into every published BaseState (the sim has no cliff or wheel
  // drop of its own).
  void test_pause_physics(bool paused) noexcept;
  void test_inject_fault() noexcept;
  void test_inject_safety(const SafetyFlags& flags) noexcept;
  // Lockstep mode only (throws HalError otherwise), from the one thread that steps the robot
  // meanwhile (it is then the scan slot's only writer): publishes `scan` as the latest scan, as
  // the physics would. For tests that need a scan pattern the ray caster cannot make.
  void test_publish_scan(const ScanSample& scan);

 private:
  friend class SimBase;
  friend class SimLidar;
  friend class SimDepth;  // reads world_'s static obstacle grid only
  friend class SimColor;  // likewise

  // What the control thread posts: the twist, the base session it belongs to (so a twist from
  // before a stop() is never obeyed after the next start()) and when it was sent (the deadman).
  struct PostedTwist {
    Twist twist;
    std::uint64_t session = 0;
    TimeNs sent_ns = 0;
  };

  // For the views (owner thread): the physics thread runs while any view is started.
  void acquire_stream();
  void release_stream() noexcept;
  void enable_base();           // a new base session: the posted twist is ignored until the next
  void disable_base() noexcept;  // the physics drives with a zero twist
  void request_odometry_reset();
  // For the views (rt side).
  void rt_post_twist(const Twist& t) noexcept;
  TimeNs rt_last_base_ns() const noexcept;
  TimeNs rt_last_scan_ns() const noexcept;

  // Physics (the physics thread, or the owner in lockstep).
  void step_to(TimeNs target_ns);
  void step(TimeNs dt_ns);
  AppliedTwist current_twist(TimeNs step_end_ns) noexcept;
  void publish_base(bool collided);
  void publish_scan();
  void publish_true_pose();
  void fail(const char* why) noexcept;
  void run_physics() noexcept;
  void start_thread();
  void stop_thread() noexcept;
  bool thread_running() const noexcept;
  TimeNs sim_of_monotonic(TimeNs monotonic_ns) const noexcept;

  SimRobotParams params_;
  TimeNs physics_period_ns_ = 0;
  TimeNs lidar_period_ns_ = 0;
  TimeNs anchor_ns_ = 0;  // CLOCK_MONOTONIC at construction (threaded clock)

  // Physics state: the physics thread (or the lockstep owner) only.
  WorldSim world_;
  WheelOdometry odometry_;
  Scan scan_;
  ScanSample scan_sample_;
  TimeNs next_scan_ns_ = 0;
  PostedTwist posted_;                  // the latest twist read from twist_slot_ ...
  std::uint64_t posted_version_ = 0;    // ... and its version (kNoVersion: none yet)
  Deadman deadman_;                     // rt_filter from physics; its counters from any thread

  // Shared.
  std::atomic<TimeNs> sim_time_ns_{0};  // the end of the last step taken
  std::atomic<std::uint64_t> steps_{0}, scans_{0}, overruns_{0};
  std::atomic<const char*> fault_{nullptr};
  std::atomic<bool> paused_{false}, fault_requested_{false}, odometry_reset_requested_{false};
  std::atomic<bool> base_enabled_{false};
  std::atomic<std::uint64_t> base_session_{0};
  std::atomic<bool> injected_bumper_{false}, injected_cliff_{false}, injected_wheel_drop_{false};
  std::atomic<TimeNs> last_base_ns_{0}, last_scan_ns_{0};
  LatestSlot<PostedTwist> twist_slot_;     // writer: the control thread
  LatestSlot<BaseState> base_slot_;        // writer: physics
  LatestSlot<TruePose> pose_slot_;         // writer: physics (or the owner while it is stopped)
  LatestSlot<ScanSample> scan_slot_;       // writer: physics (or test_publish_scan's thread)
  LatestSlot<AppliedTwist> applied_slot_;  // writer: physics

  // The physics thread and its wake-up (the mutex only guards the sleep; no rt call takes it).
  int stream_users_ = 0;  // owner thread
  std::thread thread_;
  std::mutex wake_mutex_;
  std::condition_variable wake_;
  bool stop_requested_ = false;  // guarded by wake_mutex_
  std::atomic<bool> thread_running_{false};
};

// The base view. Lifecycle per hal/devices.hpp; open() and start() throw HalError when called
// out of order (start() before open(), open() twice) or when the robot has failed.
class SimBase final : public Base {
 public:
  explicit SimBase(SimRobot& robot);
  ~SimBase() override;
  void open() override;
  void start() override;  // resets the odometry to the zero pose
  void stop() noexcept override;
  void close() noexcept override;
  DeviceState state() const noexcept override;
  std::string name() const override;
  void rt_send_twist(const Twist& t) noexcept override;  // one control thread
  bool rt_read(BaseState& out) noexcept override;
  double twist_timeout_s() const noexcept override;
  std::uint64_t deadman_trips() const noexcept override;
  std::uint64_t ignored_twists() const noexcept;  // sent while not running
  std::uint64_t contended_reads() const noexcept;  // rt_read calls that found no stable copy

 private:
  SimRobot& robot_;
  std::atomic<DeviceState> lifecycle_{DeviceState::kClosed};  // kClosed, kOpen or kRunning
  std::atomic<TimeNs> started_ns_{0};
  std::atomic<std::uint64_t> ignored_twists_{0};
};

// The LiDAR view; same lifecycle rules as SimBase.
class SimLidar final : public Lidar {
 public:
  explicit SimLidar(SimRobot& robot);
  ~SimLidar() override;
  void open() override;
  void start() override;
  void stop() noexcept override;
  void close() noexcept override;
  DeviceState state() const noexcept override;
  std::string name() const override;
  bool rt_latest_scan(ScanSample& out) noexcept override;
  std::uint64_t contended_reads() const noexcept;  // rt_latest_scan calls that found no stable copy

 private:
  SimRobot& robot_;
  std::atomic<DeviceState> lifecycle_{DeviceState::kClosed};
  std::atomic<TimeNs> started_ns_{0};
};

// The lifecycle the simulated cameras share: streaming follows the physics (a frame can be
// rendered whenever it publishes poses), a test can blind the camera, and then it goes stale.
// Threads: open/start/stop/close and blind from the owner; the rest from any thread.
class SimCameraLife {
 public:
  SimCameraLife(SimRobot& robot, std::string name, double timeout_s);
  void open();
  void start();
  void stop() noexcept;
  void close() noexcept;
  DeviceState state() const noexcept;
  std::string fault() const;
  const std::string& name() const { return name_; }
  // May a frame be rendered now (running, not blind, the simulator alive)?
  bool can_render() const noexcept;
  void rendered() noexcept;  // a frame went out
  void blind(bool b) noexcept { blind_.store(b, std::memory_order_release); }

 private:
  SimRobot& robot_;
  std::string name_;
  double timeout_s_;
  std::atomic<DeviceState> lifecycle_{DeviceState::kClosed};
  std::atomic<TimeNs> started_ns_{0};
  std::atomic<TimeNs> last_frame_ns_{0};
  std::atomic<bool> blind_{false};
};

// A depth camera on the simulated robot (issue 13): latest_depth renders a Z16 frame from the
// robot's true pose at that moment (SimDepthCamera: walls full height, the LiDAR-hidden obstacles
// as table tops), the frame a camera streaming at a few tens of hertz would have just delivered.
// It reads only the world's obstacle grid, which never changes after construction, so it needs
// no lock against the physics thread. Streaming does not start the physics.
//
// Threads: lifecycle and test_blind from the owner thread; latest_depth from the worker thread
// (it renders: a few milliseconds at 212 x 120); state(), fault(), geometry() from any thread.
class SimDepth final : public DepthCamera {
 public:
  // Throws std::invalid_argument on bad camera params.
  SimDepth(SimRobot& robot, const SimDepthCameraParams& params, std::uint64_t seed, double timeout_s = 0.5);
  ~SimDepth() override;
  void open() override { life_.open(); }
  void start() override { life_.start(); }
  void stop() noexcept override { life_.stop(); }
  void close() noexcept override { life_.close(); }
  DeviceState state() const noexcept override { return life_.state(); }
  std::string name() const override { return life_.name(); }
  std::string fault() const override { return life_.fault(); }
  bool latest_depth(DepthFrameSample& out) override;
  DepthGeometry geometry() const override;
  // Test hook: while blind the camera delivers nothing (latest_depth false) and goes stale, as a
  // camera that stopped streaming does.
  void test_blind(bool blind) noexcept { life_.blind(blind); }

 private:
  SimRobot& robot_;
  SimDepthCamera camera_;  // worker thread (its noise generator)
  SimCameraLife life_;
};

// The colour stream of the same simulated camera (issue 13's RGB model): latest_image renders the
// view SimDepth would see, in flat colours (SimDepthCamera::render_rgb), from the true pose.
// Threads as SimDepth's.
class SimColor final : public ColorCamera {
 public:
  SimColor(SimRobot& robot, const SimDepthCameraParams& params, double timeout_s = 0.5);
  ~SimColor() override;
  void open() override { life_.open(); }
  void start() override { life_.start(); }
  void stop() noexcept override { life_.stop(); }
  void close() noexcept override { life_.close(); }
  DeviceState state() const noexcept override { return life_.state(); }
  std::string name() const override { return life_.name(); }
  std::string fault() const override { return life_.fault(); }
  bool latest_image(ColorImage& out) override;
  void test_blind(bool blind) noexcept { life_.blind(blind); }

 private:
  SimRobot& robot_;
  SimDepthCamera camera_;  // worker thread
  SimCameraLife life_;
};

}  // namespace cmn::hal::sim

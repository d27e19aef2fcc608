#include "hal/sim/sim_backend.hpp"

#include <chrono>
#include <cmath>
#include <exception>
#include <sstream>
#include <stdexcept>
#include <system_error>
#include <utility>

namespace cmn::hal::sim {
namespace {

using Clock = std::chrono::steady_clock;  // CLOCK_MONOTONIC on Linux

TimeNs monotonic_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
      .count();
}

void require(bool ok, const std::string& key, double value, const std::string& rule) {
  if (ok) return;
  std::ostringstream msg;
  msg << "SimRobot: " << key << " = " << value << ": " << rule;
  throw std::invalid_argument(msg.str());
}

bool in_range(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

const SimRobotParams& validated(const SimRobotParams& p) {
  require(in_range(p.physics_rate_hz, 10.0, 10000.0), "physics_rate_hz", p.physics_rate_hz,
          "must be in [10, 10000]");
  require(std::isfinite(p.lidar_rate_hz) && p.lidar_rate_hz > 0.0 &&
              p.lidar_rate_hz <= p.physics_rate_hz,
          "lidar_rate_hz", p.lidar_rate_hz, "must be in (0, physics_rate_hz]");
  require(in_range(p.time_scale, 0.01, 1000.0), "time_scale", p.time_scale,
          "must be in [0.01, 1000]");
  require(std::isfinite(p.base_timeout_s) && p.base_timeout_s > 0.0, "base_timeout_s",
          p.base_timeout_s, "must be finite and > 0");
  require(std::isfinite(p.lidar_timeout_s) && p.lidar_timeout_s > 0.0, "lidar_timeout_s",
          p.lidar_timeout_s, "must be finite and > 0");
  require_twist_timeout_s(p.twist_timeout_s, "SimRobot: twist_timeout_s");
  require(p.world.lidar.beams <= static_cast<int>(kMaxScanBeams), "world.lidar.beams",
          p.world.lidar.beams, "must be <= kMaxScanBeams (2048) to fit a ScanSample");
  return p;
}

TimeNs period_ns(double rate_hz) { return static_cast<TimeNs>(std::llround(1e9 / rate_hz)); }

// A started view: failed if the robot failed, stale if its newest sample (or its start, before
// the first one) is older than the timeout on the sim clock.
DeviceState running_state(const SimRobot& robot, TimeNs newest_ns, TimeNs started_ns,
                          double timeout_s) {
  if (robot.failed()) return DeviceState::kFailed;
  const TimeNs since = std::max(newest_ns, started_ns);
  const auto timeout_ns = static_cast<TimeNs>(std::llround(timeout_s * 1e9));
  return robot.now_ns() - since > timeout_ns ? DeviceState::kStale : DeviceState::kRunning;
}

std::string out_of_order(const std::string& device, const char* call, DeviceState s,
                         const char* needed) {
  return device + ": " + call + " called in state " + device_state_name(s) + "; " + needed;
}

void require_healthy(const std::string& device, const SimRobot& robot) {
  if (robot.failed()) throw HalError(device + ": the simulator has failed: " + robot.fault());
}

void require_can_open(const std::string& device, DeviceState s, const SimRobot& robot) {
  if (s != DeviceState::kClosed) {
    throw HalError(out_of_order(device, "open()", s, "close() it first"));
  }
  require_healthy(device, robot);
}

void require_can_start(const std::string& device, DeviceState s, const SimRobot& robot) {
  if (s != DeviceState::kOpen) {
    const char* needed = s == DeviceState::kClosed ? "call open() first" : "stop() it first";
    throw HalError(out_of_order(device, "start()", s, needed));
  }
  require_healthy(device, robot);
}

}  // namespace

// ---------------------------------------------------------------------------------- SimRobot

SimRobot::SimRobot(const WorldMap& world, const SimRobotParams& params, std::uint64_t seed)
    : params_(validated(params)),
      physics_period_ns_(period_ns(params.physics_rate_hz)),
      lidar_period_ns_(period_ns(params.lidar_rate_hz)),
      anchor_ns_(monotonic_ns()),
      world_(world, params.world, seed),
      odometry_(params.odometry, world_.physics_rng()()),
      deadman_(params_.twist_timeout_s, "SimRobot: twist_timeout_s") {
  next_scan_ns_ = lidar_period_ns_;
  publish_true_pose();
}

SimRobot::~SimRobot() { stop_thread(); }

TimeNs SimRobot::now_ns() const noexcept {
  if (params_.mode == SimMode::kLockstep) return sim_time_ns_.load(std::memory_order_acquire);
  return sim_of_monotonic(monotonic_ns());
}

TimeNs SimRobot::sim_of_monotonic(TimeNs monotonic) const noexcept {
  if (params_.time_scale == 1.0) return monotonic;
  const double elapsed = static_cast<double>(monotonic - anchor_ns_) * params_.time_scale;
  return anchor_ns_ + static_cast<TimeNs>(std::llround(elapsed));
}

void SimRobot::advance(double dt_s) {
  if (params_.mode != SimMode::kLockstep) {
    throw HalError("sim: advance() is for lockstep mode; the physics thread steps this robot");
  }
  if (!std::isfinite(dt_s) || dt_s <= 0.0) return;
  const TimeNs target = sim_time_ns_.load(std::memory_order_relaxed) +
                        static_cast<TimeNs>(std::llround(dt_s * 1e9));
  if (paused_.load(std::memory_order_acquire)) {  // the clock runs on, nothing is produced
    sim_time_ns_.store(target, std::memory_order_release);
    return;
  }
  try {
    step_to(target);
  } catch (const std::exception& e) {
    fail("exception in a physics step");
    throw HalError(std::string("sim: a physics step failed: ") + e.what());
  }
}

void SimRobot::step_to(TimeNs target_ns) {
  while (!failed()) {
    const TimeNs left = target_ns - sim_time_ns_.load(std::memory_order_relaxed);
    if (left <= 0) return;
    step(std::min(left, physics_period_ns_));
  }
}

// One physics step: twist in, drive, odometry, publish; a scan when its deadline has come.
void SimRobot::step(TimeNs dt_ns) {
  if (fault_requested_.exchange(false, std::memory_order_acq_rel)) {
    fail("injected fault");
    return;
  }
  if (odometry_reset_requested_.exchange(false, std::memory_order_acq_rel)) odometry_.reset();
  const double dt_s = static_cast<double>(dt_ns) * 1e-9;
  const TimeNs now = sim_time_ns_.load(std::memory_order_relaxed) + dt_ns;
  const AppliedTwist applied = current_twist(now);
  const MoveResult moved =
      world_.drive(applied.twist.linear_mps, applied.twist.angular_radps, dt_s);
  odometry_.integrate(moved, dt_s);
  sim_time_ns_.store(now, std::memory_order_release);
  steps_.fetch_add(1, std::memory_order_relaxed);
  publish_base(moved.collided);
  publish_true_pose();
  applied_slot_.write(applied);
  if (now >= next_scan_ns_) {
    publish_scan();
    while (next_scan_ns_ <= now) next_scan_ns_ += lidar_period_ns_;  // missed deadlines skipped
  }
}

// The twist for the step ending at step_end_ns: the latest posted one of this base session,
// through the deadman. A read that finds the slot contended keeps the copy from before, whose
// stamp still decides whether it stands.
AppliedTwist SimRobot::current_twist(TimeNs step_end_ns) noexcept {
  (void)twist_slot_.read(posted_, posted_version_);
  AppliedTwist a;
  a.stamp_ns = step_end_ns;
  if (!base_enabled_.load(std::memory_order_acquire)) return a;
  if (posted_version_ == decltype(twist_slot_)::kNoVersion ||
      posted_.session != base_session_.load(std::memory_order_acquire)) {
    return a;
  }
  a.sent_ns = posted_.sent_ns;
  a.twist = deadman_.rt_filter(posted_.twist, posted_.sent_ns, step_end_ns);
  a.lapsed = deadman_.lapsed(posted_.sent_ns, step_end_ns);
  return a;
}

void SimRobot::publish_base(bool collided) {
  BaseState s;
  s.odom.stamp_ns = sim_time_ns_.load(std::memory_order_relaxed);
  s.odom.x_m = odometry_.pose().x();
  s.odom.y_m = odometry_.pose().y();
  s.odom.yaw_rad = odometry_.pose().yaw_rad;
  s.odom.linear_mps = odometry_.linear_mps();
  s.odom.angular_radps = odometry_.angular_radps();
  s.safety.bumper = collided || injected_bumper_.load(std::memory_order_relaxed);
  s.safety.cliff = injected_cliff_.load(std::memory_order_relaxed);
  s.safety.wheel_drop = injected_wheel_drop_.load(std::memory_order_relaxed);
  base_slot_.write(s);
  last_base_ns_.store(s.odom.stamp_ns, std::memory_order_release);
}

void SimRobot::publish_scan() {
  world_.scan(scan_);
  const TimeNs stamp = sim_time_ns_.load(std::memory_order_relaxed);
  scan_sample_ = to_sample(scan_, stamp);
  scan_slot_.write(scan_sample_);
  last_scan_ns_.store(stamp, std::memory_order_release);
  scans_.fetch_add(1, std::memory_order_relaxed);
}

void SimRobot::publish_true_pose() {
  const Pose2& p = world_.pose();
  pose_slot_.write({sim_time_ns_.load(std::memory_order_relaxed), p.x(), p.y(), p.yaw_rad});
}

void SimRobot::fail(const char* why) noexcept {
  const char* none = nullptr;
  fault_.compare_exchange_strong(none, why, std::memory_order_acq_rel);  // the first reason
}

bool SimRobot::failed() const noexcept { return fault_.load(std::memory_order_acquire) != nullptr; }
const char* SimRobot::fault() const noexcept {
  const char* f = fault_.load(std::memory_order_acquire);
  return f != nullptr ? f : "";
}

void SimRobot::set_true_pose(const Pose2& pose) {
  if (thread_running()) throw HalError("sim: set_true_pose() while the physics thread runs");
  world_.set_pose(pose);
  publish_true_pose();
}

// Retries a contended read a bounded number of times (the pose is 32 bytes, so contention is
// rare); {} if it never got a copy.
TruePose SimRobot::true_pose() const noexcept {
  TruePose p;
  for (int attempt = 0; attempt < 32; ++attempt) {
    if (pose_slot_.read_latest(p) != SlotRead::kContended) return p;
  }
  return {};
}

AppliedTwist SimRobot::applied_twist() const noexcept {
  AppliedTwist a;
  for (int attempt = 0; attempt < 32; ++attempt) {
    if (applied_slot_.read_latest(a) != SlotRead::kContended) return a;
  }
  return {};
}

const WorldSim& SimRobot::world() const {
  if (thread_running()) throw HalError("sim: world() while the physics thread runs");
  return world_;
}

std::uint64_t SimRobot::steps() const noexcept { return steps_.load(std::memory_order_relaxed); }
std::uint64_t SimRobot::scans() const noexcept { return scans_.load(std::memory_order_relaxed); }
std::uint64_t SimRobot::overruns() const noexcept {
  return overruns_.load(std::memory_order_relaxed);
}
std::uint64_t SimRobot::deadman_trips() const noexcept { return deadman_.trips(); }
TimeNs SimRobot::last_deadman_trip_ns() const noexcept { return deadman_.last_trip_ns(); }
double SimRobot::twist_timeout_s() const noexcept { return deadman_.timeout_s(); }

void SimRobot::test_pause_physics(bool paused) noexcept {
  paused_.store(paused, std::memory_order_release);
}
void SimRobot::test_inject_fault() noexcept {
  fault_requested_.store(true, std::memory_order_release);
}
void SimRobot::test_inject_safety(const SafetyFlags& flags) noexcept {
  injected_bumper_.store(flags.bumper, std::memory_order_relaxed);
  injected_cliff_.store(flags.cliff, std::memory_order_relaxed);
  injected_wheel_drop_.store(flags.wheel_drop, std::memory_order_relaxed);
}

void SimRobot::test_publish_scan(const ScanSample& scan) {
  if (params_.mode != SimMode::kLockstep) {
    throw HalError("sim: test_publish_scan() is for lockstep mode; the physics thread writes scans");
  }
  scan_slot_.write(scan);
  last_scan_ns_.store(scan.stamp_ns, std::memory_order_release);
}

void SimRobot::acquire_stream() {
  if (stream_users_ == 0 && params_.mode == SimMode::kThreaded) start_thread();
  ++stream_users_;
}

void SimRobot::release_stream() noexcept {
  if (stream_users_ == 0) return;
  if (--stream_users_ == 0) stop_thread();
}

void SimRobot::enable_base() {
  base_session_.fetch_add(1, std::memory_order_acq_rel);
  base_enabled_.store(true, std::memory_order_release);
}

void SimRobot::disable_base() noexcept { base_enabled_.store(false, std::memory_order_release); }

// Directly while nothing steps the world (then published at once), else by the next step.
void SimRobot::request_odometry_reset() {
  if (thread_running()) {
    odometry_reset_requested_.store(true, std::memory_order_release);
    return;
  }
  odometry_.reset();
  publish_base(false);
}

void SimRobot::rt_post_twist(const Twist& t) noexcept {
  twist_slot_.write({t, base_session_.load(std::memory_order_acquire), now_ns()});
}
TimeNs SimRobot::rt_last_base_ns() const noexcept {
  return last_base_ns_.load(std::memory_order_acquire);
}
TimeNs SimRobot::rt_last_scan_ns() const noexcept {
  return last_scan_ns_.load(std::memory_order_acquire);
}

bool SimRobot::thread_running() const noexcept {
  return thread_running_.load(std::memory_order_acquire);
}

// The world's time jumps to the clock's (it stood still while no thread ran).
void SimRobot::start_thread() {
  if (failed()) throw HalError(std::string("sim: the simulator has failed: ") + fault());
  const TimeNs now = now_ns();
  sim_time_ns_.store(now, std::memory_order_release);
  next_scan_ns_ = now + lidar_period_ns_;
  publish_true_pose();
  {
    std::lock_guard lock(wake_mutex_);
    stop_requested_ = false;
  }
  try {
    thread_ = std::thread([this] { run_physics(); });
  } catch (const std::system_error& e) {
    throw HalError(std::string("sim: cannot start the physics thread: ") + e.what());
  }
  thread_running_.store(true, std::memory_order_release);
}

void SimRobot::stop_thread() noexcept {
  if (!thread_.joinable()) return;
  {
    std::lock_guard lock(wake_mutex_);
    stop_requested_ = true;
  }
  wake_.notify_all();
  thread_.join();
  thread_running_.store(false, std::memory_order_release);
}

// Absolute deadlines every physics period / time_scale of CLOCK_MONOTONIC. A wake-up later than
// one period skips the missed deadlines (counted) and the world skips that time unsimulated.
void SimRobot::run_physics() noexcept {
  const double wall_period_ns = static_cast<double>(physics_period_ns_) / params_.time_scale;
  const TimeNs start_ns = monotonic_ns();
  const auto deadline_of = [&](std::uint64_t k) {
    return start_ns + static_cast<TimeNs>(std::llround(static_cast<double>(k) * wall_period_ns));
  };
  std::uint64_t k = 0;
  std::unique_lock lock(wake_mutex_);
  while (!stop_requested_ && !failed()) {
    ++k;
    const Clock::time_point wake_at{std::chrono::nanoseconds(deadline_of(k))};
    if (wake_.wait_until(lock, wake_at, [this] { return stop_requested_; })) break;
    lock.unlock();
    const auto missed = static_cast<std::uint64_t>(
        std::floor(static_cast<double>(monotonic_ns() - deadline_of(k)) / wall_period_ns));
    if (missed > 0) {
      overruns_.fetch_add(missed, std::memory_order_relaxed);
      k += missed;
    }
    const TimeNs target = sim_of_monotonic(deadline_of(k));
    if (!paused_.load(std::memory_order_acquire)) {
      // Never more than one step per wake-up: after a skip or a pause the gap is jumped.
      const TimeNs from = target - physics_period_ns_;
      if (sim_time_ns_.load(std::memory_order_relaxed) < from) {
        sim_time_ns_.store(from, std::memory_order_release);
      }
      try {
        step_to(target);
      } catch (...) {
        fail("exception in a physics step");
      }
    }
    lock.lock();
  }
}

// ---------------------------------------------------------------------------------- SimBase

SimBase::SimBase(SimRobot& robot) : robot_(robot) {}
SimBase::~SimBase() { close(); }

void SimBase::open() {
  require_can_open(name(), lifecycle_.load(std::memory_order_acquire), robot_);
  lifecycle_.store(DeviceState::kOpen, std::memory_order_release);
}

void SimBase::start() {
  require_can_start(name(), lifecycle_.load(std::memory_order_acquire), robot_);
  robot_.request_odometry_reset();
  robot_.enable_base();
  try {
    robot_.acquire_stream();
  } catch (...) {
    robot_.disable_base();
    throw;
  }
  started_ns_.store(robot_.now_ns(), std::memory_order_release);
  lifecycle_.store(DeviceState::kRunning, std::memory_order_release);
}

// The physics drives with a zero twist from the moment the base is disabled.
void SimBase::stop() noexcept {
  if (lifecycle_.load(std::memory_order_acquire) != DeviceState::kRunning) return;
  lifecycle_.store(DeviceState::kOpen, std::memory_order_release);
  robot_.disable_base();
  robot_.release_stream();
}

void SimBase::close() noexcept {
  stop();
  lifecycle_.store(DeviceState::kClosed, std::memory_order_release);
}

DeviceState SimBase::state() const noexcept {
  const DeviceState s = lifecycle_.load(std::memory_order_acquire);
  if (s != DeviceState::kRunning) return s;
  return running_state(robot_, robot_.rt_last_base_ns(),
                       started_ns_.load(std::memory_order_acquire),
                       robot_.params_.base_timeout_s);
}

std::string SimBase::name() const { return "sim base"; }

void SimBase::rt_send_twist(const Twist& t) noexcept {
  if (lifecycle_.load(std::memory_order_acquire) != DeviceState::kRunning) {
    ignored_twists_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  robot_.rt_post_twist(t);
}

bool SimBase::rt_read(BaseState& out) noexcept {
  return robot_.base_slot_.read_latest(out) == SlotRead::kNew;
}

double SimBase::twist_timeout_s() const noexcept { return robot_.twist_timeout_s(); }
std::uint64_t SimBase::deadman_trips() const noexcept { return robot_.deadman_trips(); }
std::uint64_t SimBase::contended_reads() const noexcept {
  return robot_.base_slot_.contended_reads();
}

std::uint64_t SimBase::ignored_twists() const noexcept {
  return ignored_twists_.load(std::memory_order_relaxed);
}

// ---------------------------------------------------------------------------------- SimLidar

SimLidar::SimLidar(SimRobot& robot) : robot_(robot) {}
SimLidar::~SimLidar() { close(); }

void SimLidar::open() {
  require_can_open(name(), lifecycle_.load(std::memory_order_acquire), robot_);
  lifecycle_.store(DeviceState::kOpen, std::memory_order_release);
}

void SimLidar::start() {
  require_can_start(name(), lifecycle_.load(std::memory_order_acquire), robot_);
  robot_.acquire_stream();
  started_ns_.store(robot_.now_ns(), std::memory_order_release);
  lifecycle_.store(DeviceState::kRunning, std::memory_order_release);
}

void SimLidar::stop() noexcept {
  if (lifecycle_.load(std::memory_order_acquire) != DeviceState::kRunning) return;
  lifecycle_.store(DeviceState::kOpen, std::memory_order_release);
  robot_.release_stream();
}

void SimLidar::close() noexcept {
  stop();
  lifecycle_.store(DeviceState::kClosed, std::memory_order_release);
}

DeviceState SimLidar::state() const noexcept {
  const DeviceState s = lifecycle_.load(std::memory_order_acquire);
  if (s != DeviceState::kRunning) return s;
  return running_state(robot_, robot_.rt_last_scan_ns(),
                       started_ns_.load(std::memory_order_acquire),
                       robot_.params_.lidar_timeout_s);
}

std::string SimLidar::name() const { return "sim lidar"; }

bool SimLidar::rt_latest_scan(ScanSample& out) noexcept {
  return robot_.scan_slot_.read_latest(out) == SlotRead::kNew;
}

std::uint64_t SimLidar::contended_reads() const noexcept {
  return robot_.scan_slot_.contended_reads();
}

// ---- SimDepth ----

SimCameraLife::SimCameraLife(SimRobot& robot, std::string name, double timeout_s)
    : robot_(robot), name_(std::move(name)), timeout_s_(timeout_s) {
  if (!(timeout_s > 0.0) || !std::isfinite(timeout_s)) throw std::invalid_argument(name_ + ": timeout_s must be > 0");
}

void SimCameraLife::open() {
  require_can_open(name_, lifecycle_.load(std::memory_order_acquire), robot_);
  lifecycle_.store(DeviceState::kOpen, std::memory_order_release);
}

void SimCameraLife::start() {
  require_can_start(name_, lifecycle_.load(std::memory_order_acquire), robot_);
  started_ns_.store(robot_.now_ns(), std::memory_order_release);
  lifecycle_.store(DeviceState::kRunning, std::memory_order_release);
}

void SimCameraLife::stop() noexcept {
  if (lifecycle_.load(std::memory_order_acquire) == DeviceState::kRunning) {
    lifecycle_.store(DeviceState::kOpen, std::memory_order_release);
  }
}

void SimCameraLife::close() noexcept {
  stop();
  lifecycle_.store(DeviceState::kClosed, std::memory_order_release);
}

DeviceState SimCameraLife::state() const noexcept {
  const DeviceState s = lifecycle_.load(std::memory_order_acquire);
  if (s != DeviceState::kRunning) return s;
  if (blind_.load(std::memory_order_acquire)) {
    return running_state(robot_, last_frame_ns_.load(std::memory_order_acquire),
                         started_ns_.load(std::memory_order_acquire), timeout_s_);
  }
  // A frame can be rendered whenever the physics is publishing poses.
  return running_state(robot_, robot_.true_pose().stamp_ns, started_ns_.load(std::memory_order_acquire), timeout_s_);
}

std::string SimCameraLife::fault() const {
  switch (state()) {
    case DeviceState::kStale: return blind_.load(std::memory_order_acquire) ? "no frame (blinded by a test)" : "no frame: the simulator is not stepping";
    case DeviceState::kFailed: return std::string("the simulator has failed: ") + robot_.fault();
    default: return {};
  }
}

bool SimCameraLife::can_render() const noexcept {
  return lifecycle_.load(std::memory_order_acquire) == DeviceState::kRunning && !blind_.load(std::memory_order_acquire) &&
         !robot_.failed();
}

void SimCameraLife::rendered() noexcept { last_frame_ns_.store(robot_.now_ns(), std::memory_order_release); }

SimDepth::SimDepth(SimRobot& robot, const SimDepthCameraParams& params, std::uint64_t seed, double timeout_s)
    : robot_(robot), camera_(robot.world_, params, seed), life_(robot, "sim depth camera", timeout_s) {}

SimDepth::~SimDepth() { close(); }

bool SimDepth::latest_depth(DepthFrameSample& out) {
  if (!life_.can_render()) return false;
  const TruePose p = robot_.true_pose();
  camera_.render(Pose2(p.x_m, p.y_m, p.yaw_rad), out.z16);
  out.stamp_ns = p.stamp_ns;
  out.width_px = camera_.out_width_px();
  out.height_px = camera_.out_height_px();
  out.stride_bytes = 2 * static_cast<std::size_t>(out.width_px);
  life_.rendered();
  return true;
}

DepthGeometry SimDepth::geometry() const {
  return {camera_.out_width_px(), camera_.out_height_px(), camera_.out_intrinsics(), camera_.params().mount, 0.001};
}

SimColor::SimColor(SimRobot& robot, const SimDepthCameraParams& params, double timeout_s)
    : robot_(robot), camera_(robot.world_, params, 0), life_(robot, "sim colour camera", timeout_s) {}

SimColor::~SimColor() { close(); }

bool SimColor::latest_image(ColorImage& out) {
  if (!life_.can_render()) return false;
  const TruePose p = robot_.true_pose();
  camera_.render_rgb(Pose2(p.x_m, p.y_m, p.yaw_rad), out.rgb);
  out.stamp_ns = p.stamp_ns;
  out.width_px = camera_.out_width_px();
  out.height_px = camera_.out_height_px();
  life_.rendered();
  return true;
}

}  // namespace cmn::hal::sim

#include "tools/cmn-sim/lockstep_robot.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace cmn::sim {

namespace {

constexpr double kRestLinearMps = 1e-3;   // wheels slower than this count as stopped
constexpr double kRestAngularRadps = 1e-3;
constexpr int kClearFaultAttempts = 100;  // ticks; the bumper releases on the first still one

hal::TimeNs period_ns(double rate_hz) { return static_cast<hal::TimeNs>(std::llround(1e9 / rate_hz)); }

bool terminal(rt::EventKind k) {
  switch (k) {
    case rt::EventKind::kDone:
    case rt::EventKind::kBlocked:
    case rt::EventKind::kTimeout:
    case rt::EventKind::kFault:
    case rt::EventKind::kCancelled: return true;
    default: return false;
  }
}

const rt::Event* terminal_event(const rt::StepOutput& out, std::uint32_t id) {
  for (const rt::Event& e : out.event_list())
    if (e.command_id == id && terminal(e.kind)) return &e;
  return nullptr;
}

void require(bool ok, const char* field, double value, const char* rule) {
  if (!ok) throw std::invalid_argument(std::string("lockstep params: ") + field + " = " + std::to_string(value) + ": " + rule);
}

const LockstepParams& validated(const LockstepParams& p) {
  p.validate();
  return p;
}

}  // namespace

void LockstepParams::validate() const {
  control.validate();
  require(std::isfinite(control_rate_hz) && control_rate_hz >= 10.0 && control_rate_hz <= 10000.0,
          "control_rate_hz", control_rate_hz, "must be in [10, 10000]");
  require(std::isfinite(lidar_rate_hz) && lidar_rate_hz > 0.0 && lidar_rate_hz <= control_rate_hz,
          "lidar_rate_hz", lidar_rate_hz, "must be in (0, control_rate_hz]");
  require(std::isfinite(command_cap_s) && command_cap_s > 0.0, "command_cap_s", command_cap_s, "must be > 0");
  require(std::isfinite(settle_cap_s) && settle_cap_s >= 0.0, "settle_cap_s", settle_cap_s, "must be >= 0");
  camera_memory.validate();
}

LockstepRobot::LockstepRobot(WorldSim& world, const LockstepParams& params)
    : world_(world),
      params_(validated(params)),
      control_(params.control),
      odometry_(params.odometry, world.physics_rng()()),
      dt_ns_(period_ns(params.control_rate_hz)),
      lidar_period_ns_(period_ns(params.lidar_rate_hz)),
      now_ns_(dt_ns_),
      start_ns_(dt_ns_),
      memory_(params.camera_memory) {
  take_scan();
}

double LockstepRobot::sim_seconds() const { return static_cast<double>(now_ns_ - start_ns_) * 1e-9; }

void LockstepRobot::take_scan() {
  world_.scan(scan_);
  use_scan(scan_);
}

void LockstepRobot::use_scan(const Scan& scan) {
  next_scan_ns_ = now_ns_ + lidar_period_ns_;
  const rt::PlanarPose& p = odometry_pose();
  if (memory_.size() > 0) memory_.forget(p, sim_seconds());
  if (memory_.size() == 0) {
    latest_scan_ = hal::to_sample(scan, now_ns_);
    return;
  }
  merged_ = scan;
  const double c = std::cos(p.yaw_rad), s = std::sin(p.yaw_rad);
  for (const RememberedObstacle& w : memory_.points()) {
    const double dx = w.x_m - p.x_m, dy = w.y_m - p.y_m;
    const double x = c * dx + s * dy, y = -s * dx + c * dy;  // into the robot frame now
    const auto range = static_cast<float>(std::hypot(x, y));
    if (!(range > 0.0f)) continue;
    merged_.angles_rad.push_back(static_cast<float>(std::atan2(y, x)));
    merged_.ranges_m.push_back(range);
    merged_.range_min_m = std::min(merged_.range_min_m, range);
  }
  latest_scan_ = hal::to_sample(merged_, now_ns_);
}

void LockstepRobot::remember_returns(const Scan& returns) {
  memory_.add(returns, odometry_pose(), sim_seconds());
  memory_.forget(odometry_pose(), sim_seconds());
}

rt::StepOutput LockstepRobot::tick(std::optional<rt::Command> cmd, bool lidar_on) {
  hal::BaseState base;
  base.odom = {now_ns_,           odometry_.pose().x(),      odometry_.pose().y(), odometry_.pose().yaw_rad,
               odometry_.linear_mps(), odometry_.angular_radps()};
  base.safety.bumper = bumper_;
  const rt::StepOutput out = control_.rt_step(now_ns_, base, &latest_scan_, cmd);
  const double dt_s = static_cast<double>(dt_ns_) * 1e-9;
  const MoveResult moved = world_.drive(out.twist.linear_mps, out.twist.angular_radps, dt_s);
  odometry_.integrate(moved, dt_s);
  bumper_ = moved.collided;
  true_distance_m_ += std::abs(moved.distance_m);
  now_ns_ += dt_ns_;
  ++ticks_;
  if (lidar_on && now_ns_ >= next_scan_ns_) take_scan();
  return out;
}

CommandOutcome LockstepRobot::run(rt::Command cmd) {
  cmd.id = next_id();
  const auto cap_ticks = static_cast<std::uint64_t>(std::ceil(params_.command_cap_s * params_.control_rate_hz));
  CommandOutcome res;
  std::optional<rt::Command> pending = cmd;
  const bool lidar_on = cmd.kind == rt::CommandKind::kForward || cmd.kind == rt::CommandKind::kTwist;
  // The LiDAR streams all the time: a move starts on a scan no older than one LiDAR period, as on
  // the robot (after a pivot the at-rest scan is stale, and the obstacle stop refuses it).
  if (lidar_on && now_ns_ - latest_scan_.stamp_ns >= lidar_period_ns_) take_scan();
  for (std::uint64_t t = 0;; ++t) {
    if (t == cap_ticks) {  // stop ends the command with cancelled, at the latest on this tick
      pending = rt::Command::stop(next_id());
      res.capped = true;
    }
    const rt::StepOutput out = tick(pending, lidar_on);
    pending.reset();
    res.collided = res.collided || bumper_;
    if (const rt::Event* e = terminal_event(out, cmd.id)) {
      res.kind = res.capped ? rt::EventKind::kTimeout : e->kind;
      res.flags = e->flags;
      res.travelled_m = e->travelled_m;
      break;
    }
  }
  settle();
  res.collided = res.collided || bumper_;
  clear_latched_fault();
  return res;
}

CommandOutcome LockstepRobot::drive_for(rt::Command cmd, double duration_s) {
  cmd.id = next_id();
  CommandOutcome res;
  const auto ticks = static_cast<std::uint64_t>(std::max(1.0, std::ceil(duration_s * params_.control_rate_hz)));
  if (now_ns_ - latest_scan_.stamp_ns >= lidar_period_ns_) take_scan();
  std::optional<rt::Command> pending = cmd;
  for (std::uint64_t t = 0; t < ticks; ++t) {
    const rt::StepOutput out = tick(pending, true);
    pending.reset();
    res.collided = res.collided || bumper_;
    if (const rt::Event* e = terminal_event(out, cmd.id)) {
      res.kind = e->kind;
      res.flags = e->flags;
      res.travelled_m = e->travelled_m;
    }
  }
  if (control_.state().latched_faults != rt::fault::kNone) clear_latched_fault();
  return res;
}

void LockstepRobot::settle() {
  const auto cap_ticks = static_cast<std::uint64_t>(std::ceil(params_.settle_cap_s * params_.control_rate_hz));
  for (std::uint64_t t = 0; t < cap_ticks; ++t) {
    const WheelSpeeds& w = world_.wheel_speeds();
    if (std::abs(w.linear_mps) < kRestLinearMps && std::abs(w.angular_radps) < kRestAngularRadps) return;
    tick(std::nullopt, false);
  }
}

// In discrete CMN the robot cannot back away from what it hit: after a blocked forward the
// navigator turns. The bumper releases as soon as the wheels stop pushing, so clear the latch
// then; a latched fault would refuse every later command and stall the trial.
void LockstepRobot::clear_latched_fault() {
  for (int attempt = 0; attempt < kClearFaultAttempts && control_.state().latched_faults != rt::fault::kNone;
       ++attempt) {
    if (bumper_) {
      tick(std::nullopt, false);
      continue;
    }
    const std::uint32_t id = next_id();
    const rt::StepOutput out = tick(rt::Command::clear_fault(id), false);
    const rt::Event* e = terminal_event(out, id);
    if (e != nullptr && e->kind == rt::EventKind::kDone) return;
  }
}

}  // namespace cmn::sim

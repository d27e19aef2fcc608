#include "daemon/runtime/worker.hpp"

#include <array>
#include <chrono>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <thread>

#include "estimators/wall_direction.hpp"
#include "hal/types.hpp"

namespace cmn::daemon {

namespace {

status::Mode mode_of(NavMode m) {
  switch (m) {
    case NavMode::kExploring: return status::Mode::kExploring;
    case NavMode::kPlanning: return status::Mode::kPlanning;
    case NavMode::kArrived: return status::Mode::kArrived;
    case NavMode::kUnreachable: return status::Mode::kUnreachable;
  }
  return status::Mode::kExploring;
}

std::string fault_text(std::uint32_t flags) {
  std::string s;
  const auto add = [&](std::uint32_t bit, const char* what) {
    if (!(flags & bit)) return;
    if (!s.empty()) s += ", ";
    s += what;
  };
  add(rt::fault::kBumper, "bumper");
  add(rt::fault::kCliff, "cliff");
  add(rt::fault::kWheelDrop, "wheel drop");
  add(rt::fault::kOdometryInvalid, "odometry missing or stale");
  add(rt::fault::kInvalidCommand, "invalid command");
  add(rt::fault::kOperatorStop, "e-stop (resume clears it)");
  add(rt::fault::kHalt, "halted");
  add(rt::fault::kDeviceFault, "a device is stale or failed");
  return s.empty() ? "fault" : s;
}

const char* controller_unit(rt::ActiveController a) {
  switch (a) {
    case rt::ActiveController::kPivot: return "rad";
    case rt::ActiveController::kForward: return "m";
    case rt::ActiveController::kTwist: return "s";
    case rt::ActiveController::kNone: return "";
  }
  return "";
}

}  // namespace

Worker::Worker(std::shared_ptr<const CoarseMap> map, const WorkerParams& params, WorkerContext context)
    : map_(std::move(map)),
      params_(params),
      ctx_(std::move(context)),
      executor_(params.pivot_tolerance_rad, params.navigation.step_m),
      camera_memory_(params.camera_memory) {
  if (!map_) throw std::invalid_argument("worker: no coarse map");
  if (params_.continuous && params_.continuous_filter_threads > 1) {
    filter_pool_ = std::make_unique<WorkerPool>(params_.continuous_filter_threads);
  }
  perception_.mode = perception_name(params_.perception);
  if (params_.perception == Perception::kRgb) {
    if (params_.continuous) throw std::invalid_argument("worker: the RGB panorama is the discrete mode's");
    if (ctx_.color == nullptr) throw std::invalid_argument("worker: perception rgb needs a colour camera");
    rgb_views_.emplace(params_.rgb_model);
  } else if (params_.perception != Perception::kLidar) {
    if (params_.continuous) throw std::invalid_argument("worker: the depth panorama is the discrete mode's");
    if (ctx_.depth == nullptr) {
      throw std::invalid_argument(std::string("worker: perception ") + perception_.mode + " needs a depth camera");
    }
    depth_views_.emplace(ctx_.depth->geometry(), params_.depth_band);
  }
  // Validate the navigation parameters now (the navigator itself is built with the first goal).
  for (int r = 0; r < map_->rows(); ++r)
    for (int c = 0; c < map_->cols(); ++c)
      if (map_->is_free({r, c})) {
        DiscreteNavigator probe(*map_, params_.navigation, {r, c});
        if (params_.continuous) params_.continuous->validate();
        publish(nullptr, nullptr);
        return;
      }
  throw std::invalid_argument("worker: the coarse map has no free cell");
}

// ---- the worker thread ----

void Worker::run(const std::atomic<bool>& stop) {
  shutdown_ = &stop;
  rest_since_ns_ = ctx_.now_ns();
  while (!stop.load(std::memory_order_acquire)) {
    beat();
    apply_requests();
    if (hold_for_devices()) {
      publish(last_decision_ ? &*last_decision_ : nullptr, nullptr);
      idle_wait();
      continue;
    }
    if (!should_move()) {
      if (twisting_) {  // paused, stopped or arrived: end the twist now, not at its deadline
        send_now(rt::Command::stop(next_id_++));
        twisting_ = false;
      }
      if (cnav_ && last_cdecision_) publish_continuous(*last_cdecision_, nullptr);
      else publish(last_decision_ ? &*last_decision_ : nullptr, nullptr);
      idle_wait();
      continue;
    }
    if (cnav_) {
      iterate_continuous();
      continue;
    }
    const std::optional<Scan> scan = scan_after(rest_since_ns_);
    if (!scan) continue;  // no fresh scan yet: requests are looked at again first
    iterate(*scan);
  }
  send_now(rt::Command::stop(next_id_++));
}

// A device the robot needs is not running: no command is sent until it is (the control loop
// refuses motion meanwhile anyway, kDeviceFault), and the first measurement after it is back is
// taken after that moment.
bool Worker::hold_for_devices() {
  std::string why = ctx_.device_fault ? ctx_.device_fault() : std::string();
  if (why.empty() && !device_wait_.empty()) rest_since_ns_ = ctx_.now_ns();
  device_wait_ = std::move(why);
  return !device_wait_.empty();
}

bool Worker::should_move() const { return (nav_ || cnav_) && !paused_ && !stopped_ && !arrived_; }

void Worker::idle_wait() {
  beat();
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
}

void Worker::apply_requests() {
  Requests r;
  {
    std::lock_guard lock(requests_mutex_);
    r = requests_;
    requests_ = Requests{};
  }
  if (r.goal) {
    if (params_.continuous) {
      if (!cnav_) {
        cnav_.emplace(*map_, *params_.continuous, *r.goal, params_.continuous_seed);
        cnav_->set_parallel(filter_pool_.get());
      }
      else cnav_->set_goal(*r.goal);
    } else if (!nav_) {
      nav_.emplace(*map_, params_.navigation, *r.goal);
    } else {
      nav_->set_goal(*r.goal);
    }
    arrived_ = false;
  }
  if (r.relocalize && nav_) {
    nav_->relocalize();
    aligned_ = false;
    arrived_ = false;
  }
  if (r.relocalize && cnav_) {
    cnav_->relocalize();
    arrived_ = false;
  }
  if (r.stop) stopped_ = true;  // the control loop holds the robot already (stop())
  if (r.pause) paused_ = true;
  if (r.resume) {
    paused_ = false;
    if (ctx_.clear_device_faults) ctx_.clear_device_faults();
    ctx_.channels.stop.clear_operator_stop();
    if (stopped_ || latched_flags_) {
      const MotionOutcome m = send_and_wait(rt::Command::clear_fault(next_id_++));
      if (m.kind == rt::EventKind::kDone) {
        stopped_ = false;
        latched_flags_ = 0;
      }
    }
  }
}

// The newest scan, once it was taken after `rest_ns` (when the robot came to rest), so the
// measurement is of where the robot is now, not of where it was moving.
std::optional<Scan> Worker::scan_after(hal::TimeNs rest_ns) {
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::duration<double>(params_.scan_timeout_s);
  auto sample = std::make_unique<hal::ScanSample>();
  while (std::chrono::steady_clock::now() < deadline && !shutting_down()) {
    beat();
    if (ctx_.lidar.rt_latest_scan(*sample) && sample->stamp_ns > rest_ns) return hal::to_scan(*sample);
    std::this_thread::sleep_for(std::chrono::duration<double>(params_.poll_s));
  }
  return std::nullopt;
}

namespace {

// Of the grid's known pixels, the share occupied; 0 when none is known.
double occupied_share(const LocalOccupancy& g) {
  int known = 0, occupied = 0;
  for (int r = 0; r < g.size_px(); ++r)
    for (int c = 0; c < g.size_px(); ++c) {
      const float v = g.at(r, c);
      if (v == kOccupancyUnknown) continue;
      ++known;
      occupied += v < 0.5f ? 1 : 0;
    }
  return known > 0 ? static_cast<double>(occupied) / known : 0.0;
}

}  // namespace

void Worker::iterate(const Scan& scan) {
  if (!aligned_) {
    aligned_ = true;
    if (align_with_walls(scan)) return;  // measure from the new heading next iteration
  }
  const Decision d = depth_views_ ? step_with_depth(scan) : rgb_views_ ? step_with_rgb(scan) : nav_->step(scan);
  if (d.measured) perception_.occupied_share = occupied_share(nav_->local_occupancy());
  last_decision_ = d;
  ++iterations_;
  if (d.mode == NavMode::kArrived) {
    arrived_ = true;
    publish(&d, &scan);
    return;
  }
  publish(&d, &scan);
  act(d);
}

// One continuous iteration, paced to continuous_period_s on the daemon's clock: the latest scan
// (too old, or none: stop and try again next period), the odometry pose the control loop last
// reported, the navigator's twist, sent as a timed twist with a deadline of two periods.
void Worker::iterate_continuous() {
  const double period = params_.continuous_period_s;
  while (ctx_.now_ns() < next_tick_ns_ && !shutting_down()) {
    beat();
    drain_events();
    std::this_thread::sleep_for(std::chrono::duration<double>(params_.poll_s));
  }
  const hal::TimeNs now = ctx_.now_ns();
  next_tick_ns_ = std::max(next_tick_ns_ + static_cast<hal::TimeNs>(period * 1e9), now);
  drain_events();
  if (!should_move()) return;
  auto sample = std::make_unique<hal::ScanSample>();
  ControlReport report;
  const bool have_scan = ctx_.lidar.rt_latest_scan(*sample) &&
                         static_cast<double>(now - sample->stamp_ns) * 1e-9 <= params_.continuous_scan_max_age_s;
  const bool have_pose = read_report(report);
  if (!have_scan || !have_pose) {  // fail closed: nothing to steer by
    if (twisting_) send_now(rt::Command::stop(next_id_++));
    twisting_ = false;
    last_command_ = {"stop", have_scan ? "no odometry from the control loop" : "no fresh scan"};
    if (last_cdecision_) publish_continuous(*last_cdecision_, nullptr);
    return;
  }
  const Scan scan = hal::to_scan(*sample);
  const rt::PlanarPose& p = report.controller.pose;
  const ContinuousDecision d = cnav_->step(Pose2(p.x_m, p.y_m, p.yaw_rad), scan);
  ++iterations_;
  if (d.mode == ContinuousMode::kArrived) {
    send_now(rt::Command::stop(next_id_++));
    twisting_ = false;
    arrived_ = true;
    last_command_ = {"stop", "arrived"};
  } else {
    send_now(rt::Command::twist(next_id_++, d.linear_mps, d.angular_radps, 2.0 * period));
    twisting_ = true;
    last_command_ = {"twist", continuous_mode_name(d.mode)};
  }
  last_cdecision_ = d;
  publish_continuous(d, &scan);
}

// Continuous mode sends without waiting: the events still come, and a latched fault or an
// operator stop among them must hold the worker as in the discrete mode.
void Worker::drain_events() {
  rt::Event e;
  while (ctx_.channels.events.try_pop(e)) {
    if (e.flags & rt::fault::kOperatorStop) stopped_ = true;
    if ((e.kind == rt::EventKind::kFault || e.kind == rt::EventKind::kFaultLatched) && (e.flags & rt::fault::kLatchedMask))
      on_fault(e.flags & rt::fault::kLatchedMask);
  }
}

void Worker::publish_continuous(const ContinuousDecision& d, const Scan* scan) {
  status::StatusSnapshot s;
  s.map = map_;
  const ParticleFilter& f = cnav_->filter();
  s.goal = cnav_->goal();
  switch (d.mode) {
    case ContinuousMode::kLocalizing: s.mode = status::Mode::kExploring; break;
    case ContinuousMode::kNavigating: s.mode = status::Mode::kPlanning; break;
    case ContinuousMode::kArrived: s.mode = status::Mode::kArrived; break;
    case ContinuousMode::kNoPath: s.mode = status::Mode::kUnreachable; break;
  }
  if (d.ambiguous && d.mode != ContinuousMode::kArrived) s.mode = status::Mode::kAmbiguous;
  const int quarter = static_cast<int>(std::lround(d.pose.yaw_rad / (std::numbers::pi / 2.0)));
  const auto heading = static_cast<Heading>(((quarter % 4) + 4) % 4);
  s.estimate = {d.cell, heading};
  s.confidence = d.estimate.best.mass;
  s.hypotheses.push_back({s.estimate, d.estimate.best.mass});
  s.path = cnav_->path_cells();
  const ParticleCluster& b = d.estimate.best;
  s.scale = {b.scale_m_per_cell, b.scale_m_per_cell, b.scale_log_std, b.scale_log_std,
             f.params().scale_min_m_per_cell < f.params().scale_max_m_per_cell, 1, 1};
  s.pose = status::StatusSnapshot::ContinuousPose{d.pose.x_m / d.scale_m_per_cell, -d.pose.y_m / d.scale_m_per_cell,
                                                  d.pose.yaw_rad, b.cov_xx, b.cov_xy, b.cov_yy, b.yaw_std_rad,
                                                  d.particles, d.estimate.second_mass};
  // The particles' mass per cell, as one belief layer: the snapshot PNG draws it.
  std::vector<double> mass(static_cast<std::size_t>(map_->rows()) * static_cast<std::size_t>(map_->cols()), 0.0);
  for (std::size_t i = 0; i < f.size(); ++i) {
    const CellIndex c{static_cast<int>(std::floor(f.y_cells()[i])), static_cast<int>(std::floor(f.x_cells()[i]))};
    if (map_->in_bounds(c)) mass[map_->index(c)] += f.weights()[i];
  }
  s.belief.push_back(std::move(mass));
  publish_common(s, scan);
}

// What both modes' snapshots say alike: the worker's own state over the navigator's mode, the
// last command, the faults; then the snapshot is published.
void Worker::publish_common(status::StatusSnapshot& s, const Scan* scan) {
  if (paused_) s.mode = status::Mode::kPaused;
  if (stopped_) s.mode = status::Mode::kStopped;
  if (arrived_) s.mode = status::Mode::kArrived;
  if (scan) s.obstacle.scan_age_s = static_cast<double>(ctx_.now_ns()) * 1e-9 - scan->stamp_s;
  s.last_command = last_command_;
  s.perception = perception_;
  s.faults.latched = latched_flags_ != 0;
  if (latched_flags_) s.faults.active.push_back(fault_text(latched_flags_));
  if (no_answer_) s.faults.active.push_back("the control loop did not answer a command");
  if (!device_wait_.empty()) s.faults.active.push_back("waiting for devices: " + device_wait_);
  s.iteration = iterations_;
  published_mode_.store(s.mode, std::memory_order_release);
  std::lock_guard lock(snapshot_mutex_);
  published_ = std::move(s);
}

// The robot may start at any heading: before the first iteration it turns so its axes line up
// with the walls (ActionExecutor). Returns true when it turned.
bool Worker::align_with_walls(const Scan& scan) {
  const ExecutedAction e = executor_.align_with_walls(scan, *this);
  if (e.commands == 0) return false;
  last_command_ = {e.command, e.result};
  return true;
}

// The control loop's latest report. A read that overlapped its write is retried for a few
// milliseconds: on a loaded machine the writer can be preempted mid-write, and one contended read
// must not cost an iteration its pose. False when there is none (fail closed: the caller stops).
bool Worker::read_report(ControlReport& out) {
  for (int attempt = 0; attempt < 10; ++attempt) {
    const rt::SlotRead r = ctx_.channels.report.read_latest(out);
    if (r == rt::SlotRead::kNew) return true;
    if (r == rt::SlotRead::kEmpty) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return false;
}

// The odometry-frame yaw the control loop last reported (the keeper before it has one).
double Worker::odometry_yaw_rad() {
  ControlReport report;
  if (read_report(report)) return report.controller.pose.yaw_rad;
  return executor_.keeper_yaw_rad();
}

// perception depth or fused: a measurement is a four-pivot panorama of depth views (the
// executor's pivots, as cmn-sim measures it); any other step passes the camera's forward view,
// which the wall-ahead test reads. No view at all, and the step is the LiDAR's alone.
Decision Worker::step_with_depth(const Scan& scan) {
  depth_views_->clear();
  std::string why;
  // Each view waits up to depth_frame_timeout_s from its own start for a frame taken after the
  // robot came to rest.
  const auto take = [&](int k, double yaw_rad) {
    if (k == 0 && depth_views_->count() > 0) return;  // taken before the panorama began
    if (!why.empty()) return;                          // the camera failed once: no more waiting
    const hal::TimeNs deadline = ctx_.now_ns() + static_cast<hal::TimeNs>(params_.depth_frame_timeout_s * 1e9);
    why = depth_views_->take(*ctx_.depth, rest_since_ns_, yaw_rad, [&] {
      beat();
      if (ctx_.now_ns() >= deadline || shutting_down()) return false;
      std::this_thread::sleep_for(std::chrono::duration<double>(params_.poll_s));
      return true;
    });
  };
  ControlReport report;
  const bool have_pose = read_report(report);
  // The forward view first: a camera that gives none costs no pivots.
  take(0, 0.0);
  depth_views_->process();
  if (depth_views_->count() > 0 && nav_->wants_measurement()) {
    int views = 0;
    // A view becomes rays while the robot pivots to the next (the last on the way back).
    const ExecutedAction e = executor_.panorama(*this, take, [&](int) { depth_views_->process(); }, views);
    last_command_ = {"panorama", e.result};
  }
  perception_.views = depth_views_->count();
  perception_.processing_s = depth_views_->processing_s();
  if (have_pose && depth_views_->count() > 0) publish_camera_obstacles(report.controller.pose);
  if (depth_views_->count() == 0) {
    perception_.using_now = "lidar";
    perception_.note = ctx_.depth->name() + ": " + why + "; measuring with the LiDAR alone";
    return nav_->step(scan);
  }
  perception_.using_now = perception_.mode;
  perception_.note = why.empty() ? "" : ctx_.depth->name() + ": " + why + "; the views before it are used";
  const Observation seen{params_.perception == Perception::kFused ? &scan : nullptr, depth_views_->views()};
  return nav_->step(scan, seen);
}

// perception rgb: a measurement is a four-pivot panorama of colour images that the network turns
// into the grid measured; any other step is the LiDAR's (for the wall-ahead test). A camera that
// gives no image, or fewer than four, leaves the measurement to the LiDAR, and the status says why.
Decision Worker::step_with_rgb(const Scan& scan) {
  if (!nav_->wants_measurement()) return nav_->step(scan);  // the status keeps the last measurement's
  rgb_views_->clear();
  std::string why;
  const auto capture = [&](int, double yaw_rad) {
    if (!why.empty()) return;  // the camera failed once: no more waiting
    const hal::TimeNs deadline = ctx_.now_ns() + static_cast<hal::TimeNs>(params_.depth_frame_timeout_s * 1e9);
    why = rgb_views_->capture(*ctx_.color, rest_since_ns_, yaw_rad, [&] {
      beat();
      if (ctx_.now_ns() >= deadline || shutting_down()) return false;
      std::this_thread::sleep_for(std::chrono::duration<double>(params_.poll_s));
      return true;
    });
  };
  capture(0, 0.0);
  if (rgb_views_->count() > 0) {
    int views = 0;
    const ExecutedAction e = executor_.panorama(*this, [&](int k, double yaw_rad) { if (k > 0) capture(k, yaw_rad); }, views);
    last_command_ = {"panorama", e.result};
  }
  perception_.views = rgb_views_->count();
  if (why.empty()) why = rgb_views_->predict();
  if (!why.empty()) {
    perception_.using_now = "lidar";
    perception_.note = ctx_.color->name() + ": " + why + "; measuring with the LiDAR alone";
    return nav_->step(scan);
  }
  perception_.using_now = perception_.mode;
  perception_.note = "";
  Observation seen;
  seen.grid = &rgb_views_->grid();
  return nav_->step(scan, seen);
}

// The views' obstacles, seen from `at` (the pose at the first view; the others are turns in
// place), into the camera's memory in the odometry frame, and the memory to the control loop's
// obstacle stop. It is valid memory_s from now: the next iteration republishes it, forgetting by
// then what has aged or lies far behind (a worker that stops publishing leaves the newest set
// in the stop until then).
void Worker::publish_camera_obstacles(const rt::PlanarPose& at) {
  Scan seen;
  for (const PlacedDepthView& v : depth_views_->views()) append_depth_obstacles(v, seen);
  const hal::TimeNs now = ctx_.now_ns();
  const double now_s = static_cast<double>(now) * 1e-9;
  camera_memory_.add(seen, at, now_s);
  camera_memory_.forget(at, now_s);
  auto c = std::make_unique<CameraObstacles>();
  c->valid_until_ns = now + static_cast<hal::TimeNs>(params_.camera_memory.memory_s * 1e9);
  const std::vector<RememberedObstacle>& points = camera_memory_.points();
  const std::size_t take = std::min(points.size(), kMaxCameraObstacles);  // the newest first
  for (std::size_t j = 0; j < take; ++j) {
    c->x_m[j] = static_cast<float>(points[j].x_m);
    c->y_m[j] = static_cast<float>(points[j].y_m);
  }
  c->count = static_cast<std::uint32_t>(take);
  ctx_.channels.camera_obstacles.write(*c);
}

// One action through the executor (the same rules cmn-sim measures).
void Worker::act(const Decision& d) {
  const ExecutedAction e = executor_.execute(d, *this);
  last_command_ = {e.command, e.result};
  if (e.blocked) ++blocked_;
  if (e.tell_navigator) nav_->executed(d.action, e.odometry_m, e.blocked);
}

MotionOutcome Worker::run(const rt::Command& cmd, const char* name) { return run_while(cmd, name, {}); }

MotionOutcome Worker::run_while(const rt::Command& cmd, const char* name, const std::function<void()>& meanwhile) {
  last_command_ = {name, "pending"};
  rt::Command c = cmd;
  c.id = next_id_++;
  return send_and_wait(c, meanwhile);
}

void Worker::send_now(const rt::Command& c) {
  // The control thread drains one command per period; a full queue means it is not running (the
  // command is then answered by nobody and send_and_wait times out).
  for (int i = 0; i < 100 && !ctx_.channels.commands.try_push(c); ++i) {
    beat();
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

MotionOutcome Worker::send_and_wait(const rt::Command& c, const std::function<void()>& meanwhile) {
  send_now(c);
  const hal::TimeNs sent_ns = ctx_.now_ns();
  if (meanwhile) meanwhile();  // the control loop runs the command meanwhile; its events queue up
  const auto timeout_ns = static_cast<hal::TimeNs>(params_.command_timeout_s * 1e9);
  MotionOutcome result;
  for (;;) {
    beat();
    if (shutting_down()) {  // the control loop is halted already; nobody waits for the answer
      result.kind = rt::EventKind::kCancelled;
      result.flags = rt::fault::kHalt;
      return result;
    }
    rt::Event e;
    while (ctx_.channels.events.try_pop(e)) {
      if (e.command_id != c.id) continue;  // a notice, or the end of an older command
      switch (e.kind) {
        case rt::EventKind::kDone:
        case rt::EventKind::kBlocked:
        case rt::EventKind::kTimeout:
        case rt::EventKind::kFault:
        case rt::EventKind::kCancelled: result.kind = e.kind; break;
        default: continue;  // notices tied to the command do not end it
      }
      result.travelled_m = e.travelled_m;
      result.flags = e.flags;
      rest_since_ns_ = ctx_.now_ns();
      if (e.flags & rt::fault::kOperatorStop) stopped_ = true;  // held until resume
      // Only a bumper, cliff or wheel drop latches; stale odometry (a stall of the machine) or a
      // refused command ends this command, and the next iteration tries again.
      if (result.kind == rt::EventKind::kFault && c.kind != rt::CommandKind::kClearFault) {
        if (e.flags & rt::fault::kLatchedMask) on_fault(e.flags & rt::fault::kLatchedMask);
        else if (!(e.flags & rt::fault::kExternalStopMask)) ++transient_faults_;
      }
      return result;
    }
    if (ctx_.now_ns() - sent_ns > timeout_ns) {
      ++no_answer_;
      stopped_ = true;
      result.kind = rt::EventKind::kTimeout;
      return result;
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(params_.poll_s));
  }
}

// A bumper, cliff or wheel drop latched in the control loop: the robot holds still until
// `resume` clears it (docs/DESIGN.md §6.4).
void Worker::on_fault(std::uint32_t flags) {
  ++faults_;
  latched_flags_ |= flags;
  stopped_ = true;
}

void Worker::publish(const Decision* d, const Scan* scan) {
  status::StatusSnapshot s;
  s.map = map_;
  if (nav_) {
    s.goal = nav_->goal();
    const DiscreteBayesFilter& f = nav_->filter();
    std::array<Hypothesis, status::StatusSnapshot::kMaxHypotheses> top{};
    const std::size_t n = f.top_k(top);
    for (std::size_t i = 0; i < n; ++i) s.hypotheses.push_back({{top[i].cell, top[i].heading}, top[i].p});
    s.entropy_nats = f.entropy();
    for (int l = 0; l < f.layers(); ++l) {
      const auto b = f.belief(l);
      s.belief.emplace_back(b.begin(), b.end());
    }
    s.path = nav_->path();
    const ScaleBank& bank = nav_->scale_bank();
    const ScaleEstimate e = bank.estimate();
    s.scale = {e.x_m_per_cell, e.y_m_per_cell, e.x_log_spread, e.y_log_spread, bank.layers() > 1, bank.layers(),
               bank.active_layers()};
  }
  if (d) {
    s.mode = mode_of(d->mode);
    if (d->ambiguous && d->mode != NavMode::kArrived) s.mode = status::Mode::kAmbiguous;
    s.estimate = {d->estimate.cell, d->estimate.heading};
    s.confidence = d->confidence;
    s.obstacle.blocked = d->wall_ahead;
  }
  if (!nav_) s.mode = status::Mode::kIdle;
  publish_common(s, scan);
}

// ---- the status thread ----

status::StatusSnapshot Worker::snapshot() {
  status::StatusSnapshot s;
  {
    std::lock_guard lock(snapshot_mutex_);
    s = published_;
  }
  ControlReport report;
  std::uint64_t version = 0;
  if (ctx_.channels.report.read(report, version) == rt::SlotRead::kNew) {
    const rt::ControllerState& c = report.controller;
    s.controller.active = rt::active_controller_name(c.active);
    s.controller.remaining = c.remaining;
    s.controller.remaining_unit = controller_unit(c.active);
    if (c.active == rt::ActiveController::kPivot || c.active == rt::ActiveController::kForward)
      s.controller.target = "yaw " + std::to_string(c.target_yaw_rad * 180.0 / std::numbers::pi) + " deg";
    s.obstacle.blocked = c.forward_verdict != rt::ForwardVerdict::kClear;
    s.obstacle.verdict = rt::forward_verdict_name(c.forward_verdict);
    s.obstacle.nearest_m = c.nearest_obstacle_m;
    s.obstacle.reach_m = c.obstacle_reach_m;
    if (c.latched_faults) {
      s.faults.latched = true;
      if (s.faults.active.empty()) s.faults.active.push_back(fault_text(c.latched_faults));
    }
    // The control loop's own view: true even when the worker has not caught up (or hung).
    if (c.external_stop != rt::fault::kNone) {
      s.mode = status::Mode::kStopped;
      if (c.external_stop & (rt::fault::kOperatorStop | rt::fault::kHalt)) s.faults.latched = true;
      s.faults.active.push_back(fault_text(c.external_stop));
    }
  }
  if (ctx_.devices) s.devices = ctx_.devices();
  if (ctx_.loop_timing) s.loop = ctx_.loop_timing();
  return s;
}

status::CommandResult Worker::set_goal(int row, int col) {
  const CellIndex c{row, col};
  if (!map_->in_bounds(c))
    return status::CommandResult::failure("goal (" + std::to_string(row) + ", " + std::to_string(col) +
                                          ") is outside the map (" + std::to_string(map_->rows()) + " x " +
                                          std::to_string(map_->cols()) + " cells)");
  if (!map_->is_free(c))
    return status::CommandResult::failure("goal (" + std::to_string(row) + ", " + std::to_string(col) +
                                          ") is not a free cell of the map");
  std::lock_guard lock(requests_mutex_);
  requests_.goal = c;
  return status::CommandResult::success();
}

status::CommandResult Worker::pause() {
  std::lock_guard lock(requests_mutex_);
  requests_.pause = true;
  requests_.resume = false;
  return status::CommandResult::success();
}

status::CommandResult Worker::resume() {
  std::lock_guard lock(requests_mutex_);
  requests_.resume = true;
  requests_.pause = false;
  return status::CommandResult::success();
}

status::CommandResult Worker::stop() {
  // First the control loop: it zeroes the twist and cancels the running command within one
  // period, whatever the worker is doing. Then the worker's own state, between iterations.
  ctx_.channels.stop.request_operator_stop();
  {
    std::lock_guard lock(requests_mutex_);
    requests_.stop = true;
    requests_.resume = false;
  }
  return status::CommandResult::success();
}

status::CommandResult Worker::relocalize() {
  std::lock_guard lock(requests_mutex_);
  requests_.relocalize = true;
  return status::CommandResult::success();
}

nlohmann::json Worker::metrics() {
  const status::StatusSnapshot s = snapshot();
  ControlReport report;
  std::uint64_t version = 0;
  (void)ctx_.channels.report.read(report, version);
  nlohmann::json j = {{"iterations", s.iteration},
          {"mode", status::mode_name(s.mode)},
          {"commands_rejected", report.commands_rejected},
          {"transient_faults", transient_faults_.load()},
          {"events_rejected", report.events_rejected},
          {"loop", {{"iterations", s.loop.iterations},
                    {"overruns", s.loop.overruns},
                    {"skipped", s.loop.skipped},
                    {"period_s", s.loop.period_s},
                    {"wake_latency_p50_us", s.loop.wake_latency_p50_us},
                    {"wake_latency_p99_us", s.loop.wake_latency_p99_us},
                    {"wake_latency_p999_us", s.loop.wake_latency_p999_us},
                    {"wake_latency_max_us", s.loop.wake_latency_max_us}}}};
  if (ctx_.device_metrics) j["devices"] = ctx_.device_metrics();
  if (ctx_.truth)
    if (nlohmann::json t = ctx_.truth(); !t.is_null()) j["sim_truth"] = std::move(t);
  return j;
}

}  // namespace cmn::daemon

// cmnd: the navigation daemon (docs/DESIGN.md §3-6). Loads the config, opens the devices, starts
// the control thread, the worker, the status server and the watchdog supervisor, tells systemd it
// is ready, and runs until SIGTERM / SIGINT (or, with --exit-when-arrived, until the robot has
// declared arrival).
//   cmnd --config FILE [--socket PATH] [--goal ROW COL] [--exit-when-arrived]

// GCC 12 at -O2 reports a false -Wnull-dereference inside CLI11's own code.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wnull-dereference"
#include <CLI/CLI.hpp>
#pragma GCC diagnostic pop
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <cstdio>
#include <memory>
#include <random>
#include <thread>

#include "daemon/config/config_error.hpp"
#include "daemon/config/load_config.hpp"
#include "daemon/devices/hardware_devices.hpp"
#include "daemon/devices/sim_devices.hpp"
#include "daemon/notify/notifier.hpp"
#include "daemon/notify/supervisor.hpp"
#include "daemon/notify/watchdog_interval.hpp"
#include "daemon/runtime/control_thread.hpp"
#include "daemon/runtime/sim_clock.hpp"
#include "daemon/runtime/worker.hpp"
#include "daemon/status/server.hpp"
#include "estimators/map_io/map_file.hpp"
#include "estimators/map_io/registration.hpp"
#include "estimators/map_io/world_map.hpp"
#include "hal/sim/sim_backend.hpp"
#include "rt/clock.hpp"
#include "rt/rt_setup.hpp"
#include "tools/cli_main.hpp"

namespace cmn {
namespace {

using daemon::RobotDevices;

struct Options {
  std::string config = "/etc/cmn/cmnd.yaml";
  std::string socket;
  std::vector<int> goal;
  bool exit_when_arrived = false;
};

// How long a shutdown waits for the worker to end once cancelled (systemd's TimeoutStopSec is 5 s).
constexpr int kWorkerJoinDeadlineMs = 1000;

void say(const std::string& line) { std::fprintf(stderr, "cmnd: %s\n", line.c_str()); }

rt::ControlStepParams control_params(const DaemonConfig& c) {
  rt::ControlStepParams p;
  p.controllers.min_linear_mps = c.control.min_linear_mps;
  p.controllers.max_linear_mps = c.control.max_linear_mps;
  p.controllers.min_angular_radps = c.control.min_angular_radps;
  p.controllers.max_angular_radps = c.control.max_angular_radps;
  p.controllers.pivot_tolerance_rad = c.control.pivot_tolerance_rad;
  p.controllers.overturn_margin_rad = std::max(p.controllers.overturn_margin_rad, c.control.pivot_tolerance_rad);
  p.controllers.forward_tolerance_m = c.control.forward_tolerance_m;
  p.controllers.linear_accel_mps2 = c.control.max_linear_accel_mps2;
  p.controllers.angular_accel_radps2 = c.control.max_angular_accel_radps2;
  // The stop zone is the robot's footprint corridor (rt/obstacle_stop.hpp), braking at the ramp.
  p.obstacle.robot_radius_m = c.robot.radius_m;
  p.obstacle.margin_m = c.safety.footprint_margin_m;
  p.obstacle.decel_mps2 = c.control.max_linear_accel_mps2;
  p.obstacle.latency_s = c.safety.stop_latency_s;
  p.obstacle.max_scan_age_s = c.safety.max_scan_age_s;
  p.obstacle.coverage = scan_coverage(c.safety);
  p.validate();
  return p;
}

status::LoopTiming loop_timing(const rt::LoopStats& s) {
  status::LoopTiming t;
  t.iterations = s.iterations;
  t.overruns = s.overruns;
  t.skipped = s.skipped_periods;
  t.wake_latency_p50_us = static_cast<double>(s.wake_latency_p50_ns()) * 1e-3;
  t.wake_latency_p99_us = static_cast<double>(s.wake_latency_p99_ns()) * 1e-3;
  t.wake_latency_p999_us = static_cast<double>(s.wake_latency_p999_ns()) * 1e-3;
  t.wake_latency_max_us = static_cast<double>(s.wake_latency_max_ns()) * 1e-3;
  t.period_s = static_cast<double>(s.period_ns) * 1e-9;
  return t;
}

// The signals cmnd stops on are blocked in every thread and taken by the main thread alone.
sigset_t stop_signals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  return set;
}

// The daemon proper, on whichever devices and clock: the control thread, the worker, the status
// server and the supervisor, until a signal (or arrival with --exit-when-arrived).
template <class Clock>
int run_robot(const Options& o, const DaemonConfig& cfg, rt::LinuxRtSystem& rt_system, rt::RtReport rt_report,
              RobotDevices& devices, Clock& loop_clock, std::function<nlohmann::json()> truth) {
  const sigset_t signals = stop_signals();
  auto map = std::make_shared<const CoarseMap>(load_coarse_map(cfg.map.coarse).with_unknown_as(UnknownPolicy::kAsOccupied));
  devices.open_and_start();  // HalError: exit 2, naming the device
  hal::Base& base = devices.base();
  hal::Lidar& lidar = devices.lidar();

  auto channels = std::make_unique<daemon::ControlChannels>();
  const std::vector<const hal::Device*> watched = devices.watched();
  daemon::ControlThread<Clock> control(loop_clock, cfg.control.rate_hz, control_params(cfg), base, lidar, *channels,
                                       watched);

  daemon::WorkerParams wp;
  std::string scale_note;
  wp.navigation = navigation_for_map(cfg, *map, &scale_note);
  say(scale_note);
  if (cfg.continuous.mode == "continuous") {
    wp.continuous = continuous_for(cfg, wp.navigation);
    wp.continuous_period_s = cfg.continuous.period_s;
    wp.continuous_filter_threads = cfg.continuous.filter_threads;
    say("navigation: continuous (particle filter, " + cfg.continuous.tracker + " path tracking, a twist every " +
        std::to_string(cfg.continuous.period_s) + " s)");
  }
  wp.pivot_tolerance_rad = cfg.control.pivot_tolerance_rad;
  wp.perception = perception_for(cfg);
  wp.depth_band = depth_band_for(cfg);
  wp.depth_frame_timeout_s = cfg.perception.frame_timeout_s;
  wp.rgb_model = cfg.perception.rgb_model;
  wp.camera_memory.memory_s = cfg.perception.obstacle_memory_s;
  if (wp.perception == Perception::kRgb && devices.color() != nullptr) {
    say("perception: rgb (a four-view colour panorama from the " + devices.color()->name() + " through " +
        cfg.perception.rgb_model.string() + ")");
  } else if (wp.perception != Perception::kLidar && devices.depth() != nullptr) {
    say(std::string("perception: ") + cfg.perception.mode + " (a four-view depth panorama from the " +
        devices.depth()->name() + (wp.perception == Perception::kFused ? ", with the LiDAR" : "") + ")");
  }
  const auto devices_alive = [&] { return devices.watchdog_ok(); };
  daemon::WorkerContext context{[&] { return loop_clock.now_ns(); },
                                lidar,
                                *channels,
                                [&] { return devices.states(); },
                                [&] {
                                  rt::LoopStats stats;
                                  std::uint64_t version = 0;
                                  (void)control.read_stats(stats, version);
                                  return loop_timing(stats);
                                },
                                [&] { return devices.metrics(); },
                                truth,
                                [&] { return devices.fault(); },
                                [&] { devices.clear_faults(); }};
  context.depth = devices.depth();
  context.color = devices.color();
  daemon::Worker worker(map, wp, std::move(context));
  if (o.goal.size() == 2) {
    const status::CommandResult r = worker.set_goal(o.goal[0], o.goal[1]);
    if (!r.ok) throw tools::UsageError("--goal: " + r.error);
  }

  status::StatusServerParams sp;
  sp.listen.path = cfg.status.socket;
  sp.group = cfg.status.group;
  status::StatusServer server(sp, worker);

  const Notifier notifier = Notifier::from_environment();
  Supervisor supervisor(notifier, control.heartbeat(), devices_alive,
                        ping_period(cfg.supervisor.rate_hz, watchdog_interval_from_environment()));
  const double checks_per_s = 1e6 / static_cast<double>(supervisor.period().count());
  supervisor.watch_worker(worker.heartbeat(), static_cast<int>(std::ceil(cfg.supervisor.worker_timeout_s * checks_per_s)),
                          [&channels] {
                            channels->stop.request_halt();
                            say("the worker is hung: robot halted, watchdog withheld");
                          });

  control.start(rt_system);
  while (!control.running() || control.heartbeat().load() == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  rt_report.merge(control.rt_report());
  say(rt_report.summary());
  std::atomic<bool> stop_worker{false};
  std::atomic<bool> worker_done{false};
  std::thread worker_thread([&] {
    (void)rt::apply_thread_spec(rt::thread_spec(rt::ThreadRole::kWorker), rt_system, 0);
    worker.run(stop_worker);
    worker_done.store(true, std::memory_order_release);
  });
  server.start();
  supervisor.start();
  for (const auto& [name, state] : devices.states()) say("device " + name + ": " + state);
  say("ready: " + std::string(hal_kind_name(cfg.hal.kind)) + " robot, map " + cfg.map.coarse.string() + " (" +
      std::to_string(map->rows()) + " x " + std::to_string(map->cols()) + "), status socket " +
      server.path().string());
  notifier.ready();

  status::Mode last_mode = status::Mode::kIdle;
  std::string last_device_fault;
  for (;;) {
    const timespec half_second{0, 500'000'000};
    const int sig = sigtimedwait(&signals, nullptr, &half_second);
    if (sig == SIGTERM || sig == SIGINT) {
      say(std::string("stopping on ") + (sig == SIGTERM ? "SIGTERM" : "SIGINT"));
      break;
    }
    const std::string device_fault = devices.fault();
    if (device_fault != last_device_fault) {
      say(device_fault.empty() ? "every device runs again" : "robot held: " + device_fault);
      last_device_fault = device_fault;
    }
    const status::Mode mode = worker.mode();
    if (mode != last_mode) {
      const status::StatusSnapshot s = worker.snapshot();
      const std::string line = std::string(status::mode_name(mode)) + ", estimate (" +
                               std::to_string(s.estimate.cell.row) + ", " + std::to_string(s.estimate.cell.col) +
                               ") " + heading_name(s.estimate.heading) + ", confidence " +
                               std::to_string(s.confidence).substr(0, 4) + ", iteration " +
                               std::to_string(s.iteration);
      notifier.status(line);
      say(line);
      last_mode = mode;
    }
    if (o.exit_when_arrived && mode == status::Mode::kArrived) {
      if (truth) say("sim: the robot is really at " + truth().dump());
      break;
    }
  }
  // The robot first: the control loop commands zero within one period, whatever the worker is
  // waiting for. Then the worker is cancelled and given a deadline.
  channels->stop.request_halt();
  notifier.stopping();
  stop_worker.store(true, std::memory_order_release);
  const auto worker_deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(kWorkerJoinDeadlineMs);
  while (!worker_done.load(std::memory_order_acquire) && std::chrono::steady_clock::now() < worker_deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  if (!worker_done.load(std::memory_order_acquire)) {
    say("the worker did not stop within " + std::to_string(kWorkerJoinDeadlineMs) + " ms; exiting without it");
    control.stop();  // the base is sent a zero twist
    devices.stop_and_close();
    std::fflush(nullptr);
    std::_Exit(1);  // its thread cannot be joined or destroyed
  }
  worker_thread.join();
  control.stop();  // the base is sent a zero twist
  supervisor.stop();
  server.stop();
  devices.stop_and_close();
  return 0;
}

int run_daemon(const Options& o) {
  DaemonConfig cfg = load_config(o.config);
  if (!o.socket.empty()) cfg.status.socket = o.socket;
  const sigset_t signals = stop_signals();
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  rt::LinuxRtSystem rt_system;
  rt::ProcessRtOptions process_options;
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  // A sanitizer maps terabytes of shadow memory: locking it all would exhaust the machine.
  process_options.lock_memory = false;
  say("sanitizer build: memory is not locked");
#endif
  const rt::RtReport rt_report = rt::setup_process(process_options, rt_system);

  try {
    if (cfg.hal.kind == HalKind::kSim) {
      daemon::SimDevices devices(cfg);
      const hal::sim::TruePose start = devices.robot().true_pose();
      say("sim: the robot starts at x " + std::to_string(start.x_m) + " m, y " + std::to_string(start.y_m) +
          " m, yaw " + std::to_string(start.yaw_rad) + " rad (it does not know where)");
      std::function<nlohmann::json()> truth;
      if (!cfg.hal.sim.registration.empty()) {
        const Registration reg = read_registration(cfg.hal.sim.registration);
        hal::sim::SimRobot& robot = devices.robot();
        truth = [&robot, reg] {
          const hal::sim::TruePose p = robot.true_pose();
          const CellIndex c = reg.cell_of({p.x_m, p.y_m});
          return nlohmann::json{{"x_m", p.x_m}, {"y_m", p.y_m}, {"yaw_rad", p.yaw_rad}, {"cell", {c.row, c.col}}};
        };
      }
      daemon::SimLoopClock loop_clock(devices.robot(), cfg.hal.sim.time_scale);
      return run_robot(o, cfg, rt_system, rt_report, devices, loop_clock, truth);
    }
    // The drivers' reader threads take the reader row of the thread table (SCHED_FIFO 70).
    std::unique_ptr<RobotDevices> devices = daemon::make_hardware_devices(cfg, [&rt_system] {
      (void)rt::apply_thread_spec(rt::thread_spec(rt::ThreadRole::kDeviceReader), rt_system, 0);
    });
    rt::MonotonicClock loop_clock;
    return run_robot(o, cfg, rt_system, rt_report, *devices, loop_clock, {});
  } catch (const hal::HalError& e) {
    throw tools::UsageError(e.what());
  }
}

}  // namespace
}  // namespace cmn

int main(int argc, char** argv) {
  CLI::App app{"cmnd: Coarse Map Navigation daemon (docs/DESIGN.md)"};
  cmn::Options o;
  app.add_option("--config", o.config, "YAML config (docs/config.md)")->capture_default_str();
  app.add_option("--socket", o.socket, "status socket path, overrides status.socket");
  app.add_option("--goal", o.goal, "drive to this cell from the start: ROW COL")->expected(2);
  app.add_flag("--exit-when-arrived", o.exit_when_arrived, "exit 0 once the robot has declared arrival");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  return cmn::tools::guarded_main("cmnd", [&] {
    try {
      return cmn::run_daemon(o);
    } catch (const cmn::ConfigError& e) {
      std::fprintf(stderr, "cmnd: %s\n", e.what());
      return 2;
    }
  });
}

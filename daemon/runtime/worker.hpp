#pragma once
// cmnd's worker (docs/DESIGN.md §3-4): the discrete CMN iteration on live HAL data. Each
// iteration takes the latest scan (one taken after the robot came to rest), measures and plans
// with the DiscreteNavigator, sends one command to the control thread, waits for its terminal
// event and feeds what the robot really did (distance travelled, blocked) to the prediction.
// Goal changes, pause / resume and relocalize take effect between iterations. `stop` does not
// wait for the worker: the status thread sets the control loop's stop signal
// (rt/stop_signal.hpp) itself, so the robot is still within one control period even when the
// worker is busy or hung; only `resume`, carried out by the worker, clears it. A shutdown
// (the `stop` flag of run()) ends any wait at once: the caller halts the control loop first.
//
// heartbeat() advances on every pass of every wait and every iteration: the supervisor takes a
// heartbeat that stands still for seconds as a hung worker.
//
// It is also the status server's backend: the status thread calls the StatusBackend methods; they
// only queue a request or copy the published snapshot, under a mutex the control thread never
// sees.
//
// Threads: run() on the worker thread; the StatusBackend methods on the status thread; request_stop
// from any thread.

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "daemon/action_executor.hpp"
#include "daemon/continuous_navigator.hpp"
#include "daemon/navigator.hpp"
#include "daemon/obstacle_memory.hpp"
#include "daemon/runtime/depth_views.hpp"
#include "daemon/runtime/rgb_views.hpp"
#include "daemon/runtime/queues.hpp"
#include "daemon/runtime/worker_pool.hpp"
#include "daemon/status/backend.hpp"
#include "estimators/observation.hpp"
#include "hal/devices.hpp"

namespace cmn::daemon {

struct WorkerParams {
  NavigatorParams navigation;
  double pivot_tolerance_rad = 0.0087;  // a heading trim smaller than this is not worth a pivot
  // A command the control thread does not answer within this much clock time is a fault (the
  // controllers time out on their own well before).
  double command_timeout_s = 60.0;
  // How long to wait for a scan taken after the robot came to rest.
  double scan_timeout_s = 2.0;
  // Real (wall-clock) poll period while waiting for events or scans.
  double poll_s = 0.002;
  // navigation.mode continuous: the continuous navigator instead of the discrete one, one
  // iteration per continuous_period_s of the daemon's clock, each sending a timed twist with a
  // deadline of two periods (a stalled worker stops the robot); a scan older than
  // continuous_scan_max_age_s stops it too.
  std::optional<ContinuousNavigatorParams> continuous;
  double continuous_period_s = 0.2;
  double continuous_scan_max_age_s = 0.5;
  std::uint64_t continuous_seed = 1;
  // Threads for the particle filter's measurement, the worker's own included (1: the worker
  // alone). The results do not depend on it (ParticleFilter::set_parallel).
  int continuous_filter_threads = 1;
  // perception.mode (issue 13, discrete mode only): depth or fused measure a four-pivot panorama
  // of WorkerContext::depth's frames, reduced with depth_band (its heights, depths, decimation;
  // the camera gives its intrinsics, mount and units). A view waits depth_frame_timeout_s for a
  // frame taken after its pivot; a camera that delivers none leaves the iteration on the LiDAR
  // alone, and the status says why.
  Perception perception = Perception::kLidar;
  DepthOccupancyParams depth_band;
  double depth_frame_timeout_s = 1.0;
  // perception.mode rgb: the four-pivot panorama is of WorkerContext::color's images, and this
  // network (estimators/rgb/) predicts the grid measured; each view waits depth_frame_timeout_s.
  std::filesystem::path rgb_model;
  // The views' obstacles join the LiDAR's scan in the control loop's obstacle stop
  // (ControlChannels::camera_obstacles), remembered across iterations by this rule (the one
  // cmn-sim's robot uses), on the daemon's clock.
  ObstacleMemoryParams camera_memory;
};

// What the worker needs from the rest of the daemon, injected.
struct WorkerContext {
  std::function<hal::TimeNs()> now_ns;  // the daemon's clock (the control loop's)
  hal::Lidar& lidar;
  ControlChannels& channels;
  // Filled into each snapshot by the status thread: device health and the control loop's timing.
  std::function<std::map<std::string, std::string>()> devices;
  std::function<status::LoopTiming()> loop_timing;
  // Optional: device counters for metrics (deadman trips, contended reads), as a JSON object.
  std::function<nlohmann::json()> device_metrics;
  // Optional, simulator only: the robot's true pose and cell, reported under "sim_truth" in
  // metrics (tests and the demo check arrival against it). Never read by the navigation.
  std::function<nlohmann::json()> truth;
  // Optional: "" while every device the robot needs runs, else which one is not and why
  // ("kobuki /dev/kobuki: stale: no valid packet for 300 ms"). The worker sends no command
  // meanwhile and says so in the status.
  std::function<std::string()> device_fault;
  // Optional, worker thread, on a privileged `resume`: clear the devices' latched errors (an
  // ODrive axis error) before the robot may move again.
  std::function<void()> clear_device_faults;
  // Optional: the depth camera (perception.mode depth or fused need one). Frames from the worker
  // thread; it must outlive the worker.
  hal::DepthCamera* depth = nullptr;
  // Optional: the colour camera (perception.mode rgb needs one). Images from the worker thread.
  hal::ColorCamera* color = nullptr;
};

class Worker final : public status::StatusBackend, private CommandChannel {
 public:
  // Throws std::invalid_argument for bad navigation parameters.
  Worker(std::shared_ptr<const CoarseMap> map, const WorkerParams& params, WorkerContext context);

  void run(const std::atomic<bool>& stop);  // the worker thread's body

  // StatusBackend (status thread).
  status::StatusSnapshot snapshot() override;
  status::CommandResult set_goal(int row, int col) override;
  status::CommandResult pause() override;
  status::CommandResult resume() override;
  status::CommandResult stop() override;
  status::CommandResult relocalize() override;
  nlohmann::json metrics() override;

  // Any thread: the mode of the latest snapshot (for STATUS= lines and --exit-when-arrived).
  status::Mode mode() const { return published_mode_.load(std::memory_order_acquire); }
  // Any thread: advances while the worker thread is alive and not stuck.
  const std::atomic<std::uint64_t>& heartbeat() const { return heartbeat_; }

 private:
  struct Requests {  // guarded by requests_mutex_
    std::optional<CellIndex> goal;
    bool pause = false, resume = false, stop = false, relocalize = false;
  };

  void apply_requests();
  bool should_move() const;
  bool hold_for_devices();
  std::optional<Scan> scan_after(hal::TimeNs rest_ns);
  void iterate(const Scan& scan);
  void iterate_continuous();
  void publish_continuous(const ContinuousDecision& d, const Scan* scan);
  void publish_common(status::StatusSnapshot& s, const Scan* scan);
  void drain_events();
  bool align_with_walls(const Scan& scan);
  void act(const Decision& d);
  Decision step_with_depth(const Scan& scan);
  Decision step_with_rgb(const Scan& scan);
  void publish_camera_obstacles(const rt::PlanarPose& at);
  bool read_report(ControlReport& out);
  // CommandChannel (worker thread): the executor's commands go through the queues.
  MotionOutcome run(const rt::Command& cmd, const char* name) override;
  MotionOutcome run_while(const rt::Command& cmd, const char* name, const std::function<void()>& meanwhile) override;
  double odometry_yaw_rad() override;
  MotionOutcome send_and_wait(const rt::Command& c, const std::function<void()>& meanwhile = {});
  void send_now(const rt::Command& c);
  void on_fault(std::uint32_t flags);
  void publish(const Decision* d, const Scan* scan);
  void idle_wait();
  void beat() { heartbeat_.fetch_add(1, std::memory_order_relaxed); }
  bool shutting_down() const { return shutdown_ != nullptr && shutdown_->load(std::memory_order_acquire); }

  std::shared_ptr<const CoarseMap> map_;
  WorkerParams params_;
  WorkerContext ctx_;

  // Worker thread only.
  std::optional<DiscreteNavigator> nav_;
  std::unique_ptr<WorkerPool> filter_pool_;  // continuous_filter_threads > 1; before cnav_, which uses it
  std::optional<ContinuousNavigator> cnav_;  // navigation.mode continuous
  hal::TimeNs next_tick_ns_ = 0;             // continuous: when the next iteration is due
  bool twisting_ = false;                    // continuous: a twist may be running
  std::optional<ContinuousDecision> last_cdecision_;
  ActionExecutor executor_;
  bool aligned_ = false;         // the cardinal frame has been lined up with the walls
  std::uint32_t next_id_ = 1;
  bool paused_ = false, stopped_ = false, arrived_ = false;
  std::uint32_t latched_flags_ = 0;
  hal::TimeNs rest_since_ns_ = 0;
  std::uint64_t iterations_ = 0, blocked_ = 0, faults_ = 0, no_answer_ = 0;
  std::string device_wait_;  // worker thread: why it holds for the devices ("" when it does not)
  status::CommandRecord last_command_;
  std::optional<Decision> last_decision_;
  std::optional<DepthViews> depth_views_;    // perception depth or fused
  ObstacleMemory camera_memory_;             // what depth_views_ saw in the way, odometry frame
  std::optional<RgbViews> rgb_views_;        // perception rgb
  status::StatusSnapshot::Perception perception_;

  std::mutex requests_mutex_;
  Requests requests_;

  mutable std::mutex snapshot_mutex_;
  status::StatusSnapshot published_;  // guarded by snapshot_mutex_
  std::atomic<status::Mode> published_mode_{status::Mode::kIdle};
  std::atomic<std::uint64_t> transient_faults_{0};  // commands ended by stale odometry and the like
  std::atomic<std::uint64_t> heartbeat_{0};         // written by the worker thread
  const std::atomic<bool>* shutdown_ = nullptr;     // run()'s flag, read by the worker thread
};

}  // namespace cmn::daemon

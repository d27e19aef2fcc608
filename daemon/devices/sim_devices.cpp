#include "daemon/devices/sim_devices.hpp"

#include <random>

namespace cmn::daemon {
namespace {

hal::sim::SimRobotParams sim_params(const DaemonConfig& cfg) {
  hal::sim::SimRobotParams p;
  p.world = cfg.hal.sim.params;
  p.time_scale = cfg.hal.sim.time_scale;
  p.twist_timeout_s = cfg.hal.twist_timeout_s;
  return p;
}

}  // namespace

SimDevices::SimDevices(const DaemonConfig& cfg)
    : world_(load_world_map(cfg.hal.sim.world)),
      robot_(world_, sim_params(cfg), cfg.hal.sim.seed),
      base_(robot_),
      lidar_(robot_) {
  if (cfg.hal.sim.depth_camera) depth_ = std::make_unique<hal::sim::SimDepth>(robot_, decimated_d435(cfg.hal.sim.camera_height_m), cfg.hal.sim.seed ^ 0xd435);
  if (cfg.hal.sim.color_camera) color_ = std::make_unique<hal::sim::SimColor>(robot_, decimated_d435(cfg.hal.sim.camera_height_m));
  if (cfg.hal.sim.start) {
    robot_.set_true_pose(*cfg.hal.sim.start);
  } else {
    std::mt19937_64 rng(cfg.hal.sim.seed);
    robot_.set_true_pose(robot_.world().sample_free_pose(rng));
  }
}

void SimDevices::open_and_start() {
  base_.open();
  lidar_.open();
  base_.start();
  lidar_.start();
  if (depth_) {
    depth_->open();
    depth_->start();
  }
  if (color_) {
    color_->open();
    color_->start();
  }
}

void SimDevices::stop_and_close() noexcept {
  if (depth_) depth_->close();
  if (color_) color_->close();
  base_.stop();
  lidar_.stop();
  base_.close();
  lidar_.close();
}

std::map<std::string, std::string> SimDevices::states() const {
  std::map<std::string, std::string> s{{base_.name(), state_text(base_)}, {lidar_.name(), state_text(lidar_)}};
  if (depth_) s[depth_->name()] = state_text(*depth_);
  if (color_) s[color_->name()] = state_text(*color_);
  return s;
}

nlohmann::json SimDevices::metrics() const {
  return nlohmann::json{{"deadman_trips", base_.deadman_trips()},
                        {"twist_timeout_s", base_.twist_timeout_s()},
                        {"base_contended_reads", base_.contended_reads()},
                        {"lidar_contended_reads", lidar_.contended_reads()}};
}

}  // namespace cmn::daemon

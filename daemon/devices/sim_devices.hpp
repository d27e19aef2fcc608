#pragma once
// hal.kind sim: the simulated robot (hal/sim/sim_backend.hpp) as cmnd's devices, placed at the
// configured start pose (or a random free one drawn from the seed).

#include <memory>

#include "daemon/config/daemon_config.hpp"
#include "daemon/devices/robot_devices.hpp"
#include "estimators/map_io/world_map.hpp"
#include "hal/sim/sim_backend.hpp"

namespace cmn::daemon {

class SimDevices final : public RobotDevices {
 public:
  // Throws MapIoError (the world) or std::invalid_argument (the simulator's parameters).
  explicit SimDevices(const DaemonConfig& cfg);

  hal::Base& base() override { return base_; }
  hal::Lidar& lidar() override { return lidar_; }
  hal::DepthCamera* depth() override { return depth_.get(); }
  hal::ColorCamera* color() override { return color_.get(); }
  void open_and_start() override;
  void stop_and_close() noexcept override;
  std::map<std::string, std::string> states() const override;
  nlohmann::json metrics() const override;

  hal::sim::SimRobot& robot() { return robot_; }
  hal::sim::SimDepth* sim_depth() { return depth_.get(); }  // tests: blind it

 protected:
  std::vector<const hal::Device*> all() const override { return {&base_, &lidar_}; }

 private:
  WorldMap world_;
  hal::sim::SimRobot robot_;
  hal::sim::SimBase base_;
  hal::sim::SimLidar lidar_;
  std::unique_ptr<hal::sim::SimDepth> depth_;  // hal.sim.depth_camera
  std::unique_ptr<hal::sim::SimColor> color_;  // hal.sim.color_camera
};

}  // namespace cmn::daemon

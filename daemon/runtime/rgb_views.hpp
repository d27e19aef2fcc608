#pragma once
// The colour views of one discrete CMN iteration with perception.mode rgb (issue 13): the newest
// image the colour camera took after the robot came to rest at each of the panorama's four
// headings, handed to the RGB network (estimators/rgb/) in its order (front, right, back, left:
// the views are sorted by the yaw odometry turned through, whichever way the panorama turns),
// which predicts the local occupancy the DiscreteNavigator measures with.
//
// Threads: the worker thread only (images are large; capture allocates until warm).

#include <array>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>

#include "estimators/local_occupancy.hpp"
#include "estimators/rgb/rgb_occupancy_model.hpp"
#include "hal/devices.hpp"

namespace cmn::daemon {

class RgbViews {
 public:
  // Loads the model; throws RgbModelError naming the file and what does not fit the contract.
  explicit RgbViews(const std::filesystem::path& model);

  void clear() { count_ = 0; }
  // Waits for an image stamped after `after_ns`, calling `keep_waiting` between tries (false: give
  // up), and keeps it as the view at `yaw_rad` (odometry, from the first view). Returns "" when it
  // did, else why not ("no image since the robot came to rest", "an empty image").
  std::string capture(hal::ColorCamera& camera, hal::TimeNs after_ns, double yaw_rad,
                      const std::function<bool()>& keep_waiting);
  int count() const { return count_; }
  // With four views: runs the network into grid() and returns ""; else, or when the network
  // refuses, why not.
  std::string predict();
  // The last prediction: 1.28 m at 1 cm / px for the thesis's contract, robot at the centre.
  const LocalOccupancy& grid() const { return grid_; }

 private:
  std::unique_ptr<RgbOccupancyModel> model_;
  std::array<hal::ColorImage, 4> images_;
  std::array<double, 4> yaw_rad_{};
  int count_ = 0;
  LocalOccupancy grid_;
};

}  // namespace cmn::daemon

#pragma once
// The depth views of one discrete CMN iteration (issue 13): the newest frame the depth camera took
// after the robot came to rest, reduced to rays (DepthOccupancy::extract) and placed at the yaw
// odometry turned through since the first view, up to the four of a pivot panorama. What the
// DiscreteNavigator measures with perception.mode depth or fused.
//
// Threads: the worker thread only (frames are large; capture allocates until warm).

#include <array>
#include <functional>
#include <span>
#include <string>

#include "estimators/depth_occupancy.hpp"
#include "hal/devices.hpp"

namespace cmn::daemon {

// Azimuth bins about as wide as the frame's columns are apart at its centre, a little narrower so
// that neighbouring columns do not share a bin (0.0075 rad for a D435 decimated to 212 columns).
double depth_bin_rad(const hal::DepthGeometry& geometry, int decimation);

class DepthViews {
 public:
  // `band` gives the heights, depths and decimation; its intrinsics, mount and units are taken from
  // `geometry`. Throws std::invalid_argument naming the bad field (DepthOccupancyParams::validate).
  DepthViews(const hal::DepthGeometry& geometry, DepthOccupancyParams band);

  void clear() {
    count_ = 0;
    kept_ = false;
    processing_s_ = 0.0;
  }
  // Waits for a frame stamped after `after_ns`, calling `keep_waiting` between tries (false: give
  // up), and keeps it as the view to be placed at `yaw_rad`. Returns "" when it did, else why not
  // ("no frame since the robot came to rest", "a 640 x 480 frame, 848 x 480 expected"). A full set
  // of four views takes no more. A frame still kept is processed first.
  std::string take(hal::DepthCamera& camera, hal::TimeNs after_ns, double yaw_rad,
                   const std::function<bool()>& keep_waiting);
  // Reduces the kept frame to rays and adds it as a view (nothing when none is kept): apart from
  // take() so that the panorama can do it while the robot pivots to the next view
  // (ActionExecutor::panorama's `process`).
  void process();

  int count() const { return count_; }
  // Seconds spent in process() since the last clear(), steady clock.
  double processing_s() const { return processing_s_; }
  std::span<const PlacedDepthView> views() const { return {views_.data(), static_cast<std::size_t>(count_)}; }
  const hal::DepthGeometry& geometry() const { return geometry_; }

 private:
  hal::DepthGeometry geometry_;
  DepthOccupancy occupancy_;
  hal::DepthFrameSample frame_;
  std::array<DepthRays, 4> rays_;
  std::array<PlacedDepthView, 4> views_{};
  int count_ = 0;
  bool kept_ = false;     // frame_ is taken and not yet processed
  double kept_yaw_rad_ = 0.0;
  double processing_s_ = 0.0;
};

}  // namespace cmn::daemon

// The worker's depth views (daemon/runtime/depth_views.hpp): take() keeps a frame and process()
// turns it into a view, apart so that the panorama processes a view while the robot pivots; a
// frame of the wrong size or too short is refused with the reason, and nothing is added for it.

#include "daemon/runtime/depth_views.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

namespace cmn::daemon {
namespace {

// A tiny camera (16 x 8) whose one frame the test sets; a wall 1.5 m ahead in every pixel.
const hal::DepthGeometry kGeometry{16, 8, {10.0, 10.0, 7.5, 3.5}, {0.0, 0.0, 0.3, 0.0, 0.0, 0.0}, 0.001};

class OneFrameCamera final : public hal::DepthCamera {
 public:
  OneFrameCamera() { set(kGeometry.width_px, kGeometry.height_px, 1500, 100); }
  void set(int width_px, int height_px, std::uint16_t mm, hal::TimeNs stamp_ns) {
    frame.stamp_ns = stamp_ns;
    frame.width_px = width_px;
    frame.height_px = height_px;
    frame.stride_bytes = 2 * static_cast<std::size_t>(width_px);
    frame.z16.assign(frame.stride_bytes * static_cast<std::size_t>(height_px), 0);
    for (std::size_t i = 0; i + 1 < frame.z16.size(); i += 2) {
      frame.z16[i] = static_cast<std::uint8_t>(mm & 0xff);
      frame.z16[i + 1] = static_cast<std::uint8_t>(mm >> 8);
    }
  }
  void open() override {}
  void start() override {}
  void stop() noexcept override {}
  void close() noexcept override {}
  hal::DeviceState state() const noexcept override { return hal::DeviceState::kRunning; }
  std::string name() const override { return "one-frame camera"; }
  bool latest_depth(hal::DepthFrameSample& out) override {
    out = frame;
    return true;
  }
  hal::DepthGeometry geometry() const override { return kGeometry; }

  hal::DepthFrameSample frame;
};

DepthOccupancyParams band() {
  DepthOccupancyParams p;
  p.decimation = 1;
  return p;
}

const auto kNoWait = [] { return false; };

TEST(DepthViewsTakeProcess, ATakenFrameBecomesAViewOnlyWhenProcessedOnce) {
  OneFrameCamera camera;
  DepthViews views(kGeometry, band());
  ASSERT_EQ(views.take(camera, 0, 0.0, kNoWait), "");
  EXPECT_EQ(views.count(), 0) << "kept, not yet processed";
  views.process();
  ASSERT_EQ(views.count(), 1);
  views.process();
  EXPECT_EQ(views.count(), 1) << "nothing kept: nothing added";
  EXPECT_GT(views.processing_s(), 0.0);
  // A take while a frame is kept processes that one first, at its own yaw.
  ASSERT_EQ(views.take(camera, 0, 1.5, kNoWait), "");
  ASSERT_EQ(views.take(camera, 0, 3.0, kNoWait), "");
  EXPECT_EQ(views.count(), 2);
  views.process();
  ASSERT_EQ(views.count(), 3);
  EXPECT_DOUBLE_EQ(views.views()[1].yaw_rad, 1.5);
  EXPECT_DOUBLE_EQ(views.views()[2].yaw_rad, 3.0);
  ASSERT_EQ(views.take(camera, 0, 4.5, kNoWait), "");
  EXPECT_EQ(views.take(camera, 0, 6.0, kNoWait), "four views taken already");
  EXPECT_EQ(views.count(), 4);
  views.clear();
  EXPECT_EQ(views.count(), 0);
  EXPECT_EQ(views.processing_s(), 0.0);
}

TEST(DepthViewsTakeProcess, RefusesAnOldAWrongSizedOrAShortFrameAndAddsNothing) {
  OneFrameCamera camera;
  DepthViews views(kGeometry, band());
  EXPECT_EQ(views.take(camera, 100, 0.0, kNoWait), "no frame since the robot came to rest");
  camera.set(8, 8, 1500, 200);
  EXPECT_EQ(views.take(camera, 100, 0.0, kNoWait), "a 8 x 8 frame, 16 x 8 expected");
  camera.set(16, 8, 1500, 300);
  camera.frame.z16.resize(10);
  EXPECT_EQ(views.take(camera, 100, 0.0, kNoWait), "a frame shorter than its size says");
  views.process();
  EXPECT_EQ(views.count(), 0);
  // The next good frame is taken as usual.
  camera.set(16, 8, 1500, 400);
  ASSERT_EQ(views.take(camera, 100, 0.0, kNoWait), "");
  views.process();
  EXPECT_EQ(views.count(), 1);
}

}  // namespace
}  // namespace cmn::daemon

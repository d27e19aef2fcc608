#pragma once
// Scriptable depth and colour cameras for tests: replay given frames by stamp on their clock
// (mock/replay.hpp), with the lifecycle and injections of MockLifecycle. A stale or failed
// camera keeps serving the frame of the moment it stopped producing.
//
// Threads: lifecycle and injections from the owner thread; latest_depth / latest_image from the
// worker (or status) thread; state() from any thread. The latest_* calls allocate (a frame is
// large), as the interfaces allow.

#include <string>
#include <vector>

#include "hal/devices.hpp"
#include "hal/mock/mock_clock.hpp"
#include "hal/mock/mock_lifecycle.hpp"

namespace cmn::hal::mock {

class MockDepthCamera final : public DepthCamera {
 public:
  // Stamps non-decreasing and every frame of geometry's size, else std::invalid_argument.
  MockDepthCamera(std::string name, std::vector<DepthFrameSample> frames, DepthGeometry geometry, ClockFn clock);
  void open() override { life_.open(); }
  void start() override { life_.start(); }
  void stop() noexcept override { life_.stop(); }
  void close() noexcept override { life_.close(); }
  DeviceState state() const noexcept override { return life_.state(); }
  std::string name() const override { return life_.name(); }
  // False before the first frame and while not started.
  bool latest_depth(DepthFrameSample& out) override;
  DepthGeometry geometry() const override { return geometry_; }
  MockLifecycle& lifecycle() { return life_; }

 private:
  MockLifecycle life_;
  std::vector<DepthFrameSample> frames_;
  DepthGeometry geometry_;
};

class MockColorCamera final : public ColorCamera {
 public:
  MockColorCamera(std::string name, std::vector<ColorImage> images, ClockFn clock);
  void open() override { life_.open(); }
  void start() override { life_.start(); }
  void stop() noexcept override { life_.stop(); }
  void close() noexcept override { life_.close(); }
  DeviceState state() const noexcept override { return life_.state(); }
  std::string name() const override { return life_.name(); }
  bool latest_image(ColorImage& out) override;
  MockLifecycle& lifecycle() { return life_; }

 private:
  MockLifecycle life_;
  std::vector<ColorImage> images_;
};

}  // namespace cmn::hal::mock

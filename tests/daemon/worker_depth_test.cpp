// perception.mode depth / fused / rgb in the worker (issue 13): a measurement is a panorama of four
// depth (or colour) views with three pivots and a pivot back, and a camera that delivers nothing
// leaves the robot on its LiDAR, saying why. Against the real queues, with a
// stand-in for the control thread that completes every command at once.

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <chrono>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "daemon/runtime/worker.hpp"
#include "hal/mock/mock_cameras.hpp"
#include "hal/mock/mock_lidar.hpp"
#include "tests/support/coarse_raycast.hpp"
#include "tests/support/map_text.hpp"
#include "tests/support/onnx_models.hpp"
#include "tests/support/temp_dir.hpp"

namespace cmn::daemon {
namespace {

hal::TimeNs steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// A tiny camera (16 x 8) with a wall 1.5 m ahead in every pixel.
const hal::DepthGeometry kGeometry{16, 8, {10.0, 10.0, 7.5, 3.5}, {0.0, 0.0, 0.3, 0.0, 0.0, 0.0}, 0.001};

// A frame every 0.1 s (a 10 Hz camera): a view usually waits for one after its pivot.
std::vector<hal::DepthFrameSample> frames_from(hal::TimeNs t0, double seconds) {
  std::vector<hal::DepthFrameSample> out;
  for (hal::TimeNs t = t0; t < t0 + static_cast<hal::TimeNs>(seconds * 1e9); t += 100'000'000) {
    hal::DepthFrameSample f;
    f.stamp_ns = t;
    f.width_px = kGeometry.width_px;
    f.height_px = kGeometry.height_px;
    f.stride_bytes = 2 * static_cast<std::size_t>(f.width_px);
    for (int i = 0; i < f.width_px * f.height_px; ++i) {
      f.z16.push_back(0xdc);  // 1500 mm
      f.z16.push_back(0x05);
    }
    out.push_back(std::move(f));
  }
  return out;
}

// Completes each command, a pivot at its target yaw after `pivot_s` (a real pivot takes seconds:
// longer than a view's frame timeout), and records the kinds.
class InstantControl {
 public:
  // The first report is written before the worker can ask for one.
  explicit InstantControl(ControlChannels& ch, double pivot_s = 0.0) : ch_(ch), pivot_s_(pivot_s) {
    ch_.report.write(ControlReport{});
    thread_ = std::thread([this] { loop(); });
  }
  ~InstantControl() {
    stop_ = true;
    thread_.join();
  }
  std::vector<rt::CommandKind> kinds() {
    std::lock_guard lock(mutex_);
    return kinds_;
  }

 private:
  void loop() {
    ControlReport report;
    while (!stop_) {
      rt::Command c;
      while (ch_.commands.try_pop(c)) {
        if (c.kind == rt::CommandKind::kPivotTo) {
          std::this_thread::sleep_for(std::chrono::duration<double>(pivot_s_));
          report.controller.pose.yaw_rad = c.yaw_rad;
        }
        ch_.report.write(report);
        rt::Event e;
        e.kind = rt::EventKind::kDone;
        e.command_id = c.id;
        e.travelled_m = c.distance_m;
        e.yaw_rad = report.controller.pose.yaw_rad;
        while (!ch_.events.try_push(e) && !stop_) std::this_thread::sleep_for(std::chrono::milliseconds(1));
        std::lock_guard lock(mutex_);
        kinds_.push_back(c.kind);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
  ControlChannels& ch_;
  double pivot_s_;
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  std::vector<rt::CommandKind> kinds_;
  std::thread thread_;
};

struct Rig {
  std::shared_ptr<const CoarseMap> map = std::make_shared<const CoarseMap>(testing::from_rows(
      {"##########", "#........#", "#..##....#", "#........#", "#.....#..#", "#........#", "##########"}));
  Scan scan = testing::raycast_scan(*map, 2.5, 1.5, 0.0, 0.4, 360);
  hal::mock::MockLidar lidar{"mock lidar",
                             [this](hal::TimeNs now, hal::ScanSample& out) {
                               out = hal::to_sample(scan, now);
                               return true;
                             },
                             steady_ns};
  ControlChannels channels;
};

// Runs the worker until `done` says so (or 20 s); returns the last snapshot. `camera` is opened,
// started and handed to the worker as its depth camera, or as its colour camera.
template <class Done>
status::StatusSnapshot run_until(Rig& rig, WorkerParams p, hal::Device& camera, Done done, double pivot_s = 0.0) {
  rig.lidar.open();
  rig.lidar.start();
  camera.open();
  camera.start();
  p.navigation.assumed_cell_m = 0.4;
  p.depth_frame_timeout_s = 0.2;
  WorkerContext ctx{steady_ns, rig.lidar, rig.channels, {}, {}, {}, {}, {}, {}};
  ctx.depth = dynamic_cast<hal::DepthCamera*>(&camera);
  ctx.color = dynamic_cast<hal::ColorCamera*>(&camera);
  Worker worker(rig.map, p, ctx);
  EXPECT_TRUE(worker.set_goal(5, 7).ok);
  InstantControl control(rig.channels, pivot_s);
  std::atomic<bool> shutdown{false};
  std::thread t([&] { worker.run(shutdown); });
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  status::StatusSnapshot s = worker.snapshot();
  while (std::chrono::steady_clock::now() < until && !done(s, control.kinds())) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    s = worker.snapshot();
  }
  shutdown.store(true);
  t.join();
  return s;
}

template <class Done>
status::StatusSnapshot run_until(Rig& rig, Perception perception, hal::Device& camera, Done done, double pivot_s = 0.0) {
  WorkerParams p;
  p.perception = perception;
  return run_until(rig, p, camera, done, pivot_s);
}

int pivots(const std::vector<rt::CommandKind>& kinds) {
  int n = 0;
  for (const rt::CommandKind k : kinds) n += k == rt::CommandKind::kPivotTo ? 1 : 0;
  return n;
}

TEST(WorkerDepth, AMeasurementIsAFourViewPanorama) {
  for (const Perception perception : {Perception::kDepth, Perception::kFused}) {
    Rig rig;
    hal::mock::MockDepthCamera camera("mock depth", frames_from(steady_ns(), 30.0), kGeometry, steady_ns);
    std::vector<rt::CommandKind> seen;
    // Each pivot takes 0.3 s, past the views' 0.2 s frame timeout: every view waits from its
    // own pivot's end.
    const status::StatusSnapshot s = run_until(
        rig, perception, camera,
        [&](const status::StatusSnapshot& snap, auto kinds) {
          seen = kinds;
          return snap.iteration >= 1;
        },
        0.3);
    ASSERT_GE(s.iteration, 1u) << perception_name(perception);
    EXPECT_EQ(s.perception.mode, perception_name(perception));
    EXPECT_EQ(s.perception.using_now, perception_name(perception));
    EXPECT_EQ(s.perception.views, 4);
    EXPECT_EQ(s.perception.note, "");
    EXPECT_GT(s.perception.processing_s, 0.0) << "the views were reduced to rays";
    // Three pivots to the views and one back (and maybe the first alignment with the walls).
    EXPECT_GE(pivots(seen), 4) << perception_name(perception);
    // The views' obstacles went to the control loop's obstacle stop: the wall 1.5 m ahead of each
    // view (depth is along the optical axis: 1.5 / cos 37 degrees at the frame's edge).
    auto obstacles = std::make_unique<CameraObstacles>();
    ASSERT_EQ(rig.channels.camera_obstacles.read_latest(*obstacles), rt::SlotRead::kNew) << perception_name(perception);
    ASSERT_GT(obstacles->count, 0u);
    for (std::uint32_t i = 0; i < obstacles->count; ++i) {
      const double r = std::hypot(obstacles->x_m[i], obstacles->y_m[i]);
      EXPECT_GT(r, 1.45) << i;
      EXPECT_LT(r, 1.9) << i;
    }
    EXPECT_GT(obstacles->valid_until_ns, steady_ns());
  }
}

TEST(WorkerDepth, ACameraThatDeliversNothingLeavesTheRobotOnItsLidarAndSaysWhy) {
  Rig rig;
  hal::mock::MockDepthCamera camera("mock depth", {}, kGeometry, steady_ns);
  std::vector<rt::CommandKind> seen;
  const status::StatusSnapshot s = run_until(rig, Perception::kFused, camera, [&](const status::StatusSnapshot& snap, auto kinds) {
    seen = kinds;
    return snap.iteration >= 2;
  });
  ASSERT_GE(s.iteration, 2u);
  EXPECT_EQ(s.perception.mode, "fused");
  EXPECT_EQ(s.perception.using_now, "lidar");
  EXPECT_EQ(s.perception.views, 0);
  EXPECT_NE(s.perception.note.find("mock depth: no frame since the robot came to rest"), std::string::npos)
      << s.perception.note;
  // It went on: actions were sent, and no panorama (at most the alignment and the actions' own pivots).
  EXPECT_FALSE(seen.empty());
}

TEST(WorkerDepth, RefusesDepthPerceptionWithoutACamera) {
  Rig rig;
  WorkerParams p;
  p.perception = Perception::kFused;
  EXPECT_THROW(Worker(rig.map, p, WorkerContext{steady_ns, rig.lidar, rig.channels, {}, {}, {}, {}, {}, {}}),
               std::invalid_argument);
}

// Uniform colour images every 0.1 s, red `red`.
std::vector<hal::ColorImage> images_from(hal::TimeNs t0, double seconds, std::uint8_t red) {
  std::vector<hal::ColorImage> out;
  for (hal::TimeNs t = t0; t < t0 + static_cast<hal::TimeNs>(seconds * 1e9); t += 100'000'000) {
    hal::ColorImage im;
    im.stamp_ns = t;
    im.width_px = 32;
    im.height_px = 24;
    for (int i = 0; i < 32 * 24; ++i) im.rgb.insert(im.rgb.end(), {red, 100, 100});
    out.push_back(std::move(im));
  }
  return out;
}

// perception rgb: the four colour views go through the network (crop: the front view's red
// channel through a sigmoid, all over the 1.28 m grid) and its grid is what the filter measures:
// red images read as all occupied, dark ones as all free; a camera that delivers nothing leaves
// the measurement to the LiDAR, saying why.
TEST(WorkerRgb, AMeasurementIsAColourPanoramaThroughTheNetwork) {
  testing::TempDir dir("cmn_worker_rgb");
  const std::filesystem::path model = testing::make_onnx_model("crop", dir.path());
  struct Case {
    std::uint8_t red;
    bool delivers;
  };
  for (const Case c : {Case{255, true}, Case{0, true}, Case{0, false}}) {
    Rig rig;
    hal::mock::MockColorCamera camera("mock colour", c.delivers ? images_from(steady_ns(), 30.0, c.red) : std::vector<hal::ColorImage>{}, steady_ns);
    WorkerParams p;
    p.perception = Perception::kRgb;
    p.rgb_model = model;
    std::vector<rt::CommandKind> seen;
    const status::StatusSnapshot s = run_until(
        rig, p, camera,
        [&](const status::StatusSnapshot& snap, auto kinds) {
          seen = kinds;
          return snap.iteration >= 1;
        },
        0.15);
    ASSERT_GE(s.iteration, 1u);
    EXPECT_EQ(s.perception.mode, "rgb");
    if (!c.delivers) {
      EXPECT_EQ(s.perception.using_now, "lidar");
      EXPECT_EQ(s.perception.views, 0);
      EXPECT_NE(s.perception.note.find("mock colour: no image since the robot came to rest"), std::string::npos)
          << s.perception.note;
      EXPECT_LT(pivots(seen), 4);  // no panorama without a first image
      continue;
    }
    EXPECT_EQ(s.perception.using_now, "rgb") << s.perception.note;
    EXPECT_EQ(s.perception.views, 4);
    EXPECT_EQ(s.perception.note, "");
    EXPECT_GE(pivots(seen), 4);
    EXPECT_NEAR(s.perception.occupied_share, c.red == 255 ? 1.0 : 0.0, 1e-9);
  }
}

TEST(WorkerRgb, RefusesRgbPerceptionWithoutAColourCameraOrWithABadModel) {
  Rig rig;
  testing::TempDir dir("cmn_worker_rgb");
  WorkerParams p;
  p.navigation.assumed_cell_m = 0.4;
  p.perception = Perception::kRgb;
  p.rgb_model = testing::make_onnx_model("crop", dir.path());
  WorkerContext ctx{steady_ns, rig.lidar, rig.channels, {}, {}, {}, {}, {}, {}};
  EXPECT_THROW(Worker(rig.map, p, ctx), std::invalid_argument);
  hal::mock::MockColorCamera camera("mock colour", {}, steady_ns);
  ctx.color = &camera;
  p.rgb_model = testing::make_onnx_model("wrong_output", dir.path());
  EXPECT_THROW(Worker(rig.map, p, ctx), RgbModelError);
}

}  // namespace
}  // namespace cmn::daemon

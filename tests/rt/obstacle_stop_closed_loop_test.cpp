// The obstacle stop in the loop: ControlStep drives the unicycle plant towards posts (and a person
// who steps in) with a 10 Hz LiDAR that sees them from the plant's true pose. Whatever the post's
// size or where it stands across the footprint, the forward ends blocked before the footprint
// touches it; a post beside the footprint's corridor is driven past.

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <optional>
#include <vector>

#include "rt/control_step.hpp"
#include "tests/rt/scan_world.hpp"
#include "tests/rt/unicycle_plant.hpp"

namespace cmn::rt {
namespace {

using testing::Disc;

constexpr hal::TimeNs kPeriodNs = 10'000'000;  // 100 Hz
constexpr int kTicksPerScan = 10;              // 10 Hz LiDAR
constexpr double kRobotRadiusM = 0.18;         // ObstacleStopParams' default footprint

struct Drive {
  std::optional<Event> end;      // the forward's terminal event
  double min_clearance_m = 1e9;  // smallest gap between the footprint and any post
};

class PostWorld {
 public:
  explicit PostWorld(std::vector<Disc> posts, testing::UnicyclePlantParams plant = {})
      : posts_(std::move(posts)), plant_(plant), step_(ControlStepParams{}) {}

  // Drives a forward of `distance_m` along yaw 0; `appear` posts join the world at tick `appear_tick`.
  Drive forward(double distance_m, const std::vector<Disc>& appear = {}, int appear_tick = -1) {
    Drive d;
    std::optional<Command> cmd = Command::forward(1, distance_m, 0.0);
    for (int tick = 0; tick < 3000 && !d.end; ++tick) {
      if (tick == appear_tick) posts_.insert(posts_.end(), appear.begin(), appear.end());
      if (tick % kTicksPerScan == 0) take_scan();
      const hal::BaseState base = plant_.base_state(now_);
      const StepOutput out = step_.rt_step(now_, base, scan_.get(), cmd);
      cmd.reset();
      for (const Event& e : out.event_list())
        if (e.command_id == 1 && e.kind != EventKind::kObstacleStop && e.kind != EventKind::kStaleScan) d.end = e;
      plant_.step(out.twist, 0.01);
      now_ += kPeriodNs;
      d.min_clearance_m = std::min(d.min_clearance_m, clearance_m());
    }
    return d;
  }

  double x_m() const { return plant_.x_m(); }

 private:
  // The LiDAR at the robot's true pose: each post in the robot's frame.
  void take_scan() {
    const double c = std::cos(plant_.yaw_rad()), s = std::sin(plant_.yaw_rad());
    std::vector<Disc> seen;
    for (const Disc& p : posts_) {
      const double dx = p.x_m - plant_.x_m(), dy = p.y_m - plant_.y_m();
      seen.push_back({c * dx + s * dy, -s * dx + c * dy, p.radius_m});
    }
    scan_ = testing::room_scan(720, seen);
    scan_->stamp_ns = now_;
  }

  double clearance_m() const {
    double m = 1e9;
    for (const Disc& p : posts_)
      m = std::min(m, std::hypot(p.x_m - plant_.x_m(), p.y_m - plant_.y_m()) - p.radius_m - kRobotRadiusM);
    return m;
  }

  std::vector<Disc> posts_;
  testing::UnicyclePlant plant_;
  ControlStep step_;
  std::unique_ptr<hal::ScanSample> scan_;
  hal::TimeNs now_ = kPeriodNs;
};

// Posts of 2, 4 and 6 cm, 0.2 to 0.5 m ahead of the footprint's front, centred and at the edge.
TEST(ObstacleStopClosedLoop, PostsOfAnySizeStopTheForwardBeforeContact) {
  for (const double diameter : {0.02, 0.04, 0.06}) {
    for (const double gap : {0.2, 0.3, 0.4, 0.5}) {
      for (const double side : {0.0, 0.1, -0.17}) {
        const double centre_x = kRobotRadiusM + gap + diameter / 2;
        PostWorld w({Disc{centre_x, side, diameter / 2}});
        const Drive d = w.forward(1.5);
        ASSERT_TRUE(d.end) << "the forward never ended";
        EXPECT_EQ(d.end->kind, EventKind::kBlocked)
            << diameter * 100 << " cm post, " << gap << " m ahead, " << side << " m aside: "
            << event_kind_name(d.end->kind) << " after " << d.end->travelled_m << " m";
        EXPECT_TRUE(d.end->flags & fault::kObstacle);
        EXPECT_GT(d.min_clearance_m, 0.0) << diameter * 100 << " cm post, " << gap << " m ahead, " << side
                                          << " m aside: the footprint touched it";
      }
    }
  }
}

// With the base obeying three periods late (30 ms, inside the 50 ms latency the reach allows).
TEST(ObstacleStopClosedLoop, ALateBaseStillStopsShort) {
  testing::UnicyclePlantParams plant;
  plant.delay_ticks = 3;
  PostWorld w({Disc{0.9, 0.05, 0.02}}, plant);
  const Drive d = w.forward(1.5);
  ASSERT_TRUE(d.end);
  EXPECT_EQ(d.end->kind, EventKind::kBlocked);
  EXPECT_GT(d.min_clearance_m, 0.0);
}

TEST(ObstacleStopClosedLoop, APersonSteppingInStopsTheForward) {
  PostWorld w({});
  // At full speed (after 1.5 s), a person (0.3 m across) steps in 0.2 m ahead of the footprint.
  const int tick = 150;
  const double at_x = 0.3 * (tick * 0.01 - 0.6) + 0.03;  // about where the robot is by then
  const Drive d = w.forward(2.0, {Disc{at_x + kRobotRadiusM + 0.2 + 0.15, 0.0, 0.15}}, tick);
  ASSERT_TRUE(d.end);
  EXPECT_EQ(d.end->kind, EventKind::kBlocked) << event_kind_name(d.end->kind);
  EXPECT_TRUE(d.end->flags & fault::kObstacle);
  EXPECT_GT(d.min_clearance_m, 0.0);
  EXPECT_GT(w.x_m(), 0.3);  // it had been driving
}

TEST(ObstacleStopClosedLoop, APostBesideTheCorridorIsDrivenPast) {
  PostWorld w({Disc{0.6, 0.25, 0.01}});  // 5 cm outside the footprint's edge
  const Drive d = w.forward(1.0);
  ASSERT_TRUE(d.end);
  EXPECT_EQ(d.end->kind, EventKind::kDone) << event_kind_name(d.end->kind);
  EXPECT_GT(d.min_clearance_m, 0.0);
}

}  // namespace
}  // namespace cmn::rt

// The one executor the worker and cmn-sim share: the commands it sends for each decision and what
// it tells the navigator, against a scripted command channel.

#include "daemon/action_executor.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <deque>
#include <functional>
#include <numbers>
#include <string>
#include <vector>

namespace cmn {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kTol = 0.5 * kPi / 180.0;

// Answers each command with the next scripted outcome (done by default) and follows pivots.
class ScriptedChannel final : public CommandChannel {
 public:
  MotionOutcome run(const rt::Command& cmd, const char* name) override {
    sent.push_back(cmd);
    names.emplace_back(name);
    MotionOutcome m;
    if (!script.empty()) {
      m = script.front();
      script.pop_front();
    }
    if (cmd.kind == rt::CommandKind::kPivotTo && m.kind == rt::EventKind::kDone) yaw = cmd.yaw_rad;
    if (cmd.kind == rt::CommandKind::kForward && m.kind == rt::EventKind::kDone) m.travelled_m = cmd.distance_m;
    return m;
  }
  double odometry_yaw_rad() override { return yaw; }

  double yaw = 0.0;
  std::deque<MotionOutcome> script;
  std::vector<rt::Command> sent;
  std::vector<std::string> names;
};

Decision decide(Action a, double trim = 0.0) {
  Decision d;
  d.action = a;
  d.heading_trim_rad = trim;
  return d;
}

TEST(ActionExecutor, AForwardDrivesOneStepAlongTheKeeper) {
  ScriptedChannel ch;
  ActionExecutor ex(kTol, 0.4);
  const ExecutedAction e = ex.execute(decide(Action::kForward), ch);
  ASSERT_EQ(ch.sent.size(), 1u);
  EXPECT_EQ(ch.sent[0].kind, rt::CommandKind::kForward);
  EXPECT_DOUBLE_EQ(ch.sent[0].distance_m, 0.4);
  EXPECT_TRUE(e.tell_navigator);
  EXPECT_FALSE(e.blocked);
  EXPECT_DOUBLE_EQ(e.odometry_m, 0.4);
  EXPECT_STREQ(e.result, "completed");
}

TEST(ActionExecutor, ATrimPivotsFirstThenDrivesAlongTheNewKeeper) {
  ScriptedChannel ch;
  ActionExecutor ex(kTol, 0.4);
  const ExecutedAction e = ex.execute(decide(Action::kForward, 0.1), ch);
  ASSERT_EQ(ch.sent.size(), 2u);
  EXPECT_EQ(ch.names[0], "pivot_trim");
  EXPECT_NEAR(ch.sent[0].yaw_rad, 0.1, 1e-12);
  EXPECT_NEAR(ch.sent[1].yaw_rad, 0.1, 1e-12);
  EXPECT_TRUE(e.tell_navigator);
  // The trim pivot fails: no forward, nothing to tell.
  ScriptedChannel failing;
  failing.script = {{rt::EventKind::kTimeout, 0, 0.0}};
  ActionExecutor ex2(kTol, 0.4);
  const ExecutedAction f = ex2.execute(decide(Action::kForward, 0.1), failing);
  EXPECT_EQ(failing.sent.size(), 1u);
  EXPECT_FALSE(f.tell_navigator);
  EXPECT_EQ(f.timeouts, 1);
}

TEST(ActionExecutor, OnlyAnObstacleOrTheBumperIsABlock) {
  struct Case {
    MotionOutcome outcome;
    bool blocked;
  };
  const Case cases[] = {
      {{rt::EventKind::kBlocked, rt::fault::kObstacle, 0.1}, true},
      {{rt::EventKind::kFault, rt::fault::kBumper, 0.2}, true},
      {{rt::EventKind::kBlocked, rt::fault::kScanStale, 0.1}, false},
      {{rt::EventKind::kBlocked, rt::fault::kScanInvalid, 0.0}, false},
      {{rt::EventKind::kBlocked, rt::fault::kNoScan, 0.0}, false},
      {{rt::EventKind::kTimeout, 0, 0.3}, false},
      {{rt::EventKind::kCancelled, rt::fault::kOperatorStop, 0.1}, false},
      {{rt::EventKind::kFault, rt::fault::kOdometryInvalid, 0.1}, false},
  };
  for (const Case& c : cases) {
    ScriptedChannel ch;
    ch.script = {c.outcome};
    ActionExecutor ex(kTol, 0.4);
    const ExecutedAction e = ex.execute(decide(Action::kForward), ch);
    EXPECT_EQ(e.blocked, c.blocked) << rt::event_kind_name(c.outcome.kind) << " flags " << c.outcome.flags;
    EXPECT_TRUE(e.tell_navigator);  // the robot may have moved: the prediction hears how far
    EXPECT_DOUBLE_EQ(e.odometry_m, c.outcome.travelled_m);
  }
}

TEST(ActionExecutor, ATurnMovesTheKeeperAQuarterTurnUnlessItFails) {
  ScriptedChannel ch;
  ActionExecutor ex(kTol, 0.4);
  EXPECT_TRUE(ex.execute(decide(Action::kTurnLeft), ch).tell_navigator);
  EXPECT_NEAR(ex.keeper_yaw_rad(), kPi / 2, 1e-12);
  ch.script = {{rt::EventKind::kTimeout, 0, 0.0}};
  const ExecutedAction e = ex.execute(decide(Action::kTurnLeft), ch);
  EXPECT_FALSE(e.tell_navigator);  // the belief keeps its heading
  EXPECT_NEAR(ex.keeper_yaw_rad(), kPi / 2, 1e-12);  // and the keeper its cardinal
  EXPECT_TRUE(ex.execute(decide(Action::kTurnRight), ch).tell_navigator);
  EXPECT_NEAR(ex.keeper_yaw_rad(), 0.0, 1e-12);
}

}  // namespace
}  // namespace cmn

namespace cmn {
namespace {

// The depth panorama: a view where the robot stands, three left pivots onto the keeper + 90,
// 180, 270 degrees with a view after each (placed at odometry's turn), and back onto the keeper.
TEST(ActionExecutorPanorama, FourViewsAQuarterTurnApartThenBackOntoTheKeeper) {
  ScriptedChannel ch;
  ch.yaw = 0.3;
  ActionExecutor ex(kTol, 0.4);
  Scan walls;  // no walls: the keeper is where odometry says the robot faces
  ex.align_with_walls(walls, ch);
  std::vector<std::pair<int, double>> captured;
  int views = 0;
  const ExecutedAction e = ex.panorama(ch, [&](int k, double yaw) { captured.emplace_back(k, yaw); }, views);
  EXPECT_EQ(views, 4);
  ASSERT_EQ(captured.size(), 4u);
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(captured[static_cast<std::size_t>(k)].first, k);
    EXPECT_NEAR(std::abs(wrap_angle_rad(captured[static_cast<std::size_t>(k)].second - k * kPi / 2)), 0.0, 1e-12);
  }
  ASSERT_EQ(ch.sent.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(ch.sent[i].kind, rt::CommandKind::kPivotTo);
    EXPECT_EQ(ch.names[i], "pivot_panorama");
  }
  EXPECT_NEAR(std::abs(wrap_angle_rad(ch.sent[3].yaw_rad - 0.3)), 0.0, 1e-12) << "back onto the keeper";
  EXPECT_NEAR(ex.keeper_yaw_rad(), 0.3, 1e-12);
  EXPECT_FALSE(e.tell_navigator) << "the robot ends where it began";
}

// A pivot that does not complete ends the panorama with the views so far, and the robot is sent
// back onto the keeper.
TEST(ActionExecutorPanorama, APivotThatFailsEndsItWithTheViewsSoFar) {
  ScriptedChannel ch;
  ch.script = {{rt::EventKind::kDone, 0, 0.0}, {rt::EventKind::kTimeout, 0, 0.0}};
  ActionExecutor ex(kTol, 0.4);
  int views = 0, captures = 0;
  const ExecutedAction e = ex.panorama(ch, [&](int, double) { ++captures; }, views);
  EXPECT_EQ(views, 2);
  EXPECT_EQ(captures, 2);
  ASSERT_EQ(ch.sent.size(), 3u);
  EXPECT_NEAR(ch.sent[2].yaw_rad, 0.0, 1e-12);
  EXPECT_EQ(e.timeouts, 1);
}


// With a processing step, each view is reduced while the robot pivots to the next, the last on
// the way back: a channel that overlaps (the worker's) sees process(k) between sending pivot k + 1
// and its end, and every view is processed once, in order.
class OverlappingChannel final : public CommandChannel {
 public:
  MotionOutcome run(const rt::Command& cmd, const char* name) override {
    log.push_back("pivot");
    return inner.run(cmd, name);
  }
  MotionOutcome run_while(const rt::Command& cmd, const char* name, const std::function<void()>& meanwhile) override {
    log.push_back("send");
    meanwhile();
    const MotionOutcome m = inner.run(cmd, name);
    log.push_back(m.kind == rt::EventKind::kDone ? "done" : "ended");
    return m;
  }
  double odometry_yaw_rad() override { return inner.yaw; }

  ScriptedChannel inner;
  std::vector<std::string> log;
};

TEST(ActionExecutorPanorama, EachViewIsProcessedWhileTheRobotPivotsToTheNext) {
  OverlappingChannel ch;
  ActionExecutor ex(kTol, 0.4);
  int views = 0;
  ex.panorama(
      ch, [&](int k, double) { ch.log.push_back("take " + std::to_string(k)); },
      [&](int k) { ch.log.push_back("process " + std::to_string(k)); }, views);
  EXPECT_EQ(views, 4);
  const std::vector<std::string> expected = {"take 0", "send", "process 0", "done", "take 1", "send", "process 1",
                                             "done",   "take 2", "send", "process 2", "done", "take 3", "send",
                                             "process 3", "done"};
  EXPECT_EQ(ch.log, expected);

  // A pivot that fails: its view was never taken; the one before it is processed during it.
  OverlappingChannel failing;
  failing.inner.script = {{rt::EventKind::kDone, 0, 0.0}, {rt::EventKind::kBlocked, 0, 0.0}};
  ex.panorama(
      failing, [&](int k, double) { failing.log.push_back("take " + std::to_string(k)); },
      [&](int k) { failing.log.push_back("process " + std::to_string(k)); }, views);
  EXPECT_EQ(views, 2);
  const std::vector<std::string> expected_failing = {"take 0", "send", "process 0", "done", "take 1", "send",
                                                     "process 1", "ended", "send", "done"};
  EXPECT_EQ(failing.log, expected_failing);
}

// A channel that cannot overlap (the lockstep simulator's, CommandChannel's default run_while)
// processes each view before the pivot after it: the same views, in the same order.
TEST(ActionExecutorPanorama, AChannelThatCannotOverlapProcessesEachViewBeforeThePivot) {
  ScriptedChannel ch;
  ActionExecutor ex(kTol, 0.4);
  std::vector<std::string> log;
  int views = 0;
  ex.panorama(
      ch, [&](int k, double) { log.push_back("take " + std::to_string(k)); },
      [&](int k) { log.push_back("process " + std::to_string(k) + " after " + std::to_string(ch.sent.size()) + " pivots"); },
      views);
  const std::vector<std::string> expected = {"take 0", "process 0 after 0 pivots", "take 1", "process 1 after 1 pivots",
                                             "take 2", "process 2 after 2 pivots", "take 3", "process 3 after 3 pivots"};
  EXPECT_EQ(log, expected);
  EXPECT_EQ(ch.sent.size(), 4u);
}

}  // namespace
}  // namespace cmn

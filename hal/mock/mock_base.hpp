#pragma once
// A scriptable hal::Base for tests. Its odometry comes from either
//  - a script of BaseState samples replayed by stamp on its clock (mock/replay.hpp), or
//  - a plant callback that integrates the twists it is sent (e.g. UnicyclePlant via
//    MockBase::unicycle), so a controller can be tested closed-loop;
// and it records every twist sent while it streams, stamped on its clock, in a preallocated ring
// (TwistRecorder). Twists sent while it is not started, or after it failed, are ignored and
// counted. stop() makes the standing twist zero: the next session starts from rest.
//
// The deadman (hal/devices.hpp): a twist stands for twist_timeout_s on the mock's clock; the plant
// is driven with it up to exactly then and with zero after, until the next twist. The mock has
// no thread of its own, so a lapse is found (and counted) by the next rt call; a test that kills
// its control thread reads the base once more to see it.
//
// Threads: lifecycle and injections from the owner (test) thread; rt_send_twist and rt_read
// from one control thread (the plant runs there); state() and the counters from any thread;
// recorder().records() as TwistRecorder says. rt calls never allocate or lock, provided the
// clock and the plant callback do not.

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "hal/deadman.hpp"
#include "hal/devices.hpp"
#include "hal/mock/mock_clock.hpp"
#include "hal/mock/mock_lifecycle.hpp"
#include "hal/mock/twist_recorder.hpp"
#include "hal/mock/unicycle_plant.hpp"

namespace cmn::hal::mock {

class MockBase final : public Base {
 public:
  // Integrates from its last call to now_ns with the twist that stood meanwhile, fills `out`.
  using PlantFn = std::function<void(TimeNs now_ns, const Twist& standing, BaseState& out)>;
  static constexpr std::size_t kDefaultRecordCapacity = 65536;

  // Replays `script` (stamps non-decreasing, else std::invalid_argument). twist_timeout_s: the
  // deadman's (hal/deadman.hpp; std::invalid_argument out of [0.02, 0.5] s).
  MockBase(std::string name, std::vector<BaseState> script, ClockFn clock,
           std::size_t record_capacity = kDefaultRecordCapacity,
           double twist_timeout_s = kDefaultTwistTimeoutS);
  // Closed loop: `plant` is called on every rt_send_twist and rt_read while streaming.
  MockBase(std::string name, PlantFn plant, ClockFn clock,
           std::size_t record_capacity = kDefaultRecordCapacity,
           double twist_timeout_s = kDefaultTwistTimeoutS);
  // A PlantFn driving `plant` (which must outlive the base).
  static PlantFn unicycle(UnicyclePlant& plant);

  void open() override { life_.open(); }
  void start() override { life_.start(); }
  void stop() noexcept override { life_.stop(); }
  void close() noexcept override { life_.close(); }
  DeviceState state() const noexcept override { return life_.state(); }
  std::string name() const override { return life_.name(); }

  void rt_send_twist(const Twist& t) noexcept override;
  // False before the first sample and while not started; a stale or failed base keeps
  // returning its last sample (old stamp).
  bool rt_read(BaseState& out) noexcept override;
  double twist_timeout_s() const noexcept override { return deadman_.timeout_s(); }
  std::uint64_t deadman_trips() const noexcept override { return deadman_.trips(); }

  MockLifecycle& lifecycle() { return life_; }  // fail_next_open, go_stale, fail
  const TwistRecorder& recorder() const { return recorder_; }
  std::uint64_t ignored_twists() const noexcept;

 private:
  void rt_begin_session_if_new() noexcept;
  void rt_apply_deadman(TimeNs now_ns) noexcept;

  MockLifecycle life_;
  std::vector<BaseState> script_;
  PlantFn plant_;
  TwistRecorder recorder_;
  std::atomic<std::uint64_t> ignored_twists_{0};
  Deadman deadman_;  // rt_filter from the control thread; counters from any thread
  // Control thread only.
  Twist standing_;
  TimeNs standing_sent_ns_ = 0;
  std::uint64_t seen_session_ = 0;
  BaseState last_;
  bool have_last_ = false;
};

}  // namespace cmn::hal::mock

#include "hal/mock/mock_base.hpp"

#include <stdexcept>
#include <utility>

#include "hal/mock/replay.hpp"

namespace cmn::hal::mock {

MockBase::MockBase(std::string name, std::vector<BaseState> script, ClockFn clock,
                   std::size_t record_capacity, double twist_timeout_s)
    : life_(std::move(name), std::move(clock)), script_(std::move(script)),
      recorder_(record_capacity),
      deadman_(twist_timeout_s, "MockBase " + life_.name() + ": twist_timeout_s") {
  require_sorted_by_stamp(script_, "MockBase " + life_.name());
}

MockBase::MockBase(std::string name, PlantFn plant, ClockFn clock, std::size_t record_capacity,
                   double twist_timeout_s)
    : life_(std::move(name), std::move(clock)), plant_(std::move(plant)),
      recorder_(record_capacity),
      deadman_(twist_timeout_s, "MockBase " + life_.name() + ": twist_timeout_s") {
  if (!plant_) throw std::invalid_argument("MockBase " + life_.name() + ": empty plant callback");
}

MockBase::PlantFn MockBase::unicycle(UnicyclePlant& plant) {
  return [&plant](TimeNs now_ns, const Twist& standing, BaseState& out) {
    plant.rt_advance_to(now_ns, standing);
    out = plant.rt_state();
  };
}

// A new start(): the twist of the last session no longer stands.
void MockBase::rt_begin_session_if_new() noexcept {
  const std::uint64_t session = life_.session();
  if (session == seen_session_) return;
  seen_session_ = session;
  standing_ = Twist{};
}

// A standing twist older than the timeout lapses: the plant is driven with it up to the moment
// it lapsed, and the twist that stands from then on is zero.
void MockBase::rt_apply_deadman(TimeNs now_ns) noexcept {
  (void)deadman_.rt_filter(standing_, standing_sent_ns_, now_ns);  // counts a trip
  if (!deadman_.lapsed(standing_sent_ns_, now_ns) || standing_ == Twist{}) return;
  if (plant_) {
    BaseState ignored;
    plant_(deadman_.expiry_ns(standing_sent_ns_), standing_, ignored);
  }
  standing_ = Twist{};
}

void MockBase::rt_send_twist(const Twist& t) noexcept {
  if (!life_.streaming() || life_.state() == DeviceState::kFailed) {
    ignored_twists_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  rt_begin_session_if_new();
  const TimeNs now = life_.now_ns();
  rt_apply_deadman(now);
  if (plant_) {
    BaseState ignored;
    plant_(now, standing_, ignored);  // up to now under the old twist
  }
  standing_ = t;
  standing_sent_ns_ = now;
  recorder_.rt_record(now, t);
}

bool MockBase::rt_read(BaseState& out) noexcept {
  if (!life_.streaming()) return false;
  rt_begin_session_if_new();
  const TimeNs now = life_.now_ns();
  rt_apply_deadman(now);
  if (plant_) {
    if (life_.producing()) {
      plant_(now, standing_, last_);
      have_last_ = true;
    }
    if (have_last_) out = last_;
    return have_last_;
  }
  const BaseState* latest = latest_at(script_, life_.rt_replay_time());
  if (latest == nullptr) return false;
  out = *latest;
  return true;
}

std::uint64_t MockBase::ignored_twists() const noexcept {
  return ignored_twists_.load(std::memory_order_relaxed);
}

}  // namespace cmn::hal::mock

#pragma once
// A rate cap as a token bucket: up to `burst` events at once, then `rate_hz` per second on
// average. Pure: the caller passes the time, so tests need no clock. Used by the status server to
// cap snapshots (the one costly request) per client and for all clients together.
//
// Used on the status thread only.

#include <chrono>

namespace cmn::status {

struct RateCap {
  double rate_hz = 1.0;  // > 0
  double burst = 1.0;    // >= 1
};

class TokenBucket {
 public:
  using Clock = std::chrono::steady_clock;

  // Starts full. Throws std::invalid_argument for a rate that is not > 0 or a burst below 1.
  TokenBucket(RateCap cap, Clock::time_point now);

  // True when one event may happen at `now` (refills first); take() then spends it.
  bool ready(Clock::time_point now);
  void take();

  const RateCap& cap() const { return cap_; }

 private:
  RateCap cap_;
  double tokens_;
  Clock::time_point last_;
};

}  // namespace cmn::status

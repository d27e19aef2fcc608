#include "daemon/status/token_bucket.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace cmn::status {

TokenBucket::TokenBucket(RateCap cap, Clock::time_point now) : cap_(cap), tokens_(cap.burst), last_(now) {
  if (!(std::isfinite(cap.rate_hz) && cap.rate_hz > 0.0))
    throw std::invalid_argument("rate cap: rate_hz must be a number > 0");
  if (!(std::isfinite(cap.burst) && cap.burst >= 1.0)) throw std::invalid_argument("rate cap: burst must be >= 1");
}

bool TokenBucket::ready(Clock::time_point now) {
  if (now > last_) {
    const double elapsed_s = std::chrono::duration<double>(now - last_).count();
    tokens_ = std::min(cap_.burst, tokens_ + elapsed_s * cap_.rate_hz);
    last_ = now;
  }
  return tokens_ >= 1.0;
}

void TokenBucket::take() { tokens_ = std::max(0.0, tokens_ - 1.0); }

}  // namespace cmn::status

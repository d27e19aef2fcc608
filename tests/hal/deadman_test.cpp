// hal::Deadman, the rule behind every Base's twist timeout (hal/devices.hpp).
#include "hal/deadman.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace cmn::hal {
namespace {

using ::testing::HasSubstr;
constexpr TimeNs kMs = 1'000'000;

TEST(Deadman, ATwistStandsForTheTimeoutThenZeroAndOneTripPerLapse) {
  Deadman d;  // 0.1 s
  EXPECT_EQ(d.timeout_ns(), 100 * kMs);
  const Twist go{0.5, 0.2};
  EXPECT_EQ(d.rt_filter(go, 10 * kMs, 10 * kMs), go);
  EXPECT_EQ(d.rt_filter(go, 10 * kMs, 110 * kMs), go) << "exactly the timeout old still stands";
  EXPECT_EQ(d.trips(), 0u);
  EXPECT_EQ(d.last_trip_ns(), 0);
  EXPECT_EQ(d.rt_filter(go, 10 * kMs, 111 * kMs), Twist{});
  EXPECT_EQ(d.rt_filter(go, 10 * kMs, 500 * kMs), Twist{});
  EXPECT_EQ(d.trips(), 1u) << "one lapse, one trip, however often it is applied";
  EXPECT_EQ(d.last_trip_ns(), 111 * kMs);
  // The next twist drives again (not latched) and lapses on its own.
  EXPECT_EQ(d.rt_filter(go, 600 * kMs, 650 * kMs), go);
  EXPECT_EQ(d.rt_filter(go, 600 * kMs, 800 * kMs), Twist{});
  EXPECT_EQ(d.trips(), 2u);
  EXPECT_EQ(d.last_trip_ns(), 800 * kMs);
}

TEST(Deadman, ALapsedZeroTwistStoppedNothingAndIsNoTrip) {
  Deadman d(0.05);
  EXPECT_EQ(d.rt_filter(Twist{}, 0, 1000 * kMs), Twist{});
  EXPECT_EQ(d.trips(), 0u);
  // A lapsed pure turn is a trip.
  EXPECT_EQ(d.rt_filter({0.0, 1.0}, 1000 * kMs, 1051 * kMs), Twist{});
  EXPECT_EQ(d.trips(), 1u);
  EXPECT_TRUE(d.lapsed(1000 * kMs, 1051 * kMs));
  EXPECT_FALSE(d.lapsed(1000 * kMs, 1050 * kMs));
  EXPECT_EQ(d.expiry_ns(1000 * kMs), 1050 * kMs);
}

TEST(Deadman, TheTimeoutIsBoundedToWhatARobotCanLiveWith) {
  EXPECT_NO_THROW(Deadman{kMinTwistTimeoutS});
  EXPECT_NO_THROW(Deadman{kMaxTwistTimeoutS});
  for (const double bad : {0.0, 0.01, 0.6, 5.0, -0.1, std::numeric_limits<double>::quiet_NaN(),
                           std::numeric_limits<double>::infinity()}) {
    try {
      Deadman d(bad, "hal.twist_timeout_s");
      ADD_FAILURE() << "no throw for " << bad;
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), HasSubstr("hal.twist_timeout_s"));
      EXPECT_THAT(e.what(), HasSubstr("must be in [0.02"));
    }
  }
}

}  // namespace
}  // namespace cmn::hal

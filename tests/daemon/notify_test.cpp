// The sd_notify sender against a datagram socket the test owns, and the watchdog interval rules.

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <random>
#include <string>

#include "daemon/notify/notifier.hpp"
#include "daemon/notify/watchdog_interval.hpp"
#include "tests/support/notify_socket.hpp"
#include "tests/support/temp_dir.hpp"

namespace cmn {
namespace {

using namespace std::chrono_literals;

class NotifyTest : public ::testing::Test {
 protected:
  testing::TempDir dir_{"cmn_notify"};
  testing::NotifySocket socket_{(dir_ / "notify.sock").string()};
};

TEST_F(NotifyTest, MessagesArriveVerbatim) {
  const Notifier n(socket_.address());
  ASSERT_TRUE(n.enabled()) << n.disabled_reason();
  EXPECT_TRUE(n.ready());
  EXPECT_TRUE(n.status("navigating: exploring, 12 steps"));
  EXPECT_TRUE(n.watchdog());
  EXPECT_TRUE(n.stopping());
  EXPECT_EQ(socket_.receive(), "READY=1");
  EXPECT_EQ(socket_.receive(), "STATUS=navigating: exploring, 12 steps");
  EXPECT_EQ(socket_.receive(), "WATCHDOG=1");
  EXPECT_EQ(socket_.receive(), "STOPPING=1");
  EXPECT_EQ(socket_.pending(), std::nullopt);
}

TEST_F(NotifyTest, StatusCannotSmuggleAnotherAssignment) {
  const Notifier n(socket_.address());
  n.status("map loaded\nREADY=1");
  EXPECT_EQ(socket_.receive(), "STATUS=map loaded READY=1");
}

TEST_F(NotifyTest, FromEnvironmentUsesNotifySocket) {
  ::setenv("NOTIFY_SOCKET", socket_.address().c_str(), 1);
  const Notifier n = Notifier::from_environment();
  ::unsetenv("NOTIFY_SOCKET");
  EXPECT_TRUE(n.ready());
  EXPECT_EQ(socket_.receive(), "READY=1");
}

TEST(Notify, AbstractSocketName) {
  std::random_device rd;
  testing::NotifySocket abstract("@cmn_test_notify_" + std::to_string(::getpid()) + "_" + std::to_string(rd()));
  const Notifier n(abstract.address());
  EXPECT_TRUE(n.watchdog());
  EXPECT_EQ(abstract.receive(), "WATCHDOG=1");
}

TEST(Notify, WithoutNotifySocketNothingIsSentAndNothingFails) {
  ::unsetenv("NOTIFY_SOCKET");
  const Notifier n = Notifier::from_environment();
  EXPECT_FALSE(n.enabled());
  EXPECT_EQ(n.disabled_reason(), "NOTIFY_SOCKET is not set");
  EXPECT_TRUE(n.ready());
  EXPECT_TRUE(n.status("x"));
  EXPECT_TRUE(n.watchdog());
  EXPECT_TRUE(n.stopping());
}

TEST(Notify, UnusableAddressDisables) {
  const Notifier relative("run/notify");
  EXPECT_FALSE(relative.enabled());
  EXPECT_NE(relative.disabled_reason().find("neither a path nor an @abstract name"), std::string::npos);
  const Notifier too_long("/" + std::string(200, 'x'));
  EXPECT_FALSE(too_long.enabled());
}

TEST(Notify, SendToAMissingSocketReportsFailure) {
  testing::TempDir dir("cmn_notify");
  const Notifier n((dir / "nobody.sock").string());
  ASSERT_TRUE(n.enabled());
  EXPECT_FALSE(n.ready());
}

TEST(NotifyWatchdog, IntervalFromTheEnvironmentVariables) {
  EXPECT_EQ(parse_watchdog_interval("2000000", nullptr, 42), std::chrono::microseconds(2'000'000));
  EXPECT_EQ(parse_watchdog_interval("2000000", "42", 42), std::chrono::microseconds(2'000'000));
  EXPECT_EQ(parse_watchdog_interval("2000000", "41", 42), std::nullopt);  // meant for another process
  EXPECT_EQ(parse_watchdog_interval(nullptr, "42", 42), std::nullopt);
  EXPECT_EQ(parse_watchdog_interval("0", nullptr, 42), std::nullopt);
  EXPECT_EQ(parse_watchdog_interval("2s", nullptr, 42), std::nullopt);
  EXPECT_EQ(parse_watchdog_interval("", nullptr, 42), std::nullopt);
}

TEST(NotifyWatchdog, PingPeriodIsTheRateOrHalfTheIntervalIfShorter) {
  EXPECT_EQ(ping_period(5.0, std::nullopt), 200ms);
  EXPECT_EQ(ping_period(5.0, std::chrono::microseconds(2s)), 200ms);
  EXPECT_EQ(ping_period(5.0, std::chrono::microseconds(200ms)), 100ms);
  EXPECT_EQ(ping_period(10.0, std::chrono::microseconds(1s)), 100ms);
}

}  // namespace
}  // namespace cmn

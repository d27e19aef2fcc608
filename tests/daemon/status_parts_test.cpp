// The status server's pure parts: line framing, base64, the snapshot's JSON and its PNG.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <opencv2/imgcodecs.hpp>

#include "daemon/status/base64.hpp"
#include "daemon/status/line_reader.hpp"
#include "daemon/status/snapshot_png.hpp"
#include "daemon/status/token_bucket.hpp"
#include "estimators/map_io/draw.hpp"
#include "tests/support/fake_status_backend.hpp"

namespace cmn::status {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;

std::vector<ReadLine> feed_all(LineReader& r, std::initializer_list<std::string_view> pieces) {
  std::vector<ReadLine> out;
  for (const std::string_view p : pieces) r.feed(p, out);
  return out;
}

TEST(StatusLineReader, SplitsLinesAcrossReadsAndStripsCarriageReturns) {
  LineReader r(100);
  const auto lines = feed_all(r, {"ab", "c\nde\r\n", "\nf"});
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_EQ(lines[0].text, "abc");
  EXPECT_EQ(lines[1].text, "de");
  EXPECT_EQ(lines[2].text, "");
  EXPECT_EQ(r.pending_bytes(), 1u);
}

TEST(StatusLineReader, AnOverlongLineIsReportedOnceAndDiscardedToItsNewline) {
  LineReader r(8);
  const auto lines = feed_all(r, {"12345", "6789", "abcdefghijkl", "xyz\nok\n"});
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_TRUE(lines[0].too_long);
  EXPECT_FALSE(lines[1].too_long);
  EXPECT_EQ(lines[1].text, "ok");
  EXPECT_LE(r.pending_bytes(), 8u);
}

TEST(StatusLineReader, ALineOfExactlyTheBoundIsAccepted) {
  LineReader r(4);
  const auto lines = feed_all(r, {"abcd\n", "abcde\n"});
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0].text, "abcd");
  EXPECT_TRUE(lines[1].too_long);
}

TEST(StatusBase64, RoundTripsEveryLengthAndMatchesTheRfcVectors) {
  EXPECT_EQ(base64_encode(std::vector<std::uint8_t>{'f', 'o', 'o', 'b', 'a', 'r'}), "Zm9vYmFy");
  EXPECT_EQ(base64_encode(std::vector<std::uint8_t>{'f', 'o'}), "Zm8=");
  EXPECT_EQ(base64_encode(std::vector<std::uint8_t>{'f'}), "Zg==");
  std::vector<std::uint8_t> bytes;
  for (int n = 0; n < 70; ++n) {
    EXPECT_EQ(base64_decode(base64_encode(bytes)), bytes) << n;
    bytes.push_back(static_cast<std::uint8_t>(n * 37 + 11));
  }
}

TEST(StatusBase64, RejectsWhatIsNotPaddedBase64) {
  for (const char* bad : {"abc", "ab=c", "a===", "Zg=\n", "Zm9v!mFy", "=Zm8"})
    EXPECT_FALSE(base64_decode(bad).has_value()) << bad;
}

TEST(StatusSnapshotJson, EveryFieldIsThere) {
  const json j = to_json(cmn::testing::sample_snapshot(), false);
  EXPECT_EQ(j["mode"], "exploring");
  EXPECT_EQ(j["confidence"], 0.8125);
  ASSERT_EQ(j["hypotheses"].size(), 2u);
  EXPECT_EQ(j["hypotheses"][1], json({{"row", 3}, {"col", 5}, {"heading", "N"}, {"mass", 0.125}}));
  EXPECT_EQ(j["entropy_nats"], 0.75);
  EXPECT_EQ(j["path"].size(), 6u);
  EXPECT_EQ(j["path"][1], json::array({3, 3}));
  EXPECT_EQ(j["last_command"], json({{"name", "forward"}, {"result", "completed"}}));
  EXPECT_EQ(j["controller"],
            json({{"active", "pivot"}, {"target", "yaw N"}, {"remaining", 0.5}, {"remaining_unit", "rad"}}));
  EXPECT_EQ(j["obstacle"], json({{"verdict", "clear"},
                                 {"nearest_m", 0.75},
                                 {"reach_m", 0.25},
                                 {"blocked", false},
                                 {"scan_age_s", 0.125}}));
  EXPECT_EQ(j["devices"], json({{"base", "ok"}, {"lidar", "stale"}}));
  EXPECT_EQ(j["faults"], json({{"latched", false}, {"active", json::array()}}));
  EXPECT_EQ(j["loop"]["iterations"], 1234);
  EXPECT_EQ(j["loop"]["wake_latency_p99_us"], 40.0);
  EXPECT_EQ(j["loop"]["period_s"], 0.01);
  EXPECT_EQ(j["iteration"], 42);
  EXPECT_EQ(j["scale"], json({{"estimated", true},
                              {"m_per_cell", {0.41, 0.375}},
                              {"log_spread", {0.0583, 0.0488}},
                              {"layers", 13},
                              {"active_layers", 3}}));
  EXPECT_FALSE(j.contains("belief"));
}

TEST(StatusSnapshotJson, AnAmbiguousRunSaysSo) {
  status::StatusSnapshot s = cmn::testing::sample_snapshot();
  s.mode = status::Mode::kAmbiguous;
  EXPECT_EQ(to_json(s, false)["mode"], "ambiguous");
}

TEST(StatusSnapshotJson, NoGoalIsNullAndNonFiniteNumbersAreNull) {
  StatusSnapshot s;
  s.confidence = std::numeric_limits<double>::quiet_NaN();
  s.entropy_nats = std::numeric_limits<double>::infinity();
  const json j = to_json(s, true);
  EXPECT_TRUE(j["goal"].is_null());
  EXPECT_TRUE(j["confidence"].is_null());
  EXPECT_TRUE(j["entropy_nats"].is_null());
  EXPECT_TRUE(j["map"].is_null());
  EXPECT_EQ(j["belief"], json::array());
  EXPECT_EQ(j["mode"], "idle");
  EXPECT_NO_THROW((void)j.dump());
}

// Pixels of exactly `colour` in rows y0 .. y1 - 1 (all rows by default).
int count_colour(const Canvas& img, Rgb colour, int y0 = 0, int y1 = -1) {
  if (y1 < 0) y1 = img.height;
  int n = 0;
  for (int y = std::max(y0, 0); y < std::min(y1, img.height); ++y)
    for (int x = 0; x < img.width; ++x) n += img.at(x, y) == colour ? 1 : 0;
  return n;
}

TEST(StatusSnapshotPng, ShowsGoalPathAndEstimateAtLeastEightPixelsACell) {
  const StatusSnapshot s = cmn::testing::sample_snapshot();
  const Canvas img = render_snapshot(s);
  const int px = snapshot_cell_px(*s.map);
  EXPECT_GE(px, 8);
  EXPECT_GE(count_colour(img, kSnapshotGoalRgb), (px * 3 / 4) * (px * 3 / 4));
  EXPECT_GE(count_colour(img, kSnapshotPathRgb), 4 * (px / 2) * (px / 2));
  EXPECT_GT(count_colour(img, kSnapshotEstimateRgb), px);

  StatusSnapshot bare = s;
  bare.goal.reset();
  bare.path.clear();
  const Canvas img2 = render_snapshot(bare);
  EXPECT_EQ(count_colour(img2, kSnapshotGoalRgb), 0);
  EXPECT_EQ(count_colour(img2, kSnapshotPathRgb), 0);
}

// Each layer panel shows the heat of zero mass on every free cell without mass: 21 of them here.
TEST(StatusSnapshotPng, EveryLayerGetsAPanel) {
  const Rgb zero = inferno(0.0);
  const int px = snapshot_cell_px(*cmn::testing::small_test_map());
  for (const int layers : {0, 1, 4}) {
    const Canvas img = render_snapshot(cmn::testing::sample_snapshot(layers));
    EXPECT_EQ(count_colour(img, zero), layers * 21 * px * px) << layers;
  }
}

// The title above the panels and the legend below them are drawn in ink: only text is that
// colour, and the map's walls (40) and the heat map's darkest (inferno(0)) are not it.
TEST(StatusSnapshotPng, TitleAboveAndLegendBelowThePanels) {
  constexpr Rgb kInk{30, 30, 30};
  const StatusSnapshot s = cmn::testing::sample_snapshot();
  const Canvas img = render_snapshot(s);
  const int text_px = kFontHeightPx * 2;
  EXPECT_GT(count_colour(img, kInk, 0, text_px + 6), 100);                       // the title's first line
  EXPECT_GT(count_colour(img, kInk, img.height - text_px - 6, img.height), 100);  // the legend's last line
  // Only the title shows the iteration: another one changes the picture.
  StatusSnapshot other = s;
  other.iteration = 123456789;
  EXPECT_NE(render_snapshot(other).rgb, img.rgb);
}

TEST(StatusSnapshotPng, EncodedBytesDecodeToTheRendering) {
  const std::vector<std::uint8_t> png = encode_snapshot_png(cmn::testing::sample_snapshot());
  const cv::Mat back = cv::imdecode(png, cv::IMREAD_COLOR);
  const Canvas direct = render_snapshot(cmn::testing::sample_snapshot());
  ASSERT_EQ(back.cols, direct.width);
  ASSERT_EQ(back.rows, direct.height);
  int differ = 0;
  for (int y = 0; y < direct.height; ++y)
    for (int x = 0; x < direct.width; ++x) {
      const cv::Vec3b bgr = back.at<cv::Vec3b>(y, x);
      differ += direct.at(x, y) == Rgb{bgr[2], bgr[1], bgr[0]} ? 0 : 1;
    }
  EXPECT_EQ(differ, 0);
}

// The snapshot rate cap: a burst at once, then the rate; time passed in, no clock.
TEST(StatusTokenBucket, ABurstThenTheRate) {
  using namespace std::chrono_literals;
  const TokenBucket::Clock::time_point t0{};
  TokenBucket b({2.0, 3.0}, t0);
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(b.ready(t0)) << i;
    b.take();
  }
  EXPECT_FALSE(b.ready(t0));
  EXPECT_FALSE(b.ready(t0 + 499ms));
  EXPECT_TRUE(b.ready(t0 + 500ms));  // 2 per second: one back after half a second
  b.take();
  EXPECT_FALSE(b.ready(t0 + 600ms));
  EXPECT_TRUE(b.ready(t0 + 1h));  // never more than the burst saved up
  for (int i = 0; i < 3; ++i) b.take();
  EXPECT_FALSE(b.ready(t0 + 1h));
  EXPECT_THROW(TokenBucket({0.0, 1.0}, t0), std::invalid_argument);
  EXPECT_THROW(TokenBucket({1.0, 0.5}, t0), std::invalid_argument);
}

TEST(StatusSnapshotPng, RefusesASnapshotItCannotDraw) {
  StatusSnapshot s = cmn::testing::sample_snapshot();
  s.belief[2].pop_back();
  EXPECT_THROW(render_snapshot(s), std::invalid_argument);
  s.map.reset();
  EXPECT_THROW(render_snapshot(s), std::invalid_argument);
}

}  // namespace
}  // namespace cmn::status

// cmn-sim as a user runs it: the JSON contract of docs/DESIGN.md §6.3, results independent of
// --jobs, and bad input answered with one line and exit code 2.

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "tests/support/run_binary.hpp"
#include "tests/support/temp_dir.hpp"

namespace cmn {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const fs::path kSim = fs::path(CMN_BIN_DIR) / "cmn-sim";
const fs::path kMapTool = fs::path(CMN_BIN_DIR) / "cmn-map";
const fs::path kHouse = fs::path(CMN_SOURCE_DIR) / "configs/maps/aws_small_house.yaml";

using Result = cmn::testing::RunResult;
using cmn::testing::slurp;

class CmnSimCli : public ::testing::Test {
 protected:
  Result run(const fs::path& bin, const std::string& args) {
    return cmn::testing::run_command(bin.string() + " " + args, tmp_.path());
  }
  void expect_bad_input(const Result& r, const std::string& what) {
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_THAT(r.err, HasSubstr(what));
  }
  cmn::testing::TempDir tmp_{"cmn_sim_cli_test"};
};

TEST_F(CmnSimCli, Help) {
  const Result r = run(kSim, "--help");
  EXPECT_EQ(r.code, 0);
  EXPECT_THAT(r.out, HasSubstr("--world"));
  EXPECT_THAT(r.out, HasSubstr("--trials"));
}

TEST_F(CmnSimCli, JsonFollowsTheContractAndJobsDoNotChangeResults) {
  const std::string common = "--world " + kHouse.string() + " --cell-size-m 0.4 --trials 6 --seed 7 --budget 120 --quiet";
  const Result one = run(kSim, common + " --jobs 1 --json " + (tmp_ / "one.json").string());
  ASSERT_EQ(one.code, 0) << one.err;
  const Result two = run(kSim, common + " --jobs 3 --json " + (tmp_ / "two.json").string());
  ASSERT_EQ(two.code, 0) << two.err;
  const auto a = nlohmann::json::parse(slurp(tmp_ / "one.json"));
  const auto b = nlohmann::json::parse(slurp(tmp_ / "two.json"));
  EXPECT_EQ(a["trials"], b["trials"]);
  EXPECT_EQ(a["summary"], b["summary"]);
  ASSERT_EQ(a["trials"].size(), 6u);
  for (const auto& t : a["trials"]) {
    for (const char* key : {"seed", "start", "goal", "reached_goal", "declared_arrival", "localized", "steps",
                            "steps_to_converge", "distance_m", "collisions", "spl", "sim_seconds", "control_ticks",
                            "timeouts"})
      EXPECT_TRUE(t.contains(key)) << key;
    EXPECT_EQ(t["start"].size(), 2u);
    EXPECT_LE(t["steps"].get<int>(), 120);
    EXPECT_GE(t["spl"].get<double>(), 0.0);
    EXPECT_LE(t["spl"].get<double>(), 1.0);
    // SPL's reference is the path with diagonal steps: no longer than the 4-connected one.
    const double octile = t["shortest_path_octile_cells"].get<double>();
    EXPECT_LE(octile, t["shortest_path_cells"].get<double>() + 1e-9);
    EXPECT_GE(octile, 0.5 * t["shortest_path_cells"].get<double>());
    if (t["success"].get<bool>()) {
      const double taken = t["distance_m"].get<double>() / a["config"]["cell_size_m"].get<double>();
      EXPECT_NEAR(t["spl"].get<double>(), octile / std::max(octile, taken), 1e-9) << t.dump();
    } else {
      EXPECT_EQ(t["spl"].get<double>(), 0.0);
    }
  }
  for (const char* key : {"trials", "success_rate", "success_ci95", "localization_rate", "false_arrival_rate",
                          "median_steps_to_converge", "mean_spl"})
    EXPECT_TRUE(a["summary"].contains(key)) << key;
  EXPECT_EQ(a["summary"]["trials"], 6);
  const auto ci = a["summary"]["success_ci95"];
  EXPECT_LE(ci[0].get<double>(), a["summary"]["success_rate"].get<double>());
  EXPECT_GE(ci[1].get<double>(), a["summary"]["success_rate"].get<double>());
  EXPECT_THAT(one.out, HasSubstr("success"));
}

// No cell size given: the robot estimates it, and each trial reports the estimate beside the
// registration's truth (DESIGN 6.3).
TEST_F(CmnSimCli, AnUnknownScaleIsEstimatedAndReportedBesideTheTruth) {
  const Result r = run(kSim, "--world " + kHouse.string() + " --cell-size-m 0.5 --trials 3 --seed 3 --motion discrete "
                             "--quiet --scale-range 0.2 1.0 --json " + (tmp_ / "s.json").string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(tmp_ / "s.json"));
  int close = 0;
  for (const auto& t : j["trials"]) {
    ASSERT_TRUE(t.contains("scale_estimate_m_per_cell")) << t;
    ASSERT_EQ(t["scale_truth_m_per_cell"].size(), 2u);
    EXPECT_NEAR(t["scale_truth_m_per_cell"][0].get<double>(), 0.5, 1e-9);
    EXPECT_NEAR(t["scale_truth_m_per_cell"][1].get<double>(), 0.5, 1e-9);
    const double e = t["scale_estimate_m_per_cell"][0].get<double>();
    EXPECT_GE(e, 0.2);
    EXPECT_LE(e, 1.0);
    close += std::abs(e / 0.5 - 1.0) <= 0.1 ? 1 : 0;
    EXPECT_TRUE(t["outcome"] == "arrived" || t["outcome"] == "ambiguous" || t["outcome"] == "budget") << t["outcome"];
  }
  EXPECT_GE(close, 2) << "the estimate within 10% of 0.5 m in at least 2 of 3 trials";
  EXPECT_TRUE(j["summary"].contains("scale_within_10pct_rate"));
  EXPECT_EQ(j["config"]["scale_range_m_per_cell"], nlohmann::json({0.2, 1.0}));
  EXPECT_THAT(r.out, HasSubstr("scale within 10%"));
  // A known scale reports no estimate, but the truth still.
  const Result k = run(kSim, "--world " + kHouse.string() + " --cell-size-m 0.5 --trials 1 --seed 3 --motion discrete "
                             "--quiet --scale-hint --json " + (tmp_ / "k.json").string());
  ASSERT_EQ(k.code, 0) << k.err;
  const auto kj = nlohmann::json::parse(slurp(tmp_ / "k.json"));
  EXPECT_FALSE(kj["trials"][0].contains("scale_estimate_m_per_cell"));
  EXPECT_TRUE(kj["trials"][0].contains("scale_truth_m_per_cell"));
}

// The TurtleBot3 world is symmetric under a half turn: the robot must never claim arrival at a
// goal it cannot tell from its twin; such runs end "ambiguous".
TEST_F(CmnSimCli, ASymmetricMapEndsAmbiguousInsteadOfAFalseArrival) {
  const fs::path tb3 = fs::path(CMN_SHARED_MAPS) / "tb3_world/map.yaml";
  if (!fs::exists(tb3)) GTEST_SKIP() << tb3 << " is not available";
  const Result r = run(kSim, "--world " + tb3.string() + " --cell-size-m 0.4 --trials 8 --seed 1 --motion discrete "
                             "--quiet --scale-hint --budget 300 --json " + (tmp_ / "t.json").string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(tmp_ / "t.json"));
  int ambiguous = 0;
  for (const auto& t : j["trials"]) {
    EXPECT_FALSE(t["declared_arrival"].get<bool>() && !t["reached_goal"].get<bool>()) << "a false arrival: " << t;
    ambiguous += t["outcome"] == "ambiguous" ? 1 : 0;
  }
  EXPECT_GE(ambiguous, 1);
  EXPECT_EQ(j["summary"]["false_arrival_rate"].get<double>(), 0.0);
  EXPECT_GT(j["summary"]["ambiguous_rate"].get<double>(), 0.0);
}

TEST_F(CmnSimCli, PhysicsIsTheDefaultAndReachesTheGoalMostOfTheTime) {
  const Result r = run(kSim, "--world " + kHouse.string() + " --cell-size-m 0.4 --trials 5 --seed 1 --jobs 2 --quiet --json " +
                                 (tmp_ / "p.json").string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(tmp_ / "p.json"));
  EXPECT_EQ(j["config"]["motion"], "physics");
  EXPECT_EQ(j["config"]["control_rate_hz"].get<double>(), 100.0);
  int successes = 0;
  for (const auto& t : j["trials"]) {
    successes += t["success"].get<bool>() ? 1 : 0;
    // The controllers ran: a tick is one period of 10 ms, and an action takes many of them.
    const auto ticks = t["control_ticks"].get<std::uint64_t>();
    EXPECT_NEAR(t["sim_seconds"].get<double>(), 0.01 * static_cast<double>(ticks), 1e-6) << t.dump();
    EXPECT_GT(ticks, 10u * t["steps"].get<std::uint64_t>()) << t.dump();
    EXPECT_GT(t["distance_m"].get<double>(), 0.0);
  }
  EXPECT_GE(successes, 3) << j["trials"].dump();
}

TEST_F(CmnSimCli, ControlRateSetsTheTickLength) {
  const Result r = run(kSim, "--world " + kHouse.string() + " --cell-size-m 0.4 --trials 1 --seed 2 --budget 10 --quiet "
                                 "--control-rate-hz 50 --json " + (tmp_ / "c.json").string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(tmp_ / "c.json"));
  EXPECT_EQ(j["config"]["control_rate_hz"].get<double>(), 50.0);
  const auto& t = j["trials"][0];
  EXPECT_GT(t["control_ticks"].get<std::uint64_t>(), 0u);
  EXPECT_NEAR(t["sim_seconds"].get<double>(), 0.02 * t["control_ticks"].get<double>(), 1e-6);
}

TEST_F(CmnSimCli, DiscreteMotionGivesTheResultsOfTheDiscreteModel) {
  // The first four trials of seed 1 on the house as the discrete-only cmn-sim (before the physics
  // mode) reported them: --motion discrete must not have changed. (With the navigator of then:
  // the fit-drop recovery, added since, off.)
  const Result r = run(kSim, "--world " + kHouse.string() + " --cell-size-m 0.4 --trials 4 --seed 1 --jobs 2 --quiet "
                                 "--motion discrete --fit-drop-nats 0 --json " + (tmp_ / "d.json").string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(tmp_ / "d.json"));
  EXPECT_EQ(j["config"]["motion"], "discrete");
  EXPECT_TRUE(j["config"]["control_rate_hz"].is_null());
  const struct {
    int steps;
    double distance_m;
    int final_row, final_col;
  } before[] = {{65, 24.268318304329078, 9, 40}, {66, 24.32662530960276, 24, 30},
                {42, 13.749901175457406, 10, 27}, {88, 26.49394818002968, 16, 45}};
  ASSERT_EQ(j["trials"].size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    const auto& t = j["trials"][i];
    EXPECT_EQ(t["steps"].get<int>(), before[i].steps) << i;
    EXPECT_NEAR(t["distance_m"].get<double>(), before[i].distance_m, 1e-9) << i;
    EXPECT_EQ(t["final_cell"][0].get<int>(), before[i].final_row) << i;
    EXPECT_EQ(t["final_cell"][1].get<int>(), before[i].final_col) << i;
    EXPECT_TRUE(t["success"].get<bool>()) << i;
    EXPECT_EQ(t["control_ticks"].get<int>(), 0) << i;
  }
  // The same seed in physics mode draws the same starts and goals but moves differently.
  const Result p = run(kSim, "--world " + kHouse.string() + " --cell-size-m 0.4 --trials 4 --seed 1 --jobs 2 --quiet --json " +
                                 (tmp_ / "p.json").string());
  ASSERT_EQ(p.code, 0) << p.err;
  const auto k = nlohmann::json::parse(slurp(tmp_ / "p.json"));
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(k["trials"][i]["start"], j["trials"][i]["start"]) << i;
    EXPECT_EQ(k["trials"][i]["goal"], j["trials"][i]["goal"]) << i;
    EXPECT_NE(k["trials"][i]["distance_m"], j["trials"][i]["distance_m"]) << i;
  }
}

TEST_F(CmnSimCli, PhysicsResultsDoNotDependOnJobs) {
  const std::string common = "--world " + kHouse.string() + " --cell-size-m 0.4 --trials 4 --seed 11 --budget 60 --quiet";
  ASSERT_EQ(run(kSim, common + " --jobs 1 --json " + (tmp_ / "one.json").string()).code, 0);
  ASSERT_EQ(run(kSim, common + " --jobs 2 --json " + (tmp_ / "two.json").string()).code, 0);
  const auto a = nlohmann::json::parse(slurp(tmp_ / "one.json"));
  const auto b = nlohmann::json::parse(slurp(tmp_ / "two.json"));
  EXPECT_EQ(a["config"]["motion"], "physics");
  EXPECT_EQ(a["trials"], b["trials"]);
  EXPECT_EQ(a["summary"], b["summary"]);
}

TEST_F(CmnSimCli, RenderAndTraceWorkInBothMotionModes) {
  for (const char* motion : {"physics", "discrete"}) {
    const std::string m = motion;
    const Result r = run(kSim, "--world " + kHouse.string() + " --cell-size-m 0.4 --trials 1 --seed 5 --budget 15 --quiet --motion " +
                                   m + " --render " + (tmp_ / (m + ".png")).string() + " --trace " + (tmp_ / (m + ".csv")).string());
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_GT(fs::file_size(tmp_ / (m + ".png")), 0u) << m;
    std::istringstream csv(slurp(tmp_ / (m + ".csv")));
    std::string line;
    int rows = 0;
    while (std::getline(csv, line)) ++rows;
    EXPECT_GE(rows, 2) << m;  // the header and at least the first decision
  }
}

// The three grids side by side: a PNG of three 300 px panels with their borders (the IHDR's
// width and height, big-endian at bytes 16 and 20); an unwritable path is exit 2 or 1 with the
// path named, not a crash.
TEST_F(CmnSimCli, RenderPerceptionDrawsTheLidarDepthAndFusedGrids) {
  const fs::path png = tmp_ / "grids.png";
  const Result r = run(kSim, "--world " + kHouse.string() + " --cell-size-m 0.4 --trials 1 --seed 5 --budget 1 --quiet " +
                                 "--invisible-fraction 0.5 --render-perception " + png.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string bytes = slurp(png);
  ASSERT_GT(bytes.size(), 24u);
  auto be32 = [&](std::size_t at) {
    return (static_cast<unsigned>(static_cast<unsigned char>(bytes[at])) << 24) |
           (static_cast<unsigned>(static_cast<unsigned char>(bytes[at + 1])) << 16) |
           (static_cast<unsigned>(static_cast<unsigned char>(bytes[at + 2])) << 8) |
           static_cast<unsigned>(static_cast<unsigned char>(bytes[at + 3]));
  };
  EXPECT_EQ(bytes.substr(1, 3), "PNG");
  EXPECT_EQ(be32(16), 3u * 308u);
  EXPECT_EQ(be32(20), 330u + 26u);
  const Result bad = run(kSim, "--world " + kHouse.string() + " --cell-size-m 0.4 --trials 1 --budget 1 --quiet " +
                                   "--render-perception /nonexistent-dir/grids.png");
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.err.find("/nonexistent-dir/grids.png"), std::string::npos) << bad.err;
}

// A 4 x 4 m room with 0.1 m posts every 0.8 m, as posts.yaml + posts.pgm in `dir`.
void write_posts_world(const fs::path& dir) {
  const int w = 80, h = 80;
  std::string pgm = "P5\n" + std::to_string(w) + " " + std::to_string(h) + "\n255\n";
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) {
      const bool border = r == 0 || c == 0 || r == h - 1 || c == w - 1;
      const bool post = (r % 16 == 7 || r % 16 == 8) && (c % 16 == 7 || c % 16 == 8);
      pgm.push_back(static_cast<char>(border || post ? 0 : 254));
    }
  std::ofstream(dir / "posts.pgm", std::ios::binary) << pgm;
  std::ofstream(dir / "posts.yaml") << "image: posts.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\n"
                                         "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
}

TEST_F(CmnSimCli, PhysicsBumpsDoNotStallTheTrial) {
  // A 4 x 4 m room with 0.1 m posts every 0.8 m that the LiDAR does not see (tables): the obstacle
  // stop cannot help, the bumper latches a fault, and unless the trial clears it once the bumper
  // releases, every later command is refused and the robot never moves again (one collision).
  write_posts_world(tmp_.path());
  const Result r = run(kSim, "--world " + (tmp_ / "posts.yaml").string() +
                                 " --cell-size-m 0.4 --occupied-fraction 0.5 --invisible-fraction 1 --trials 4 --seed 1"
                                 " --budget 60 --quiet --json " + (tmp_ / "posts.json").string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(tmp_ / "posts.json"));
  int most = 0;
  for (const auto& t : j["trials"]) most = std::max(most, t["collisions"].get<int>());
  EXPECT_GE(most, 3) << j["trials"].dump();
}

// Issue 13: the same posts are table tops to the depth camera. Measuring with its panorama, the
// robot sees them and its obstacle stop does too: fewer bumps per forward action than with the
// LiDAR alone, which cannot see them at all.
TEST_F(CmnSimCli, TheDepthPanoramaSeesWhatTheLidarMisses) {
  write_posts_world(tmp_.path());
  const auto sim = [&](const std::string& perception) {
    const fs::path out = tmp_ / (perception + ".json");
    const Result r = run(kSim, "--world " + (tmp_ / "posts.yaml").string() +
                                   " --cell-size-m 0.4 --occupied-fraction 0.5 --invisible-fraction 1 --trials 4 --seed 1"
                                   " --budget 40 --quiet --perception " + perception + " --json " + out.string());
    EXPECT_EQ(r.code, 0) << r.err;
    return nlohmann::json::parse(slurp(out));
  };
  const nlohmann::json lidar = sim("lidar"), depth = sim("depth"), fused = sim("fused");
  EXPECT_EQ(depth["config"]["perception"], "depth");
  EXPECT_EQ(depth["config"]["camera"]["width_px"], 212);
  EXPECT_FALSE(lidar["config"].contains("camera"));
  int panoramas = 0;
  for (const auto& t : depth["trials"]) panoramas += t["panoramas"].get<int>();
  EXPECT_GT(panoramas, 4);
  for (const auto& t : lidar["trials"]) EXPECT_EQ(t["panoramas"].get<int>(), 0);
  const double bumps_lidar = lidar["summary"]["collisions_per_1000_forward"].get<double>();
  EXPECT_GT(bumps_lidar, 0.0);
  EXPECT_LT(depth["summary"]["collisions_per_1000_forward"].get<double>(), bumps_lidar);
  EXPECT_LT(fused["summary"]["collisions_per_1000_forward"].get<double>(), bumps_lidar);
  // The continuous navigator has no panorama.
  const Result bad = run(kSim, "--world " + kHouse.string() + " --cell-size-m 0.4 --trials 1 --navigator continuous"
                               " --perception depth");
  EXPECT_EQ(bad.code, 2) << bad.err;
  EXPECT_THAT(bad.err, HasSubstr("discrete navigator"));
}

TEST_F(CmnSimCli, RegistrationFromCmnMapDeriveWorks) {
  ASSERT_EQ(run(kMapTool, "derive " + kHouse.string() + " " + (tmp_ / "house.cmap").string() + " --cell-size-m 0.4").code, 0);
  const Result r = run(kSim, "--world " + kHouse.string() + " --coarse " + (tmp_ / "house.cmap").string() +
                                 " --registration " + (tmp_ / "house.reg.yaml").string() +
                                 " --trials 2 --budget 40 --quiet --render " + (tmp_ / "trial.png").string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(tmp_ / "trial.png"));
}

// --kidnap-at-step carries the robot off before that step: every trial that got that far says
// so, the others (arrived earlier) do not; the JSON's config records it.
TEST_F(CmnSimCli, KidnapAtStepMovesTheRobotAndSaysWhen) {
  const Result r = run(kSim, "--world " + kHouse.string() + " --cell-size-m 0.4 --trials 4 --seed 2 --budget 60 "
                                 "--kidnap-at-step 10 --motion discrete --quiet --json " + (tmp_ / "k.json").string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(tmp_ / "k.json"));
  EXPECT_EQ(j["config"]["kidnap_at_step"], 10);
  int kidnapped = 0;
  for (const auto& t : j["trials"]) {
    if (t["steps"].get<int>() >= 10) {
      ASSERT_EQ(t["kidnapped_at_step"], 10) << t.dump();
      ASSERT_TRUE(t.contains("recovered_after_steps")) << t.dump();  // a number, or null if never
      if (!t["recovered_after_steps"].is_null()) {
        EXPECT_GE(t["recovered_after_steps"].get<int>(), 0);
      }
      ++kidnapped;
    } else {
      EXPECT_TRUE(t["kidnapped_at_step"].is_null()) << t.dump();
    }
  }
  EXPECT_GT(kidnapped, 0);
  const Result bad = run(kSim, "--world " + kHouse.string() + " --cell-size-m 0.4 --trials 1 --kidnap-at-step -3");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("kidnap"), std::string::npos) << bad.err;
}

TEST_F(CmnSimCli, TheContinuousNavigatorDrivesOnTwistsAndReportsItsPoseError) {
  const Result r = run(kSim, "--world " + kHouse.string() + " --cell-size-m 0.4 --scale-hint --trials 3 --seed 4 "
                                 "--navigator continuous --particles 20000 --jobs 1 --quiet --json " +
                                 (tmp_ / "c.json").string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(tmp_ / "c.json"));
  EXPECT_EQ(j["config"]["navigator"], "continuous");
  EXPECT_EQ(j["config"]["tracker"], "rpp");
  EXPECT_EQ(j["config"]["max_particles"], 20000);
  int arrived_right = 0;
  for (const auto& t : j["trials"]) {
    ASSERT_TRUE(t.contains("median_position_error_cells")) << t.dump();
    EXPECT_LT(t["median_position_error_cells"].get<double>(), 1.0) << t.dump();
    EXPECT_GT(t["sim_seconds"].get<double>(), 0.0);
    arrived_right += t["success"].get<bool>() ? 1 : 0;
    // An arrival is preceded by the check for rivals.
    if (t["declared_arrival"].get<bool>()) {
      ASSERT_TRUE(t.contains("rival_checks")) << t.dump();
      EXPECT_GE(t["rival_checks"].get<int>(), 1) << t.dump();
    }
  }
  EXPECT_GE(arrived_right, 2);
  EXPECT_EQ(j["config"]["rival_window_scans"], 8);
  EXPECT_TRUE(j["summary"].contains("median_position_error_cells"));
  // --render draws the particles' mass per cell as the belief panel.
  const Result drawn = run(kSim, "--world " + kHouse.string() + " --cell-size-m 0.4 --scale-hint --trials 1 --seed 4 "
                                      "--navigator continuous --particles 20000 --budget 40 --quiet --render " +
                                      (tmp_ / "c.png").string());
  ASSERT_EQ(drawn.code, 0) << drawn.err;
  const cv::Mat img = cv::imread((tmp_ / "c.png").string());
  EXPECT_FALSE(img.empty());
}

TEST_F(CmnSimCli, GoalsInARowCountWhatWasCompleted) {
  const Result r = run(kSim, "--world " + kHouse.string() + " --cell-size-m 0.4 --scale-hint --trials 2 --seed 1 "
                                 "--navigator continuous --particles 20000 --goals 3 --jobs 1 --quiet --json " +
                                 (tmp_ / "g.json").string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(tmp_ / "g.json"));
  EXPECT_EQ(j["config"]["goals"], 3);
  int complete = 0;
  for (const auto& t : j["trials"]) {
    EXPECT_EQ(t["goals_requested"], 3);
    const int done = t["goals_completed"].get<int>();
    EXPECT_GE(done, 0);
    EXPECT_LE(done, 3);
    complete += done == 3 ? 1 : 0;
    if (done == 3) {
      EXPECT_TRUE(t["success"].get<bool>()) << t.dump();
    }
  }
  EXPECT_NEAR(j["summary"]["goal_sequences_complete_rate"].get<double>(), complete / 2.0, 1e-12);
  EXPECT_GE(complete, 1);
  const Result bad = run(kSim, "--world " + kHouse.string() + " --cell-size-m 0.4 --trials 1 --goals 3");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--navigator continuous"), std::string::npos) << bad.err;
}

TEST_F(CmnSimCli, TheContinuousNavigatorRefusesWhatItCannotDo) {
  const std::string base = "--world " + kHouse.string() + " --cell-size-m 0.4 --trials 1 --navigator continuous ";
  struct Case {
    std::string args, says;
  };
  for (const Case& c : {Case{"--motion discrete", "physics"}, Case{"--particles 0", "particles"},
                        Case{"--particles 100 --min-particles 500", "min-particles"},
                        Case{"--tracker pid", "tracker"},
                        Case{"--budget 20 --kidnap-at-step 50", "past the --budget"},
                        Case{"--scale-range 0.5 0.2", "MIN"}, Case{"--rival-window 65", "rival-window"}}) {
    const Result bad = run(kSim, base + c.args);
    EXPECT_EQ(bad.code, 2) << c.args << ": " << bad.err;
    EXPECT_NE(bad.err.find(c.says), std::string::npos) << c.args << ": " << bad.err;
  }
}

TEST_F(CmnSimCli, TraceHasOneRowPerStepAndTheJsonTheFinalCells) {
  const Result r = run(kSim, "--world " + kHouse.string() + " --cell-size-m 0.4 --trials 1 --seed 3 --budget 30 --quiet --json " +
                                 (tmp_ / "t.json").string() + " --trace " + (tmp_ / "t.csv").string());
  ASSERT_EQ(r.code, 0) << r.err;
  std::istringstream csv(slurp(tmp_ / "t.csv"));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "step,true_row,true_col,true_heading,mode,action,est_row,est_col,est_heading,confidence,measured,wall_ahead,"
                  "truth_area_mass,rival_row,rival_col,rival_heading,rival_mass,log_evidence,true_yaw_deg,trim_deg,"
                  "scale_x_m_per_cell,scale_x_log_spread,log_uniform_evidence,recovering");
  int rows = 0;
  std::string last;
  while (std::getline(csv, line)) {
    EXPECT_EQ(std::count(line.begin(), line.end(), ','), 23) << line;
    EXPECT_EQ(line.substr(0, line.find(',')), std::to_string(rows)) << "steps are numbered from 0";
    last = line;
    ++rows;
  }
  const auto j = nlohmann::json::parse(slurp(tmp_ / "t.json"));
  const auto& t = j["trials"][0];
  EXPECT_EQ(rows, t["steps"].get<int>() + 1);  // one row per decision, the last one included
  ASSERT_EQ(t["final_cell"].size(), 2u);
  // The last row's true cell is the trial's final cell.
  std::istringstream fields(last);
  std::string step, row, col;
  std::getline(fields, step, ',');
  std::getline(fields, row, ',');
  std::getline(fields, col, ',');
  EXPECT_EQ(std::stoi(row), t["final_cell"][0].get<int>());
  EXPECT_EQ(std::stoi(col), t["final_cell"][1].get<int>());
}

TEST_F(CmnSimCli, FilterThreadsDoNotChangeTheResults) {
  const std::string common = "--world " + kHouse.string() + " --cell-size-m 0.4 --trials 2 --seed 5 --budget 60 --quiet "
                             "--navigator continuous --particles 20000 --jobs 1 --json ";
  const Result one = run(kSim, common + (tmp_ / "one.json").string());
  ASSERT_EQ(one.code, 0) << one.err;
  const Result three = run(kSim, common + (tmp_ / "three.json").string() + " --filter-threads 3");
  ASSERT_EQ(three.code, 0) << three.err;
  EXPECT_EQ(nlohmann::json::parse(slurp(tmp_ / "one.json"))["trials"],
            nlohmann::json::parse(slurp(tmp_ / "three.json"))["trials"]);
  const Result bad = run(kSim, "--world " + kHouse.string() + " --cell-size-m 0.4 --trials 1 --filter-threads 2");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--filter-threads"), std::string::npos) << bad.err;
}

TEST_F(CmnSimCli, ContinuousTraceHasTheFilterStateOfEveryStep) {
  const Result r = run(kSim, "--world " + kHouse.string() + " --cell-size-m 0.4 --trials 1 --seed 3 --budget 40 --quiet " +
                                 "--navigator continuous --particles 5000 --scale-hint --kidnap-at-step 20 --json " +
                                 (tmp_ / "t.json").string() + " --trace " + (tmp_ / "t.csv").string());
  ASSERT_EQ(r.code, 0) << r.err;
  std::istringstream csv(slurp(tmp_ / "t.csv"));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "step,true_row,true_col,mode,true_x_cells,true_y_cells,true_yaw_deg,est_x_cells,est_y_cells,est_yaw_deg,"
                  "position_error_cells,yaw_error_deg,updated,confident,mass,second_mass,position_std_cells,particles,"
                  "injected,log_evidence,fit_fast,fit_slow,scale_m_per_cell,truth_log_lik,estimate_log_lik,linear_mps,"
                  "angular_radps");
  std::vector<std::vector<double>> rows;
  std::vector<std::string> modes;
  while (std::getline(csv, line)) {
    std::istringstream fields(line);
    std::string f;
    std::vector<double> v;
    for (int k = 0; std::getline(fields, f, ','); ++k) {
      if (k == 3) modes.push_back(f);
      v.push_back(k == 3 ? 0.0 : std::stod(f));
    }
    ASSERT_EQ(v.size(), 27u) << line;
    EXPECT_EQ(v[0], static_cast<double>(rows.size())) << "steps are numbered from 0";
    // The error columns are the estimate against the truth.
    EXPECT_NEAR(v[10], std::hypot(v[7] - v[4], v[8] - v[5]), 1e-3 + 1e-4 * v[10]) << line;
    EXPECT_GT(v[17], 0.0) << "particles";
    EXPECT_GT(v[22], 0.0) << "scale";
    // The scan scored at the truth and at the estimate: log likelihoods, below 0 (every beam
    // term is a log of at most 1, and a scan of the house has returns).
    EXPECT_LT(v[23], 0.0) << line;
    EXPECT_LT(v[24], 0.0) << line;
    rows.push_back(v);
  }
  const auto j = nlohmann::json::parse(slurp(tmp_ / "t.json"));
  const auto& t = j["trials"][0];
  ASSERT_EQ(rows.size(), static_cast<std::size_t>(t["steps"].get<int>() + 1));
  EXPECT_EQ(rows.front()[12], 1.0) << "the first step measures";
  for (const std::string& m : modes) EXPECT_TRUE(m == "localizing" || m == "navigating" || m == "arrived" || m == "no_path") << m;
  // The robot is carried before step 20: the true pose jumps there, and only there by more than
  // a drive of one period could move it.
  ASSERT_GT(rows.size(), 21u);
  const double jump = std::hypot(rows[20][4] - rows[19][4], rows[20][5] - rows[19][5]);
  EXPECT_GT(jump, 1.0);
  EXPECT_EQ(rows.back()[1], t["final_cell"][0].get<double>());
  EXPECT_EQ(rows.back()[2], t["final_cell"][1].get<double>());
}

TEST_F(CmnSimCli, StartAndGoalAreJoinedInTheWorldNotOnlyOnTheCoarseMap) {
  // Two rooms, 2 x 2 m each, 5 cm/px, split by a one-pixel wall with a 0.2 m gap: too narrow for
  // the 0.36 m robot. With cells free up to 90% occupied the coarse map joins the rooms anyway.
  const int w = 80, h = 40;
  std::string pgm = "P5\n" + std::to_string(w) + " " + std::to_string(h) + "\n255\n";
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) {
      const bool border = r == 0 || c == 0 || r == h - 1 || c == w - 1;
      const bool wall = c == 40 && !(r >= 18 && r < 22);
      pgm.push_back(static_cast<char>(border || wall ? 0 : 254));
    }
  std::ofstream(tmp_ / "rooms.pgm", std::ios::binary) << pgm;
  std::ofstream(tmp_ / "rooms.yaml") << "image: rooms.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\n"
                                         "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
  const Result r = run(kSim, "--world " + (tmp_ / "rooms.yaml").string() +
                                 " --cell-size-m 0.4 --occupied-fraction 0.9 --trials 20 --budget 5 --quiet --json " +
                                 (tmp_ / "r.json").string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(tmp_ / "r.json"));
  int left = 0, right = 0;
  for (const auto& t : j["trials"]) {
    const bool start_left = t["start"][1].get<int>() <= 4, goal_left = t["goal"][1].get<int>() <= 4;
    EXPECT_EQ(start_left, goal_left) << t.dump();
    (start_left ? left : right) += 1;
  }
  EXPECT_GT(left, 0);  // both rooms are used, each for its own pairs
  EXPECT_GT(right, 0);
}

TEST_F(CmnSimCli, BadInputIsOneLineAndExitTwo) {
  expect_bad_input(run(kSim, "--trials 3"), "--world");
  expect_bad_input(run(kSim, "--world " + kHouse.string()), "--registration");
  expect_bad_input(run(kSim, "--world " + (tmp_ / "nope.yaml").string() + " --cell-size-m 0.4"), "nope.yaml");
  expect_bad_input(run(kSim, "--world " + kHouse.string() + " --registration " + (tmp_ / "nope.reg.yaml").string()),
                   "nope.reg.yaml");
  // A registration of another world.
  ASSERT_EQ(run(kMapTool, "derive " + kHouse.string() + " " + (tmp_ / "house.cmap").string() + " --cell-size-m 0.4").code, 0);
  fs::copy_file(kHouse, tmp_ / "other.yaml");
  fs::copy_file(kHouse.parent_path() / "aws_small_house.pgm", tmp_ / "aws_small_house.pgm");
  expect_bad_input(run(kSim, "--world " + (tmp_ / "other.yaml").string() + " --registration " +
                                 (tmp_ / "house.reg.yaml").string()),
                   "not on --world");
  // A goal in a wall (cell (0, 0) of a derived map is its occupied margin), and outside the map.
  expect_bad_input(run(kSim, "--world " + kHouse.string() + " --cell-size-m 0.4 --goal 0 0"), "occupied");
  expect_bad_input(run(kSim, "--world " + kHouse.string() + " --cell-size-m 0.4 --goal 999 3"), "outside");
  // A world with no room for the robot anywhere: a 1 m x 1 m box with a huge robot.
  {
    std::ofstream(tmp_ / "box.pgm", std::ios::binary) << "P5\n20 20\n255\n" << std::string(400, '\xfe');
    std::ofstream(tmp_ / "box.yaml") << "image: box.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
                                        "occupied_thresh: 0.65\nfree_thresh: 0.196\n";
  }
  expect_bad_input(run(kSim, "--world " + (tmp_ / "box.yaml").string() + " --cell-size-m 0.2 --robot-radius-m 2"),
                   "room");
  expect_bad_input(run(kSim, "--world " + kHouse.string() + " --cell-size-m -1"), "--cell-size-m");
  expect_bad_input(run(kSim, "--world " + kHouse.string() + " --cell-size-m 0.4 --motion teleport"), "--motion");
  expect_bad_input(run(kSim, "--world " + kHouse.string() + " --cell-size-m 0.4 --control-rate-hz 5"), "--control-rate-hz");
}

}  // namespace
}  // namespace cmn

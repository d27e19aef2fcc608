#include "estimators/map_io/registration.hpp"
#include "tests/support/temp_dir.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <string>

#include "estimators/map_io/atomic_file.hpp"
#include "estimators/map_io/map_io_error.hpp"

namespace cmn {
namespace {

namespace fs = std::filesystem;

constexpr double kPi = std::numbers::pi;

// A fresh folder per test, removed afterwards.
class RegistrationFiles : public ::testing::Test {
 protected:
  fs::path write_text(const std::string& name, const std::string& text) const {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p;
  }

  // Reads `path` expecting a MapIoError whose message names the file and contains `needle`.
  static void expect_read_error(const fs::path& path, const std::string& needle) {
    try {
      read_registration(path);
      ADD_FAILURE() << "no error reading " << path << " (expected one about '" << needle << "')";
    } catch (const MapIoError& e) {
      const std::string what = e.what();
      EXPECT_EQ(e.file(), path);
      EXPECT_NE(what.find(path.string()), std::string::npos) << what;
      EXPECT_NE(what.find(needle), std::string::npos) << what;
    }
  }

  cmn::testing::TempDir tmp_{"cmn_registration_test"};
  const fs::path& dir_ = tmp_.path();
};

Registration sample_registration(const fs::path& dir) {
  Registration reg;
  reg.world = dir / "worlds" / "house.yaml";
  reg.coarse = dir / "house.cmap";
  // Values with no short decimal form, so a lossy writer would show.
  reg.affine << 2.5 / 3.0, 0.1 + 0.2, 1e-7 * kPi, std::sqrt(2.0), -std::numbers::e, 12345.678901234567;
  return reg;
}

RegistrationWarp sample_warp() {
  RegistrationWarp w;
  w.x0_m = -1.25;
  w.y0_m = 0.5;
  w.step_m = 2.0;
  w.cols = 3;
  w.rows = 2;
  w.dcol = {0.0, 1.0, 2.0, 10.0, 11.0, 12.0};
  w.drow = {0.0, -0.5, -1.0, 0.25, -0.25, -0.75};
  return w;
}

Registration y_flipping_registration() {
  // 0.4 m cells, image 20 m tall: col = x / 0.4, row = (20 - y) / 0.4.
  Registration reg;
  reg.affine << 2.5, 0.0, 0.0, 0.0, -2.5, 50.0;
  return reg;
}

TEST_F(RegistrationFiles, RoundTripWithoutWarpIsExactAndWritesRelativePaths) {
  const Registration reg = sample_registration(dir_);
  const fs::path file = dir_ / "house.reg.yaml";
  write_registration(reg, file);

  const Registration back = read_registration(file);
  EXPECT_EQ(back.world, reg.world);
  EXPECT_EQ(back.coarse, reg.coarse);
  for (Eigen::Index i = 0; i < 6; ++i) EXPECT_EQ(back.affine.data()[i], reg.affine.data()[i]) << i;
  EXPECT_TRUE(back.warp.empty());

  const std::string text = read_file(file);
  EXPECT_NE(text.find("world: worlds/house.yaml"), std::string::npos) << text;
  EXPECT_NE(text.find("coarse: house.cmap"), std::string::npos) << text;
  EXPECT_EQ(text.find("warp"), std::string::npos) << text;
}

TEST_F(RegistrationFiles, RoundTripWithWarpIsExact) {
  Registration reg = sample_registration(dir_);
  reg.warp = sample_warp();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (double& v : reg.warp.dcol) v += u(rng);
  for (double& v : reg.warp.drow) v += u(rng);
  const fs::path file = dir_ / "sub" / "warped.reg.yaml";
  fs::create_directories(file.parent_path());
  write_registration(reg, file);

  const Registration back = read_registration(file);
  EXPECT_EQ(back.world, reg.world);
  EXPECT_EQ(back.coarse, reg.coarse);
  EXPECT_EQ(back.affine, reg.affine);
  EXPECT_EQ(back.warp.x0_m, reg.warp.x0_m);
  EXPECT_EQ(back.warp.y0_m, reg.warp.y0_m);
  EXPECT_EQ(back.warp.step_m, reg.warp.step_m);
  EXPECT_EQ(back.warp.cols, reg.warp.cols);
  EXPECT_EQ(back.warp.rows, reg.warp.rows);
  EXPECT_EQ(back.warp.dcol, reg.warp.dcol);
  EXPECT_EQ(back.warp.drow, reg.warp.drow);
}

TEST_F(RegistrationFiles, PathsResolveAgainstTheFileFolder) {
  fs::create_directories(dir_ / "regs");
  const fs::path file = write_text("regs/a.reg.yaml",
                                   "world: ../worlds/w.yaml\n"
                                   "coarse: /abs/c.png\n"
                                   "affine: [[1, 0, 0], [0, -1, 10]]\n");
  const Registration reg = read_registration(file);
  EXPECT_EQ(reg.world, dir_ / "worlds" / "w.yaml");
  EXPECT_EQ(reg.coarse, fs::path("/abs/c.png"));
}

TEST_F(RegistrationFiles, AnEmptyWarpBlockMeansNoWarp) {
  const fs::path file = write_text("e.reg.yaml",
                                   "world: w.yaml\ncoarse: c.png\naffine: [[1, 0, 0], [0, -1, 10]]\n"
                                   "warp: {x0_m: 0.0, y0_m: 0.0, step_m: 1.0, cols: 0, rows: 0, "
                                   "dcol: [], drow: []}\n");
  const Registration reg = read_registration(file);
  EXPECT_TRUE(reg.warp.empty());
  EXPECT_EQ(reg.cell_coords({1.5, 2.5}), Eigen::Vector2d(1.5, 7.5));
}

TEST(RegistrationWarp, BilinearAtNodesBetweenNodesAndClampedOutside) {
  const RegistrationWarp w = sample_warp();
  // Nodes: (i, j) at x = -1.25 + 2j, y = 0.5 + 2i.
  EXPECT_DOUBLE_EQ(w.offset_at({-1.25, 0.5}).x(), 0.0);
  EXPECT_DOUBLE_EQ(w.offset_at({0.75, 0.5}).x(), 1.0);
  EXPECT_DOUBLE_EQ(w.offset_at({2.75, 2.5}).x(), 12.0);
  EXPECT_DOUBLE_EQ(w.offset_at({2.75, 2.5}).y(), -0.75);
  EXPECT_DOUBLE_EQ(w.offset_at({0.75, 2.5}).y(), -0.25);
  // Between nodes: halfway along x on row 0, a quarter up between rows at column 1.
  EXPECT_DOUBLE_EQ(w.offset_at({-0.25, 0.5}).x(), 0.5);
  EXPECT_DOUBLE_EQ(w.offset_at({0.75, 1.0}).x(), 1.0 + 0.25 * 10.0);
  // The centre of the first square: mean of its four corners.
  EXPECT_DOUBLE_EQ(w.offset_at({-0.25, 1.5}).x(), (0.0 + 1.0 + 10.0 + 11.0) / 4.0);
  EXPECT_DOUBLE_EQ(w.offset_at({-0.25, 1.5}).y(), (0.0 - 0.5 + 0.25 - 0.25) / 4.0);
  // Outside: the nearest edge value holds (corner beyond both axes, and beyond one axis only).
  EXPECT_DOUBLE_EQ(w.offset_at({-100.0, -100.0}).x(), 0.0);
  EXPECT_DOUBLE_EQ(w.offset_at({100.0, 100.0}).x(), 12.0);
  EXPECT_DOUBLE_EQ(w.offset_at({-0.25, 100.0}).x(), 10.5);
  EXPECT_DOUBLE_EQ(w.offset_at({100.0, 1.5}).y(), (-1.0 - 0.75) / 2.0);
}

TEST(RegistrationWarp, SingleNodeIsAConstantOffset) {
  RegistrationWarp w;
  w.cols = 1;
  w.rows = 1;
  w.dcol = {0.75};
  w.drow = {-2.0};
  EXPECT_EQ(w.offset_at({-50.0, 3.0}), Eigen::Vector2d(0.75, -2.0));
  EXPECT_EQ(w.offset_at({50.0, -3.0}), Eigen::Vector2d(0.75, -2.0));
}

TEST(RegistrationMapping, CellOfAppliesAffineThenWarpAndFloors) {
  Registration reg = y_flipping_registration();
  EXPECT_EQ(reg.cell_of({1.0, 19.9}), (CellIndex{0, 2}));
  EXPECT_EQ(reg.cell_of({-0.1, 20.1}), (CellIndex{-1, -1}));
  reg.warp = sample_warp();
  // At node (0, 1), x = 0.75, y = 0.5: affine (1.875, 48.75) plus offset (1, -0.5).
  EXPECT_EQ(reg.cell_coords({0.75, 0.5}), Eigen::Vector2d(2.875, 48.25));
  EXPECT_EQ(reg.cell_of({0.75, 0.5}), (CellIndex{48, 2}));
}

TEST(RegistrationHeading, CardinalsWithAYFlippingAffine) {
  const Registration reg = y_flipping_registration();
  EXPECT_EQ(reg.heading_of(0.0), Heading::kEast);
  EXPECT_EQ(reg.heading_of(kPi / 2), Heading::kNorth);
  EXPECT_EQ(reg.heading_of(kPi), Heading::kWest);
  EXPECT_EQ(reg.heading_of(-kPi), Heading::kWest);
  EXPECT_EQ(reg.heading_of(-kPi / 2), Heading::kSouth);
  EXPECT_EQ(reg.heading_of(3 * kPi / 2), Heading::kSouth);
  EXPECT_EQ(reg.heading_of(2 * kPi), Heading::kEast);
}

TEST(RegistrationHeading, NearDiagonalsRoundToTheNearerCardinal) {
  const Registration reg = y_flipping_registration();
  constexpr double kOff = 0.05;  // radians either side of a diagonal
  const Heading ccw_order[] = {Heading::kEast, Heading::kNorth, Heading::kWest, Heading::kSouth};
  for (int q = 0; q < 4; ++q) {
    const double diagonal = q * kPi / 2 + kPi / 4;
    EXPECT_EQ(reg.heading_of(diagonal - kOff), ccw_order[q]) << "quadrant " << q;
    EXPECT_EQ(reg.heading_of(diagonal + kOff), ccw_order[(q + 1) % 4]) << "quadrant " << q;
  }
}

TEST(RegistrationHeading, FollowsTheAffineNotTheWorld) {
  // Without the y flip (row = +y), world north points down the image: coarse S.
  Registration no_flip;
  no_flip.affine << 2.5, 0.0, 0.0, 0.0, 2.5, 0.0;
  EXPECT_EQ(no_flip.heading_of(kPi / 2), Heading::kSouth);
  EXPECT_EQ(no_flip.heading_of(0.0), Heading::kEast);
  // A world map rotated by pi (origin yaw pi): world east is coarse west, world north coarse S.
  Registration rotated;
  rotated.affine << -2.5, 0.0, 10.0, 0.0, 2.5, 0.0;
  EXPECT_EQ(rotated.heading_of(0.0), Heading::kWest);
  EXPECT_EQ(rotated.heading_of(kPi / 2), Heading::kSouth);
  // Anisotropic scale changes which cardinal is nearest: 0.5 rad is nearer E in the world, but
  // squeezing x by 4 relative to y turns it to 65 deg on the map, nearer N.
  Registration squeezed;
  squeezed.affine << 0.5, 0.0, 0.0, 0.0, -2.0, 0.0;
  EXPECT_EQ(squeezed.heading_of(0.5), Heading::kNorth);
}

TEST_F(RegistrationFiles, MissingKeysAreNamed) {
  expect_read_error(write_text("a.reg.yaml", "world: w.yaml\ncoarse: c.png\n"), "'affine'");
  expect_read_error(write_text("b.reg.yaml", "coarse: c.png\naffine: [[1, 0, 0], [0, 1, 0]]\n"),
                    "'world'");
  expect_read_error(write_text("c.reg.yaml", "world: w.yaml\naffine: [[1, 0, 0], [0, 1, 0]]\n"),
                    "'coarse'");
  expect_read_error(write_text("d.reg.yaml",
                               "world: w.yaml\ncoarse: c.png\naffine: [[1, 0, 0], [0, 1, 0]]\n"
                               "warp: {x0_m: 0, y0_m: 0, cols: 1, rows: 1, dcol: [0], drow: [0]}\n"),
                    "'warp.step_m'");
}

TEST_F(RegistrationFiles, UnknownKeysAreNamed) {
  expect_read_error(write_text("u.reg.yaml", "world: w.yaml\ncoarse: c.png\n"
                                             "afine: [[1, 0, 0], [0, 1, 0]]\n"),
                    "'afine'");
}

TEST_F(RegistrationFiles, BadAffinesAreRejected) {
  const std::string head = "world: w.yaml\ncoarse: c.png\n";
  expect_read_error(write_text("2x2.reg.yaml", head + "affine: [[1, 0], [0, 1]]\n"), "'affine'");
  expect_read_error(write_text("3rows.reg.yaml", head + "affine: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\n"),
                    "'affine'");
  expect_read_error(write_text("flat.reg.yaml", head + "affine: [1, 0, 0, 0, 1, 0]\n"), "'affine'");
  expect_read_error(write_text("text.reg.yaml", head + "affine: [[1, x, 0], [0, 1, 0]]\n"),
                    "'affine[0][1]'");
  expect_read_error(write_text("nan.reg.yaml", head + "affine: [[1, 0, 0], [0, .nan, 0]]\n"),
                    "'affine[1][1]'");
  expect_read_error(write_text("inf.reg.yaml", head + "affine: [[1, 0, .inf], [0, 1, 0]]\n"),
                    "'affine[0][2]'");
  expect_read_error(write_text("singular.reg.yaml", head + "affine: [[1, 2, 5], [2, 4, 7]]\n"),
                    "singular");
}

TEST_F(RegistrationFiles, BadWarpsAreRejected) {
  const std::string head = "world: w.yaml\ncoarse: c.png\naffine: [[1, 0, 0], [0, 1, 0]]\n";
  expect_read_error(write_text("size.reg.yaml",
                               head + "warp: {x0_m: 0, y0_m: 0, step_m: 1, cols: 2, rows: 2, "
                                      "dcol: [0, 0, 0], drow: [0, 0, 0, 0]}\n"),
                    "'warp.dcol'");
  expect_read_error(write_text("size2.reg.yaml",
                               head + "warp: {x0_m: 0, y0_m: 0, step_m: 1, cols: 2, rows: 1, "
                                      "dcol: [0, 0], drow: [0, 0, 0]}\n"),
                    "'warp.drow'");
  expect_read_error(write_text("step.reg.yaml",
                               head + "warp: {x0_m: 0, y0_m: 0, step_m: 0, cols: 1, rows: 1, "
                                      "dcol: [0], drow: [0]}\n"),
                    "'warp.step_m'");
  expect_read_error(write_text("neg.reg.yaml",
                               head + "warp: {x0_m: 0, y0_m: 0, step_m: -2, cols: 1, rows: 1, "
                                      "dcol: [0], drow: [0]}\n"),
                    "'warp.step_m'");
  expect_read_error(write_text("cols.reg.yaml",
                               head + "warp: {x0_m: 0, y0_m: 0, step_m: 1, cols: 1.5, rows: 1, "
                                      "dcol: [0], drow: [0]}\n"),
                    "'warp.cols'");
}

TEST_F(RegistrationFiles, ParseErrorsAndMissingFilesNameTheFile) {
  expect_read_error(write_text("broken.reg.yaml", "world: w.yaml\naffine: [[1, 0, 0], [0, 1\n"),
                    "YAML");
  expect_read_error(write_text("list.reg.yaml", "- 1\n- 2\n"), "expected a YAML map");
  expect_read_error(dir_ / "nowhere.reg.yaml", "no such file");
}

TEST_F(RegistrationFiles, WriterRefusesWhatTheReaderWouldRejectAndLeavesNothing) {
  Registration reg = sample_registration(dir_);
  reg.affine << 1, 2, 0, 2, 4, 0;
  const fs::path file = dir_ / "bad.reg.yaml";
  EXPECT_THROW(write_registration(reg, file), MapIoError);
  reg = sample_registration(dir_);
  reg.warp = sample_warp();
  reg.warp.drow.pop_back();
  EXPECT_THROW(write_registration(reg, file), MapIoError);
  EXPECT_TRUE(fs::is_empty(dir_));
  EXPECT_THROW(write_registration(sample_registration(dir_), dir_ / "no_such_dir" / "r.reg.yaml"),
               MapIoError);
}

}  // namespace
}  // namespace cmn

#include "estimators/map_io/sketch.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <random>
#include <stdexcept>
#include <vector>

#include "estimators/map_io/derive.hpp"
#include "estimators/map_io/registration.hpp"
#include "tests/support/temp_dir.hpp"

namespace cmn {
namespace {

namespace fs = std::filesystem;

const WorldMap& house() {
  static const WorldMap world =
      load_world_map(fs::path(CMN_SOURCE_DIR) / "configs/maps/aws_small_house.yaml");
  return world;
}

WorldMap make_world(int width, int height, double resolution_m, Cell fill) {
  WorldMap w;
  w.meta.image = "hand_built.pgm";
  w.meta.resolution_m = resolution_m;
  w.width = width;
  w.height = height;
  w.cells.assign(static_cast<std::size_t>(width) * static_cast<std::size_t>(height), fill);
  return w;
}

void fill_px(WorldMap& w, int r0, int c0, int r1, int c1, Cell v) {  // inclusive box
  for (int r = r0; r <= r1; ++r)
    for (int c = c0; c <= c1; ++c)
      w.cells[static_cast<std::size_t>(r) * static_cast<std::size_t>(w.width) + static_cast<std::size_t>(c)] = v;
}

// A 10 m x 10 m room at 0.05 m/px: 4-px walls, a 10 x 10 px box (0.25 m²) of furniture inside and
// an unknown margin outside.
WorldMap room_with_box() {
  WorldMap w = make_world(220, 220, 0.05, Cell::kUnknown);
  fill_px(w, 10, 10, 209, 209, Cell::kOccupied);
  fill_px(w, 14, 14, 205, 205, Cell::kFree);
  fill_px(w, 100, 100, 109, 109, Cell::kOccupied);
  return w;
}

// The centres of the pixels of the largest 8-connected component of occupied pixels (the
// building's walls; specks and furniture are left out), n of them at random.
std::vector<Eigen::Vector2d> wall_pixel_centres(const WorldMap& w, std::size_t n, std::uint64_t seed) {
  std::vector<int> label(w.cells.size(), -1);
  std::vector<std::vector<std::size_t>> comps;
  for (std::size_t start = 0; start < w.cells.size(); ++start) {
    if (w.cells[start] != Cell::kOccupied || label[start] >= 0) continue;
    std::vector<std::size_t> comp{start};
    label[start] = static_cast<int>(comps.size());
    for (std::size_t q = 0; q < comp.size(); ++q) {
      const int r = static_cast<int>(comp[q] / static_cast<std::size_t>(w.width));
      const int c = static_cast<int>(comp[q] % static_cast<std::size_t>(w.width));
      for (int dr = -1; dr <= 1; ++dr) {
        for (int dc = -1; dc <= 1; ++dc) {
          if (r + dr < 0 || r + dr >= w.height || c + dc < 0 || c + dc >= w.width) continue;
          const std::size_t m = static_cast<std::size_t>(r + dr) * static_cast<std::size_t>(w.width) +
                                static_cast<std::size_t>(c + dc);
          if (w.cells[m] != Cell::kOccupied || label[m] >= 0) continue;
          label[m] = label[start];
          comp.push_back(m);
        }
      }
    }
    comps.push_back(std::move(comp));
  }
  const auto largest = std::max_element(comps.begin(), comps.end(),
                                        [](const auto& a, const auto& b) { return a.size() < b.size(); });
  std::vector<Eigen::Vector2d> all;
  for (const std::size_t i : *largest) {
    const auto r = static_cast<double>(i / static_cast<std::size_t>(w.width));
    const auto c = static_cast<double>(i % static_cast<std::size_t>(w.width));
    all.push_back(w.world_of({c + 0.5, r + 0.5}));
  }
  std::mt19937_64 rng(seed);
  std::shuffle(all.begin(), all.end(), rng);
  all.resize(std::min(n, all.size()));
  return all;
}

double hit_rate(const Registration& reg, const CoarseMap& map, const std::vector<Eigen::Vector2d>& points) {
  std::size_t hits = 0;
  for (const Eigen::Vector2d& x : points) {
    const CellIndex c = reg.cell_of(x);
    if (map.in_bounds(c) && map.at(c) == Cell::kOccupied) ++hits;
  }
  return static_cast<double>(hits) / static_cast<double>(points.size());
}

std::size_t cells_differing(const CoarseMap& a, const CoarseMap& b) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.cells().size(); ++i) n += a.cells()[i] != b.cells()[i] ? 1 : 0;
  return n;
}

TEST(SketchTest, ZeroDistortionEqualsDerive) {
  for (const double cell : {0.4, 0.3}) {
    SketchParams sp;
    sp.cell_size_m = cell;
    const Sketch s = make_sketch(house(), sp);
    DeriveParams dp;
    dp.cell_size_m = cell;
    const DerivedMap d = derive_coarse_map(house(), dp);
    EXPECT_EQ(s.map.cells(), d.map.cells()) << cell;
    EXPECT_EQ(s.map.rows(), d.map.rows());
    EXPECT_EQ(s.affine, d.affine);
    EXPECT_TRUE(s.warp.empty());
    EXPECT_FALSE(s.map.metadata().nominal_cell_size_m.has_value());  // a sketch has no known scale
    EXPECT_NE(s.map.metadata().processing.find("sketch seed=1 cell_size_m=" + std::string(cell == 0.4 ? "0.4" : "0.3")),
              std::string::npos);
  }
  SketchParams sp;
  sp.record_nominal_cell_size = true;
  EXPECT_EQ(make_sketch(house(), sp).map.metadata().nominal_cell_size_m, 0.4);
}

// The sampled renderer (taken by any geometric distortion) agrees with derive's exact area
// averaging when the distortion is negligible.
TEST(SketchTest, SampledRenderingMatchesDeriveWithoutDistortion) {
  SketchParams sp;
  sp.stretch_x = 1e-9;
  const Sketch s = make_sketch(house(), sp);
  const DerivedMap d = derive_coarse_map(house(), DeriveParams{});
  ASSERT_EQ(s.map.rows(), d.map.rows());
  ASSERT_EQ(s.map.cols(), d.map.cols());
  EXPECT_LE(cells_differing(s.map, d.map), s.map.cells().size() / 200);
  EXPECT_TRUE(s.affine.isApprox(d.affine, 1e-6));
}

TEST(SketchTest, StretchAndRotationGiveTheExpectedAffine) {
  SketchParams sp;
  sp.stretch_x = 0.2;
  sp.stretch_y = -0.1;
  Sketch s = make_sketch(house(), sp);
  // 0.4 m cells: 2.5 cells per metre, times (1 + s); y flipped.
  EXPECT_NEAR(s.affine(0, 0), 3.0, 1e-12);
  EXPECT_NEAR(s.affine(0, 1), 0.0, 1e-12);
  EXPECT_NEAR(s.affine(1, 0), 0.0, 1e-12);
  EXPECT_NEAR(s.affine(1, 1), -2.25, 1e-12);
  std::array<double, 2> mpc = metres_per_cell(sketch_registration(s));
  EXPECT_NEAR(mpc[0], 0.4 / 1.2, 1e-12);
  EXPECT_NEAR(mpc[1], 0.4 / 0.9, 1e-12);
  const DerivedMap d = derive_coarse_map(house(), DeriveParams{});
  EXPECT_NEAR(s.map.cols(), d.map.cols() * 1.2, 2.0);
  EXPECT_NEAR(s.map.rows(), d.map.rows() * 0.9, 2.0);

  sp = SketchParams{};
  sp.rotation_deg = 2.0;
  s = make_sketch(house(), sp);
  const double t = 2.0 * std::numbers::pi / 180.0;
  EXPECT_NEAR(s.affine(0, 0), 2.5 * std::cos(t), 1e-12);
  EXPECT_NEAR(s.affine(0, 1), -2.5 * std::sin(t), 1e-12);
  EXPECT_NEAR(s.affine(1, 0), -2.5 * std::sin(t), 1e-12);
  EXPECT_NEAR(s.affine(1, 1), -2.5 * std::cos(t), 1e-12);
  mpc = metres_per_cell(sketch_registration(s));
  EXPECT_NEAR(mpc[0], 0.4, 1e-12);
  EXPECT_NEAR(mpc[1], 0.4, 1e-12);
  // Counter-clockwise as displayed: world east (+x) points a little up the map (row decreasing).
  const Eigen::Vector2d east = s.affine.leftCols<2>() * Eigen::Vector2d(1.0, 0.0);
  EXPECT_GT(east.x(), 0.0);
  EXPECT_LT(east.y(), 0.0);

  sp = SketchParams{};
  sp.random_stretch = 0.2;
  sp.random_rotation_deg = 2.0;
  s = make_sketch(house(), sp);
  EXPECT_LE(std::abs(s.draws.stretch_x), 0.2);
  EXPECT_LE(std::abs(s.draws.stretch_y), 0.2);
  EXPECT_LE(std::abs(s.draws.rotation_deg), 2.0);
  EXPECT_NE(s.draws.stretch_x, 0.0);
  mpc = metres_per_cell(sketch_registration(s));
  EXPECT_NEAR(mpc[0], 0.4 / (1.0 + s.draws.stretch_x), 1e-12);
  EXPECT_NEAR(mpc[1], 0.4 / (1.0 + s.draws.stretch_y), 1e-12);
}

TEST(SketchTest, MetresPerCellOfAPlainAffine) {
  Registration reg;
  reg.affine << 2.0, 0.0, 5.0, 0.0, -4.0, 1.0;
  const std::array<double, 2> mpc = metres_per_cell(reg);
  EXPECT_DOUBLE_EQ(mpc[0], 0.5);
  EXPECT_DOUBLE_EQ(mpc[1], 0.25);
}

// The registration (affine + warp grid) says where the world's walls are on the rendered sketch;
// the same registration without its warp, or shifted by a cell, does much worse.
TEST(SketchTest, WarpedRegistrationPutsWallsOnOccupiedCells) {
  SketchParams sp;
  sp.seed = 7;
  sp.random_stretch = 0.2;
  sp.random_rotation_deg = 2.0;
  sp.warp_cells = 1.0;
  sp.warp_length_m = 3.0;
  const Sketch s = make_sketch(house(), sp);
  ASSERT_FALSE(s.warp.empty());
  const Registration reg = sketch_registration(s);
  const std::vector<Eigen::Vector2d> walls = wall_pixel_centres(house(), 4000, 3);
  const double good = hit_rate(reg, s.map, walls);
  EXPECT_GE(good, 0.95);

  Registration no_warp = reg;
  no_warp.warp = RegistrationWarp{};
  Registration shifted = reg;
  shifted.affine(0, 2) += 1.0;
  shifted.affine(1, 2) += 1.0;
  const double bad_no_warp = hit_rate(no_warp, s.map, walls);
  const double bad_shifted = hit_rate(shifted, s.map, walls);
  EXPECT_LT(bad_no_warp, good - 0.1) << good;
  EXPECT_LT(bad_shifted, good - 0.2) << good;
  // The warp really is as large as asked, and no larger.
  double largest = 0.0;
  for (std::size_t i = 0; i < s.warp.dcol.size(); ++i)
    largest = std::max({largest, std::abs(s.warp.dcol[i]), std::abs(s.warp.drow[i])});
  EXPECT_LE(largest, 1.0);
  EXPECT_GT(largest, 0.4);
}

TEST(SketchTest, SameSeedSameSketchOtherSeedAnother) {
  SketchParams sp;
  sp.random_stretch = 0.2;
  sp.random_rotation_deg = 2.0;
  sp.warp_cells = 1.0;
  sp.drop_furniture = 0.5;
  sp.thick_walls = 0.3;
  sp.thin_walls = 0.3;
  sp.wrong_cells = 3;
  const Sketch a = make_sketch(house(), sp);
  const Sketch b = make_sketch(house(), sp);
  EXPECT_EQ(a.map, b.map);
  EXPECT_EQ(a.affine, b.affine);
  EXPECT_EQ(a.warp.dcol, b.warp.dcol);
  EXPECT_EQ(a.warp.drow, b.warp.drow);
  sp.seed = 2;
  const Sketch c = make_sketch(house(), sp);
  EXPECT_NE(a.affine, c.affine);
  EXPECT_NE(a.warp.dcol, c.warp.dcol);
  EXPECT_NE(a.map.cells(), c.map.cells());
}

TEST(SketchTest, FurnitureRemovalDropsSmallBlobsButNotTheOuterWalls) {
  SketchParams sp;
  sp.cell_size_m = 0.25;  // 5 px cells: the box covers whole cells
  const WorldMap world = room_with_box();
  const Sketch kept = make_sketch(world, sp);
  sp.drop_furniture = 1.0;
  const Sketch dropped = make_sketch(world, sp);
  EXPECT_EQ(kept.draws.furniture_dropped, 0);
  EXPECT_EQ(dropped.draws.furniture_dropped, 1);
  // The box's cells become free, the walls stay.
  const CellIndex box = Registration{{}, {}, dropped.affine, {}}.cell_of(world.world_of({105.0, 105.0}));
  EXPECT_EQ(kept.map.at(box), Cell::kOccupied);
  EXPECT_EQ(dropped.map.at(box), Cell::kFree);
  EXPECT_EQ(kept.map.count(Cell::kOccupied) - dropped.map.count(Cell::kOccupied), 4u);  // 2 x 2 cells
  // A blob over the area threshold stays.
  sp.furniture_max_m2 = 0.2;
  EXPECT_EQ(make_sketch(world, sp).draws.furniture_dropped, 0);

  // The real house: every outer wall pixel still lands on an occupied cell.
  SketchParams hp;
  hp.drop_furniture = 1.0;
  const Sketch h = make_sketch(house(), hp);
  const Sketch h0 = make_sketch(house(), SketchParams{});
  EXPECT_GT(h.draws.furniture_dropped, 0);
  EXPECT_LT(h.map.count(Cell::kOccupied), h0.map.count(Cell::kOccupied));
  EXPECT_EQ(h.map.rows(), h0.map.rows());
  EXPECT_EQ(h.map.cols(), h0.map.cols());
  for (std::size_t i = 0; i < h.map.cells().size(); ++i) {
    if (h.map.cells()[i] == Cell::kOccupied) {
      EXPECT_EQ(h0.map.cells()[i], Cell::kOccupied);  // nothing added
    }
  }
}

TEST(SketchTest, WrongCellsFlipsExactlyN) {
  for (const int n : {1, 3, 25}) {
    SketchParams sp;
    sp.wrong_cells = n;
    const Sketch s = make_sketch(house(), sp);
    const Sketch plain = make_sketch(house(), SketchParams{});
    EXPECT_EQ(cells_differing(s.map, plain.map), static_cast<std::size_t>(n));
    EXPECT_EQ(s.draws.cells_flipped, n);
    for (int r = 0; r < s.map.rows(); ++r) {
      for (int c = 0; c < s.map.cols(); ++c) {
        if (r == 0 || c == 0 || r == s.map.rows() - 1 || c == s.map.cols() - 1) {
          EXPECT_EQ(s.map.at({r, c}), plain.map.at({r, c}));  // the border is never touched
        }
      }
    }
  }
  // A map with one free cell off the border keeps it.
  WorldMap tiny = make_world(20, 20, 0.1, Cell::kOccupied);
  fill_px(tiny, 8, 8, 11, 11, Cell::kFree);
  SketchParams sp;
  sp.wrong_cells = 5;
  const Sketch s = make_sketch(tiny, sp);
  EXPECT_GE(s.map.count(Cell::kFree), 1u);
  sp.wrong_cells = 1000;
  EXPECT_THROW(make_sketch(tiny, sp), std::invalid_argument);
}

TEST(SketchTest, ThickWallsGrowThinWallsShrinkButStay) {
  SketchParams sp;
  sp.cell_size_m = 0.1;  // 2 px cells: the 4 px walls are 2 cells thick
  const WorldMap world = room_with_box();
  const Sketch plain = make_sketch(world, sp);
  sp.thick_walls = 1.0;
  const Sketch thick = make_sketch(world, sp);
  EXPECT_GT(thick.draws.strokes_thickened, 0);
  EXPECT_GT(thick.map.count(Cell::kOccupied), plain.map.count(Cell::kOccupied));
  for (std::size_t i = 0; i < plain.map.cells().size(); ++i) {
    if (plain.map.cells()[i] == Cell::kOccupied) {
      EXPECT_EQ(thick.map.cells()[i], Cell::kOccupied);
    }
  }
  sp.thick_walls = 0.0;
  sp.thin_walls = 1.0;
  const Sketch thin = make_sketch(world, sp);
  EXPECT_GT(thin.draws.strokes_thinned, 0);
  EXPECT_LT(thin.map.count(Cell::kOccupied), plain.map.count(Cell::kOccupied));
  // Still one closed room: the walls thinned but did not open.
  EXPECT_EQ(free_components(thin.map).count(), free_components(plain.map).count());
  const Registration reg{{}, {}, thin.affine, {}};
  for (const double y : {1.0, 5.0, 9.0}) {
    // Across the left wall (x 0.5..0.7 m, inside the border cell) one cell stays occupied.
    bool wall = false;
    for (double x = 0.525; x < 0.7; x += 0.05) wall = wall || thin.map.at(reg.cell_of({x, y})) == Cell::kOccupied;
    EXPECT_TRUE(wall) << y;
  }
}

TEST(SketchTest, RegistrationReadsBackTheSame) {
  SketchParams sp;
  sp.random_stretch = 0.2;
  sp.warp_cells = 1.0;
  const Sketch s = make_sketch(house(), sp);
  cmn::testing::TempDir tmp("sketch_test");
  Registration reg = sketch_registration(s);
  reg.world = fs::path(CMN_SOURCE_DIR) / "configs/maps/aws_small_house.yaml";
  reg.coarse = tmp / "house.cmap";
  write_registration(reg, tmp / "house.reg.yaml");
  const Registration back = read_registration(tmp / "house.reg.yaml");
  EXPECT_EQ(back.affine, reg.affine);
  EXPECT_EQ(back.warp.cols, reg.warp.cols);
  EXPECT_EQ(back.warp.rows, reg.warp.rows);
  EXPECT_EQ(back.warp.step_m, reg.warp.step_m);
  EXPECT_EQ(back.warp.x0_m, reg.warp.x0_m);
  EXPECT_EQ(back.warp.dcol, reg.warp.dcol);
  EXPECT_EQ(back.warp.drow, reg.warp.drow);
  for (const Eigen::Vector2d& x : wall_pixel_centres(house(), 200, 5)) EXPECT_EQ(back.cell_of(x), reg.cell_of(x));
}

TEST(SketchTest, BadParamsThrow) {
  const auto bad = [](auto edit) {
    SketchParams sp;
    edit(sp);
    EXPECT_THROW(make_sketch(house(), sp), std::invalid_argument);
  };
  bad([](SketchParams& p) { p.cell_size_m = 0.0; });
  bad([](SketchParams& p) { p.stretch_x = 0.6; });
  bad([](SketchParams& p) { p.stretch_y = -0.51; });
  bad([](SketchParams& p) { p.random_stretch = 0.3; });
  bad([](SketchParams& p) { p.rotation_deg = 4.0; });
  bad([](SketchParams& p) { p.warp_cells = -1.0; });
  bad([](SketchParams& p) { p.warp_length_m = 0.0; });
  bad([](SketchParams& p) { p.drop_furniture = 1.5; });
  bad([](SketchParams& p) { p.thick_walls = 0.6; p.thin_walls = 0.6; });
  bad([](SketchParams& p) { p.wrong_cells = -1; });
  bad([](SketchParams& p) { p.warp_cells = 2.0; p.warp_length_m = 0.5; });  // would fold the map
}

}  // namespace
}  // namespace cmn

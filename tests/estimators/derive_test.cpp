#include "estimators/map_io/derive.hpp"

#include <gtest/gtest.h>

#include "tests/support/map_text.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace cmn {
namespace {

namespace fs = std::filesystem;

constexpr double kPi = std::numbers::pi;

WorldMap make_world(int width, int height, double resolution_m, Cell fill,
                    const Eigen::Vector3d& origin = Eigen::Vector3d::Zero()) {
  WorldMap w;
  w.meta.image = "hand_built.pgm";
  w.meta.resolution_m = resolution_m;
  w.meta.origin = origin;
  w.width = width;
  w.height = height;
  w.cells.assign(static_cast<std::size_t>(width) * static_cast<std::size_t>(height), fill);
  return w;
}

void set_px(WorldMap& w, int row, int col, Cell v) {
  w.cells[static_cast<std::size_t>(row) * static_cast<std::size_t>(w.width) +
          static_cast<std::size_t>(col)] = v;
}

// Fills the inclusive pixel box [c0, c1] x [r0, r1].
void fill_box(WorldMap& w, int r0, int c0, int r1, int c1, Cell v) {
  for (int r = r0; r <= r1; ++r)
    for (int c = c0; c <= c1; ++c) set_px(w, r, c, v);
}

// The outline of the inclusive box [c0, c1] x [r0, r1], one pixel thick.
void outline_box(WorldMap& w, int r0, int c0, int r1, int c1, Cell v) {
  for (int c = c0; c <= c1; ++c) {
    set_px(w, r0, c, v);
    set_px(w, r1, c, v);
  }
  for (int r = r0; r <= r1; ++r) {
    set_px(w, r, c0, v);
    set_px(w, r, c1, v);
  }
}

// A 40 x 30 px room at 0.05 m: unknown outside, 1-px walls at cols 4 / 35 and rows 3 / 26, free
// inside, with a 6 x 6 px table at cols 17..22, rows 10..15.
WorldMap room_world() {
  WorldMap w = make_world(40, 30, 0.05, Cell::kUnknown);
  fill_box(w, 3, 4, 26, 35, Cell::kFree);
  outline_box(w, 3, 4, 26, 35, Cell::kOccupied);
  fill_box(w, 10, 17, 15, 22, Cell::kOccupied);
  return w;
}

// Reference area average, written the slow, obvious way: for every cell of the full grid, every
// pixel's overlap area with the cell's box, and whatever of the box lies outside the image.
std::vector<double> naive_means(const WorldMap& w, double k, int rows, int cols) {
  const auto overlap = [](double lo, double hi, double a, double b) {
    return std::max(0.0, std::min(hi, b) - std::max(lo, a));
  };
  std::vector<double> means;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const double x0 = c * k, x1 = (c + 1) * k, y0 = r * k, y1 = (r + 1) * k;
      double occupied_area = 0.0;
      for (int py = 0; py < w.height; ++py)
        for (int px = 0; px < w.width; ++px) {
          const double area = overlap(x0, x1, px, px + 1.0) * overlap(y0, y1, py, py + 1.0);
          if (w.at(py, px) != Cell::kFree) occupied_area += area;
        }
      const double inside_area = overlap(x0, x1, 0.0, w.width) * overlap(y0, y1, 0.0, w.height);
      means.push_back((occupied_area + (k * k - inside_area)) / (k * k));
    }
  }
  return means;
}

// Checks derive (uncropped) against the naive reference: same grid size and the same class for
// every cell whose reference mean is not within rounding of the threshold.
void expect_matches_reference(const WorldMap& w, const DeriveParams& params) {
  const DerivedMap d = derive_coarse_map(w, params);
  const double k = params.cell_size_m / w.meta.resolution_m;
  const int rows = static_cast<int>(std::ceil(w.height / k - 1e-9));
  const int cols = static_cast<int>(std::ceil(w.width / k - 1e-9));
  ASSERT_EQ(d.map.rows(), rows);
  ASSERT_EQ(d.map.cols(), cols);
  const std::vector<double> means = naive_means(w, k, rows, cols);
  int compared = 0;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const double mean = means[static_cast<std::size_t>(r * cols + c)];
      if (std::abs(mean - params.occupied_fraction) < 1e-7) continue;
      const Cell expected = mean >= params.occupied_fraction ? Cell::kOccupied : Cell::kFree;
      EXPECT_EQ(d.map.at({r, c}), expected)
          << "cell (" << r << ", " << c << ") mean " << mean << " k " << k;
      ++compared;
    }
  EXPECT_GT(compared, rows * cols / 2);
}

using cmn::testing::from_rows;

Registration registration_of(const DerivedMap& d) {
  Registration reg;
  reg.affine = d.affine;
  return reg;
}

TEST(DeriveArea, RoomAtAnIntegerRatio) {
  const DerivedMap d = derive_coarse_map(room_world(), {.cell_size_m = 0.4});
  // k = 8: the walls fall in the border cells, which also hold unknown; the table covers 36/64 of
  // cell (1, 2).
  const CoarseMap expected = from_rows({
      "#####",
      "#.#.#",
      "#...#",
      "#####",
  });
  EXPECT_EQ(d.map.cells(), expected.cells());
  EXPECT_EQ(d.map.rows(), 4);
  EXPECT_EQ(d.map.cols(), 5);
  expect_matches_reference(room_world(), {.cell_size_m = 0.4, .crop_to_known = false});
}

TEST(DeriveArea, RoomAtANonIntegerRatioMatchesTheReference) {
  expect_matches_reference(room_world(), {.cell_size_m = 0.37, .crop_to_known = false});
  expect_matches_reference(room_world(), {.cell_size_m = 0.13, .crop_to_known = false});
}

TEST(DeriveArea, RandomWorldsMatchTheReference) {
  std::mt19937 rng(12345);
  std::uniform_int_distribution<int> side(12, 45);
  std::uniform_real_distribution<double> ratio(1.1, 9.7);
  std::uniform_real_distribution<double> fraction(0.05, 0.6);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int trial = 0; trial < 25; ++trial) {
    WorldMap w = make_world(side(rng), side(rng), 0.05, Cell::kFree);
    for (Cell& cell : w.cells) {
      const double u = unit(rng);
      cell = u < 0.04 ? Cell::kOccupied : u < 0.07 ? Cell::kUnknown : Cell::kFree;
    }
    DeriveParams params{.cell_size_m = ratio(rng) * 0.05, .occupied_fraction = fraction(rng),
                        .crop_to_known = false};
    SCOPED_TRACE("trial " + std::to_string(trial) + " k " + std::to_string(params.cell_size_m / 0.05));
    expect_matches_reference(w, params);
  }
}

TEST(DeriveArea, CellsSmallerThanAPixelMatchTheReference) {
  WorldMap w = make_world(9, 7, 0.05, Cell::kFree);
  set_px(w, 3, 4, Cell::kOccupied);
  set_px(w, 0, 8, Cell::kUnknown);
  expect_matches_reference(w, {.cell_size_m = 0.03, .occupied_fraction = 0.5, .crop_to_known = false});
}

TEST(DeriveArea, ThinWallsKeepARoomClosedAtTheDefaultFraction) {
  // A closed 1-px outline in an open, known world, shifted through every offset within a cell:
  // the inside must never join the outside.
  for (int offset = 0; offset < 8; ++offset) {
    WorldMap w = make_world(96, 80, 0.05, Cell::kFree);
    outline_box(w, 20 + offset, 17 + offset, 55 + offset, 66 + offset, Cell::kOccupied);
    const DerivedMap d = derive_coarse_map(w, {.cell_size_m = 0.4, .crop_to_known = false});
    const Registration reg = registration_of(d);
    const CellIndex inside = reg.cell_of(w.world_of({40.0 + offset, 40.0 + offset}));
    const CellIndex outside = reg.cell_of(w.world_of({4.0, 4.0}));
    ASSERT_TRUE(d.map.is_free(inside)) << "offset " << offset;
    ASSERT_TRUE(d.map.is_free(outside)) << "offset " << offset;
    const FreeComponents comps = free_components(d.map);
    EXPECT_NE(comps.label[d.map.index(inside)], comps.label[d.map.index(outside)]) << "offset " << offset;
  }
}

TEST(DeriveGeometry, AffinePutsEveryWorldPointInTheCellHoldingItsPixel) {
  std::mt19937 rng(99);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double yaws[] = {0.0, kPi, 3.14, 0.7, -2.1, kPi / 2};
  for (const double yaw : yaws) {
    WorldMap w = make_world(53, 37, 0.05, Cell::kFree, {-3.7, 12.25, yaw});
    const DeriveParams params{.cell_size_m = 0.37, .crop_to_known = false};
    const DerivedMap d = derive_coarse_map(w, params);
    const Registration reg = registration_of(d);
    const double k = params.cell_size_m / w.meta.resolution_m;
    const double c = std::cos(yaw), s = std::sin(yaw);
    int checked = 0;
    for (int i = 0; i < 2000; ++i) {
      const double u = unit(rng) * w.width, v = unit(rng) * w.height;
      // Away from cell edges, where rounding may legitimately go either way.
      const double fu = u / k - std::floor(u / k), fv = v / k - std::floor(v / k);
      if (std::min({fu, 1 - fu, fv, 1 - fv}) < 1e-6) continue;
      // Pixel (u, v) to world, written out independently of the code under test.
      const double a_m = u * w.meta.resolution_m, b_m = (w.height - v) * w.meta.resolution_m;
      const Eigen::Vector2d xy(w.meta.origin.x() + c * a_m - s * b_m,
                               w.meta.origin.y() + s * a_m + c * b_m);
      const CellIndex expected{static_cast<int>(std::floor(v / k)), static_cast<int>(std::floor(u / k))};
      ASSERT_EQ(reg.cell_of(xy), expected) << "yaw " << yaw << " pixel (" << u << ", " << v << ")";
      // The world map's own pixel_of agrees with the affine.
      const Eigen::Vector2d px = w.pixel_of(xy);
      EXPECT_NEAR((d.affine.leftCols<2>() * xy + d.affine.col(2) - px / k).norm(), 0.0, 1e-9);
      ++checked;
    }
    EXPECT_GT(checked, 1900);
  }
}

TEST(DeriveGeometry, OriginYawPiTurnsTheMapAround) {
  // Like mit_stata_basement: the image's +col axis points to world -x and its top to world -y.
  WorldMap w = make_world(40, 32, 0.05, Cell::kFree, {25.9, 48.5, kPi});
  fill_box(w, 0, 0, 7, 7, Cell::kOccupied);  // the image's top-left cell
  const DerivedMap d = derive_coarse_map(w, {.cell_size_m = 0.4, .crop_to_known = false});
  EXPECT_EQ(d.map.at({0, 0}), Cell::kOccupied);
  EXPECT_EQ(d.map.count(Cell::kOccupied), 1u);
  const Registration reg = registration_of(d);
  // Pixel (4.5, 4.5) lies at origin + R(pi) * 0.05 * (4.5, 32 - 4.5).
  EXPECT_EQ(reg.cell_of({25.9 - 0.225, 48.5 - 1.375}), (CellIndex{0, 0}));
  // The lower-left corner of the image is the world origin; just inside it is the last row.
  EXPECT_EQ(reg.cell_of({25.9 - 0.01, 48.5 - 0.01}), (CellIndex{3, 0}));
  EXPECT_EQ(reg.cell_of({25.9 - 1.99, 48.5 - 1.59}), (CellIndex{0, 4}));
  EXPECT_EQ(reg.heading_of(0.0), Heading::kWest);
  EXPECT_EQ(reg.heading_of(kPi / 2), Heading::kSouth);
}

TEST(DeriveGeometry, UsualMapsFlipYSoWorldNorthIsCoarseNorth) {
  const DerivedMap d = derive_coarse_map(room_world(), {.cell_size_m = 0.4});
  const Registration reg = registration_of(d);
  EXPECT_EQ(reg.heading_of(kPi / 2), Heading::kNorth);
  EXPECT_EQ(reg.heading_of(0.0), Heading::kEast);
  EXPECT_DOUBLE_EQ(d.affine(0, 0), 2.5);
  EXPECT_DOUBLE_EQ(d.affine(1, 1), -2.5);
}

TEST(DeriveCrop, DropsUnknownBordersAndShiftsTheAffine) {
  // 100 x 80 px, known only in cols 30..69, rows 20..59. At k = 8 the known span touches cells
  // 3..8 across and 2..7 down; with one cell of margin the crop keeps cols 2..9 and rows 1..8.
  WorldMap w = make_world(100, 80, 0.05, Cell::kUnknown, {1.0, -2.0, 0.0});
  fill_box(w, 20, 30, 59, 69, Cell::kFree);
  outline_box(w, 20, 30, 59, 69, Cell::kOccupied);
  const DerivedMap full = derive_coarse_map(w, {.cell_size_m = 0.4, .crop_to_known = false});
  const DerivedMap crop = derive_coarse_map(w, {.cell_size_m = 0.4});
  ASSERT_EQ(full.map.rows(), 10);
  ASSERT_EQ(full.map.cols(), 13);
  ASSERT_EQ(crop.map.rows(), 8);
  ASSERT_EQ(crop.map.cols(), 8);
  for (int r = 0; r < crop.map.rows(); ++r)
    for (int c = 0; c < crop.map.cols(); ++c)
      EXPECT_EQ(crop.map.at({r, c}), full.map.at({r + 1, c + 2})) << r << ", " << c;
  EXPECT_EQ(crop.affine.leftCols<2>(), full.affine.leftCols<2>());
  EXPECT_DOUBLE_EQ(crop.affine(0, 2), full.affine(0, 2) - 2.0);
  EXPECT_DOUBLE_EQ(crop.affine(1, 2), full.affine(1, 2) - 1.0);
  const Eigen::Vector2d inside = w.world_of({50.0, 40.0});
  const CellIndex in_full = registration_of(full).cell_of(inside);
  EXPECT_EQ(registration_of(crop).cell_of(inside), (CellIndex{in_full.row - 1, in_full.col - 2}));
  EXPECT_TRUE(crop.map.is_free(registration_of(crop).cell_of(inside)));
}

TEST(DeriveCrop, KeepsCellsAtTheImageEdge) {
  // Known pixels reach the left and top edges: nothing to drop there, and no margin beyond them.
  WorldMap w = make_world(60, 50, 0.05, Cell::kUnknown);
  fill_box(w, 0, 0, 20, 20, Cell::kFree);
  const DerivedMap crop = derive_coarse_map(w, {.cell_size_m = 0.4});
  // Known span 0..20 covers cells 0..2; one more cell of margin each way gives 4 x 4.
  EXPECT_EQ(crop.map.rows(), 4);
  EXPECT_EQ(crop.map.cols(), 4);
  const DerivedMap full = derive_coarse_map(w, {.cell_size_m = 0.4, .crop_to_known = false});
  EXPECT_EQ(crop.affine, full.affine);
}

TEST(DeriveMetadata, RecordsCellSizeSourceAndParameters) {
  DeriveParams params{.cell_size_m = 0.37, .occupied_fraction = 0.25};
  const DerivedMap by_image = derive_coarse_map(room_world(), params);
  EXPECT_EQ(by_image.map.metadata().nominal_cell_size_m, 0.37);
  EXPECT_EQ(by_image.map.metadata().source, "hand_built.pgm");
  EXPECT_EQ(by_image.map.metadata().processing,
            "derive cell_size_m=0.37 occupied_fraction=0.25 crop_to_known=1");
  params.world_name = "room.yaml";
  EXPECT_EQ(derive_coarse_map(room_world(), params).map.metadata().source, "room.yaml");
}

TEST(DeriveErrors, RejectsBadParameters) {
  const WorldMap w = room_world();
  for (const double s : {0.0, -0.4, std::nan(""), std::numeric_limits<double>::infinity()}) {
    EXPECT_THROW(derive_coarse_map(w, {.cell_size_m = s}), std::invalid_argument) << s;
  }
  EXPECT_THROW(derive_coarse_map(w, {.occupied_fraction = 0.0}), std::invalid_argument);
  EXPECT_THROW(derive_coarse_map(w, {.occupied_fraction = 1.5}), std::invalid_argument);
  // 0.0004 m cells on 0.05 m pixels: 5000 x 3750 cells.
  try {
    derive_coarse_map(w, {.cell_size_m = 0.0004, .crop_to_known = false});
    ADD_FAILURE() << "an oversized result was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("4000"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(derive_coarse_map(w, {.cell_size_m = 0.001}));  // 2000 x 1500: allowed
}

TEST(DeriveErrors, RejectsResultsWithoutFreeCells) {
  EXPECT_THROW(derive_coarse_map(make_world(40, 30, 0.05, Cell::kOccupied), {}), std::invalid_argument);
  EXPECT_THROW(derive_coarse_map(make_world(40, 30, 0.05, Cell::kUnknown), {}), std::invalid_argument);
  EXPECT_THROW(derive_coarse_map(make_world(40, 30, 0.05, Cell::kUnknown), {.crop_to_known = false}),
               std::invalid_argument);
  // Free space narrower than a cell, with walls either side: every cell is >= 10% wall.
  WorldMap corridor = make_world(40, 30, 0.05, Cell::kOccupied);
  fill_box(corridor, 0, 0, 29, 2, Cell::kFree);
  EXPECT_THROW(derive_coarse_map(corridor, {}), std::invalid_argument);
  EXPECT_THROW(derive_coarse_map(WorldMap{}, {}), std::invalid_argument);
}

// ---- real maps ----

// Summed-area table of non-free pixels, to ask whether a pixel box is entirely free.
class NonFreeCounts {
 public:
  explicit NonFreeCounts(const WorldMap& w)
      : width_(w.width), height_(w.height),
        sums_(static_cast<std::size_t>((w.width + 1) * (w.height + 1)), 0) {
    for (int r = 0; r < height_; ++r)
      for (int c = 0; c < width_; ++c)
        sum(r + 1, c + 1) = sum(r, c + 1) + sum(r + 1, c) - sum(r, c) + (w.at(r, c) != Cell::kFree ? 1 : 0);
  }
  // True when every pixel within `radius` (Chebyshev) of (r, c) is inside the image and free.
  bool all_free_around(int r, int c, int radius) const {
    const int r0 = r - radius, c0 = c - radius, r1 = r + radius + 1, c1 = c + radius + 1;
    if (r0 < 0 || c0 < 0 || r1 > height_ || c1 > width_) return false;
    return sum(r1, c1) - sum(r0, c1) - sum(r1, c0) + sum(r0, c0) == 0;
  }

 private:
  // Non-free pixels in rows [0, r) x cols [0, c).
  long& sum(int r, int c) { return sums_[static_cast<std::size_t>(r * (width_ + 1) + c)]; }
  long sum(int r, int c) const { return sums_[static_cast<std::size_t>(r * (width_ + 1) + c)]; }
  int width_;
  int height_;
  std::vector<long> sums_;
};

struct RealMapNumbers {
  double free_fraction = 0.0;
  double largest_component_share = 0.0;
  int sampled = 0;                 // free pixels on a 3-px grid
  double in_free_cells = 0.0;      // share of them whose world point falls in a free cell
  int interior = 0;                // those with only free pixels within one cell side around them
  double interior_in_free = 0.0;   // share of interior ones in free cells: 1 if the affine is right
};

// Derives at 0.4 m and checks, through the world map's own pixel -> world conversion and the
// derived affine, where sampled free pixels land. `shift_cells` moves the affine, to show that the
// measure notices a wrong registration.
RealMapNumbers measure_real_map(const WorldMap& world, double occupied_fraction,
                                const Eigen::Vector2d& shift_cells = Eigen::Vector2d::Zero()) {
  const DerivedMap d = derive_coarse_map(world, {.cell_size_m = 0.4, .occupied_fraction = occupied_fraction});
  Registration reg = registration_of(d);
  reg.affine.col(2) += shift_cells;
  RealMapNumbers n;
  n.free_fraction = d.map.free_fraction();
  const FreeComponents comps = free_components(d.map);
  n.largest_component_share = static_cast<double>(comps.sizes[static_cast<std::size_t>(comps.largest())]) /
                              static_cast<double>(d.map.count(Cell::kFree));
  const NonFreeCounts non_free(world);
  const int radius = static_cast<int>(std::ceil(0.4 / world.meta.resolution_m));
  int in_free = 0, interior_in_free = 0;
  for (int r = 0; r < world.height; r += 3)
    for (int c = 0; c < world.width; c += 3) {
      if (world.at(r, c) != Cell::kFree) continue;
      const bool free_cell = d.map.is_free(reg.cell_of(world.world_of({c + 0.5, r + 0.5})));
      ++n.sampled;
      in_free += free_cell ? 1 : 0;
      if (!non_free.all_free_around(r, c, radius)) continue;
      ++n.interior;
      interior_in_free += free_cell ? 1 : 0;
    }
  n.in_free_cells = static_cast<double>(in_free) / std::max(n.sampled, 1);
  n.interior_in_free = static_cast<double>(interior_in_free) / std::max(n.interior, 1);
  return n;
}

void print_numbers(const std::string& name, double occupied_fraction, const RealMapNumbers& n) {
  std::cout << "[ derive ] " << name << " at 0.4 m, occupied_fraction " << occupied_fraction
            << ": free fraction " << n.free_fraction << ", largest free component "
            << n.largest_component_share << " of free cells; sampled free pixels in free cells "
            << n.in_free_cells << " of " << n.sampled << "; interior free pixels in free cells "
            << n.interior_in_free << " of " << n.interior << "\n";
}

void check_real_map(const std::string& folder, const std::string& yaml_name = "map.yaml") {
  const fs::path yaml = fs::path(CMN_SHARED_MAPS) / folder / yaml_name;
  if (!fs::exists(yaml)) GTEST_SKIP() << yaml << " is not available";
  const WorldMap world = load_world_map(yaml);
  const RealMapNumbers n = measure_real_map(world, 0.1);
  print_numbers(folder, 0.1, n);
  ::testing::Test::RecordProperty("free_fraction", std::to_string(n.free_fraction));
  ::testing::Test::RecordProperty("largest_component_share", std::to_string(n.largest_component_share));
  ::testing::Test::RecordProperty("free_pixels_in_free_cells", std::to_string(n.in_free_cells));
  ::testing::Test::RecordProperty("interior_free_pixels_in_free_cells", std::to_string(n.interior_in_free));
  EXPECT_GT(n.free_fraction, 0.15);
  EXPECT_LT(n.free_fraction, 0.9);
  EXPECT_GT(n.largest_component_share, 0.8);
  EXPECT_GT(n.sampled, 1000);
  EXPECT_GT(n.interior, 300);
  // A pixel with only free pixels within a cell side lies in a cell made of free pixels only, so
  // a right affine puts every one of them in a free cell.
  EXPECT_EQ(n.interior_in_free, 1.0);
  // At the default fraction, cells touching a wall are occupied, which costs the free pixels
  // near walls (about 16-21% on these maps); a lenient fraction keeps most of them.
  EXPECT_GE(n.in_free_cells, 0.75);
  const RealMapNumbers lenient = measure_real_map(world, 0.5);
  print_numbers(folder, 0.5, lenient);
  EXPECT_GE(lenient.in_free_cells, 0.9);
  // One cell off in either axis is noticed.
  for (const Eigen::Vector2d& shift : {Eigen::Vector2d(1, 0), Eigen::Vector2d(0, 1), Eigen::Vector2d(0, -1)}) {
    const RealMapNumbers off = measure_real_map(world, 0.1, shift);
    std::cout << "[ derive ] " << folder << " with the affine shifted by (" << shift.transpose()
              << ") cells: interior free pixels in free cells " << off.interior_in_free << "\n";
    EXPECT_LT(off.interior_in_free, 0.995) << "shift " << shift.transpose();
  }
}

TEST(DeriveRealMaps, AwsSmallHouse) { check_real_map("aws_small_house"); }
TEST(DeriveRealMaps, BrsuC069Lab) { check_real_map("brsu_c069_lab"); }
// Origin yaw 3.14: the image is turned (almost) half round in the world.
TEST(DeriveRealMaps, MitStataBasement) { check_real_map("mit_stata_basement", "stata_basement.yaml"); }

}  // namespace
}  // namespace cmn

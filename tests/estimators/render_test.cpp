#include "estimators/map_io/render.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <stdexcept>

#include "estimators/map_io/draw.hpp"
#include "estimators/map_io/image.hpp"

namespace cmn {
namespace {

CoarseMap random_map(int rows, int cols, unsigned seed) {
  CoarseMap m(rows, cols);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> kind(0, 2);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) m.set({r, c}, static_cast<Cell>(kind(rng)));
  return m;
}

int expected_grey(Cell v) { return v == Cell::kFree ? 255 : v == Cell::kOccupied ? 40 : 160; }

void expect_grey(const Canvas& image, PixelPoint p, int grey, const std::string& what) {
  ASSERT_TRUE(image.contains(p.x, p.y)) << what;
  const auto g = static_cast<std::uint8_t>(grey);
  EXPECT_EQ(image.at(p.x, p.y), (Rgb{g, g, g})) << what << " at (" << p.x << ", " << p.y << ")";
}

struct Box {
  int x = 0, y = 0, width = 0, height = 0;
};

// Pixels darker than the unknown grey inside `box`: only text is that dark outside the map.
int dark_pixels(const Canvas& image, Box box) {
  const int x0 = std::max(box.x, 0), y0 = std::max(box.y, 0);
  const int x1 = std::min(box.x + box.width, image.width), y1 = std::min(box.y + box.height, image.height);
  int n = 0;
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) n += image.at(x, y).r < 128 ? 1 : 0;
  return n;
}

TEST(RenderLayout, AutoCellSizeAimsAt800PixelsWithinLimits) {
  const PreviewParams bare{.cell_px = 0, .grid = true, .labels = false};
  EXPECT_EQ(preview_layout(CoarseMap(50, 100), bare).cell_px, 8);
  EXPECT_EQ(preview_layout(CoarseMap(50, 100), bare).width_px, 800);
  EXPECT_EQ(preview_layout(CoarseMap(50, 100), bare).height_px, 400);
  EXPECT_EQ(preview_layout(CoarseMap(30, 40), bare).cell_px, 20);
  EXPECT_EQ(preview_layout(CoarseMap(5, 5), bare).cell_px, 64);
  EXPECT_EQ(preview_layout(CoarseMap(10, 2000), bare).cell_px, 1);
  const PreviewLayout seven_by_three = preview_layout(CoarseMap(7, 3), {.cell_px = 5, .grid = true, .labels = false});
  EXPECT_EQ(seven_by_three.width_px, 15);
  EXPECT_EQ(seven_by_three.height_px, 35);
}

TEST(RenderLayout, RejectsWhatItCannotDraw) {
  EXPECT_THROW(preview_layout(CoarseMap(), {}), std::invalid_argument);
  EXPECT_THROW(render_preview(CoarseMap(), {}), std::invalid_argument);
  EXPECT_THROW(preview_layout(CoarseMap(3, 3), {.cell_px = -1}), std::invalid_argument);
  EXPECT_THROW(preview_layout(CoarseMap(3, 3), {.cell_px = 65}), std::invalid_argument);
  EXPECT_THROW(preview_layout(CoarseMap(1000, 10), {.cell_px = 64}), std::invalid_argument);
}

TEST(RenderCells, WithoutLabelsCellRCIsAtRowRTimesCellPx) {
  const CoarseMap map = random_map(9, 13, 1);
  const int cp = 7;
  const Canvas image = render_preview(map, {.cell_px = cp, .grid = true, .labels = false});
  ASSERT_EQ(image.width, 13 * cp);
  ASSERT_EQ(image.height, 9 * cp);
  ASSERT_EQ(image.rgb.size(), static_cast<std::size_t>(13 * cp * 9 * cp * 3));
  for (int r = 0; r < map.rows(); ++r)
    for (int c = 0; c < map.cols(); ++c) {
      expect_grey(image, {c * cp + cp / 2, r * cp + cp / 2}, expected_grey(map.at({r, c})),
                  "cell " + std::to_string(r) + "," + std::to_string(c));
      // The far corner of the cell too: no grid there, and nothing shifted by a pixel.
      expect_grey(image, {c * cp + cp - 1, r * cp + cp - 1}, expected_grey(map.at({r, c})), "corner");
    }
}

TEST(RenderCells, EveryCellCentreShowsItsColourInEveryLayout) {
  const CoarseMap map = random_map(23, 37, 2);
  for (const int cp : {0, 1, 3, 4, 9}) {
    for (const bool labels : {false, true}) {
      const PreviewParams params{.cell_px = cp, .grid = true, .labels = labels};
      const PreviewLayout layout = preview_layout(map, params);
      const Canvas image = render_preview(map, params);
      ASSERT_EQ(image.width, layout.width_px);
      ASSERT_EQ(image.height, layout.height_px);
      if (labels) {
        EXPECT_GT(layout.left_px, 0);
        EXPECT_GT(layout.top_px, 0);
      }
      for (int r = 0; r < map.rows(); ++r)
        for (int c = 0; c < map.cols(); ++c) {
          const PixelPoint origin = layout.cell_origin({r, c});
          const PixelPoint centre{origin.x + layout.cell_px / 2, origin.y + layout.cell_px / 2};
          EXPECT_EQ(layout.cell_centre({r, c}), centre);
          expect_grey(image, centre, expected_grey(map.at({r, c})),
                      "cell_px " + std::to_string(cp) + " labels " + std::to_string(labels));
        }
    }
  }
}

TEST(RenderGrid, LinesBetweenCellsOnlyFromFourPixels) {
  const CoarseMap map(4, 4, Cell::kFree);
  const Canvas grid8 = render_preview(map, {.cell_px = 8, .grid = true, .labels = false});
  expect_grey(grid8, {8, 4}, 200, "vertical line between cols 0 and 1");
  expect_grey(grid8, {4, 16}, 200, "horizontal line between rows 1 and 2");
  expect_grey(grid8, {0, 4}, 255, "no line on the map's outer edge");
  expect_grey(grid8, {9, 4}, 255, "a line is one pixel wide");
  const Canvas off = render_preview(map, {.cell_px = 8, .grid = false, .labels = false});
  expect_grey(off, {8, 4}, 255, "grid off");
  const Canvas small = render_preview(map, {.cell_px = 3, .grid = true, .labels = false});
  expect_grey(small, {3, 1}, 255, "cells under 4 px have no grid");
}

TEST(RenderLabels, NumbersEveryTenCellsInTheMargins) {
  const CoarseMap map(25, 25, Cell::kFree);
  const PreviewParams params{.cell_px = 20, .grid = true, .labels = true};
  const PreviewLayout layout = preview_layout(map, params);
  const Canvas image = render_preview(map, params);
  const auto col_band = [&](int c) {
    return Box{layout.cell_origin({0, c}).x, 0, layout.cell_px, layout.top_px - 1};
  };
  const auto row_band = [&](int r) {
    return Box{0, layout.cell_origin({r, 0}).y, layout.left_px - 1, layout.cell_px};
  };
  for (const int labelled : {0, 10, 20}) {
    EXPECT_GT(dark_pixels(image, col_band(labelled)), 0) << "col " << labelled;
    EXPECT_GT(dark_pixels(image, row_band(labelled)), 0) << "row " << labelled;
  }
  for (const int plain : {5, 15, 24}) {
    EXPECT_EQ(dark_pixels(image, col_band(plain)), 0) << "col " << plain;
    EXPECT_EQ(dark_pixels(image, row_band(plain)), 0) << "row " << plain;
  }
  const Canvas bare = render_preview(map, {.cell_px = 20, .grid = true, .labels = false});
  EXPECT_EQ(bare.width, 500);
  EXPECT_EQ(bare.height, 500);
  EXPECT_EQ(dark_pixels(bare, Box{0, 0, 500, 500}), 0);
}

TEST(RenderLabels, TinyCellsSpaceLabelsSoTheyDoNotOverlap) {
  // At 1 px per cell, "10" and "20" would overlap; labels thin out to a rounder spacing.
  const CoarseMap map(10, 400, Cell::kFree);
  const PreviewParams params{.cell_px = 1, .grid = true, .labels = true};
  const PreviewLayout layout = preview_layout(map, params);
  const Canvas image = render_preview(map, params);
  const Box top_margin{layout.left_px, 0, 400, layout.top_px - 1};
  // Dark columns in the top margin come in separate runs, one per label, with gaps of at least
  // kLabelGapPx (3) blank columns between them. Inside these labels (multiples of 20) the font
  // leaves at most 2 blank columns between glyphs ("1" then another digit).
  std::vector<int> run_widths;
  int blank = 0;
  for (int x = top_margin.x; x < top_margin.x + top_margin.width; ++x) {
    if (dark_pixels(image, Box{x, 0, 1, top_margin.height}) == 0) {
      ++blank;
      continue;
    }
    if (run_widths.empty() || blank >= 3) run_widths.push_back(1);
    else run_widths.back() += blank + 1;
    blank = 0;
  }
  EXPECT_GE(run_widths.size(), 4u);
  EXPECT_LT(run_widths.size(), 40u);
  // No run is wider than the widest label: labels that touched would make one run of two.
  const int widest = text_size("399").width;
  for (const int w : run_widths) EXPECT_LE(w, widest);
}

}  // namespace
}  // namespace cmn

// draw.hpp: the raster primitives, the colour map and the built-in font behind render_preview and
// cmnd's snapshot.

#include "estimators/map_io/draw.hpp"

#include <gtest/gtest.h>

#include <climits>
#include <cmath>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace cmn {
namespace {

constexpr Rgb kBlack{0, 0, 0}, kWhite{255, 255, 255}, kRed{255, 0, 0};

int count_colour(const Canvas& c, Rgb colour) {
  int n = 0;
  for (int y = 0; y < c.height; ++y)
    for (int x = 0; x < c.width; ++x) n += c.at(x, y) == colour ? 1 : 0;
  return n;
}

// How much of a white shape lies on a black canvas, in pixels (edge pixels count by coverage).
double coverage_sum(const Canvas& c) {
  double sum = 0.0;
  for (int y = 0; y < c.height; ++y)
    for (int x = 0; x < c.width; ++x) sum += c.at(x, y).r / 255.0;
  return sum;
}

struct Box {
  int x0 = INT_MAX, y0 = INT_MAX, x1 = INT_MIN, y1 = INT_MIN;  // inclusive; empty when x0 > x1
  bool empty() const { return x0 > x1; }
};

// The bounding box of the pixels that are not `background`.
Box marked_box(const Canvas& c, Rgb background) {
  Box b;
  for (int y = 0; y < c.height; ++y)
    for (int x = 0; x < c.width; ++x)
      if (!(c.at(x, y) == background)) {
        b.x0 = std::min(b.x0, x), b.y0 = std::min(b.y0, y), b.x1 = std::max(b.x1, x), b.y1 = std::max(b.y1, y);
      }
  return b;
}

TEST(DrawRect, FillClipsAtEveryEdgeAndIgnoresWhatIsOutside) {
  Canvas c(10, 8, kWhite);
  fill_rect(c, -3, -2, 6, 5, kRed);  // x -3..2, y -2..2
  EXPECT_EQ(count_colour(c, kRed), 3 * 3);
  EXPECT_EQ(c.at(2, 2), kRed);
  EXPECT_EQ(c.at(3, 2), kWhite);
  EXPECT_EQ(c.at(2, 3), kWhite);
  fill_rect(c, 8, 6, 100, 100, kBlack);  // runs off the bottom-right corner
  EXPECT_EQ(count_colour(c, kBlack), 2 * 2);
  EXPECT_EQ(c.at(9, 7), kBlack);

  Canvas untouched(10, 8, kWhite);
  fill_rect(untouched, 10, 0, 5, 5, kRed);
  fill_rect(untouched, 0, -5, 5, 5, kRed);
  fill_rect(untouched, 2, 2, 0, 5, kRed);
  fill_rect(untouched, 2, 2, -4, 5, kRed);
  fill_rect(untouched, INT_MAX - 1, INT_MAX - 1, INT_MAX, INT_MAX, kRed);
  fill_rect(untouched, INT_MIN, INT_MIN, 5, 5, kRed);
  EXPECT_EQ(count_colour(untouched, kWhite), 80);

  Canvas all(4, 3, kWhite);
  fill_rect(all, INT_MIN, INT_MIN, INT_MAX, INT_MAX, kRed);  // reaches -1: nothing inside
  EXPECT_EQ(count_colour(all, kRed), 0);
  fill_rect(all, -1000, -1000, INT_MAX, INT_MAX, kRed);
  EXPECT_EQ(count_colour(all, kRed), 12);
}

TEST(DrawRect, OutlineIsTheBoxsOutermostPixels) {
  Canvas c(10, 10, kWhite);
  draw_rect(c, 2, 3, 5, 4, kRed);  // x 2..6, y 3..6
  for (const auto& [x, y] : std::vector<std::pair<int, int>>{{2, 3}, {6, 3}, {2, 6}, {6, 6}, {4, 3}, {2, 5}})
    EXPECT_EQ(c.at(x, y), kRed) << x << "," << y;
  EXPECT_EQ(c.at(4, 4), kWhite);
  EXPECT_EQ(c.at(7, 3), kWhite);
  EXPECT_EQ(count_colour(c, kRed), 2 * 5 + 2 * (4 - 2));

  Canvas clipped(10, 10, kWhite);
  draw_rect(clipped, -1, -1, 12, 12, kRed);  // every side just outside
  EXPECT_EQ(count_colour(clipped, kRed), 0);
  draw_rect(clipped, 0, 0, 10, 10, kRed);  // every side on the edge
  EXPECT_EQ(count_colour(clipped, kRed), 36);
}

TEST(DrawLine, HorizontalAndVerticalIncludeBothEndsInEitherOrder) {
  Canvas c(10, 10, kWhite);
  draw_hline(c, 7, 2, 4, kRed);
  EXPECT_EQ(c.at(2, 4), kRed);
  EXPECT_EQ(c.at(7, 4), kRed);
  EXPECT_EQ(c.at(1, 4), kWhite);
  EXPECT_EQ(c.at(8, 4), kWhite);
  EXPECT_EQ(count_colour(c, kRed), 6);
  draw_vline(c, 0, -5, 100, kBlack);
  EXPECT_EQ(count_colour(c, kBlack), 10);
  draw_hline(c, INT_MIN, INT_MAX, 9, kBlack);
  EXPECT_EQ(count_colour(c, kBlack), 19);
  draw_hline(c, 0, 9, 10, kRed);  // the row below the canvas
  draw_vline(c, -1, 0, 9, kRed);
  EXPECT_EQ(count_colour(c, kRed), 6);
}

TEST(DrawLine, BresenhamMarksBothEndsAndOnePixelPerStepInEveryOctant) {
  const int cx = 20, cy = 20;
  for (const auto& [dx, dy] : std::vector<std::pair<int, int>>{
           {13, 5}, {5, 13}, {-5, 13}, {-13, 5}, {-13, -5}, {-5, -13}, {5, -13}, {13, -5}, {9, 9}, {0, 7}, {-7, 0}}) {
    Canvas c(41, 41, kWhite);
    draw_line(c, cx, cy, cx + dx, cy + dy, kRed);
    EXPECT_EQ(c.at(cx, cy), kRed) << dx << "," << dy;
    EXPECT_EQ(c.at(cx + dx, cy + dy), kRed) << dx << "," << dy;
    EXPECT_EQ(count_colour(c, kRed), std::max(std::abs(dx), std::abs(dy)) + 1) << dx << "," << dy;
    // 8-connected: every marked pixel but the ends has a marked neighbour on either side along
    // the major axis.
    const bool x_major = std::abs(dx) >= std::abs(dy);
    for (int y = 0; y < c.height; ++y)
      for (int x = 0; x < c.width; ++x) {
        if (!(c.at(x, y) == kRed) || (x == cx && y == cy) || (x == cx + dx && y == cy + dy)) continue;
        int neighbours = 0;
        for (int k = -1; k <= 1; ++k)
          for (const int side : {-1, 1})
            neighbours += x_major ? (c.contains(x + side, y + k) && c.at(x + side, y + k) == kRed)
                                  : (c.contains(x + k, y + side) && c.at(x + k, y + side) == kRed);
        EXPECT_EQ(neighbours, 2) << dx << "," << dy << " at " << x << "," << y;
      }
  }
  Canvas dot(3, 3, kWhite);
  draw_line(dot, 1, 1, 1, 1, kRed);
  EXPECT_EQ(count_colour(dot, kRed), 1);
}

TEST(DrawLine, ClipsLinesThatCrossOrMissTheCanvas) {
  Canvas c(10, 10, kWhite);
  draw_line(c, -50, 5, 50, 5, kRed);
  EXPECT_EQ(count_colour(c, kRed), 10);
  Canvas diagonal(10, 10, kWhite);
  draw_line(diagonal, -1000000000, -1000000000, 1000000000, 1000000000, kRed);  // quick: only the visible steps
  EXPECT_EQ(count_colour(diagonal, kRed), 10);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(diagonal.at(i, i), kRed) << i;
  Canvas extremes(10, 10, kWhite);
  draw_line(extremes, INT_MIN, INT_MIN, INT_MAX, INT_MAX, kRed);
  draw_line(extremes, INT_MAX, INT_MIN, INT_MIN, INT_MAX, kRed);
  EXPECT_LE(count_colour(extremes, kRed), 20);
  Canvas missed(10, 10, kWhite);
  draw_line(missed, -5, -1, 20, -1, kRed);
  draw_line(missed, 10, 0, 10, 9, kRed);
  draw_line(missed, -10, 5, -1, 12, kRed);
  EXPECT_EQ(count_colour(missed, kRed), 0);
}

TEST(DrawDisc, CoverageIsPiRSquaredAndTheEdgeIsSmooth) {
  for (const int r : {3, 10, 25}) {
    Canvas c(2 * r + 9, 2 * r + 9, kBlack);
    const int centre = r + 4;
    fill_disc(c, centre, centre, r, kWhite);
    const double area = std::numbers::pi * r * r;
    EXPECT_NEAR(coverage_sum(c), area, 0.01 * area + 0.5) << r;
    EXPECT_EQ(c.at(centre, centre), kWhite);
    EXPECT_EQ(c.at(centre + r - 1, centre), kWhite);
    EXPECT_EQ(c.at(centre + r + 1, centre), kBlack);
    EXPECT_EQ(c.at(centre, centre - r - 1), kBlack);
    // The edge blends: pixels between the colours exist around the rim.
    int partial = 0;
    for (int y = 0; y < c.height; ++y)
      for (int x = 0; x < c.width; ++x) partial += c.at(x, y).r > 0 && c.at(x, y).r < 255 ? 1 : 0;
    EXPECT_GT(partial, 4 * r) << r;
  }
}

TEST(DrawDisc, ClipsAtTheCornerAndOutside) {
  Canvas c(30, 30, kBlack);
  fill_disc(c, 0, 0, 10, kWhite);  // a quarter inside, plus the half-pixel strips along both axes
  const double quarter = std::numbers::pi * 100 / 4;
  EXPECT_GT(coverage_sum(c), quarter);
  EXPECT_LT(coverage_sum(c), quarter + 2 * 10 + 1);
  Canvas none(30, 30, kBlack);
  fill_disc(none, -12, 15, 10, kWhite);
  fill_disc(none, 15, 45, 10, kWhite);
  fill_disc(none, INT_MAX, INT_MIN, 1000, kWhite);
  fill_disc(none, 15, 15, -1, kWhite);
  EXPECT_EQ(coverage_sum(none), 0.0);
}

TEST(DrawCircle, RingCoverageIsItsLengthTimesItsWidthAndLeavesTheInside) {
  Canvas c(41, 41, kBlack);
  draw_circle(c, 20, 20, 12, kWhite);
  EXPECT_NEAR(coverage_sum(c), 2 * std::numbers::pi * 12, 0.05 * 2 * std::numbers::pi * 12);
  EXPECT_EQ(c.at(20, 20), kBlack);
  EXPECT_EQ(c.at(20 + 12, 20), kWhite);
  EXPECT_EQ(c.at(20, 20 - 12), kWhite);
  Canvas thick(41, 41, kBlack);
  draw_circle(thick, 20, 20, 12, kWhite, 3);
  EXPECT_NEAR(coverage_sum(thick), 3 * 2 * std::numbers::pi * 12, 0.05 * 3 * 2 * std::numbers::pi * 12);
  Canvas clipped(10, 10, kBlack);
  draw_circle(clipped, 5, 5, 50, kWhite);
  EXPECT_EQ(coverage_sum(clipped), 0.0);
}

TEST(DrawThickLine, EachColumnAcrossAHorizontalLineSumsToItsThickness) {
  for (const int t : {1, 2, 4, 7}) {
    Canvas c(40, 30, kBlack);
    draw_thick_line(c, 5, 15, 34, 15, t, kWhite);
    double column = 0.0;
    for (int y = 0; y < c.height; ++y) column += c.at(20, y).r / 255.0;
    EXPECT_NEAR(column, t, 0.02) << t;
    EXPECT_EQ(c.at(5, 15), kWhite) << t;
    EXPECT_EQ(c.at(34, 15), kWhite) << t;
    EXPECT_EQ(c.at(34 + t / 2 + 2, 15), kBlack) << t;  // round caps end half the width past the end
  }
  Canvas clipped(10, 10, kBlack);
  draw_thick_line(clipped, -1e300, 5, 1e300, 5, 3, kWhite);
  EXPECT_NEAR(coverage_sum(clipped), 30.0, 0.5);
  draw_thick_line(clipped, std::nan(""), 0, 5, 5, 3, kRed);
  EXPECT_EQ(count_colour(clipped, kRed), 0);
}

TEST(DrawArrow, ShaftToTheTipAndTwoHeadStrokesBackFromIt) {
  Canvas c(60, 60, kBlack);
  draw_arrow(c, 10, 30, 50, 30, kWhite, 1, 0.25);  // head strokes 10 px long at +-45 degrees
  EXPECT_EQ(c.at(10, 30), kWhite);
  EXPECT_EQ(c.at(30, 30), kWhite);
  EXPECT_EQ(c.at(50, 30), kWhite);
  EXPECT_EQ(c.at(53, 30), kBlack);
  // The head strokes end at the tip - 10 * (cos 45, +-sin 45) = (42.9, 22.9) and (42.9, 37.1).
  EXPECT_GT(c.at(43, 23).r, 100);
  EXPECT_GT(c.at(43, 37).r, 100);
  EXPECT_GT(c.at(46, 26).r, 100);
  EXPECT_EQ(c.at(40, 20), kBlack);
  EXPECT_EQ(c.at(13, 27), kBlack);  // no head at the start
  EXPECT_EQ(c.at(13, 33), kBlack);
}

TEST(DrawCompose, BlitCopiesWhatFallsInside) {
  const Canvas red(4, 4, kRed);
  Canvas c(6, 6, kWhite);
  blit(c, red, 4, 4);
  EXPECT_EQ(count_colour(c, kRed), 4);
  EXPECT_EQ(c.at(5, 5), kRed);
  blit(c, red, -2, -3);
  EXPECT_EQ(count_colour(c, kRed), 4 + 2);
  EXPECT_EQ(c.at(1, 0), kRed);
  blit(c, red, 6, 0);
  blit(c, red, 0, -4);
  blit(c, red, INT_MAX, INT_MIN);
  EXPECT_EQ(count_colour(c, kRed), 6);
  Canvas quadrants(2, 2, kBlack);
  quadrants.set(1, 0, kRed);
  blit(c, quadrants, 2, 2);
  EXPECT_EQ(c.at(3, 2), kRed);
  EXPECT_EQ(c.at(2, 2), kBlack);
}

TEST(DrawCompose, PadBesideAndBelowPlaceTheirPartsAndFillTheRest) {
  Canvas a(3, 2, kRed), b(2, 4, kBlack);
  const Canvas padded = pad(a, 1, 2, 3, 4, kWhite);
  EXPECT_EQ(padded.width, 3 + 3 + 4);
  EXPECT_EQ(padded.height, 2 + 1 + 2);
  EXPECT_EQ(padded.at(3, 1), kRed);
  EXPECT_EQ(padded.at(5, 2), kRed);
  EXPECT_EQ(count_colour(padded, kRed), 6);
  EXPECT_EQ(pad(a, -1, -1, -1, -1, kWhite).width, 3);

  const Canvas side = beside(a, b, 5, kWhite);
  EXPECT_EQ(side.width, 3 + 5 + 2);
  EXPECT_EQ(side.height, 4);
  EXPECT_EQ(side.at(0, 0), kRed);
  EXPECT_EQ(side.at(0, 3), kWhite);  // below the shorter one
  EXPECT_EQ(side.at(4, 0), kWhite);  // the gap
  EXPECT_EQ(side.at(8, 3), kBlack);

  const Canvas stacked = below(a, b, 1, kWhite);
  EXPECT_EQ(stacked.width, 3);
  EXPECT_EQ(stacked.height, 2 + 1 + 4);
  EXPECT_EQ(stacked.at(2, 1), kRed);
  EXPECT_EQ(stacked.at(0, 2), kWhite);
  EXPECT_EQ(stacked.at(1, 6), kBlack);
  EXPECT_EQ(stacked.at(2, 6), kWhite);  // right of the narrower one

  // An empty part adds nothing, not even the gap: grids build up from an empty canvas.
  EXPECT_EQ(beside(Canvas(), b, 5, kWhite).width, 2);
  EXPECT_EQ(below(a, Canvas(), 5, kWhite).height, 2);
}

TEST(DrawCompose, ScaleUpMakesBlocksOfNearestPixels) {
  Canvas c(2, 1, kRed);
  c.set(1, 0, kBlack);
  const Canvas big = scale_up(c, 3);
  EXPECT_EQ(big.width, 6);
  EXPECT_EQ(big.height, 3);
  EXPECT_EQ(count_colour(big, kRed), 9);
  EXPECT_EQ(big.at(2, 2), kRed);
  EXPECT_EQ(big.at(3, 0), kBlack);
  EXPECT_EQ(scale_up(c, 1).rgb, c.rgb);
  EXPECT_THROW(scale_up(c, 0), std::invalid_argument);
  EXPECT_THROW(scale_up(Canvas(1000, 1), 1000), std::invalid_argument);
}

TEST(DrawBlend, MovesTowardsTheColourByAlpha) {
  EXPECT_EQ(blend(kBlack, kWhite, 0.0), kBlack);
  EXPECT_EQ(blend(kBlack, kWhite, 1.0), kWhite);
  EXPECT_EQ(blend(kBlack, kWhite, 0.5), (Rgb{128, 128, 128}));
  EXPECT_EQ(blend(kWhite, kRed, 2.0), kRed);
  EXPECT_EQ(blend(kWhite, kRed, -1.0), kWhite);
}

TEST(DrawInferno, EndpointsAndMiddleAreMatplotlibsAndClampOutsideZeroToOne) {
  EXPECT_EQ(inferno(0.0), (Rgb{0, 0, 4}));
  EXPECT_EQ(inferno(1.0), (Rgb{252, 255, 164}));
  EXPECT_EQ(inferno(-3.0), inferno(0.0));
  EXPECT_EQ(inferno(7.0), inferno(1.0));
  EXPECT_EQ(inferno(std::nan("")), inferno(0.0));
  // Entries 127 and 128 of the published table: (186, 54, 85) and (188, 55, 84).
  const Rgb mid = inferno(0.5);
  EXPECT_NEAR(mid.r, 187, 2);
  EXPECT_NEAR(mid.g, 55, 2);
  EXPECT_NEAR(mid.b, 85, 2);
  // Dark to light: the sum of the channels rises over the map.
  EXPECT_LT(inferno(0.25).r + inferno(0.25).g, inferno(0.75).r + inferno(0.75).g);
}

TEST(DrawInferno, MatchesOpenCvsInfernoTableAtEveryLevel) {
  cv::Mat levels(1, 256, CV_8U), bgr;
  for (int i = 0; i < 256; ++i) levels.at<std::uint8_t>(0, i) = static_cast<std::uint8_t>(i);
  cv::applyColorMap(levels, bgr, cv::COLORMAP_INFERNO);
  for (int i = 0; i < 256; ++i) {
    const Rgb ours = inferno(i / 255.0);
    const cv::Vec3b theirs = bgr.at<cv::Vec3b>(0, i);
    EXPECT_NEAR(ours.r, theirs[2], 2) << i;
    EXPECT_NEAR(ours.g, theirs[1], 2) << i;
    EXPECT_NEAR(ours.b, theirs[0], 2) << i;
  }
}

std::string printable() {
  std::string s;
  for (char c = ' '; c <= '~'; ++c) s += c;
  return s;
}

TEST(DrawText, EveryPrintableGlyphButSpaceHasPixelsAndNoTwoAreTheSame) {
  std::set<std::vector<std::uint8_t>> seen;
  for (const char c : printable()) {
    Canvas cell(kGlyphAdvancePx, kFontHeightPx, kWhite);
    draw_text(cell, std::string(1, c), 0, 0, kBlack);
    const int ink = count_colour(cell, kBlack);
    if (c == ' ') {
      EXPECT_EQ(ink, 0);
      continue;
    }
    EXPECT_GT(ink, 0) << "'" << c << "'";
    EXPECT_TRUE(seen.insert(cell.rgb).second) << "'" << c << "' looks like another glyph";
    // The sixth column is the gap to the next glyph.
    for (int y = 0; y < kFontHeightPx; ++y) EXPECT_EQ(cell.at(kGlyphAdvancePx - 1, y), kWhite) << "'" << c << "'";
  }
}

TEST(DrawText, TextSizeIsTheBoxDrawTextMarks) {
  for (const int scale : {1, 2, 3}) {
    for (const std::string& text :
         std::vector<std::string>{"HgH", "0123456789", "estimate (2, 3) E   p = 0.81", printable()}) {
      const TextSize size = text_size(text, scale);
      EXPECT_EQ(size.height, kFontHeightPx * scale);
      EXPECT_EQ(size.width, (static_cast<int>(text.size()) * kGlyphAdvancePx - 1) * scale);
      Canvas c(size.width + 20, size.height + 20, kWhite);
      draw_text(c, text, 7, 5, kBlack, scale);
      const Box b = marked_box(c, kWhite);
      ASSERT_FALSE(b.empty()) << text;
      EXPECT_GE(b.x0, 7) << text;
      EXPECT_GE(b.y0, 5) << text;
      EXPECT_LE(b.x1, 7 + size.width - 1) << text;
      EXPECT_LE(b.y1, 5 + size.height - 1) << text;
      if (text == "HgH") {  // H reaches the cell's left, right and top, g its bottom
        EXPECT_EQ(b.x0, 7);
        EXPECT_EQ(b.y0, 5);
        EXPECT_EQ(b.x1, 7 + size.width - 1);
        EXPECT_EQ(b.y1, 5 + size.height - 1);
      }
    }
  }
  EXPECT_EQ(text_size("", 2), (TextSize{0, 0}));
  EXPECT_EQ(text_size("ab", 0), text_size("ab", 1));
}

TEST(DrawText, DigitsSitOnTheBaselineAndDescendersGoBelowIt) {
  Canvas digits(60, kFontHeightPx, kWhite);
  draw_text(digits, "0123456789", 0, 0, kBlack);
  EXPECT_EQ(marked_box(digits, kWhite).y1, kFontAscentPx - 1);
  Canvas descender(6, kFontHeightPx, kWhite);
  draw_text(descender, "g", 0, 0, kBlack);
  EXPECT_EQ(marked_box(descender, kWhite).y1, kFontHeightPx - 1);
}

TEST(DrawText, ScaleMakesEachFontPixelABlock) {
  Canvas one(kGlyphAdvancePx, kFontHeightPx, kWhite), three(3 * kGlyphAdvancePx, 3 * kFontHeightPx, kWhite);
  draw_text(one, "R", 0, 0, kBlack);
  draw_text(three, "R", 0, 0, kBlack, 3);
  EXPECT_EQ(scale_up(one, 3).rgb, three.rgb);
}

TEST(DrawText, ClipsAtTheEdgesAndDrawsOtherBytesAsQuestionMarks) {
  Canvas c(20, 6, kWhite);
  draw_text(c, "HHHHHH", -3, -2, kBlack);  // runs off the left, top, right and bottom
  const Box b = marked_box(c, kWhite);
  EXPECT_EQ(b.x0, 0);
  EXPECT_EQ(b.y0, 0);
  EXPECT_EQ(b.x1, 19);
  EXPECT_EQ(b.y1, 4);  // rows 2..6 of the glyphs
  Canvas far(20, 20, kWhite);
  draw_text(far, "far away", INT_MAX - 3, INT_MAX - 3, kBlack, 1000);
  draw_text(far, "far away", INT_MIN, INT_MIN, kBlack, 1000);
  draw_text(far, "wide", 0, 0, kBlack, INT_MAX);
  EXPECT_LE(count_colour(far, kBlack), 400);

  Canvas odd(6, kFontHeightPx, kWhite), question(6, kFontHeightPx, kWhite);
  draw_text(odd, "\x01", 0, 0, kBlack);
  draw_text(question, "?", 0, 0, kBlack);
  EXPECT_EQ(odd.rgb, question.rgb);
  Canvas high(6, kFontHeightPx, kWhite);
  draw_text(high, "\xc3", 0, 0, kBlack);
  EXPECT_EQ(high.rgb, question.rgb);
}

}  // namespace
}  // namespace cmn

#pragma once
// Drawing on a Canvas without OpenCV: the few primitives the coarse-map preview (render.hpp) and
// cmnd's snapshot (daemon/status/snapshot_png.hpp) need, so that cmnd links no OpenCV (issue 14).
//
// Coordinates are pixels, x to the right and y down from the top-left pixel; a pixel's centre is
// at its integer coordinates. Every function clips at the canvas's edges: a shape partly or wholly
// outside is drawn where it falls inside, and nothing is written out of bounds. Widths, heights
// and thicknesses below 1 and negative radii draw nothing (a negative width is not a mirrored
// rectangle).
//
// Lines, rectangles and text are crisp (every pixel written is the colour given). Discs, rings,
// thick lines and arrows are anti-aliased: an edge pixel is blended with what is under it by the
// fraction of it the shape covers.
//
// Pure functions: no state, no allocation except where a new canvas is returned. Any thread may
// call them; two threads must not draw on the same canvas at once.

#include <string_view>

#include "estimators/map_io/image.hpp"

namespace cmn {

// --- Rectangles and 1-px lines (crisp) ----------------------------------------------------------

// The width x height pixels from (x, y).
void fill_rect(Canvas& canvas, int x, int y, int width, int height, Rgb colour);
// The 1-px outline of the same box (its outermost pixels).
void draw_rect(Canvas& canvas, int x, int y, int width, int height, Rgb colour);
// From (x0, y) to (x1, y), both ends included, in either order.
void draw_hline(Canvas& canvas, int x0, int x1, int y, Rgb colour);
// From (x, y0) to (x, y1), both ends included, in either order.
void draw_vline(Canvas& canvas, int x, int y0, int y1, Rgb colour);
// Bresenham's 8-connected line from (x0, y0) to (x1, y1), both ends included.
void draw_line(Canvas& canvas, int x0, int y0, int x1, int y1, Rgb colour);

// --- Anti-aliased shapes ------------------------------------------------------------------------

// `under` moved towards `over` by `alpha` (clamped to 0..1), each channel rounded.
Rgb blend(Rgb under, Rgb over, double alpha);
// Every point within thickness_px / 2 of the segment (round caps), edges anti-aliased. A
// thickness of 1 is a smooth 1-px line.
void draw_thick_line(Canvas& canvas, double x0, double y0, double x1, double y1, int thickness_px, Rgb colour);
// The ring of points at radius_px from the centre, thickness_px wide (centred on the radius).
void draw_circle(Canvas& canvas, int cx, int cy, int radius_px, Rgb colour, int thickness_px = 1);
// Every point within radius_px of the centre; its coverage sums to about pi * radius_px^2.
void fill_disc(Canvas& canvas, int cx, int cy, int radius_px, Rgb colour);
// A line from (x0, y0) to the tip (x1, y1) with two head strokes at +-45 degrees back from the
// tip, each tip_length times the line's length (as OpenCV's arrowedLine draws it).
void draw_arrow(Canvas& canvas, int x0, int y0, int x1, int y1, Rgb colour, int thickness_px = 1,
                double tip_length = 0.1);

// --- Composing canvases -------------------------------------------------------------------------

// Copies `src` into `dst` with its top-left pixel at (x, y); what falls outside `dst` is dropped.
void blit(Canvas& dst, const Canvas& src, int x, int y);
// `src` with margins added (negative margins count as 0), filled with `fill`.
Canvas pad(const Canvas& src, int top, int bottom, int left, int right, Rgb fill);
// `left` and `right` side by side, tops aligned, gap_px between; the shorter one padded below.
Canvas beside(const Canvas& left, const Canvas& right, int gap_px, Rgb fill);
// `top` above `bottom`, left edges aligned, gap_px between; the narrower one padded right.
Canvas below(const Canvas& top, const Canvas& bottom, int gap_px, Rgb fill);
// Each pixel becomes a factor x factor block (nearest neighbour). Throws std::invalid_argument for
// a factor below 1 or a result over kMaxImageSidePx a side.
Canvas scale_up(const Canvas& src, int factor);

// --- Colour map ---------------------------------------------------------------------------------

// Matplotlib's "inferno" at t in 0..1 (clamped; NaN is 0): near black (0, 0, 4) through purple,
// red and orange to pale yellow (252, 255, 164). Within 2 of the published 256-entry table in
// every channel.
Rgb inferno(double t);

// --- Text ---------------------------------------------------------------------------------------
// A built-in 5 x 7 pixel font for printable ASCII (32..126); any other byte is drawn as '?'. One
// line: '\n' is not a line break. Each glyph takes a cell 6 px wide (5 and a 1-px gap) and 9 px
// tall: capitals and digits fill its top 7 rows, descenders (g j p q y , ;) the last 2. `scale`
// multiplies everything (each font pixel becomes scale x scale); values below 1 count as 1.

inline constexpr int kGlyphAdvancePx = 6;
inline constexpr int kFontAscentPx = 7;   // capitals and digits: rows 0..6 of the cell
inline constexpr int kFontDescentPx = 2;  // below the baseline
inline constexpr int kFontHeightPx = kFontAscentPx + kFontDescentPx;

struct TextSize {
  int width = 0;   // from the first glyph's left column to the last glyph's right one (no gap after)
  int height = 0;  // kFontHeightPx * scale, or 0 for empty text
  friend bool operator==(const TextSize&, const TextSize&) = default;
};

// The box draw_text fills (never more): every pixel it writes lies inside it.
TextSize text_size(std::string_view text, int scale = 1);
// Draws `text` with the top-left of its box at (x, y_top); the baseline is y_top + kFontAscentPx
// * scale. Only the glyphs' pixels are written (no background).
void draw_text(Canvas& canvas, std::string_view text, int x, int y_top, Rgb colour, int scale = 1);

}  // namespace cmn

#include "estimators/map_io/draw.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <numbers>
#include <stdexcept>
#include <string>

namespace cmn {

namespace {

// A pixel range [begin, end) along one axis, already clipped to 0..size.
struct Span {
  int begin = 0;
  int end = 0;
  bool empty() const { return begin >= end; }
};

// [from, from + count) clipped to 0..size; long long so that no sum of two ints overflows.
Span clip(long long from, long long count, int size) {
  const long long b = std::max(from, 0LL);
  const long long e = std::min(from + std::max(count, 0LL), static_cast<long long>(size));
  return b < e ? Span{static_cast<int>(b), static_cast<int>(e)} : Span{};
}

// The pixels from floor(lo) to ceil(hi), clipped to 0..size.
Span clip_between(double lo, double hi, int size) {
  constexpr double kFar = 1e12;  // past any canvas, and still exact as a long long
  const auto first = static_cast<long long>(std::floor(std::clamp(lo, -kFar, kFar)));
  const auto last = static_cast<long long>(std::ceil(std::clamp(hi, -kFar, kFar)));
  return clip(first, last - first + 1, size);
}

std::size_t offset(const Canvas& c, int x, int y) {
  return (static_cast<std::size_t>(y) * static_cast<std::size_t>(c.width) + static_cast<std::size_t>(x)) * 3;
}

void fill_box(Canvas& canvas, long long x, long long y, long long width, long long height, Rgb colour) {
  const Span xs = clip(x, width, canvas.width), ys = clip(y, height, canvas.height);
  if (xs.empty() || ys.empty()) return;
  for (int row = ys.begin; row < ys.end; ++row) {
    std::uint8_t* p = canvas.rgb.data() + offset(canvas, xs.begin, row);
    for (int col = xs.begin; col < xs.end; ++col, p += 3) {
      p[0] = colour.r;
      p[1] = colour.g;
      p[2] = colour.b;
    }
  }
}

// Blends `colour` over the pixels within half_width + 1 of the box [x0, x1] x [y0, y1] by their
// coverage, taken from distance(x, y), the distance of a pixel's centre from the shape's middle
// line: full from half a pixel inside the edge (half_width), none from half a pixel outside it.
template <class Distance>
void paint_near(Canvas& canvas, double x0, double y0, double x1, double y1, double half_width, Rgb colour,
                Distance distance) {
  const double reach = half_width + 1.0;
  const Span xs = clip_between(std::min(x0, x1) - reach, std::max(x0, x1) + reach, canvas.width);
  const Span ys = clip_between(std::min(y0, y1) - reach, std::max(y0, y1) + reach, canvas.height);
  for (int y = ys.begin; y < ys.end; ++y)
    for (int x = xs.begin; x < xs.end; ++x) {
      const double coverage = half_width + 0.5 - distance(static_cast<double>(x), static_cast<double>(y));
      if (!(coverage > 0.0)) continue;  // also NaN
      canvas.set(x, y, coverage >= 1.0 ? colour : blend(canvas.at(x, y), colour, coverage));
    }
}

// Distance from (px, py) to the segment. Along the segment it is the distance across it, taken
// from a cross product, so that a segment with ends far outside the canvas (say 1e300) still
// measures the pixels near it exactly.
double distance_to_segment(double px, double py, double x0, double y0, double x1, double y1) {
  const double length = std::hypot(x1 - x0, y1 - y0);
  if (!(length > 0.0) || !std::isfinite(length)) return std::hypot(px - x0, py - y0);
  const double ux = (x1 - x0) / length, uy = (y1 - y0) / length;
  const double along = (px - x0) * ux + (py - y0) * uy;
  if (along <= 0.0) return std::hypot(px - x0, py - y0);
  if (along >= length) return std::hypot(px - x1, py - y1);
  return std::abs((px - x0) * uy - (py - y0) * ux);
}

// Every 5th entry (0, 5, ..., 255) of matplotlib's 256-entry inferno table (BIDS colormaps,
// CC0), as 8-bit RGB; linear interpolation between them stays within 2 of the full table.
constexpr std::array<Rgb, 52> kInfernoAnchors{{
    {0, 0, 4},       {2, 2, 12},      {5, 4, 23},      {10, 7, 34},     {16, 9, 45},     {22, 11, 57},
    {30, 12, 69},    {38, 12, 81},    {47, 10, 91},    {56, 9, 98},     {64, 10, 103},   {73, 11, 106},
    {81, 14, 108},   {89, 16, 110},   {97, 19, 110},   {105, 22, 110},  {113, 25, 110},  {120, 28, 109},
    {128, 31, 108},  {136, 34, 106},  {144, 37, 104},  {152, 39, 102},  {160, 42, 99},   {168, 46, 95},
    {176, 49, 91},   {183, 53, 87},   {191, 57, 82},   {198, 61, 77},   {204, 66, 72},   {211, 71, 67},
    {217, 77, 61},   {223, 83, 55},   {228, 90, 49},   {233, 97, 43},   {237, 105, 37},  {241, 113, 31},
    {244, 121, 24},  {247, 130, 18},  {249, 139, 11},  {250, 148, 7},   {251, 157, 7},   {252, 166, 12},
    {252, 176, 20},  {251, 186, 31},  {250, 196, 42},  {248, 205, 55},  {246, 215, 70},  {244, 225, 86},
    {242, 234, 105}, {242, 242, 125}, {245, 249, 146}, {252, 255, 164},
}};

}  // namespace

void fill_rect(Canvas& canvas, int x, int y, int width, int height, Rgb colour) {
  fill_box(canvas, x, y, width, height, colour);
}

void draw_rect(Canvas& canvas, int x, int y, int width, int height, Rgb colour) {
  if (width < 1 || height < 1) return;
  fill_box(canvas, x, y, width, 1, colour);
  fill_box(canvas, x, static_cast<long long>(y) + height - 1, width, 1, colour);
  fill_box(canvas, x, y, 1, height, colour);
  fill_box(canvas, static_cast<long long>(x) + width - 1, y, 1, height, colour);
}

void draw_hline(Canvas& canvas, int x0, int x1, int y, Rgb colour) {
  const int lo = std::min(x0, x1), hi = std::max(x0, x1);
  fill_box(canvas, lo, y, static_cast<long long>(hi) - lo + 1, 1, colour);
}

void draw_vline(Canvas& canvas, int x, int y0, int y1, Rgb colour) {
  const int lo = std::min(y0, y1), hi = std::max(y0, y1);
  fill_box(canvas, x, lo, 1, static_cast<long long>(hi) - lo + 1, colour);
}

void draw_line(Canvas& canvas, int x0, int y0, int x1, int y1, Rgb colour) {
  // Step along the major axis; the minor coordinate at step i is i * minor / major rounded (half
  // up), which is Bresenham's choice. Computing it per step lets the steps outside the canvas be
  // skipped, so a long line costs what its visible part does.
  const long long dx = static_cast<long long>(x1) - x0, dy = static_cast<long long>(y1) - y0;
  const bool x_major = std::llabs(dx) >= std::llabs(dy);
  const long long major = x_major ? std::llabs(dx) : std::llabs(dy);
  const long long minor = x_major ? std::llabs(dy) : std::llabs(dx);
  const long long step_major = (x_major ? dx : dy) < 0 ? -1 : 1;
  const long long step_minor = (x_major ? dy : dx) < 0 ? -1 : 1;
  const long long start_major = x_major ? x0 : y0, start_minor = x_major ? y0 : x0;
  const long long size_major = x_major ? canvas.width : canvas.height;
  // Steps i in [first, last] keep the major coordinate start + step * i inside 0..size-1.
  long long first = 0, last = major;
  if (step_major > 0) {
    first = std::max(first, -start_major);
    last = std::min(last, size_major - 1 - start_major);
  } else {
    first = std::max(first, start_major - (size_major - 1));
    last = std::min(last, start_major);
  }
  for (long long i = first; i <= last; ++i) {
    const long long along = start_major + step_major * i;
    // Rounded half up; in long double because i * minor may pass 2^63 near the int limits.
    const long long rounded =
        major == 0 ? 0 : static_cast<long long>(std::floor((2.0L * i * minor + major) / (2.0L * major)));
    const long long across = start_minor + step_minor * rounded;
    const long long x = x_major ? along : across, y = x_major ? across : along;
    if (x >= 0 && y >= 0 && x < canvas.width && y < canvas.height)
      canvas.set(static_cast<int>(x), static_cast<int>(y), colour);
  }
}

Rgb blend(Rgb under, Rgb over, double alpha) {
  const double a = std::clamp(alpha, 0.0, 1.0);
  const auto mix = [a](std::uint8_t u, std::uint8_t o) {
    return static_cast<std::uint8_t>(std::lround(u + (static_cast<double>(o) - u) * a));
  };
  return {mix(under.r, over.r), mix(under.g, over.g), mix(under.b, over.b)};
}

void draw_thick_line(Canvas& canvas, double x0, double y0, double x1, double y1, int thickness_px, Rgb colour) {
  if (thickness_px < 1 || !std::isfinite(x0) || !std::isfinite(y0) || !std::isfinite(x1) || !std::isfinite(y1)) return;
  paint_near(canvas, x0, y0, x1, y1, thickness_px / 2.0, colour,
             [&](double px, double py) { return distance_to_segment(px, py, x0, y0, x1, y1); });
}

void draw_circle(Canvas& canvas, int cx, int cy, int radius_px, Rgb colour, int thickness_px) {
  if (radius_px < 0 || thickness_px < 1) return;
  const double r = radius_px;
  paint_near(canvas, cx - r, cy - r, cx + r, cy + r, thickness_px / 2.0, colour,
             [&](double px, double py) { return std::abs(std::hypot(px - cx, py - cy) - r); });
}

void fill_disc(Canvas& canvas, int cx, int cy, int radius_px, Rgb colour) {
  if (radius_px < 0) return;
  // A line of one point, radius_px wide each side: coverage radius + 0.5 - distance, whose sum is
  // pi * (radius^2 + 1/12).
  paint_near(canvas, cx, cy, cx, cy, radius_px, colour,
             [&](double px, double py) { return std::hypot(px - cx, py - cy); });
}

void draw_arrow(Canvas& canvas, int x0, int y0, int x1, int y1, Rgb colour, int thickness_px, double tip_length) {
  draw_thick_line(canvas, x0, y0, x1, y1, thickness_px, colour);
  const double length = std::hypot(static_cast<double>(x1) - x0, static_cast<double>(y1) - y0);
  if (!(length > 0.0) || !(tip_length > 0.0)) return;
  const double tip = length * tip_length;
  const double back = std::atan2(static_cast<double>(y0) - y1, static_cast<double>(x0) - x1);
  for (const double side : {-1.0, 1.0}) {
    const double a = back + side * std::numbers::pi / 4.0;
    draw_thick_line(canvas, x1 + tip * std::cos(a), y1 + tip * std::sin(a), x1, y1, thickness_px, colour);
  }
}

void blit(Canvas& dst, const Canvas& src, int x, int y) {
  const Span xs = clip(x, src.width, dst.width), ys = clip(y, src.height, dst.height);
  if (xs.empty() || ys.empty()) return;
  const auto bytes = static_cast<std::size_t>(xs.end - xs.begin) * 3;
  for (int row = ys.begin; row < ys.end; ++row)
    std::memcpy(dst.rgb.data() + offset(dst, xs.begin, row), src.rgb.data() + offset(src, xs.begin - x, row - y),
                bytes);
}

Canvas pad(const Canvas& src, int top, int bottom, int left, int right, Rgb fill) {
  top = std::max(top, 0), bottom = std::max(bottom, 0), left = std::max(left, 0), right = std::max(right, 0);
  Canvas out(src.width + left + right, src.height + top + bottom, fill);
  blit(out, src, left, top);
  return out;
}

Canvas beside(const Canvas& left, const Canvas& right, int gap_px, Rgb fill) {
  if (left.empty()) return right;
  if (right.empty()) return left;
  const int gap = std::max(gap_px, 0);
  Canvas out(left.width + gap + right.width, std::max(left.height, right.height), fill);
  blit(out, left, 0, 0);
  blit(out, right, left.width + gap, 0);
  return out;
}

Canvas below(const Canvas& top, const Canvas& bottom, int gap_px, Rgb fill) {
  if (top.empty()) return bottom;
  if (bottom.empty()) return top;
  const int gap = std::max(gap_px, 0);
  Canvas out(std::max(top.width, bottom.width), top.height + gap + bottom.height, fill);
  blit(out, top, 0, 0);
  blit(out, bottom, 0, top.height + gap);
  return out;
}

Canvas scale_up(const Canvas& src, int factor) {
  if (factor < 1) throw std::invalid_argument("scale_up: the factor must be at least 1, got " + std::to_string(factor));
  const long long w = static_cast<long long>(src.width) * factor, h = static_cast<long long>(src.height) * factor;
  if (w > kMaxImageSidePx || h > kMaxImageSidePx)
    throw std::invalid_argument("scale_up: " + std::to_string(w) + " x " + std::to_string(h) + " px is over " +
                                std::to_string(kMaxImageSidePx) + " a side");
  Canvas out(static_cast<int>(w), static_cast<int>(h));
  const auto row_bytes = static_cast<std::size_t>(out.width) * 3;
  for (int y = 0; y < src.height; ++y) {
    // One widened row, then copies of it for the block's other rows.
    std::uint8_t* first = out.rgb.data() + offset(out, 0, y * factor);
    for (int x = 0; x < src.width; ++x) {
      const std::uint8_t* p = src.rgb.data() + offset(src, x, y);
      for (int k = 0; k < factor; ++k, first += 3) std::memcpy(first, p, 3);
    }
    const std::uint8_t* row = out.rgb.data() + offset(out, 0, y * factor);
    for (int k = 1; k < factor; ++k) std::memcpy(out.rgb.data() + offset(out, 0, y * factor + k), row, row_bytes);
  }
  return out;
}

Rgb inferno(double t) {
  const double clamped = std::isnan(t) ? 0.0 : std::clamp(t, 0.0, 1.0);
  const double pos = clamped * static_cast<double>(kInfernoAnchors.size() - 1);
  const auto i = std::min(static_cast<std::size_t>(pos), kInfernoAnchors.size() - 2);
  return blend(kInfernoAnchors[i], kInfernoAnchors[i + 1], pos - static_cast<double>(i));
}

}  // namespace cmn

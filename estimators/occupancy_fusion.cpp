#include "estimators/occupancy_fusion.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace cmn {
namespace {

constexpr float kFree = 1.0f;
constexpr float kOccupied = 0.0f;

void fail(const std::string& what) { throw std::invalid_argument("occupancy fusion: " + what); }

void require_same(const LocalOccupancy& a, const LocalOccupancy& b) {
  if (a.size_px() != b.size_px() || a.m_per_px() != b.m_per_px()) {
    fail("grids differ: " + std::to_string(a.size_px()) + " px at " + std::to_string(a.m_per_px()) + " m/px against " +
         std::to_string(b.size_px()) + " px at " + std::to_string(b.m_per_px()) + " m/px");
  }
}

// The rule, folded one vote at a time: `acc` starts unknown.
float vote(float acc, float v) {
  if (acc == kOccupied || v == kOccupied) return kOccupied;
  if (v == kFree || acc == kFree) return kFree;
  return kOccupancyUnknown;
}

}  // namespace

void fuse_views(std::span<const LocalOccupancy* const> views, std::span<const double> yaw_rad, LocalOccupancy& out) {
  if (views.empty()) fail("no view to fuse");
  if (views.size() != yaw_rad.size()) {
    fail(std::to_string(views.size()) + " views but " + std::to_string(yaw_rad.size()) + " yaws");
  }
  for (std::size_t k = 0; k < views.size(); ++k) {
    if (views[k] == nullptr) fail("view " + std::to_string(k) + " is null");
    require_same(*views[k], out);
    if (!std::isfinite(yaw_rad[k])) fail("yaw of view " + std::to_string(k) + " is not finite");
  }
  const int n = out.size_px();
  const double half = 0.5 * n;
  std::fill(out.data().begin(), out.data().end(), kOccupancyUnknown);
  for (std::size_t k = 0; k < views.size(); ++k) {
    // A point at angle a in out's frame is at angle a - yaw in view k's frame.
    const double c = std::cos(yaw_rad[k]), s = std::sin(yaw_rad[k]);
    const LocalOccupancy& view = *views[k];
    for (int r = 0; r < n; ++r) {
      for (int col = 0; col < n; ++col) {
        // Pixel centre in out's robot frame (x forward = +col, y left = -row).
        const double x = col + 0.5 - half, y = half - (r + 0.5);
        const double vx = c * x + s * y, vy = -s * x + c * y;
        const int vr = static_cast<int>(std::floor(half - vy)), vc = static_cast<int>(std::floor(half + vx));
        if (!view.in_bounds(vr, vc)) continue;
        out.set(r, col, vote(out.at(r, col), view.at(vr, vc)));
      }
    }
  }
}

void fuse_same_frame(const LocalOccupancy& a, const LocalOccupancy& b, LocalOccupancy& out) {
  require_same(a, b);
  require_same(a, out);
  for (std::size_t i = 0; i < out.data().size(); ++i) out.data()[i] = vote(vote(kOccupancyUnknown, a.data()[i]), b.data()[i]);
}

void CornerFillParams::validate() const {
  if (!(corner_fraction > 0.0 && corner_fraction <= 0.5)) {
    throw std::invalid_argument("corner fill: corner_fraction must be in (0, 0.5], got " + std::to_string(corner_fraction));
  }
  if (!(occupied_fraction >= 0.0 && occupied_fraction < 1.0)) {
    throw std::invalid_argument("corner fill: occupied_fraction must be in [0, 1), got " + std::to_string(occupied_fraction));
  }
}

int fill_corners(LocalOccupancy& grid, const CornerFillParams& params) {
  params.validate();
  const int n = grid.size_px();
  const int side = std::max(1, static_cast<int>(std::lround(params.corner_fraction * n)));
  int filled = 0;
  for (const int r0 : {0, n - side}) {
    for (const int c0 : {0, n - side}) {
      int occupied = 0;
      for (int r = r0; r < r0 + side; ++r)
        for (int c = c0; c < c0 + side; ++c) occupied += grid.at(r, c) == kOccupied ? 1 : 0;
      if (occupied <= params.occupied_fraction * side * side) continue;
      for (int r = r0; r < r0 + side; ++r)
        for (int c = c0; c < c0 + side; ++c) grid.set(r, c, kOccupied);
      ++filled;
    }
  }
  return filled;
}

}  // namespace cmn

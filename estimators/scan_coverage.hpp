#pragma once
// Does a scan say anything about the way ahead? A LiDAR reports "no return" (0, NaN, inf, or a
// range outside [range_min_m, range_max_m]) when it is spinning up, its window is dirty, its
// motor stalled while the driver still stamps scans, or the surface is black or glass. A scan
// whose forward sector is mostly "no return" is blind there, not clear: the obstacle stop (rt)
// and the navigator's corridor test (daemon) both refuse forward motion on it, with this one
// rule so the two layers cannot disagree.
//
// The sector is [-half_angle, +half_angle] around forward, split into `bins` equal bins; the
// sector is covered when at least min_valid_returns valid returns fall in it and at least
// min_covered_fraction of its bins hold one. Far open space beyond range_max_m also counts as no
// return (an RPLIDAR cannot tell the two apart): configure the fractions for the room, not to
// zero.
//
// Pure and allocation-free: safe on the control thread.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numbers>

namespace cmn {

struct ScanCoverageParams {
  double half_angle_rad = std::numbers::pi / 2.0;  // (0, pi]: the sector a forward move sweeps
  int bins = 18;                                   // 1..kMaxCoverageBins (10 degrees each by default)
  int min_valid_returns = 20;                      // >= 1
  double min_covered_fraction = 0.5;               // (0, 1]

  // Returns the first bad field's complaint, or nullptr.
  const char* invalid_reason() const;
};

inline constexpr int kMaxCoverageBins = 360;

struct ScanCoverage {
  int valid_returns = 0;     // in the sector
  int covered_bins = 0;
  double covered_fraction = 0.0;
  bool sufficient = false;   // the sector is seen well enough to trust "nothing there"
};

// The same validity rule as everywhere a range is read (hal/types.hpp, estimators/scan.hpp).
inline bool is_valid_return(float range_m, float range_min_m, float range_max_m) {
  return std::isfinite(range_m) && range_m > 0.0f && range_m >= range_min_m && range_m <= range_max_m;
}

inline const char* ScanCoverageParams::invalid_reason() const {
  if (!(half_angle_rad > 0.0 && half_angle_rad <= std::numbers::pi)) return "half_angle_rad must be in (0, pi]";
  if (bins < 1 || bins > kMaxCoverageBins) return "bins must be in 1..360";
  if (min_valid_returns < 1) return "min_valid_returns must be >= 1";
  if (!(min_covered_fraction > 0.0 && min_covered_fraction <= 1.0)) return "min_covered_fraction must be in (0, 1]";
  return nullptr;
}

// `angles_rad` and `ranges_m` hold `n` beams (robot frame, 0 = forward, counter-clockwise); the
// sector is centred on centre_rad (0: forward, pi: backward).
inline ScanCoverage forward_coverage(const float* angles_rad, const float* ranges_m, std::size_t n,
                                     float range_min_m, float range_max_m, const ScanCoverageParams& p,
                                     double centre_rad = 0.0) {
  std::array<std::uint8_t, kMaxCoverageBins> seen{};
  ScanCoverage c;
  const double bin_rad = 2.0 * p.half_angle_rad / p.bins;
  for (std::size_t i = 0; i < n; ++i) {
    if (!is_valid_return(ranges_m[i], range_min_m, range_max_m) || !std::isfinite(angles_rad[i])) continue;
    const double a = std::remainder(static_cast<double>(angles_rad[i]) - centre_rad, 2.0 * std::numbers::pi);
    if (std::abs(a) > p.half_angle_rad) continue;
    ++c.valid_returns;
    const int bin = std::min(p.bins - 1, static_cast<int>((a + p.half_angle_rad) / bin_rad));
    if (seen[static_cast<std::size_t>(bin)] == 0) {
      seen[static_cast<std::size_t>(bin)] = 1;
      ++c.covered_bins;
    }
  }
  c.covered_fraction = static_cast<double>(c.covered_bins) / p.bins;
  c.sufficient = c.valid_returns >= p.min_valid_returns && c.covered_fraction >= p.min_covered_fraction;
  return c;
}

}  // namespace cmn

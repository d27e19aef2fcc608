#pragma once
// The discrete Bayes filter written straight from its definition (estimators/
// discrete_bayes_filter.hpp), pixel by pixel: rotate O explicitly, upscale each 3x3 patch
// explicitly, sum the squared error directly. Slow on purpose; it is the reference the fast filter
// is tested and benchmarked against, so it shares no code with it.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <utility>
#include <vector>

#include "estimators/coarse_map.hpp"
#include "estimators/discrete_bayes_filter.hpp"
#include "estimators/local_occupancy.hpp"

namespace cmn::testing {

// A square image of doubles, row-major, row 0 at the top.
struct NaiveImage {
  int n = 0;
  std::vector<double> px;

  explicit NaiveImage(int side = 0) : n(side), px(static_cast<std::size_t>(side) * side, 0.0) {}
  double& at(int r, int c) { return px[static_cast<std::size_t>(r) * n + c]; }
  double at(int r, int c) const { return px[static_cast<std::size_t>(r) * n + c]; }
};

// O as the filter compares it: clamped to [0, 1], or thresholded (>= 0.5 is free) when binarize;
// an unknown pixel (kOccupancyUnknown) becomes NaN, which the comparisons skip.
inline NaiveImage naive_prepared(const LocalOccupancy& obs, bool binarize) {
  NaiveImage out(obs.size_px());
  for (int r = 0; r < out.n; ++r)
    for (int c = 0; c < out.n; ++c) {
      const double v = obs.at(r, c);
      out.at(r, c) = obs.at(r, c) == kOccupancyUnknown ? std::nan("")
                     : binarize                         ? (v >= 0.5 ? 1.0 : 0.0)
                                                        : std::clamp(v, 0.0, 1.0);
    }
  return out;
}

// 90° counter-clockwise: what was at the image's right (the robot's forward) ends up at the top.
inline NaiveImage naive_rotate_ccw(const NaiveImage& in) {
  NaiveImage out(in.n);
  for (int r = 0; r < in.n; ++r)
    for (int c = 0; c < in.n; ++c) out.at(in.n - 1 - c, r) = in.at(r, c);
  return out;
}

// O turned from "robot faces east" to "robot faces h": one quarter turn CCW per heading step.
inline NaiveImage naive_rotate_to(const NaiveImage& in, Heading h) {
  NaiveImage out = in;
  for (int k = 0; k < static_cast<int>(h); ++k) out = naive_rotate_ccw(out);
  return out;
}

// The 3x3 neighbourhood of `cell` in map orientation, scaled to n x n by nearest-neighbour blocks
// (pixel i in block floor(3 i / n)); off-map and non-free cells are 0.
inline void naive_upscale_patch(const CoarseMap& map, CellIndex cell, NaiveImage& out, int k = 3) {
  for (int i = 0; i < out.n; ++i)
    for (int j = 0; j < out.n; ++j) {
      const CellIndex m{cell.row - k / 2 + k * i / out.n, cell.col - k / 2 + k * j / out.n};
      out.at(i, j) = map.is_free(m) ? 1.0 : 0.0;
    }
}

// The likelihood from per-block squared errors of an n x n comparison: a block whose map cell is
// occupied has its error replaced by the saturated one, area * max(0, 1 - occupied fraction /
// saturation); then (1 - MSE)^gamma with the floor, the MSE over the known pixels (1 if none).
inline double naive_likelihood_of_blocks(std::vector<double> block_sse, const std::vector<double>& block_area,
                                         const std::vector<bool>& block_occupied, const DbfParams& params) {
  double sse = 0.0, pixels = 0.0;
  for (const double a : block_area) pixels += a;
  if (pixels == 0.0) return 1.0;
  for (std::size_t b = 0; b < block_sse.size(); ++b) {
    if (block_occupied[b] && params.occupied_saturation < 1.0 && block_area[b] > 0.0) {
      // With u = 0 the squared error is sum o^2, so the occupied fraction is 1 - that / area.
      const double occupied_fraction = 1.0 - block_sse[b] / block_area[b];
      block_sse[b] = block_area[b] * std::max(0.0, 1.0 - occupied_fraction / params.occupied_saturation);
    }
    sse += block_sse[b];
  }
  const double mse = sse / pixels;
  return std::max(params.likelihood_floor, std::pow(std::max(0.0, 1.0 - mse), params.gamma));
}

// Squared error summed per block; a block whose map cell is occupied (patch value 0) has its
// error replaced by the saturated one: area * max(0, 1 - occupied fraction / saturation).
inline double naive_cell_likelihood(const NaiveImage& rotated, const NaiveImage& patch,
                                    const DbfParams& params) {
  const int k = params.patch_cells;
  std::vector<double> block_sse(static_cast<std::size_t>(k * k)), block_area(block_sse.size());
  std::vector<bool> block_occupied(block_sse.size());
  for (int i = 0; i < rotated.n; ++i)
    for (int j = 0; j < rotated.n; ++j) {
      const auto b = static_cast<std::size_t>(k * (k * i / rotated.n) + k * j / rotated.n);
      block_occupied[b] = patch.at(i, j) == 0.0;
      if (std::isnan(rotated.at(i, j))) continue;
      const double d = rotated.at(i, j) - patch.at(i, j);
      block_sse[b] += d * d;
      block_area[b] += 1.0;
    }
  return naive_likelihood_of_blocks(block_sse, block_area, block_occupied, params);
}

// The likelihood of every cell (row-major) for one heading.
inline std::vector<double> naive_likelihood(const CoarseMap& map, const LocalOccupancy& obs,
                                            const DbfParams& params, Heading h) {
  const NaiveImage rotated = naive_rotate_to(naive_prepared(obs, params.binarize), h);
  NaiveImage patch(obs.size_px());
  std::vector<double> out;
  for (int r = 0; r < map.rows(); ++r)
    for (int c = 0; c < map.cols(); ++c) {
      naive_upscale_patch(map, {r, c}, patch, params.patch_cells);
      out.push_back(naive_cell_likelihood(rotated, patch, params));
    }
  return out;
}

// What a robot at `cell` facing h would see if its local occupancy were exactly the map: the
// upscaled patch turned back into the robot frame (forward = +col).
inline LocalOccupancy naive_robot_view(const CoarseMap& map, CellIndex cell, Heading h, int n) {
  NaiveImage patch(n);
  naive_upscale_patch(map, cell, patch);
  const int back = (4 - static_cast<int>(h)) % 4;
  for (int k = 0; k < back; ++k) patch = naive_rotate_ccw(patch);
  LocalOccupancy out(LocalOccupancyParams{n, 0.01});
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) out.set(r, c, static_cast<float>(patch.at(r, c)));
  return out;
}

// A belief of layers in heading order (one per entry of `headings`), each row-major.
struct NaiveBelief {
  std::vector<Heading> headings;
  std::vector<std::vector<double>> layers;
};

inline NaiveBelief naive_uniform(const CoarseMap& map, std::vector<Heading> headings) {
  NaiveBelief b{std::move(headings), {}};
  const double p = 1.0 / (static_cast<double>(map.count(Cell::kFree)) *
                          static_cast<double>(b.headings.size()));
  for (std::size_t l = 0; l < b.headings.size(); ++l) {
    std::vector<double> layer;
    for (const Cell v : map.cells()) layer.push_back(v == Cell::kFree ? p : 0.0);
    b.layers.push_back(std::move(layer));
  }
  return b;
}

inline void naive_normalise(NaiveBelief& b) {
  double total = 0.0;
  for (const auto& layer : b.layers)
    for (const double v : layer) total += v;
  for (auto& layer : b.layers)
    for (double& v : layer) v /= total;
}

inline void naive_measure(const CoarseMap& map, const LocalOccupancy& obs,
                          const DbfParams& params, NaiveBelief& b) {
  for (std::size_t l = 0; l < b.layers.size(); ++l) {
    const std::vector<double> lik = naive_likelihood(map, obs, params, b.headings[l]);
    for (std::size_t i = 0; i < lik.size(); ++i) b.layers[l][i] *= lik[i];
  }
  naive_normalise(b);
}

// Each free cell keeps 1 - p_move of its mass and sends p_move one step along the layer's
// heading, or keeps everything when the next cell is not free.
inline void naive_predict_forward(const CoarseMap& map, double p_move, NaiveBelief& b) {
  for (std::size_t l = 0; l < b.layers.size(); ++l) {
    std::vector<double> out(b.layers[l].size(), 0.0);
    for (int r = 0; r < map.rows(); ++r)
      for (int c = 0; c < map.cols(); ++c) {
        const CellIndex from{r, c};
        const double m = b.layers[l][map.index(from)];
        const CellIndex to = step(from, b.headings[l]);
        if (map.is_free(from) && map.is_free(to)) {
          out[map.index(from)] += (1.0 - p_move) * m;
          out[map.index(to)] += p_move * m;
        } else {
          out[map.index(from)] += m;
        }
      }
    b.layers[l] = std::move(out);
  }
  naive_normalise(b);
}

// --- Sub-cells ---------------------------------------------------------------------------------

// The pixel shift of sub-cell q of s, straight from the header: the sub-cell centre's offset
// from the cell centre, (q + 0.5) / s - 0.5 cells, in pixels of n spanning k cells.
inline int naive_shift_px(int q, int s, int n, int k) {
  return static_cast<int>(std::lround(((q + 0.5) / s - 0.5) * n / k));
}

// floor(a / b) for b > 0 and any a.
inline int naive_floor_div(int a, int b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

// The likelihood of sub-cell (qr, qc) of `cell` for O rotated to the map frame: pixel (i, j)
// lies in map cell (row - k/2 + floor(k (i + dr) / n), col - k/2 + floor(k (j + dc) / n)); blocks
// are those map cells, each saturated as in naive_cell_likelihood.
inline double naive_subcell_likelihood(const CoarseMap& map, const NaiveImage& rotated, CellIndex cell,
                                       int qr, int qc, const DbfParams& params) {
  const int n = rotated.n, k = params.patch_cells, s = params.subcells;
  const int dr = naive_shift_px(qr, s, n, k), dc = naive_shift_px(qc, s, n, k);
  const int w = k + 2;  // relative cells -1..k
  std::vector<double> block_sse(static_cast<std::size_t>(w * w)), block_area(block_sse.size());
  std::vector<bool> block_occupied(block_sse.size());
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const int br = naive_floor_div(k * (i + dr), n), bc = naive_floor_div(k * (j + dc), n);
      const CellIndex m{cell.row - k / 2 + br, cell.col - k / 2 + bc};
      const double u = map.is_free(m) ? 1.0 : 0.0;
      const auto b = static_cast<std::size_t>(w * (br + 1) + bc + 1);
      block_occupied[b] = u == 0.0;
      if (std::isnan(rotated.at(i, j))) continue;
      const double d = rotated.at(i, j) - u;
      block_sse[b] += d * d;
      block_area[b] += 1.0;
    }
  return naive_likelihood_of_blocks(block_sse, block_area, block_occupied, params);
}

// Every sub-cell state's likelihood for heading h, (rows s) x (cols s) row-major.
inline std::vector<double> naive_fine_likelihood(const CoarseMap& map, const LocalOccupancy& obs,
                                                 const DbfParams& params, Heading h) {
  const NaiveImage rotated = naive_rotate_to(naive_prepared(obs, params.binarize), h);
  const int s = params.subcells;
  std::vector<double> out(static_cast<std::size_t>(map.rows() * s) * static_cast<std::size_t>(map.cols() * s));
  for (int r = 0; r < map.rows() * s; ++r)
    for (int c = 0; c < map.cols() * s; ++c)
      out[static_cast<std::size_t>(r) * static_cast<std::size_t>(map.cols() * s) + static_cast<std::size_t>(c)] =
          naive_subcell_likelihood(map, rotated, {r / s, c / s}, r % s, c % s, params);
  return out;
}

// P(the robot crossed m states) for a travel of x states with Gaussian error sigma: its position,
// uniform over the start state, plus the travel, by direct numerical integration (fine steps;
// the filter uses a coarser quadrature, so compare with a tolerance).
inline std::vector<double> naive_move_distribution(double x, double sigma, int longest) {
  std::vector<double> p(static_cast<std::size_t>(longest) + 1, 0.0);
  constexpr int kU = 400, kE = 801;
  double total = 0.0;
  for (int e = 0; e < kE; ++e) {
    const double t = sigma == 0.0 ? 0.0 : -5.0 + 10.0 * e / (kE - 1);
    const double we = sigma == 0.0 ? (e == 0 ? 1.0 : 0.0) : std::exp(-0.5 * t * t);
    if (we == 0.0) continue;
    for (int u = 0; u < kU; ++u) {
      const double start = (u + 0.5) / kU - 0.5;  // inside state 0, centred on 0
      const double end = start + x + sigma * t;
      const int m = std::clamp(static_cast<int>(std::floor(end + 0.5)), 0, longest);
      p[static_cast<std::size_t>(m)] += we;
      total += we;
    }
  }
  for (double& v : p) v /= total;
  return p;
}

// Fine states (rows s) x (cols s) of one layer after a travel: state i sends p[m] of its mass m
// states along the heading, or to the last free state before an occupied one or the map edge.
inline std::vector<double> naive_predict_travel(const CoarseMap& map, int s, Heading h,
                                                const std::vector<double>& p,
                                                const std::vector<double>& fine) {
  const int fr = map.rows() * s, fc = map.cols() * s;
  const auto free_at = [&](int r, int c) {
    return r >= 0 && c >= 0 && r < fr && c < fc && map.is_free({r / s, c / s});
  };
  const CellIndex d = step({0, 0}, h);
  std::vector<double> out(fine.size(), 0.0);
  for (int r = 0; r < fr; ++r)
    for (int c = 0; c < fc; ++c) {
      const double mass = fine[static_cast<std::size_t>(r) * fc + c];
      if (mass == 0.0) continue;
      for (std::size_t m = 0; m < p.size(); ++m) {
        int rr = r, cc = c;
        for (std::size_t k = 0; k < m && free_at(rr + d.row, cc + d.col); ++k) rr += d.row, cc += d.col;
        out[static_cast<std::size_t>(rr) * fc + cc] += p[m] * mass;
      }
    }
  return out;
}

}  // namespace cmn::testing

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

// O as the filter compares it: clamped to [0, 1], or thresholded (>= 0.5 is free) when binarize.
inline NaiveImage naive_prepared(const LocalOccupancy& obs, bool binarize) {
  NaiveImage out(obs.size_px());
  for (int r = 0; r < out.n; ++r)
    for (int c = 0; c < out.n; ++c) {
      const double v = obs.at(r, c);
      out.at(r, c) = binarize ? (v >= 0.5 ? 1.0 : 0.0) : std::clamp(v, 0.0, 1.0);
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
      const double d = rotated.at(i, j) - patch.at(i, j);
      block_sse[b] += d * d;
      block_area[b] += 1.0;
      block_occupied[b] = patch.at(i, j) == 0.0;
    }
  double sse = 0.0;
  for (std::size_t b = 0; b < block_sse.size(); ++b) {
    if (block_occupied[b] && params.occupied_saturation < 1.0 && block_area[b] > 0.0) {
      // With u = 0 the squared error is sum o^2, so the occupied fraction is 1 - that / area.
      const double occupied_fraction = 1.0 - block_sse[b] / block_area[b];
      block_sse[b] = block_area[b] * std::max(0.0, 1.0 - occupied_fraction / params.occupied_saturation);
    }
    sse += block_sse[b];
  }
  const double mse = sse / static_cast<double>(rotated.px.size());
  return std::max(params.likelihood_floor, std::pow(std::max(0.0, 1.0 - mse), params.gamma));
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

}  // namespace cmn::testing

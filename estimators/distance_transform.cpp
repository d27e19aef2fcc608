#include "estimators/distance_transform.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <stdexcept>
#include <string>

namespace cmn {
namespace {

void check_shape(const std::vector<std::uint8_t>& mask, int width, int height, const char* who) {
  if (width < 0 || height < 0 || width > kMaxSidePx || height > kMaxSidePx) {
    throw std::invalid_argument(std::string(who) + ": size " + std::to_string(width) + " x " +
                                std::to_string(height) + " is outside 0.." +
                                std::to_string(kMaxSidePx) + " per side");
  }
  if (mask.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height)) {
    throw std::invalid_argument(std::string(who) + ": the mask holds " +
                                std::to_string(mask.size()) + " pixels, not " +
                                std::to_string(width) + " x " + std::to_string(height));
  }
}

std::size_t index(int x, int y, int width) {
  return static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
         static_cast<std::size_t>(x);
}

// Stands for "no zero pixel in this column": above any real distance (sides <= kMaxSidePx), and
// a power of two, so exact as a float, where adding 1 leaves it unchanged.
constexpr std::int32_t kNoZero = std::int32_t{1} << 30;

// Vertical distance in pixels from each pixel to the nearest 0 in its column, or kNoZero, into
// `out`: two sweeps over whole rows (down, then up) rather than one column at a time, for the
// cache. Stored as float (exact: integers up to 2^16) in the result buffer, which the row pass
// then overwrites row by row: a second image-sized buffer would cost its clearing and page faults
// (about a quarter of the time on 1000 x 1000).
void vertical_distances(const std::vector<std::uint8_t>& mask, int width, int height,
                        std::vector<float>& out) {
  const auto far = static_cast<float>(kNoZero);
  for (int x = 0; x < width; ++x) out[index(x, 0, width)] = mask[x] == 0 ? 0.0f : far;
  for (int y = 1; y < height; ++y) {
    const std::uint8_t* m = mask.data() + index(0, y, width);
    const float* above = out.data() + index(0, y - 1, width);
    float* d = out.data() + index(0, y, width);
    for (int x = 0; x < width; ++x) d[x] = m[x] == 0 ? 0.0f : std::min(above[x] + 1.0f, far);
  }
  for (int y = height - 2; y >= 0; --y) {
    const float* below = out.data() + index(0, y + 1, width);
    float* d = out.data() + index(0, y, width);
    for (int x = 0; x < width; ++x) d[x] = std::min(d[x], below[x] + 1.0f);
  }
}

// The lower envelope of the parabolas f(x) = (x - site)^2 + site_f along one row, each parabola
// kept as the x range where it is lowest, starting at start_num / start_den (exact rationals:
// the intersection of two parabolas is ((f_q + q^2) - (f_p + p^2)) / (2 (q - p))). The buffers
// live across rows so that a row allocates nothing.
class RowEnvelope {
 public:
  explicit RowEnvelope(int width)
      : dy_(static_cast<std::size_t>(width)),
        site_(dy_.size()),
        site_f_(site_.size()),
        start_num_(site_.size()),
        start_den_(site_.size()) {}

  // Replaces the column distances in `row` (kNoZero where a column has no 0) by the distances
  // to the nearest 0 of the image; +infinity everywhere if no column has a 0.
  void transform(float* row, int width) {
    for (int x = 0; x < width; ++x) {
      dy_[static_cast<std::size_t>(x)] = static_cast<std::int32_t>(row[x]);
    }
    build(dy_.data(), width);
    if (count_ == 0) {
      std::fill(row, row + width, std::numeric_limits<float>::infinity());
      return;
    }
    std::size_t k = 0;
    for (int x = 0; x < width; ++x) {
      // Parabola k + 1 takes over from k where it starts; start_den_ > 0.
      while (k + 1 < count_ && start_num_[k + 1] <= std::int64_t{x} * start_den_[k + 1]) ++k;
      const std::int64_t dx = x - site_[k];
      const std::int64_t squared = site_f_[k] + dx * dx;
      // Exact in float below 2^24 (sides up to 2896 px), so the root is correctly rounded.
      row[x] = std::sqrt(static_cast<float>(squared));
    }
  }

 private:
  void build(const std::int32_t* dy, int width) {
    count_ = 0;
    for (int q = 0; q < width; ++q) {
      if (dy[q] >= kNoZero) continue;
      const std::int64_t fq = std::int64_t{dy[q]} * dy[q];
      const std::int64_t q2 = std::int64_t{q} * q;
      std::int64_t num = 0;
      std::int64_t den = 1;
      while (count_ > 0) {
        const std::size_t k = count_ - 1;
        const std::int64_t p = site_[k];
        num = (fq + q2) - (site_f_[k] + p * p);
        den = 2 * (q - p);
        // Parabola k is nowhere lowest if q overtakes it before it starts. The first parabola
        // starts at -infinity and always stays.
        if (k == 0 || num * start_den_[k] > start_num_[k] * den) break;
        --count_;
      }
      site_[count_] = q;
      site_f_[count_] = fq;
      start_num_[count_] = num;
      start_den_[count_] = den;
      ++count_;
    }
  }

  std::vector<std::int32_t> dy_;
  std::vector<std::int32_t> site_;
  std::vector<std::int64_t> site_f_;
  std::vector<std::int64_t> start_num_;
  std::vector<std::int64_t> start_den_;
  std::size_t count_ = 0;
};

// Union-find over provisional labels; a set's root is its smallest label.
class LabelSets {
 public:
  LabelSets() : parent_{0} {}

  std::int32_t make() {
    const auto label = static_cast<std::int32_t>(parent_.size());
    parent_.push_back(label);
    return label;
  }
  std::int32_t find(std::int32_t label) {
    while (parent_[static_cast<std::size_t>(label)] != label) {
      std::int32_t& up = parent_[static_cast<std::size_t>(label)];
      up = parent_[static_cast<std::size_t>(up)];  // path halving
      label = up;
    }
    return label;
  }
  std::int32_t unite(std::int32_t a, std::int32_t b) {
    a = find(a);
    b = find(b);
    if (a > b) std::swap(a, b);
    parent_[static_cast<std::size_t>(b)] = a;
    return a;
  }
  std::size_t size() const { return parent_.size(); }

 private:
  std::vector<std::int32_t> parent_;
};

// One raster pass: each non-zero pixel takes a provisional label, joined with those of its
// already visited 8-neighbours (west, north-west, north, north-east). North touches the other
// three, so their sets already hold it; west and north-west touch each other. So one look at
// north, and at most one union (west or north-west with north-east), per pixel.
std::vector<std::int32_t> provisional_labels(const std::vector<std::uint8_t>& mask, int width,
                                             int height, LabelSets& sets) {
  std::vector<std::int32_t> labels(mask.size(), 0);
  for (int y = 0; y < height; ++y) {
    const std::uint8_t* m = mask.data() + index(0, y, width);
    std::int32_t* row = labels.data() + index(0, y, width);
    const std::int32_t* up = y > 0 ? row - width : nullptr;
    for (int x = 0; x < width; ++x) {
      if (m[x] == 0) continue;
      if (up != nullptr && up[x] != 0) {
        row[x] = up[x];
        continue;
      }
      std::int32_t label = x > 0 ? row[x - 1] : 0;
      if (label == 0 && up != nullptr && x > 0) label = up[x - 1];
      const std::int32_t north_east = up != nullptr && x + 1 < width ? up[x + 1] : 0;
      if (north_east != 0) label = label == 0 ? north_east : sets.unite(label, north_east);
      row[x] = label != 0 ? label : sets.make();
    }
  }
  return labels;
}

// Final label of each provisional one: components numbered by their first 2 x 2 block in
// row-major block order (OpenCV's order, see the header). The four pixels of a block are
// mutually 8-adjacent, so a block meets at most one component.
std::vector<std::int32_t> block_order_numbers(const std::vector<std::int32_t>& provisional,
                                              int width, int height, LabelSets& sets) {
  std::vector<std::int32_t> number_of_root(sets.size(), 0);
  std::int32_t next = 1;
  for (int by = 0; by < height; by += 2) {
    for (int bx = 0; bx < width; bx += 2) {
      for (int y = by; y < std::min(by + 2, height); ++y) {
        for (int x = bx; x < std::min(bx + 2, width); ++x) {
          const std::int32_t label = provisional[index(x, y, width)];
          if (label == 0) continue;
          std::int32_t& number = number_of_root[static_cast<std::size_t>(sets.find(label))];
          if (number == 0) number = next++;
        }
      }
    }
  }
  std::vector<std::int32_t> number(sets.size(), 0);
  for (std::size_t label = 1; label < number.size(); ++label) {
    number[label] =
        number_of_root[static_cast<std::size_t>(sets.find(static_cast<std::int32_t>(label)))];
  }
  return number;
}

}  // namespace

std::vector<float> distance_to_zero(const std::vector<std::uint8_t>& mask, int width, int height) {
  check_shape(mask, width, height, "distance_to_zero");
  std::vector<float> out(mask.size());
  if (out.empty()) return out;
  vertical_distances(mask, width, height, out);
  RowEnvelope envelope(width);
  for (int y = 0; y < height; ++y) envelope.transform(out.data() + index(0, y, width), width);
  return out;
}

ComponentLabels label_components_8(const std::vector<std::uint8_t>& mask, int width, int height) {
  check_shape(mask, width, height, "label_components_8");
  LabelSets sets;
  ComponentLabels out;
  out.labels = provisional_labels(mask, width, height, sets);
  const std::vector<std::int32_t> number = block_order_numbers(out.labels, width, height, sets);
  std::int32_t count = 0;
  for (const std::int32_t n : number) count = std::max(count, n);
  out.area_px.assign(static_cast<std::size_t>(count) + 1, 0);
  for (std::int32_t& label : out.labels) {
    label = number[static_cast<std::size_t>(label)];
    ++out.area_px[static_cast<std::size_t>(label)];
  }
  return out;
}

}  // namespace cmn

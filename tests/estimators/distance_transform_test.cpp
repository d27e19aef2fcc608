#include "estimators/distance_transform.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

// OpenCV is the reference here (the code these functions replace called it); only the tests and
// the benchmarks link it.

namespace cmn {
namespace {

struct Size {
  int width;
  int height;
};

// Every shape that has an edge case of its own: single pixels, single rows and columns, odd and
// even sides (OpenCV's labelling scans 2 x 2 blocks), and the 300 x 200 of the brief.
const std::vector<Size> kSizes = {{1, 1},  {2, 1},   {1, 2},   {2, 2},   {3, 3},
                                  {1, 97}, {97, 1},  {1, 256}, {256, 1}, {5, 7},
                                  {7, 5},  {16, 16}, {33, 17}, {64, 63}, {300, 200}};
// Per cent of non-zero pixels: 0 and 100 are the all-zero and the all-non-zero masks.
const std::vector<int> kDensities = {0, 1, 10, 30, 50, 70, 90, 99, 100};

std::size_t at(int x, int y, int width) {
  return static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
         static_cast<std::size_t>(x);
}

// Non-zero values other than 255 too: both functions must treat every non-zero value alike.
std::vector<std::uint8_t> random_mask(Size size, int density_percent, std::mt19937& rng) {
  std::uniform_int_distribution<int> percent(0, 99);
  std::uniform_int_distribution<int> value(1, 255);
  std::vector<std::uint8_t> mask(at(0, size.height, size.width));
  for (std::uint8_t& m : mask) {
    m = percent(rng) < density_percent ? static_cast<std::uint8_t>(value(rng)) : 0;
  }
  return mask;
}

cv::Mat to_mat(const std::vector<std::uint8_t>& mask, Size size) {
  cv::Mat m(size.height, size.width, CV_8U);
  for (int y = 0; y < size.height; ++y) {
    for (int x = 0; x < size.width; ++x) m.at<std::uint8_t>(y, x) = mask[at(x, y, size.width)];
  }
  return m;
}

std::string describe(Size size, int density, int trial) {
  return std::to_string(size.width) + " x " + std::to_string(size.height) + ", " +
         std::to_string(density) + "% non-zero, trial " + std::to_string(trial);
}

TEST(DistanceTransform, ASingleZeroPixelGivesTheEuclideanDistanceToIt) {
  const int width = 7;
  const int height = 5;
  const int zx = 2;
  const int zy = 3;
  std::vector<std::uint8_t> mask(at(0, height, width), 1);
  mask[at(zx, zy, width)] = 0;
  const std::vector<float> d = distance_to_zero(mask, width, height);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const double expected = std::hypot(x - zx, y - zy);
      EXPECT_NEAR(d[at(x, y, width)], expected, 1e-6) << "(" << x << ", " << y << ")";
    }
  }
  EXPECT_EQ(d[at(zx, zy, width)], 0.0f);
  EXPECT_EQ(d[at(6, 0, width)], 5.0f) << "a 4-3-5 triangle, exactly";
}

TEST(DistanceTransform, TheNearestOfSeveralZerosWins) {
  // 0 . . . . . 0  on one row, and a zero two rows below the middle.
  const int width = 7;
  const int height = 3;
  std::vector<std::uint8_t> mask(at(0, height, width), 255);
  mask[at(0, 0, width)] = 0;
  mask[at(6, 0, width)] = 0;
  mask[at(3, 2, width)] = 0;
  const std::vector<float> d = distance_to_zero(mask, width, height);
  EXPECT_EQ(d[at(1, 0, width)], 1.0f);
  EXPECT_EQ(d[at(5, 0, width)], 1.0f);
  EXPECT_EQ(d[at(3, 0, width)], 2.0f) << "the zero below (2) beats the ones beside (3)";
  EXPECT_EQ(d[at(2, 0, width)], 2.0f) << "(0, 0) and (3, 2): 2 and sqrt(5)";
  EXPECT_EQ(d[at(1, 2, width)], 2.0f) << "(3, 2) and (0, 0): 2 and sqrt(5)";
  EXPECT_EQ(d[at(0, 2, width)], 2.0f) << "(0, 0) two up, (3, 2) three across";
  EXPECT_EQ(d[at(6, 2, width)], 2.0f);
  EXPECT_EQ(d[at(5, 1, width)], std::sqrt(2.0f)) << "(6, 0) diagonally";
}

TEST(DistanceTransform, AllZeroIsZeroAndNoZeroIsInfinite) {
  const std::vector<float> zeros = distance_to_zero(std::vector<std::uint8_t>(12, 0), 4, 3);
  for (const float d : zeros) EXPECT_EQ(d, 0.0f);
  const std::vector<float> none = distance_to_zero(std::vector<std::uint8_t>(12, 9), 4, 3);
  for (const float d : none) EXPECT_EQ(d, std::numeric_limits<float>::infinity());
}

TEST(DistanceTransform, LongDistancesAreExact) {
  // One zero in a corner of 2000 x 3: every squared distance is an integer below 2^24, so the
  // float result is the correctly rounded root.
  const int width = 2000;
  const int height = 3;
  std::vector<std::uint8_t> mask(at(0, height, width), 1);
  mask[at(0, 0, width)] = 0;
  const std::vector<float> d = distance_to_zero(mask, width, height);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      ASSERT_EQ(d[at(x, y, width)], std::sqrt(static_cast<float>(x * x + y * y)))
          << "(" << x << ", " << y << ")";
    }
  }
}

TEST(DistanceTransform, AnEmptyImageGivesAnEmptyResult) {
  EXPECT_TRUE(distance_to_zero({}, 0, 0).empty());
  EXPECT_TRUE(distance_to_zero({}, 5, 0).empty());
  EXPECT_TRUE(label_components_8({}, 0, 7).labels.empty());
  EXPECT_EQ(label_components_8({}, 0, 7).count(), 0);
}

TEST(DistanceTransform, AMaskOfTheWrongSizeOrShapeThrows) {
  EXPECT_THROW(distance_to_zero(std::vector<std::uint8_t>(11, 0), 4, 3), std::invalid_argument);
  EXPECT_THROW(distance_to_zero({}, -1, 0), std::invalid_argument);
  EXPECT_THROW(distance_to_zero({}, 0, kMaxSidePx + 1), std::invalid_argument);
  EXPECT_THROW(label_components_8(std::vector<std::uint8_t>(13, 0), 4, 3), std::invalid_argument);
}

// The reference: what signed_distance_field.cpp and world_sim.cpp called before.
TEST(DistanceTransform, MatchesOpenCvsPreciseL2OnRandomMasks) {
  std::mt19937 rng(20240611);
  for (const Size size : kSizes) {
    for (const int density : kDensities) {
      for (int trial = 0; trial < 3; ++trial) {
        const std::vector<std::uint8_t> mask = random_mask(size, density, rng);
        const std::vector<float> ours = distance_to_zero(mask, size.width, size.height);
        cv::Mat reference;
        cv::distanceTransform(to_mat(mask, size), reference, cv::DIST_L2, cv::DIST_MASK_PRECISE,
                              CV_32F);
        float worst = 0.0f;
        for (int y = 0; y < size.height; ++y) {
          for (int x = 0; x < size.width; ++x) {
            const float a = ours[at(x, y, size.width)];
            const float b = reference.at<float>(y, x);
            // No zero pixel at all: OpenCV says about 3.2e7, we say infinity; callers clamp.
            if (std::isinf(a) && b > 1e7f) continue;
            worst = std::max(worst, std::abs(a - b));
          }
        }
        EXPECT_LE(worst, 1e-4f) << describe(size, density, trial);
      }
    }
  }
}

TEST(DistanceTransformLabels, DiagonalNeighboursJoinAndAreasCount) {
  // 1 . . 1
  // . 1 . 1
  // . . . 1
  // 1 1 . .
  const int width = 4;
  const std::vector<std::uint8_t> mask = {1, 0, 0, 1,  //
                                          0, 1, 0, 1,  //
                                          0, 0, 0, 1,  //
                                          1, 1, 0, 0};
  const ComponentLabels c = label_components_8(mask, width, 4);
  ASSERT_EQ(c.count(), 3);
  EXPECT_EQ(c.labels[at(0, 0, width)], 1);
  EXPECT_EQ(c.labels[at(1, 1, width)], 1) << "diagonal to (0, 0)";
  EXPECT_EQ(c.labels[at(3, 0, width)], 2);
  EXPECT_EQ(c.labels[at(3, 2, width)], 2);
  EXPECT_EQ(c.labels[at(0, 3, width)], 3);
  EXPECT_EQ(c.labels[at(1, 3, width)], 3);
  EXPECT_EQ(c.labels[at(2, 2, width)], 0);
  EXPECT_EQ(c.area_px, (std::vector<std::int32_t>{9, 2, 3, 2})) << "background first";
}

TEST(DistanceTransformLabels, AUShapeMergedAtTheBottomIsOneComponent) {
  // Two arms that meet only on the last row, and a V that meets by a diagonal.
  const int width = 7;
  const std::vector<std::uint8_t> mask = {1, 0, 1, 0, 1, 0, 1,  //
                                          1, 0, 1, 0, 0, 1, 0,  //
                                          1, 1, 1, 0, 0, 0, 0};
  const ComponentLabels c = label_components_8(mask, width, 3);
  ASSERT_EQ(c.count(), 2);
  for (const std::size_t i : {at(0, 0, width), at(2, 0, width), at(1, 2, width)}) {
    EXPECT_EQ(c.labels[i], 1);
  }
  for (const std::size_t i : {at(4, 0, width), at(6, 0, width), at(5, 1, width)}) {
    EXPECT_EQ(c.labels[i], 2);
  }
  EXPECT_EQ(c.area_px[1], 7);
  EXPECT_EQ(c.area_px[2], 3);
}

TEST(DistanceTransformLabels, NumbersComponentsByTheirFirstTwoByTwoBlock) {
  // A at (5, 0) comes first in raster order, but B at (0, 1) shares the first 2 x 2 block row
  // and comes first in block order: OpenCV labels B 1 and A 2, and so must we.
  const int width = 8;
  std::vector<std::uint8_t> mask(at(0, 4, width), 0);
  mask[at(5, 0, width)] = 1;
  mask[at(0, 1, width)] = 1;
  mask[at(3, 2, width)] = 1;  // C: the next block row
  const ComponentLabels c = label_components_8(mask, width, 4);
  ASSERT_EQ(c.count(), 3);
  EXPECT_EQ(c.labels[at(0, 1, width)], 1);
  EXPECT_EQ(c.labels[at(5, 0, width)], 2);
  EXPECT_EQ(c.labels[at(3, 2, width)], 3);

  cv::Mat labels, stats, centroids;
  ASSERT_EQ(cv::connectedComponentsWithStats(to_mat(mask, {width, 4}), labels, stats, centroids,
                                             8, CV_32S),
            4);
  EXPECT_EQ(labels.at<int>(1, 0), 1) << "OpenCV's order, which the test above assumes";
  EXPECT_EQ(labels.at<int>(0, 5), 2);
  EXPECT_EQ(labels.at<int>(2, 3), 3);
}

TEST(DistanceTransformLabels, MatchOpenCvsConnectedComponentsOnRandomMasks) {
  std::mt19937 rng(7);
  for (const Size size : kSizes) {
    for (const int density : kDensities) {
      for (int trial = 0; trial < 3; ++trial) {
        const std::vector<std::uint8_t> mask = random_mask(size, density, rng);
        const ComponentLabels ours = label_components_8(mask, size.width, size.height);
        cv::Mat labels, stats, centroids;
        const int count = cv::connectedComponentsWithStats(to_mat(mask, size), labels, stats,
                                                           centroids, 8, CV_32S);
        ASSERT_EQ(ours.count() + 1, count) << describe(size, density, trial);
        int mismatched = 0;
        for (int y = 0; y < size.height; ++y) {
          for (int x = 0; x < size.width; ++x) {
            if (ours.labels[at(x, y, size.width)] != labels.at<int>(y, x)) ++mismatched;
          }
        }
        EXPECT_EQ(mismatched, 0) << describe(size, density, trial);
        for (int label = 0; label < count; ++label) {
          EXPECT_EQ(ours.area_px[static_cast<std::size_t>(label)],
                    stats.at<int>(label, cv::CC_STAT_AREA))
              << "label " << label << ", " << describe(size, density, trial);
        }
      }
    }
  }
}

}  // namespace
}  // namespace cmn

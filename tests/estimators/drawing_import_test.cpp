#include "estimators/map_io/drawing_import.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "estimators/map_io/map_io_error.hpp"
#include "tests/support/temp_dir.hpp"

namespace cmn {
namespace {

using ::testing::HasSubstr;

const std::filesystem::path kPhoto =
    std::filesystem::path(CMN_SOURCE_DIR) / "configs/maps/hand_drawn_exp120.jpg";

struct Structure {
  std::size_t free_regions = 0;
  std::vector<cv::Rect> obstacles;  // 8-connected occupied blobs, bounding boxes
  std::vector<int> obstacle_area;
  cv::Rect free_box;
  bool ring_occupied = true;
};

Structure structure_of(const CoarseMap& m) {
  Structure s;
  s.free_regions = free_components(m).count();
  cv::Mat occ(m.rows(), m.cols(), CV_8U), freem(m.rows(), m.cols(), CV_8U);
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < m.cols(); ++c) {
      const bool o = m.at({r, c}) != Cell::kFree;
      occ.at<std::uint8_t>(r, c) = o ? 255 : 0;
      freem.at<std::uint8_t>(r, c) = o ? 0 : 255;
      if ((r == 0 || c == 0 || r == m.rows() - 1 || c == m.cols() - 1) && !o) s.ring_occupied = false;
    }
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(occ, labels, stats, centroids, 8, CV_32S);
  for (int i = 1; i < n; ++i) {
    s.obstacles.emplace_back(stats.at<int>(i, cv::CC_STAT_LEFT), stats.at<int>(i, cv::CC_STAT_TOP),
                             stats.at<int>(i, cv::CC_STAT_WIDTH), stats.at<int>(i, cv::CC_STAT_HEIGHT));
    s.obstacle_area.push_back(stats.at<int>(i, cv::CC_STAT_AREA));
  }
  s.free_box = cv::boundingRect(freem);
  return s;
}

// The thesis's phone photo of a marker sketch (yellow paper, wooden table visible above and left
// of it). What a user needs from it, at every granularity a user would pick:
class HandDrawnPhoto : public ::testing::TestWithParam<int> {};

TEST_P(HandDrawnPhoto, ConvertsToTheRoomWithDefaults) {
  DrawingImportParams p;
  p.cells_across = GetParam();
  const CoarseMap m = import_drawing_file(kPhoto, p);
  const Structure s = structure_of(m);

  // The drawing is landscape, about 3:2 after cropping to it.
  EXPECT_EQ(m.cols(), GetParam());
  EXPECT_NEAR(static_cast<double>(m.rows()) / m.cols(), 0.69, 0.05);
  // One connected free region: the room.
  EXPECT_EQ(s.free_regions, 1u);
  // Closed outer walls: nothing free on the map's edge.
  EXPECT_TRUE(s.ring_occupied);
  // The walls (with everything drawn against them) are one obstacle that spans the map; each of
  // the five free-standing table blocks is an obstacle of its own.
  ASSERT_EQ(s.obstacles.size(), 6u);
  EXPECT_EQ(s.obstacles[0], cv::Rect(0, 0, m.cols(), m.rows()));
  for (std::size_t i = 1; i < s.obstacles.size(); ++i) {
    const cv::Rect& t = s.obstacles[i];
    EXPECT_GT(t.x, 0);
    EXPECT_GT(t.y, 0);
    // A table block is roughly a fifth of the room wide and an eighth to a sixth of it high.
    EXPECT_NEAR(static_cast<double>(t.width) / m.cols(), 0.2, 0.06) << "block " << i;
    EXPECT_NEAR(static_cast<double>(t.height) / m.rows(), 0.17, 0.07) << "block " << i;
  }
  // No trace of the table or the paper margin: the room fills the map up to thin walls on the
  // left and right, the thick hatched walls at top and bottom (each under a sixth of the height).
  EXPECT_LE(s.free_box.x, std::max(2, m.cols() / 20));
  EXPECT_GE(s.free_box.br().x, m.cols() - std::max(2, m.cols() / 20));
  EXPECT_LE(s.free_box.y, m.rows() / 6);
  EXPECT_GE(s.free_box.br().y, m.rows() - m.rows() / 6);
  EXPECT_NEAR(m.free_fraction(), 0.42, 0.06);
}

INSTANTIATE_TEST_SUITE_P(Granularity, HandDrawnPhoto, ::testing::Values(60, 80, 100, 120));

TEST(DrawingImport, RecordsProcessingAndSource) {
  DrawingImportParams p;
  p.cells_across = 60;
  p.nominal_cell_size_m = 0.15;
  DrawingImportStages st;
  const CoarseMap m = import_drawing_file(kPhoto, p, &st);
  EXPECT_EQ(m.metadata().source, "hand_drawn_exp120.jpg");
  EXPECT_THAT(m.metadata().processing, HasSubstr("cells_across=60"));
  EXPECT_EQ(m.metadata().nominal_cell_size_m, 0.15);
  // The sheet was found: four corners, inside the photo, enclosing most of it.
  ASSERT_EQ(st.paper_corners.size(), 4u);
  EXPECT_GT(cv::contourArea(st.paper_corners), 0.8 * 4032 * 3024);
}

// A synthetic photo: white sheet with a drawn room (outline, one block) on a mid-grey table,
// seen at an angle, with optional light-on-dark colours.
cv::Mat synthetic_photo(bool light_on_dark, bool perspective) {
  const int w = 800, h = 600;
  const cv::Scalar paper = light_on_dark ? cv::Scalar(30, 30, 30) : cv::Scalar(235, 235, 235);
  const cv::Scalar ink = light_on_dark ? cv::Scalar(240, 240, 240) : cv::Scalar(20, 20, 60);
  cv::Mat sheet(h, w, CV_8UC3, paper);
  cv::rectangle(sheet, cv::Rect(100, 100, 600, 400), ink, 12);         // outer walls
  cv::rectangle(sheet, cv::Rect(300, 220, 150, 100), ink, cv::FILLED);  // a table
  cv::putText(sheet, "tiny print", cv::Point(600, 60), cv::FONT_HERSHEY_PLAIN, 0.8, ink, 1);
  const cv::Scalar table = light_on_dark ? cv::Scalar(140, 140, 140) : cv::Scalar(70, 100, 130);
  cv::Mat photo(900, 1200, CV_8UC3, table);
  const std::vector<cv::Point2f> src = {{0, 0}, {800, 0}, {800, 600}, {0, 600}};
  const std::vector<cv::Point2f> dst =
      perspective ? std::vector<cv::Point2f>{{250, 120}, {1000, 170}, {1080, 820}, {150, 760}}
                  : std::vector<cv::Point2f>{{200, 150}, {1000, 150}, {1000, 750}, {200, 750}};
  cv::Mat warped, mask;
  const cv::Mat hm = cv::getPerspectiveTransform(src, dst);
  cv::warpPerspective(sheet, warped, hm, photo.size());
  cv::warpPerspective(cv::Mat(h, w, CV_8U, cv::Scalar(255)), mask, hm, photo.size());
  warped.copyTo(photo, mask);
  return photo;
}

// `frame` is the part of the sheet the map should cover (the outline when cropped, the sheet when
// not), in sheet pixels.
void expect_room_with_one_table(const CoarseMap& m, const cv::Rect& frame = {100, 100, 600, 400}) {
  const Structure s = structure_of(m);
  EXPECT_EQ(s.free_regions, 1u);
  EXPECT_TRUE(s.ring_occupied);
  ASSERT_EQ(s.obstacles.size(), 2u);
  EXPECT_EQ(s.obstacles[0], cv::Rect(0, 0, m.cols(), m.rows()));
  // The table (sheet x 300..450, y 220..320) where it was drawn.
  const cv::Rect& t = s.obstacles[1];
  const double fx = static_cast<double>(frame.width) / m.cols();
  EXPECT_NEAR(t.width * fx, 150.0, 2 * fx);
  EXPECT_NEAR(frame.x + (t.x + 0.5 * t.width) * fx, 375.0, 2 * fx);
  EXPECT_NEAR(frame.y + (t.y + 0.5 * t.height) * fx, 270.0, 2 * fx);
  EXPECT_NEAR(static_cast<double>(m.rows()) / m.cols(),
              static_cast<double>(frame.height) / frame.width, 0.05);
}

TEST(DrawingImport, RectifiesAPaperPhotographedAtAnAngle) {
  DrawingImportParams p;
  p.cells_across = 60;
  DrawingImportStages st;
  const CoarseMap m = import_drawing(synthetic_photo(false, true), p, &st);
  expect_room_with_one_table(m);
  ASSERT_EQ(st.paper_corners.size(), 4u);
  EXPECT_NEAR(st.paper_corners[0].x, 250, 15);
  EXPECT_NEAR(st.paper_corners[2].y, 820, 15);
}

TEST(DrawingImport, InvertReadsLightOnDark) {
  DrawingImportParams p;
  p.cells_across = 60;
  p.invert = true;
  p.crop = false;  // a dark sheet on a lighter table: no bright sheet to find
  const cv::Mat photo = synthetic_photo(true, false);
  const CoarseMap m = import_drawing(photo(cv::Rect(200, 150, 800, 600)), p);
  expect_room_with_one_table(m, {0, 0, 800, 600});
}

// Lit from one side: the far side of the sheet is darker than the ink on the near side, so no
// single threshold works; the local-mean threshold does.
TEST(DrawingImport, AdaptiveThresholdCopesWithUnevenLight) {
  cv::Mat img(400, 600, CV_8U);
  for (int c = 0; c < img.cols; ++c) img.col(c).setTo(static_cast<int>(250 - 0.25 * c));
  cv::Mat ink_layer = img.clone();
  cv::rectangle(ink_layer, cv::Rect(20, 20, 560, 360), 0, 8);
  cv::rectangle(ink_layer, cv::Rect(250, 150, 60, 60), 0, 8);  // a table drawn as an outline
  // Ink is 60% darker than the paper under it: on the right, paper is darker than left ink.
  cv::Mat photo;
  cv::addWeighted(img, 0.4, ink_layer, 0.6, 0.0, photo);
  cv::Mat mask = ink_layer == 0;
  img.copyTo(photo, ~mask);

  DrawingImportParams p;
  p.crop = false;
  p.cells_across = 60;
  p.threshold = 150;
  const double fixed_free = import_drawing(photo, p).free_fraction();

  p.threshold.reset();
  p.adaptive = true;
  const CoarseMap m = import_drawing(photo, p);
  const Structure s = structure_of(m);
  EXPECT_EQ(s.free_regions, 1u);
  ASSERT_EQ(s.obstacles.size(), 2u);
  // The outlined table's inside is a closed free island: filled as an obstacle of its own.
  EXPECT_EQ(m.at({18, 28}), Cell::kOccupied);
  // Any one threshold reads the darker side as ink and loses much of the room.
  EXPECT_LT(fixed_free, 0.8 * m.free_fraction());
}

TEST(DrawingImport, FixedThresholdOnACleanDrawing) {
  DrawingImportParams p;
  p.cells_across = 60;
  p.threshold = 128;
  expect_room_with_one_table(import_drawing(synthetic_photo(false, false), p));
}

TEST(DrawingImport, TransparentPixelsAreFree) {
  // An RGBA drawing whose "white" is transparent black, as some paint programs save it.
  cv::Mat img(300, 400, CV_8UC4, cv::Scalar(0, 0, 0, 0));
  cv::rectangle(img, cv::Rect(20, 20, 360, 260), cv::Scalar(0, 0, 0, 255), 8);
  cv::rectangle(img, cv::Rect(150, 100, 100, 80), cv::Scalar(0, 0, 0, 255), cv::FILLED);
  DrawingImportParams p;
  p.cells_across = 40;
  p.crop = false;
  p.threshold = 128;
  const CoarseMap m = import_drawing(img, p);
  const Structure s = structure_of(m);
  EXPECT_EQ(s.free_regions, 1u);
  EXPECT_EQ(s.obstacles.size(), 2u);
}

TEST(DrawingImport, CleanUpRemovesSpecksAndIslands) {
  cv::Mat img(400, 400, CV_8U, cv::Scalar(255));
  cv::rectangle(img, cv::Rect(10, 10, 380, 380), 0, 10);
  cv::circle(img, cv::Point(200, 200), 2, 0, cv::FILLED);            // a speck of dirt
  cv::rectangle(img, cv::Rect(300, 300, 60, 60), 0, 6);               // a closed tiny box
  DrawingImportParams p;
  p.crop = false;
  p.threshold = 128;
  p.cells_across = 50;
  const CoarseMap m = import_drawing(img, p);
  EXPECT_EQ(m.at({25, 25}), Cell::kFree);            // the speck is gone
  EXPECT_EQ(m.at({41, 41}), Cell::kOccupied);        // the box's inside is an island: filled
  EXPECT_EQ(free_components(m).count(), 1u);
  // With clean-up off, both remain.
  p.min_speck_cells = 0;
  p.min_region_fraction = 0.0;
  const CoarseMap raw = import_drawing(img, p);
  EXPECT_EQ(free_components(raw).count(), 2u);
}

TEST(DrawingImport, ScaleFactorSetsTheGrid) {
  cv::Mat img(200, 300, CV_8U, cv::Scalar(255));
  cv::rectangle(img, cv::Rect(0, 0, 300, 200), 0, 6);
  DrawingImportParams p;
  p.crop = false;
  p.scale = 0.1;
  const CoarseMap m = import_drawing(img, p);
  EXPECT_EQ(m.cols(), 30);
  EXPECT_EQ(m.rows(), 20);
}

TEST(DrawingImport, BadParametersAreRejected) {
  const cv::Mat img(50, 50, CV_8U, cv::Scalar(255));
  DrawingImportParams p;
  p.threshold = 300;
  EXPECT_THROW(import_drawing(img, p), std::invalid_argument);
  p = {};
  p.cells_across = 1;
  EXPECT_THROW(import_drawing(img, p), std::invalid_argument);
  p = {};
  p.scale = -1.0;
  EXPECT_THROW(import_drawing(img, p), std::invalid_argument);
  p = {};
  p.ink_fraction = 0.0;
  EXPECT_THROW(import_drawing(img, p), std::invalid_argument);
  p = {};
  p.adaptive = true;
  p.adaptive_block_px = 4;
  EXPECT_THROW(import_drawing(img, p), std::invalid_argument);
}

TEST(DrawingImport, RefusesResultsOverTheCellLimit) {
  const cv::Mat img(100, 100, CV_8U, cv::Scalar(255));
  DrawingImportParams p;
  p.crop = false;
  p.scale = 50.0;  // 5000 cells a side
  try {
    import_drawing(img, p);
    FAIL() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("4000"));
  }
}

TEST(DrawingImport, BlankPaperHasNothingDrawn) {
  cv::Mat photo(600, 800, CV_8U, cv::Scalar(60));
  cv::rectangle(photo, cv::Rect(100, 100, 600, 400), 230, cv::FILLED);
  try {
    import_drawing(photo, DrawingImportParams{});
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("nothing is drawn"));
  }
}

TEST(DrawingImport, AllInkHasNoFreeCell) {
  const cv::Mat img(100, 100, CV_8U, cv::Scalar(0));
  DrawingImportParams p;
  p.crop = false;
  p.threshold = 128;
  p.cells_across = 10;
  EXPECT_THROW(import_drawing(img, p), std::runtime_error);
}

TEST(DrawingImport, FileErrorsNameTheFile) {
  const cmn::testing::TempDir tmp("cmn_drawing_import_test");
  const auto& dir = tmp.path();
  try {
    import_drawing_file(dir / "missing.png", {});
    FAIL();
  } catch (const MapIoError& e) {
    EXPECT_THAT(e.what(), HasSubstr("missing.png"));
    EXPECT_THAT(e.what(), HasSubstr("no such file"));
  }
  // A JPEG cut in half still decodes partly in some decoders; a PNG cut short does not.
  std::vector<std::uint8_t> png;
  cv::imencode(".png", cv::Mat(64, 64, CV_8U, cv::Scalar(128)), png);
  png.resize(png.size() / 2);
  const auto trunc = dir / "truncated.png";
  {
    std::FILE* f = std::fopen(trunc.c_str(), "wb");
    ASSERT_NE(f, nullptr);
    std::fwrite(png.data(), 1, png.size(), f);
    std::fclose(f);
  }
  try {
    import_drawing_file(trunc, {});
    FAIL();
  } catch (const MapIoError& e) {
    EXPECT_THAT(e.what(), HasSubstr("truncated.png"));
  }
  // An all-black image: the pipeline's reason, with the file name in front.
  const auto black = dir / "black.png";
  cv::imwrite(black.string(), cv::Mat(64, 64, CV_8U, cv::Scalar(0)));
  DrawingImportParams p;
  p.crop = false;
  p.threshold = 128;
  try {
    import_drawing_file(black, p);
    FAIL();
  } catch (const MapIoError& e) {
    EXPECT_THAT(e.what(), HasSubstr("black.png: "));
    EXPECT_THAT(e.what(), HasSubstr("no free cell"));
  }
}

}  // namespace
}  // namespace cmn

#include "tests/support/temp_dir.hpp"
#include "estimators/map_io/map_file.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <string>
#include <vector>

#include "estimators/map_io/image.hpp"
#include "estimators/map_io/map_io_error.hpp"

namespace cmn {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::HasSubstr;

using cmn::testing::TempDir;

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const MapIoError& e) {
    return e.what();
  }
  return "no error";
}

CoarseMap random_map(int rows, int cols, bool with_unknown, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> kind(0, with_unknown ? 2 : 1);
  CoarseMap map(rows, cols);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) map.set({r, c}, static_cast<Cell>(kind(rng)));
  }
  return map;
}

// ---- Dispatch. ----

TEST(MapFileKind, ByExtensionCaseInsensitive) {
  EXPECT_EQ(map_file_kind("a/b.cmap"), MapFileKind::kCmap);
  EXPECT_EQ(map_file_kind("B.CMAP"), MapFileKind::kCmap);
  EXPECT_EQ(map_file_kind("x.Png"), MapFileKind::kImage);
  EXPECT_EQ(map_file_kind("x.pgm"), MapFileKind::kImage);
  EXPECT_EQ(map_file_kind("x.BMP"), MapFileKind::kImage);
  EXPECT_EQ(map_file_kind("x.JPG"), MapFileKind::kImage);
  EXPECT_EQ(map_file_kind("x.jpeg"), MapFileKind::kImage);
  EXPECT_EQ(map_file_kind("x.YAML"), MapFileKind::kRosYaml);
  EXPECT_EQ(map_file_kind("x.yml"), MapFileKind::kRosYaml);
}

TEST(MapFileKind, UnknownExtensionListsTheKnownOnes) {
  EXPECT_THAT(error_of([] { map_file_kind("maps/room.tiff"); }),
              AllOf(HasSubstr("room.tiff"), HasSubstr("unknown map file extension '.tiff'"),
                    HasSubstr(".cmap, .png, .pgm"), HasSubstr(".yaml")));
  EXPECT_THAT(error_of([] { map_file_kind("noext"); }), HasSubstr("extension ''"));
  EXPECT_THAT(error_of([] { save_coarse_map(CoarseMap(1, 1), "/tmp/x.gif"); }), HasSubstr("'.gif'"));
}

// ---- The thesis's coarse maps. ----

struct ThesisPng {
  const char* name;
  int cols;
  int rows;
  std::size_t free;  // counted by an independent stdlib-only PNG decoder
};

TEST(MapFileThesis, CoarsePngsLoadExactly) {
  const fs::path root = CMN_SHARED_MAPS;
  if (!fs::is_directory(root)) GTEST_SKIP() << "no shared maps at " << root;
  const std::vector<ThesisPng> pngs = {
      {"cmn_exp120_coarse/exp120_v1.png", 50, 30, 854},
      {"cmn_exp120_coarse/exp120_v2.png", 50, 30, 920},
      {"cmn_exp120_coarse/exp120_v3.png", 30, 18, 323},
      {"cmn_exp120_coarse/exp120_smaller.png", 30, 15, 291},   // RGBA
      {"cmn_exp120_coarse/exp120_smallest.png", 15, 8, 75},    // RGBA
      {"cmn_eudora_coarse/eudora_coarse_mpp_03.png", 23, 18, 258},
      {"cmn_eudora_coarse/eudora_coarse_mpp_04.png", 17, 13, 129},
      {"cmn_eudora_coarse/eudora_coarse_mpp_05.png", 14, 11, 100},
      {"cmn_exp120_handdrawn/hand_drawn_map_final_good.png", 117, 72, 5114},
      {"cmn_exp120_handdrawn/hand_drawn_map_thresholded.png", 84, 50, 2265},
  };
  for (const ThesisPng& png : pngs) {
    SCOPED_TRACE(png.name);
    const CoarseMap map = load_coarse_map(root / png.name);
    EXPECT_EQ(map.cols(), png.cols);
    EXPECT_EQ(map.rows(), png.rows);
    EXPECT_EQ(map.count(Cell::kFree), png.free);
    EXPECT_EQ(map.count(Cell::kOccupied), map.cells().size() - png.free);
    EXPECT_FALSE(map.has_unknown());
    EXPECT_EQ(map.metadata().source, fs::path(png.name).filename().string());
  }
}

TEST(MapFileThesis, Exp120V1WhitePixelsAreExactlyTheFreeCells) {
  const fs::path root = CMN_SHARED_MAPS;
  if (!fs::is_directory(root)) GTEST_SKIP() << "no shared maps at " << root;
  const CoarseMap map = load_coarse_map(root / "cmn_exp120_coarse/exp120_v1.png");
  const cv::Mat grey = cv::imread((root / "cmn_exp120_coarse/exp120_v1.png").string(), cv::IMREAD_GRAYSCALE);
  ASSERT_EQ(grey.rows, map.rows());
  for (int r = 0; r < map.rows(); ++r) {
    for (int c = 0; c < map.cols(); ++c) {
      EXPECT_EQ(map.at({r, c}) == Cell::kFree, grey.at<std::uint8_t>(r, c) == 255) << r << "," << c;
    }
  }
}

// ---- Image semantics. ----

TEST(MapFileImage, ThresholdAt128AndTransparentIsFree) {
  TempDir dir;
  cv::Mat bgra(1, 5, CV_8UC4);
  bgra.at<cv::Vec4b>(0, 0) = {127, 127, 127, 255};  // occupied
  bgra.at<cv::Vec4b>(0, 1) = {128, 128, 128, 255};  // free
  bgra.at<cv::Vec4b>(0, 2) = {0, 0, 0, 0};          // transparent: free
  bgra.at<cv::Vec4b>(0, 3) = {0, 0, 0, 1};          // nearly transparent black: occupied
  bgra.at<cv::Vec4b>(0, 4) = {0, 255, 129, 255};    // mean 128: free
  ASSERT_TRUE(cv::imwrite((dir / "t.png").string(), bgra));
  const CoarseMap map = load_coarse_map(dir / "t.png");
  EXPECT_EQ(map.cells(), (std::vector<Cell>{Cell::kOccupied, Cell::kFree, Cell::kFree,
                                            Cell::kOccupied, Cell::kFree}));
}

TEST(MapFileImage, LargerThanACoarseMapSuggestsConvert) {
  TempDir dir;
  {
    std::ofstream out(dir / "big.pgm", std::ios::binary);
    out << "P5\n" << CoarseMap::kMaxSideCells + 1 << " 1\n255\n"
        << std::string(static_cast<std::size_t>(CoarseMap::kMaxSideCells) + 1, '\xFF');
  }
  EXPECT_THAT(error_of([&] { load_coarse_map(dir / "big.pgm"); }),
              AllOf(HasSubstr("big.pgm"), HasSubstr("4001x1"), HasSubstr("cmn-map convert")));
  std::ofstream(dir / "big.yaml") << "image: big.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n"
                                     "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
  EXPECT_THAT(error_of([&] { load_coarse_map(dir / "big.yaml"); }),
              AllOf(HasSubstr("big.yaml"), HasSubstr("4001x1"), HasSubstr("cmn-map convert")));
}

TEST(MapFileImage, UnreadableImageNamesTheFile) {
  TempDir dir;
  std::ofstream(dir / "junk.png") << "not a png at all";
  EXPECT_THAT(error_of([&] { load_coarse_map(dir / "junk.png"); }),
              AllOf(HasSubstr("junk.png"), HasSubstr("not an image")));
  EXPECT_THAT(error_of([&] { load_coarse_map(dir / "absent.bmp"); }),
              AllOf(HasSubstr("absent.bmp"), HasSubstr("no such file")));
}

// ---- Saving and reading back. ----

TEST(MapFileSave, CmapAndYamlKeepEverythingIncludingUnknown) {
  TempDir dir;
  CoarseMap map = random_map(13, 21, true, 5);
  map.metadata().nominal_cell_size_m = 0.4;
  save_coarse_map(map, dir / "m.cmap");
  EXPECT_EQ(load_coarse_map(dir / "m.cmap"), map);

  save_coarse_map(map, dir / "m.yaml");
  const CoarseMap from_yaml = load_coarse_map(dir / "m.yaml");
  EXPECT_EQ(from_yaml.cells(), map.cells());
  EXPECT_EQ(from_yaml.metadata().nominal_cell_size_m, 0.4);
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{"m.cmap", "m.pgm", "m.yaml"}));
}

TEST(MapFileSave, YamlWithoutCellSizeRecordsOneMetre) {
  TempDir dir;
  save_coarse_map(random_map(3, 3, false, 1), dir / "m.yaml");
  EXPECT_EQ(load_coarse_map(dir / "m.yaml").metadata().nominal_cell_size_m, 1.0);
}

TEST(MapFileSave, ImagesRoundTripFreeAndOccupied) {
  TempDir dir;
  const CoarseMap map = random_map(17, 29, false, 9);
  for (const std::string name : {"m.png", "m.pgm", "M.PNG"}) {
    SCOPED_TRACE(name);
    save_coarse_map(map, dir / name);
    EXPECT_EQ(load_coarse_map(dir / name).cells(), map.cells());
  }
}

TEST(MapFileSave, ImageValuesAndUnknownReadsBackAsFree) {
  TempDir dir;
  CoarseMap map(1, 3);
  map.set({0, 0}, Cell::kOccupied);
  map.set({0, 2}, Cell::kUnknown);
  save_coarse_map(map, dir / "m.png");
  const cv::Mat grey = cv::imread((dir / "m.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(grey.type(), CV_8UC1);
  EXPECT_EQ(grey.at<std::uint8_t>(0, 0), 0);
  EXPECT_EQ(grey.at<std::uint8_t>(0, 1), 255);
  EXPECT_EQ(grey.at<std::uint8_t>(0, 2), 128);
  EXPECT_EQ(load_coarse_map(dir / "m.png").at({0, 2}), Cell::kFree);
}

TEST(MapFileSave, PgmIsBinaryGreyWithTheSameValues) {
  TempDir dir;
  CoarseMap map(1, 3);
  map.set({0, 0}, Cell::kOccupied);
  map.set({0, 2}, Cell::kUnknown);
  save_coarse_map(map, dir / "m.pgm");
  const cv::Mat grey = cv::imread((dir / "m.pgm").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(grey.type(), CV_8UC1);
  EXPECT_EQ(grey.at<std::uint8_t>(0, 0), 0);
  EXPECT_EQ(grey.at<std::uint8_t>(0, 1), 255);
  EXPECT_EQ(grey.at<std::uint8_t>(0, 2), 128);
}

TEST(MapFileSave, JpegAndBmpAreRefused) {
  TempDir dir;
  EXPECT_THAT(error_of([&] { save_coarse_map(CoarseMap(2, 2), dir / "m.jpg"); }),
              AllOf(HasSubstr("m.jpg"), HasSubstr("lossy")));
  // cmnd would not read a BMP back.
  EXPECT_THAT(error_of([&] { save_coarse_map(CoarseMap(2, 2), dir / "m.bmp"); }),
              AllOf(HasSubstr("m.bmp"), HasSubstr("BMP is not written"), HasSubstr(".png")));
  EXPECT_TRUE(dir.entries().empty());
}

// cmnd reads PNG and PGM / PPM only; a photo format behind an image extension is refused by name.
TEST(MapFileImage, JpegAndBmpAreRefusedByNameOnLoading) {
  TempDir dir;
  std::vector<std::uint8_t> bytes;
  ASSERT_TRUE(cv::imencode(".jpg", cv::Mat(8, 8, CV_8UC3, cv::Scalar(255, 255, 255)), bytes));
  std::ofstream(dir / "m.jpg", std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()),
                                                      static_cast<std::streamsize>(bytes.size()));
  EXPECT_THAT(error_of([&] { load_coarse_map(dir / "m.jpg"); }),
              AllOf(HasSubstr("m.jpg"), HasSubstr("a JPEG"), HasSubstr("cmn-map")));
  ASSERT_TRUE(cv::imencode(".bmp", cv::Mat(8, 8, CV_8UC1, cv::Scalar(255)), bytes));
  std::ofstream(dir / "m.bmp", std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()),
                                                      static_cast<std::streamsize>(bytes.size()));
  EXPECT_THAT(error_of([&] { load_coarse_map(dir / "m.bmp"); }),
              AllOf(HasSubstr("m.bmp"), HasSubstr("a BMP"), HasSubstr("cmn-map")));
}

// What cmn-map convert does with a small photo it decoded with OpenCV: the same cells as loading
// the file.
TEST(MapFileImage, DecodedImageIsClassifiedAsTheFileWouldBe) {
  TempDir dir;
  const CoarseMap map = random_map(9, 14, false, 3);
  save_coarse_map(map, dir / "m.png");
  const CoarseMap from_image = coarse_map_from_image(read_image(dir / "m.png"), dir / "m.png");
  EXPECT_EQ(from_image, load_coarse_map(dir / "m.png"));
  EXPECT_EQ(from_image.metadata().source, "m.png");
  Image wide;
  wide.width = CoarseMap::kMaxSideCells + 1;
  wide.height = 1;
  wide.samples.assign(static_cast<std::size_t>(wide.width), 255);
  EXPECT_THAT(error_of([&] { coarse_map_from_image(wide, "wide.bmp"); }),
              AllOf(HasSubstr("wide.bmp"), HasSubstr("4001x1"), HasSubstr("cmn-map convert")));
}

TEST(MapFileSave, MissingFolderLeavesNothing) {
  TempDir dir;
  for (const std::string name : {"m.cmap", "m.png", "m.yaml"}) {
    SCOPED_TRACE(name);
    EXPECT_THAT(error_of([&] { save_coarse_map(CoarseMap(2, 2), dir / "missing" / name); }),
                AllOf(HasSubstr(name), HasSubstr("does not exist")));
  }
  EXPECT_TRUE(dir.entries().empty());
}

TEST(MapFileSave, DirectoryInTheWayLeavesNothing) {
  TempDir dir;
  for (const std::string name : {"d.cmap", "d.png", "d.yaml"}) {
    SCOPED_TRACE(name);
    fs::create_directory(dir / name);
    EXPECT_THAT(error_of([&] { save_coarse_map(CoarseMap(2, 2), dir / name); }),
                AllOf(HasSubstr(name), HasSubstr("is a directory")));
  }
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{"d.cmap", "d.png", "d.yaml"}));
}

}  // namespace
}  // namespace cmn

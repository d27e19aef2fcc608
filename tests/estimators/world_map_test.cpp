#include "tests/support/temp_dir.hpp"
#include "estimators/map_io/world_map.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <numbers>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "estimators/map_io/atomic_file.hpp"
#include "estimators/map_io/map_io_error.hpp"
#include "tests/support/png_builder.hpp"

namespace cmn {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::HasSubstr;

using cmn::testing::TempDir;

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

void write_pgm(const fs::path& path, int width, int height, const std::vector<std::uint8_t>& px) {
  std::ofstream out(path, std::ios::binary);
  out << "P5\n" << width << " " << height << "\n255\n";
  out.write(reinterpret_cast<const char*>(px.data()), static_cast<std::streamsize>(px.size()));
}

// Test images are written by OpenCV, an encoder independent of the decoder under test.
void imwrite_png(const fs::path& path, const cv::Mat& image) {
  ASSERT_TRUE(cv::imwrite(path.string(), image));
}

std::string ros_yaml(const std::string& image, const std::string& extra = "",
                     const std::string& thresholds = "occupied_thresh: 0.65\nfree_thresh: 0.196\n") {
  return "image: " + image + "\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n" + thresholds +
         extra;
}

// One row of grey pixels behind a ROS YAML; returns the loaded cells.
std::vector<Cell> load_row(const TempDir& dir, const std::vector<std::uint8_t>& px,
                           const std::string& yaml_text) {
  write_pgm(dir / "row.pgm", static_cast<int>(px.size()), 1, px);
  write_text(dir / "row.yaml", yaml_text);
  return load_world_map(dir / "row.yaml").cells;
}

constexpr Cell F = Cell::kFree;
constexpr Cell O = Cell::kOccupied;
constexpr Cell U = Cell::kUnknown;

// ---- Every shared map. ----

struct SharedMapExpectation {
  int width;
  int height;
  double free;
  double occupied;
  double unknown;
  double tolerance;
};

// Computed once by an independent decoder (a stdlib-only Python script that parses the PGM bytes,
// inflates the PNGs with zlib and applies the SOURCES.md rules).
const std::map<std::string, SharedMapExpectation>& shared_map_table() {
  static const std::map<std::string, SharedMapExpectation> table = {
      {"aws_bookstore/map.yaml", {384, 384, 0.419677734, 0.033596463, 0.546725803, 1e-6}},
      {"aws_small_house/map.yaml", {500, 500, 0.252084, 0.013768, 0.734148, 1e-6}},
      {"brsu_c069_lab/map.yaml", {576, 544, 0.139645246, 0.012941049, 0.847413705, 1e-6}},
      {"cmn_building1/building1.yaml", {945, 945, 0.955583550, 0.044416450, 0.0, 1e-6}},
      {"cmn_building2/building2.yaml", {366, 366, 0.830429395, 0.169570605, 0.0, 1e-6}},
      {"mit_building31/building_31.yaml", {693, 648, 0.959914400, 0.039087970, 0.000997631, 1e-6}},
      {"mit_stata_basement/stata_basement.yaml", {1730, 1300, 0.137962650, 0.008174300, 0.853863050, 1e-6}},
      {"nav2_depot/depot.yaml", {604, 307, 0.967928252, 0.032071748, 0.0, 1e-6}},
      {"nav2_warehouse/warehouse.yaml", {1006, 1674, 0.844569382, 0.018378973, 0.137051645, 1e-6}},
      {"tb3_office/map_office.yaml", {1202, 1337, 0.707696721, 0.001676961, 0.290626318, 1e-6}},
      {"tb3_office_raw/map_office_raw.yaml", {384, 384, 0.389112684, 0.031168620, 0.579718696, 1e-6}},
      {"tb3_world/map.yaml", {384, 384, 0.053839789, 0.005391439, 0.940768772, 1e-6}},
      {"ucsd_atkinson_1f/ucsd_atkinson_1f_full_tuned.yaml", {1360, 1807, 0.028406686, 0.008254663, 0.963338650, 1e-6}},
      {"ucsd_atkinson_6f/ucsd_atkinson_6f_icra2019_fx_net.yaml", {1131, 1209, 0.042949321, 0.014546808, 0.942503871, 1e-6}},
      {"upenn_levine/levine.yaml", {2048, 2048, 0.998370171, 0.001629829, 0.0, 1e-6}},
      {"willow_garage/willow-full-0.05.yaml", {1165, 945, 0.498951336, 0.012225174, 0.488823489, 1e-6}},
      {"willow_garage/willow-full-0.10.yaml", {584, 526, 0.438548232, 0.022660685, 0.538791083, 1e-6}},
      {"wrs20_arena/map.yaml", {192, 416, 0.106044671, 0.008939303, 0.885016026, 1e-6}},
  };
  return table;
}

constexpr const char* kDefaultsFile = "cmn_exp120_coarse/default.yaml";
// A thesis-format YAML whose image is a phone photo (JPEG): cmnd does not read photos.
constexpr const char* kPhotoMap = "cmn_exp120_handdrawn/hand_drawn_map.yaml";

std::vector<std::string> shared_yamls(const fs::path& root) {
  std::vector<std::string> names;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (e.is_regular_file() && e.path().extension() == ".yaml") {
      names.push_back(fs::relative(e.path(), root).generic_string());
    }
  }
  std::sort(names.begin(), names.end());
  return names;
}

TEST(WorldMapShared, EveryYamlLoadsWithTheIndependentlyComputedStatistics) {
  const fs::path root = CMN_SHARED_MAPS;
  if (!fs::is_directory(root)) GTEST_SKIP() << "no shared maps at " << root;
  const auto& table = shared_map_table();
  std::size_t loaded = 0;
  for (const std::string& name : shared_yamls(root)) {
    SCOPED_TRACE(name);
    if (name == kDefaultsFile || name == kPhotoMap) continue;
    const auto it = table.find(name);
    ASSERT_NE(it, table.end()) << "a shared map without an expected row: add it to the table";
    const SharedMapExpectation& want = it->second;
    const WorldMap world = load_world_map(root / name);
    EXPECT_EQ(world.width, want.width);
    EXPECT_EQ(world.height, want.height);
    ASSERT_EQ(world.cells.size(), static_cast<std::size_t>(want.width) * static_cast<std::size_t>(want.height));
    EXPECT_NEAR(world.fraction(Cell::kFree), want.free, want.tolerance);
    EXPECT_NEAR(world.fraction(Cell::kOccupied), want.occupied, want.tolerance);
    EXPECT_NEAR(world.fraction(Cell::kUnknown), want.unknown, want.tolerance);
    EXPECT_EQ(world.meta.thesis_format, name.starts_with("cmn_"));
    ++loaded;
  }
  EXPECT_EQ(loaded, table.size());
}

TEST(WorldMapShared, DefaultsFileIsRejectedWithNoImage) {
  const fs::path root = CMN_SHARED_MAPS;
  if (!fs::is_directory(root)) GTEST_SKIP() << "no shared maps at " << root;
  try {
    load_world_map(root / kDefaultsFile);
    FAIL() << "a defaults file has no image and must not load";
  } catch (const MapIoError& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr("default.yaml"), HasSubstr("no image")));
  }
}

TEST(WorldMapShared, ThePhotoBehindAThesisYamlIsRefusedByName) {
  const fs::path root = CMN_SHARED_MAPS;
  if (!fs::is_directory(root)) GTEST_SKIP() << "no shared maps at " << root;
  try {
    load_world_map(root / kPhotoMap);
    FAIL() << "a JPEG map image must be refused";
  } catch (const MapIoError& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr("hand_drawn_map.JPG"), HasSubstr("hand_drawn_map.yaml"),
                                HasSubstr("a JPEG"), HasSubstr("cmn-map")));
  }
}

TEST(WorldMapShared, AbsoluteImagePathFallsBackToTheFileBesideTheYaml) {
  const fs::path root = CMN_SHARED_MAPS;
  if (!fs::is_directory(root)) GTEST_SKIP() << "no shared maps at " << root;
  const RosMapYaml meta = read_ros_map_yaml(root / "tb3_office/map_office.yaml");
  EXPECT_EQ(meta.image, root / "tb3_office" / "map_office.pgm");
  EXPECT_NEAR(meta.resolution_m, 0.011611161, 1e-12);
}

TEST(WorldMapShared, StataBasementKeepsItsRotatedOrigin) {
  const fs::path root = CMN_SHARED_MAPS;
  if (!fs::is_directory(root)) GTEST_SKIP() << "no shared maps at " << root;
  const RosMapYaml meta = read_ros_map_yaml(root / "mit_stata_basement/stata_basement.yaml");
  EXPECT_DOUBLE_EQ(meta.origin.x(), 25.9);
  EXPECT_DOUBLE_EQ(meta.origin.y(), 48.5);
  EXPECT_DOUBLE_EQ(meta.origin.z(), 3.14);
  EXPECT_DOUBLE_EQ(meta.resolution_m, 0.0504);
}

// ---- Pixel semantics on synthetic maps. ----

TEST(RosMapSemantics, TrinaryThresholdsIncludingThe205Edge) {
  TempDir dir;
  const auto cells = load_row(dir, {0, 89, 90, 204, 205, 206, 254, 255}, ros_yaml("row.pgm"));
  EXPECT_EQ(cells, (std::vector<Cell>{O, O, U, U, U, F, F, F}));
}

TEST(RosMapSemantics, NegateUsesVOver255) {
  TempDir dir;
  for (const std::string negate : {"1", "true", "True"}) {
    SCOPED_TRACE(negate);
    std::string yaml = ros_yaml("row.pgm");
    yaml.replace(yaml.find("negate: 0"), 9, "negate: " + negate);
    const auto cells = load_row(dir, {0, 49, 50, 165, 166, 255}, yaml);
    EXPECT_EQ(cells, (std::vector<Cell>{F, F, U, U, O, O}));
  }
}

TEST(RosMapSemantics, RawModeReadsOccupancyPercentAndIgnoresNegate) {
  TempDir dir;
  const std::vector<std::uint8_t> px = {0, 19, 20, 65, 66, 100, 101, 255};
  const std::vector<Cell> want = {F, F, U, U, O, O, U, U};
  EXPECT_EQ(load_row(dir, px, ros_yaml("row.pgm", "mode: raw\n")), want);
  std::string negated = ros_yaml("row.pgm", "mode: raw\n");
  negated.replace(negated.find("negate: 0"), 9, "negate: 1");
  EXPECT_EQ(load_row(dir, px, negated), want);
}

TEST(RosMapSemantics, ScaleModeClassifiesTheInBetweenAsUnknown) {
  TempDir dir;
  const auto cells = load_row(dir, {0, 89, 90, 150, 205, 206, 255}, ros_yaml("row.pgm", "mode: scale\n"));
  EXPECT_EQ(cells, (std::vector<Cell>{O, O, U, U, U, F, F}));
}

TEST(RosMapSemantics, Depot025FreeThresholdMakes205Free) {
  TempDir dir;
  const auto cells =
      load_row(dir, {0, 190, 191, 205, 254},
               ros_yaml("row.pgm", "mode: trinary\n", "occupied_thresh: 0.65\nfree_thresh: 0.25\n"));
  // p(190) = 0.2549 >= 0.25 is unknown; p(191) = 0.2510 also; p(205) = 0.196 < 0.25 is free.
  EXPECT_EQ(cells, (std::vector<Cell>{O, U, U, F, F}));
}

TEST(RosMapSemantics, ColourIsTheMeanOfRgbAndTransparentIsUnknown) {
  TempDir dir;
  cv::Mat bgra(1, 6, CV_8UC4);
  bgra.at<cv::Vec4b>(0, 0) = {255, 255, 255, 255};  // opaque white: free
  bgra.at<cv::Vec4b>(0, 1) = {255, 255, 255, 0};    // transparent white: unknown
  bgra.at<cv::Vec4b>(0, 2) = {0, 0, 0, 0};          // transparent black: unknown
  bgra.at<cv::Vec4b>(0, 3) = {0, 0, 0, 255};        // opaque black: occupied
  bgra.at<cv::Vec4b>(0, 4) = {0, 255, 0, 255};      // green: mean 85 occupied (luma 150 would be unknown)
  bgra.at<cv::Vec4b>(0, 5) = {255, 255, 0, 128};    // mean 170, half transparent: unknown
  imwrite_png(dir / "rgba.png", bgra);
  write_text(dir / "rgba.yaml", ros_yaml("rgba.png"));
  const WorldMap world = load_world_map(dir / "rgba.yaml");
  EXPECT_EQ(world.cells, (std::vector<Cell>{F, U, U, O, O, U}));
}

// A grey PNG may mark one grey value transparent (tRNS) instead of carrying an alpha channel;
// those pixels are unknown like any transparent one.
TEST(RosMapSemantics, TheTransparentGreyOfAPngIsUnknown) {
  TempDir dir;
  cmn::testing::PngSpec spec;
  spec.width = 3;
  spec.height = 1;
  spec.samples = {254, 7, 0};
  spec.trns = {0, 7};  // grey 7 is transparent
  write_text(dir / "k.png", cmn::testing::build_png(spec));
  write_text(dir / "k.yaml", ros_yaml("k.png"));
  EXPECT_EQ(load_world_map(dir / "k.yaml").cells, (std::vector<Cell>{F, U, O}));
}

TEST(RosMapSemantics, SixteenBitImagesAreScaled) {
  TempDir dir;
  cv::Mat grey16(1, 4, CV_16UC1);
  grey16.at<std::uint16_t>(0, 0) = 0;
  grey16.at<std::uint16_t>(0, 1) = 205 * 257;
  grey16.at<std::uint16_t>(0, 2) = 206 * 257;
  grey16.at<std::uint16_t>(0, 3) = 65535;
  imwrite_png(dir / "g16.png", grey16);
  write_text(dir / "g16.yaml", ros_yaml("g16.png"));
  EXPECT_EQ(load_world_map(dir / "g16.yaml").cells, (std::vector<Cell>{O, U, F, F}));
}

TEST(RosMapSemantics, ThesisFormatBrighterThanThresholdIsFree) {
  TempDir dir;
  write_pgm(dir / "sketch.pgm", 4, 1, {0, 200, 201, 255});
  write_text(dir / "sketch.yaml", "resolution: 0.05\nocc_thresh_min: 200\nocc_thresh_max: 255\n");
  const WorldMap world = load_world_map(dir / "sketch.yaml");
  EXPECT_TRUE(world.meta.thesis_format);
  EXPECT_EQ(world.meta.image, dir / "sketch.pgm");
  EXPECT_EQ(world.cells, (std::vector<Cell>{O, O, F, F}));
}

TEST(RosMapSemantics, RowZeroIsTheTopOfTheImage) {
  TempDir dir;
  write_pgm(dir / "col.pgm", 1, 3, {0, 254, 205});
  write_text(dir / "col.yaml", ros_yaml("col.pgm"));
  const WorldMap world = load_world_map(dir / "col.yaml");
  ASSERT_EQ(world.height, 3);
  EXPECT_EQ(world.at(0, 0), O);
  EXPECT_EQ(world.at(1, 0), F);
  EXPECT_EQ(world.at(2, 0), U);
  EXPECT_NEAR(world.fraction(F), 1.0 / 3.0, 1e-12);
}

TEST(RosMapGeometry, PixelOfAndWorldOfHonourOriginYaw) {
  WorldMap world;
  world.width = 10;
  world.height = 4;
  world.meta.resolution_m = 0.5;
  world.meta.origin = {1.0, 2.0, std::numbers::pi / 2};
  // The lower-left corner of the image is the origin; +col runs along the origin's yaw.
  const Eigen::Vector2d corner = world.world_of({0.0, 4.0});
  EXPECT_NEAR(corner.x(), 1.0, 1e-12);
  EXPECT_NEAR(corner.y(), 2.0, 1e-12);
  const Eigen::Vector2d one_col = world.world_of({1.0, 4.0});
  EXPECT_NEAR(one_col.x(), 1.0, 1e-12);
  EXPECT_NEAR(one_col.y(), 2.5, 1e-12);
  const Eigen::Vector2d one_row_up = world.world_of({0.0, 3.0});
  EXPECT_NEAR(one_row_up.x(), 0.5, 1e-12);
  EXPECT_NEAR(one_row_up.y(), 2.0, 1e-12);
  for (const Eigen::Vector2d& px : {Eigen::Vector2d(0.5, 0.5), Eigen::Vector2d(9.25, 3.75),
                                   Eigen::Vector2d(-2.0, 7.0)}) {
    const Eigen::Vector2d back = world.pixel_of(world.world_of(px));
    EXPECT_NEAR(back.x(), px.x(), 1e-9);
    EXPECT_NEAR(back.y(), px.y(), 1e-9);
  }
}

TEST(RosMapGeometry, ZeroYawPixelCentres) {
  WorldMap world;
  world.width = 4;
  world.height = 2;
  world.meta.resolution_m = 0.1;
  world.meta.origin = {-1.0, -1.0, 0.0};
  // 0.05 m right of and 0.15 m above the lower-left corner of a 0.2 m tall image: the centre of
  // pixel (col 0, row 0), the top-left one.
  const Eigen::Vector2d px = world.pixel_of({-0.95, -0.85});
  EXPECT_NEAR(px.x(), 0.5, 1e-9);
  EXPECT_NEAR(px.y(), 0.5, 1e-9);
}

// ---- Bad input: each names the file and the reason. ----

std::string load_error(const fs::path& yaml) {
  try {
    load_world_map(yaml);
  } catch (const MapIoError& e) {
    return e.what();
  }
  return "no error";
}

TEST(RosMapErrors, MissingYaml) {
  TempDir dir;
  EXPECT_THAT(load_error(dir / "absent.yaml"), AllOf(HasSubstr("absent.yaml"), HasSubstr("no such file")));
}

TEST(RosMapErrors, MissingRelativeImage) {
  TempDir dir;
  write_text(dir / "m.yaml", ros_yaml("gone.pgm"));
  EXPECT_THAT(load_error(dir / "m.yaml"),
              AllOf(HasSubstr("gone.pgm"), HasSubstr("no such file"), HasSubstr("m.yaml")));
}

TEST(RosMapErrors, MissingAbsoluteImageWithNothingBeside) {
  TempDir dir;
  write_text(dir / "m.yaml", ros_yaml("/home/nobody/maps/office.pgm"));
  EXPECT_THAT(load_error(dir / "m.yaml"),
              AllOf(HasSubstr("m.yaml"), HasSubstr("/home/nobody/maps/office.pgm"),
                    HasSubstr("does not exist")));
}

TEST(RosMapErrors, YamlParseErrorGivesTheLine) {
  TempDir dir;
  write_text(dir / "m.yaml", "image: a.pgm\nresolution: 0.05\norigin: [0, 0, 0\nnegate: 0\n");
  EXPECT_THAT(load_error(dir / "m.yaml"),
              AllOf(HasSubstr("m.yaml"), HasSubstr("YAML parse error at line")));
}

TEST(RosMapErrors, MissingKey) {
  TempDir dir;
  write_pgm(dir / "a.pgm", 1, 1, {0});
  write_text(dir / "m.yaml", "image: a.pgm\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n");
  EXPECT_THAT(load_error(dir / "m.yaml"),
              AllOf(HasSubstr("m.yaml"), HasSubstr("missing required key 'resolution'")));
}

TEST(RosMapErrors, WrongTypeKey) {
  TempDir dir;
  write_pgm(dir / "a.pgm", 1, 1, {0});
  std::string yaml = ros_yaml("a.pgm");
  yaml.replace(yaml.find("resolution: 0.05"), 16, "resolution: [0.05]");
  write_text(dir / "m.yaml", yaml);
  EXPECT_THAT(load_error(dir / "m.yaml"),
              AllOf(HasSubstr("m.yaml"), HasSubstr("'resolution'"), HasSubstr("expected a number")));
  write_text(dir / "m.yaml", ros_yaml("a.pgm", "", "occupied_thresh: high\nfree_thresh: 0.196\n"));
  EXPECT_THAT(load_error(dir / "m.yaml"), AllOf(HasSubstr("'occupied_thresh'"), HasSubstr("expected a number")));
  std::string negate = ros_yaml("a.pgm");
  negate.replace(negate.find("negate: 0"), 9, "negate: 2");
  write_text(dir / "m.yaml", negate);
  EXPECT_THAT(load_error(dir / "m.yaml"), AllOf(HasSubstr("'negate'"), HasSubstr("expected 0, 1")));
}

TEST(RosMapErrors, BadThresholds) {
  TempDir dir;
  write_pgm(dir / "a.pgm", 1, 1, {0});
  write_text(dir / "m.yaml", ros_yaml("a.pgm", "", "occupied_thresh: 0.3\nfree_thresh: 0.4\n"));
  EXPECT_THAT(load_error(dir / "m.yaml"),
              AllOf(HasSubstr("m.yaml"), HasSubstr("'free_thresh'"), HasSubstr("must be below")));
  write_text(dir / "m.yaml", ros_yaml("a.pgm", "", "occupied_thresh: 1.5\nfree_thresh: 0.2\n"));
  EXPECT_THAT(load_error(dir / "m.yaml"), AllOf(HasSubstr("'occupied_thresh'"), HasSubstr("outside [0")));
  write_text(dir / "m.yaml", ros_yaml("a.pgm", "", "occupied_thresh: 0.65\nfree_thresh: -0.1\n"));
  EXPECT_THAT(load_error(dir / "m.yaml"), AllOf(HasSubstr("'free_thresh'"), HasSubstr("outside [0")));
}

TEST(RosMapErrors, NegativeOrNonFiniteResolution) {
  TempDir dir;
  write_pgm(dir / "a.pgm", 1, 1, {0});
  for (const std::string bad : {"-0.05", "0", ".nan", ".inf"}) {
    SCOPED_TRACE(bad);
    std::string yaml = ros_yaml("a.pgm");
    yaml.replace(yaml.find("resolution: 0.05"), 16, "resolution: " + bad);
    write_text(dir / "m.yaml", yaml);
    EXPECT_THAT(load_error(dir / "m.yaml"), AllOf(HasSubstr("m.yaml"), HasSubstr("'resolution'")));
  }
}

TEST(RosMapErrors, OriginMustBeThreeNumbers) {
  TempDir dir;
  write_pgm(dir / "a.pgm", 1, 1, {0});
  std::string yaml = ros_yaml("a.pgm");
  yaml.replace(yaml.find("origin: [0.0, 0.0, 0.0]"), 23, "origin: [0.0, 0.0]");
  write_text(dir / "m.yaml", yaml);
  EXPECT_THAT(load_error(dir / "m.yaml"),
              AllOf(HasSubstr("'origin'"), HasSubstr("3 numbers"), HasSubstr("2 items")));
}

TEST(RosMapErrors, UnknownMode) {
  TempDir dir;
  write_pgm(dir / "a.pgm", 1, 1, {0});
  write_text(dir / "m.yaml", ros_yaml("a.pgm", "mode: fancy\n"));
  EXPECT_THAT(load_error(dir / "m.yaml"), AllOf(HasSubstr("'mode'"), HasSubstr("'fancy'")));
}

TEST(RosMapErrors, TopLevelNotAMapping) {
  TempDir dir;
  write_text(dir / "m.yaml", "- just\n- a list\n");
  EXPECT_THAT(load_error(dir / "m.yaml"), AllOf(HasSubstr("m.yaml"), HasSubstr("not a mapping")));
}

TEST(RosMapErrors, TruncatedPng) {
  TempDir dir;
  cv::Mat noise(64, 64, CV_8UC1);
  cv::randu(noise, 0, 256);
  std::vector<std::uint8_t> png;
  ASSERT_TRUE(cv::imencode(".png", noise, png));
  png.resize(png.size() / 2);
  std::ofstream(dir / "t.png", std::ios::binary)
      .write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
  write_text(dir / "m.yaml", ros_yaml("t.png"));
  EXPECT_THAT(load_error(dir / "m.yaml"), AllOf(HasSubstr("t.png"), HasSubstr("truncated PNG")));
}

TEST(RosMapErrors, TruncatedPgm) {
  TempDir dir;
  {
    std::ofstream out(dir / "t.pgm", std::ios::binary);
    out << "P5\n100 100\n255\n" << std::string(5000, '\xFE');
  }
  write_text(dir / "m.yaml", ros_yaml("t.pgm"));
  EXPECT_THAT(load_error(dir / "m.yaml"), AllOf(HasSubstr("t.pgm"), HasSubstr("truncated PGM")));
}

TEST(RosMapErrors, ZeroSizeImage) {
  TempDir dir;
  write_text(dir / "empty.pgm", "");
  write_text(dir / "m.yaml", ros_yaml("empty.pgm"));
  EXPECT_THAT(load_error(dir / "m.yaml"), AllOf(HasSubstr("empty.pgm"), HasSubstr("m.yaml"), HasSubstr("empty")));
  write_text(dir / "zero.pgm", "P5\n0 0\n255\n");
  write_text(dir / "m.yaml", ros_yaml("zero.pgm"));
  EXPECT_THAT(load_error(dir / "m.yaml"), AllOf(HasSubstr("zero.pgm"), HasSubstr("0 size")));
}

TEST(RosMapErrors, ImageOver20000PxASide) {
  TempDir dir;
  write_pgm(dir / "wide.pgm", kMaxWorldImageSidePx + 1, 1,
            std::vector<std::uint8_t>(static_cast<std::size_t>(kMaxWorldImageSidePx) + 1, 254));
  write_text(dir / "m.yaml", ros_yaml("wide.pgm"));
  EXPECT_THAT(load_error(dir / "m.yaml"),
              AllOf(HasSubstr("wide.pgm"), HasSubstr("20001x1 px, over 20000 px a side"), HasSubstr("m.yaml")));
}

// ---- Export. ----

CoarseMap sample_map() {
  CoarseMap map(3, 4);
  map.set({0, 0}, O);
  map.set({1, 2}, U);
  map.set({2, 3}, O);
  return map;
}

TEST(RosMapSave, RoundTripsThroughLoadWorldMap) {
  TempDir dir;
  const CoarseMap map = sample_map();
  save_ros_map(map, dir / "out.yaml", 0.25, {1.5, -2.0, 0.1});
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{"out.pgm", "out.yaml"}));
  const WorldMap world = load_world_map(dir / "out.yaml");
  EXPECT_EQ(world.width, 4);
  EXPECT_EQ(world.height, 3);
  EXPECT_EQ(world.cells, map.cells());
  EXPECT_DOUBLE_EQ(world.meta.resolution_m, 0.25);
  EXPECT_DOUBLE_EQ(world.meta.origin.x(), 1.5);
  EXPECT_DOUBLE_EQ(world.meta.origin.z(), 0.1);
  const std::string pgm = read_file(dir / "out.pgm");
  EXPECT_EQ(pgm.substr(0, 11), "P5\n4 3\n255\n");
  EXPECT_EQ(static_cast<unsigned char>(pgm[11]), 0);     // occupied
  EXPECT_EQ(static_cast<unsigned char>(pgm[12]), 254);   // free
  EXPECT_EQ(static_cast<unsigned char>(pgm[11 + 6]), 205);  // unknown at (1, 2)
  const std::string yaml = read_file(dir / "out.yaml");
  EXPECT_THAT(yaml, HasSubstr("image: \"out.pgm\""));
}

TEST(RosMapSave, OddFileNamesSurviveTheYaml) {
  TempDir dir;
  save_ros_map(sample_map(), dir / "a: \"b\" #c.yaml", 1.0);
  EXPECT_EQ(load_world_map(dir / "a: \"b\" #c.yaml").cells, sample_map().cells());
}

TEST(RosMapSave, MissingFolderIsAClearErrorAndLeavesNothing) {
  TempDir dir;
  try {
    save_ros_map(sample_map(), dir / "nope" / "out.yaml", 1.0);
    FAIL() << "expected an error";
  } catch (const MapIoError& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr("out.yaml"), HasSubstr("does not exist")));
  }
  EXPECT_TRUE(dir.entries().empty());
}

TEST(RosMapSave, TargetThatIsADirectoryLeavesNothing) {
  TempDir dir;
  fs::create_directory(dir / "out.yaml");
  try {
    save_ros_map(sample_map(), dir / "out.yaml", 1.0);
    FAIL() << "expected an error";
  } catch (const MapIoError& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr("out.yaml"), HasSubstr("is a directory")));
  }
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{"out.yaml"}));
}

TEST(RosMapSave, PgmDirectoryInTheWayLeavesNothing) {
  TempDir dir;
  fs::create_directory(dir / "out.pgm");
  EXPECT_THROW(save_ros_map(sample_map(), dir / "out.yaml", 1.0), MapIoError);
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{"out.pgm"}));
}

TEST(RosMapSave, BadResolutionIsRejected) {
  TempDir dir;
  EXPECT_THROW(save_ros_map(sample_map(), dir / "out.yaml", 0.0), MapIoError);
  EXPECT_THROW(save_ros_map(sample_map(), dir / "out.yaml", std::nan("")), MapIoError);
  EXPECT_TRUE(dir.entries().empty());
}

}  // namespace
}  // namespace cmn

// cmn-map as a user runs it: exit codes (docs/DESIGN.md §6.1), one-line errors naming the file and
// the reason, and no output left behind when a command fails.

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "estimators/map_io/cmap.hpp"
#include "estimators/map_io/map_file.hpp"
#include "estimators/map_io/registration.hpp"
#include "estimators/map_io/sketch.hpp"
#include "tests/support/onnx_models.hpp"
#include "tests/support/run_binary.hpp"
#include "tests/support/temp_dir.hpp"

namespace cmn {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

const fs::path kBin = fs::path(CMN_BIN_DIR) / "cmn-map";
const fs::path kMaps = fs::path(CMN_SOURCE_DIR) / "configs/maps";

using Result = cmn::testing::RunResult;
using cmn::testing::slurp;

class CmnMapCli : public ::testing::Test {
 protected:
  void SetUp() override { fs::create_directories(dir_ / "work"); }

  // Runs cmn-map with no display, so `tune` behaves as on a robot over ssh.
  Result run(const std::string& args) {
    return cmn::testing::run_command("env -u DISPLAY -u WAYLAND_DISPLAY " + kBin.string() + " " + args, dir_);
  }
  fs::path work(const std::string& name) const { return dir_ / "work" / name; }
  std::vector<std::string> work_files() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir_ / "work")) names.push_back(e.path().filename());
    std::sort(names.begin(), names.end());
    return names;
  }
  // A failed command: exit 2, exactly one line on stderr that names `what`, nothing written.
  void expect_bad_input(const Result& r, const std::string& what, const std::string& why,
                        const std::vector<std::string>& files_before) {
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_THAT(r.err, HasSubstr(what));
    EXPECT_THAT(r.err, HasSubstr(why));
    EXPECT_EQ(work_files(), files_before);
  }

  cmn::testing::TempDir tmp_{"cmn_map_cli_test"};
  const fs::path& dir_ = tmp_.path();
};

TEST_F(CmnMapCli, HelpEverywhere) {
  for (const std::string sub : {"", "convert ", "derive ", "info ", "preview ", "rgb-grid ", "set-scale ", "sketch ", "tune "}) {
    const Result r = run(sub + "--help");
    EXPECT_EQ(r.code, 0) << sub;
    EXPECT_THAT(r.out, HasSubstr("Usage: cmn-map")) << sub;
  }
  EXPECT_THAT(run("convert --help").out, HasSubstr("--cells-across"));
}

TEST_F(CmnMapCli, ConvertThePhotoThenInfoAndPreview) {
  const Result c = run("convert " + (kMaps / "hand_drawn_exp120.jpg").string() + " " +
                       work("room.cmap").string() + " --cells-across 60 --stages " +
                       work("stages").string());
  ASSERT_EQ(c.code, 0) << c.err;
  EXPECT_THAT(c.err, HasSubstr("1 free region"));
  const CoarseMap m = read_cmap(work("room.cmap"));
  EXPECT_EQ(m.cols(), 60);
  EXPECT_EQ(free_components(m).count(), 1u);
  EXPECT_TRUE(fs::exists(work("stages") / "1-input.png"));
  EXPECT_TRUE(fs::exists(work("stages") / "4-coarse.png"));

  const Result i = run("info " + work("room.cmap").string());
  ASSERT_EQ(i.code, 0) << i.err;
  EXPECT_THAT(i.out, HasSubstr("cols"));
  EXPECT_THAT(i.out, HasSubstr("free regions:  1"));
  EXPECT_THAT(i.out, HasSubstr("hand_drawn_exp120.jpg"));
  const Result j = run("info --json " + work("room.cmap").string());
  ASSERT_EQ(j.code, 0) << j.err;
  EXPECT_THAT(j.out, HasSubstr("\"cols\":60"));

  const Result p = run("preview " + work("room.cmap").string() + " " + work("room.png").string());
  ASSERT_EQ(p.code, 0) << p.err;
  const cv::Mat img = cv::imread(work("room.png").string());
  ASSERT_FALSE(img.empty());
  EXPECT_GT(img.cols, 400);
}

// rgb-grid: a model (tests/support/make_onnx_model.py, the front view's red channel through a
// sigmoid) on four saved views; the grid's value computed by hand; bad models and images exit 2.
TEST_F(CmnMapCli, RgbGridRunsAModelOnFourSavedViews) {
  const auto model = [&](const std::string& kind) { return cmn::testing::make_onnx_model(kind, dir_).string(); };
  std::string views;
  for (const auto& [name, rgb] : std::vector<std::pair<std::string, std::string>>{
           {"front", "\xc8\x32\x0a"}, {"right", "\x1e\x78\xf0"}, {"back", std::string(3, '\0')}, {"left", "\xff\xff\xff"}}) {
    std::string ppm = "P6 64 48 255\n";
    for (int i = 0; i < 64 * 48; ++i) ppm += rgb;
    std::ofstream(dir_ / (name + ".ppm"), std::ios::binary) << ppm;
    views += " " + (dir_ / (name + ".ppm")).string();
  }
  const Result r = run("rgb-grid " + model("crop") + views + " " + work("grid.png").string() + " --scale 2");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("128 x 128 px at 0.010 m"));
  const cv::Mat grid = cv::imread(work("grid.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(grid.rows, 256);
  ASSERT_EQ(grid.type(), CV_8UC1);
  // Red 200 -> (200 / 255 - 0.485) / 0.229 -> p(occupied) 0.787 -> free 0.213 -> 54 of 255.
  const double free = 1.0 - 1.0 / (1.0 + std::exp(-((200.0 / 255.0 - 0.485) / 0.229)));
  EXPECT_NEAR(grid.at<std::uint8_t>(10, 10), 255.0 * free, 1.0);
  const std::vector<std::string> before = work_files();
  expect_bad_input(run("rgb-grid " + model("wrong_input") + views + " " + work("x.png").string()), "wrong_input.onnx",
                   "cmn feeds 1x3x224x896", before);
  expect_bad_input(run("rgb-grid " + (dir_ / "none.onnx").string() + views + " " + work("x.png").string()), "none.onnx",
                   "cannot read", before);
  expect_bad_input(run("rgb-grid " + model("crop") + " " + (dir_ / "nope.png").string() + views.substr(views.find(' ', 1)) +
                       " " + work("x.png").string()),
                   "nope.png", "no such file", before);
}

TEST_F(CmnMapCli, SmallImagesAreCoarseMapsAlready) {
  const Result r = run("convert " + (kMaps / "exp120_v1.png").string() + " " + work("v1.cmap").string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("one pixel per cell"));
  const CoarseMap m = read_cmap(work("v1.cmap"));
  EXPECT_EQ(m.rows(), 30);
  EXPECT_EQ(m.cols(), 50);
  EXPECT_EQ(m, load_coarse_map(kMaps / "exp120_v1.png").with_unknown_as(UnknownPolicy::kKeep));
}

// cmnd reads PNG and PGM only, but cmn-map imports a small drawing saved as BMP (or a JPEG) as it
// imports a PNG: one pixel per cell, or --as-is.
TEST_F(CmnMapCli, SmallBmpAndJpegDrawingsAreCoarseMapsToo) {
  const CoarseMap png = load_coarse_map(kMaps / "exp120_v1.png");
  const cv::Mat drawing = cv::imread((kMaps / "exp120_v1.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_TRUE(cv::imwrite(work("v1.bmp").string(), drawing));
  for (const std::string flags : {"", "--as-is "}) {
    SCOPED_TRACE(flags);
    const Result r = run("convert " + flags + work("v1.bmp").string() + " " + work("v1.cmap").string());
    ASSERT_EQ(r.code, 0) << r.err;
    const CoarseMap m = read_cmap(work("v1.cmap"));
    EXPECT_EQ(m.cells(), png.cells());
    EXPECT_EQ(m.metadata().source, "v1.bmp");
  }
  // info reads maps as cmnd does, and says where to go with a BMP.
  const std::vector<std::string> before = work_files();
  expect_bad_input(run("info " + work("v1.bmp").string()), "v1.bmp", "imported with cmn-map", before);
}

TEST_F(CmnMapCli, ConvertsBetweenEveryFormat) {
  ASSERT_EQ(run("convert " + (kMaps / "exp120_v1.png").string() + " " + work("a.cmap").string()).code, 0);
  for (const std::string ext : {".png", ".pgm", ".yaml"}) {
    ASSERT_EQ(run("convert " + work("a.cmap").string() + " " + work("b" + ext).string()).code, 0) << ext;
    ASSERT_EQ(run("convert " + work("b" + ext).string() + " " + work("c.cmap").string()).code, 0) << ext;
    const CoarseMap a = read_cmap(work("a.cmap")), c = read_cmap(work("c.cmap"));
    EXPECT_EQ(a.cells(), c.cells()) << ext;
  }
}

TEST_F(CmnMapCli, DeriveWritesTheMapAndItsRegistration) {
  const Result r = run("derive " + (kMaps / "aws_small_house.yaml").string() + " " +
                       work("house.cmap").string() + " --cell-size-m 0.4");
  ASSERT_EQ(r.code, 0) << r.err;
  const CoarseMap m = read_cmap(work("house.cmap"));
  ASSERT_TRUE(m.metadata().nominal_cell_size_m.has_value());
  EXPECT_DOUBLE_EQ(*m.metadata().nominal_cell_size_m, 0.4);
  const Registration reg = read_registration(work("house.reg.yaml"));
  EXPECT_EQ(fs::canonical(reg.world), fs::canonical(kMaps / "aws_small_house.yaml"));
  EXPECT_EQ(fs::canonical(reg.coarse), fs::canonical(work("house.cmap")));
  // 0.4 m cells: 2.5 cells per metre, y flipped (rows grow downwards).
  EXPECT_DOUBLE_EQ(reg.affine(0, 0), 2.5);
  EXPECT_DOUBLE_EQ(reg.affine(1, 1), -2.5);
  // The world origin (-12.5, -12.5) is the image's lower-left corner: the last row, first column
  // of the uncropped grid; it lies on or outside the cropped map's bottom-left edge.
  const CellIndex corner = reg.cell_of({-12.5 + 1e-6, -12.5 + 1e-6});
  EXPECT_LE(corner.col, 0);
  EXPECT_GE(corner.row, m.rows() - 1);
}

TEST_F(CmnMapCli, BadInputIsOneLineAndExitTwo) {
  const auto before = work_files();
  // Usage.
  expect_bad_input(run("convert"), "IN", "required", before);
  expect_bad_input(run("frobnicate"), "frobnicate", "unknown subcommand", before);
  expect_bad_input(run("convert --cells-across 1 a.png b.cmap"), "--cells-across", "range", before);
  // Missing, unreadable and truncated inputs.
  expect_bad_input(run("convert " + work("nope.png").string() + " " + work("o.cmap").string()),
                   "nope.png", "no such file", before);
  {
    std::vector<std::uint8_t> png;
    cv::imencode(".png", cv::Mat(64, 64, CV_8U, cv::Scalar(200)), png);
    std::ofstream(dir_ / "trunc.png", std::ios::binary)
        .write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size() / 2));
    std::ofstream(dir_ / "empty.png", std::ios::binary).flush();
  }
  expect_bad_input(run("convert --cells-across 8 " + (dir_ / "trunc.png").string() + " " + work("o.cmap").string()),
                   "trunc.png", "truncated PNG", before);
  expect_bad_input(run("convert " + (dir_ / "empty.png").string() + " " + work("o.cmap").string()),
                   "empty.png", "empty", before);
  // Absurd sizes: an image over 20,000 px a side, and a result over 4,000 cells a side.
  {
    std::ofstream f(dir_ / "wide.pgm", std::ios::binary);
    f << "P5\n20001 1\n255\n" << std::string(20001, '\xff');
  }
  expect_bad_input(run("convert --cells-across 100 " + (dir_ / "wide.pgm").string() + " " + work("o.cmap").string()),
                   "wide.pgm", "20000", before);
  cv::imwrite((dir_ / "white.png").string(), cv::Mat(500, 500, CV_8U, cv::Scalar(255)));
  expect_bad_input(run("convert --no-crop --scale 10 " + (dir_ / "white.png").string() + " " + work("o.cmap").string()),
                   "4000", "a side", before);
  // A map with no free cell.
  cv::imwrite((dir_ / "black.png").string(), cv::Mat(300, 300, CV_8U, cv::Scalar(0)));
  expect_bad_input(run("convert --no-crop --threshold 128 --cells-across 30 " + (dir_ / "black.png").string() +
                       " " + work("o.cmap").string()),
                   "black.png", "no free cell", before);
  cv::imwrite((dir_ / "black_small.png").string(), cv::Mat(20, 30, CV_8U, cv::Scalar(0)));
  expect_bad_input(run("convert --as-is " + (dir_ / "black_small.png").string() + " " + work("o.cmap").string()),
                   "black_small.png", "no free cell", before);
  // ROS YAML whose image is missing, and one with a wrong field.
  std::ofstream(dir_ / "lost.yaml") << "image: lost.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n"
                                       "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
  expect_bad_input(run("derive " + (dir_ / "lost.yaml").string() + " " + work("o.cmap").string() + " --cell-size-m 0.4"),
                   "lost.pgm", "", before);
  std::ofstream(dir_ / "neg.yaml") << "image: white.png\nresolution: -1\norigin: [0, 0, 0]\n"
                                      "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
  expect_bad_input(run("convert " + (dir_ / "neg.yaml").string() + " " + work("o.cmap").string()),
                   "neg.yaml", "resolution", before);
  // A .cmap with a flipped bit (CRC) and a truncated one.
  ASSERT_EQ(run("convert " + (kMaps / "exp120_v1.png").string() + " " + (dir_ / "good.cmap").string()).code, 0);
  std::string bytes = slurp(dir_ / "good.cmap");
  std::string flipped = bytes;
  flipped[flipped.size() / 2] = static_cast<char>(flipped[flipped.size() / 2] ^ 0x10);
  std::ofstream(dir_ / "flipped.cmap", std::ios::binary) << flipped;
  std::ofstream(dir_ / "short.cmap", std::ios::binary) << bytes.substr(0, bytes.size() - 7);
  expect_bad_input(run("info " + (dir_ / "flipped.cmap").string()), "flipped.cmap", "CRC", before);
  expect_bad_input(run("info " + (dir_ / "short.cmap").string()), "short.cmap", "", before);
  // Outputs that cannot be written, or in a format that does not exist.
  expect_bad_input(run("convert " + (dir_ / "good.cmap").string() + " " + work("missing/dir/o.cmap").string()),
                   "o.cmap", "does not exist", before);
  expect_bad_input(run("convert " + (dir_ / "good.cmap").string() + " " + work("o.txt").string()),
                   "o.txt", "extension", before);
  expect_bad_input(run("preview " + (dir_ / "good.cmap").string() + " " + work("o.jpg").string()),
                   "o.jpg", ".png", before);
  expect_bad_input(run("convert " + (dir_ / "good.cmap").string() + " " + work("o.bmp").string()),
                   "o.bmp", "BMP is not written", before);
  // tune with no display.
  expect_bad_input(run("tune " + (kMaps / "hand_drawn_exp120.jpg").string()), "tune", "display", before);
}

TEST_F(CmnMapCli, FailedDeriveLeavesNeitherFile) {
  const auto before = work_files();
  // The registration cannot be written (a folder is in its way): the coarse map goes too.
  fs::create_directories(work("house.reg.yaml"));
  const auto with_dir = work_files();
  const Result r = run("derive " + (kMaps / "aws_small_house.yaml").string() + " " +
                       work("house.cmap").string() + " --cell-size-m 0.4");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr("house.reg.yaml"));
  EXPECT_EQ(work_files(), with_dir);
  EXPECT_FALSE(fs::exists(work("house.cmap")));
  (void)before;
}

TEST_F(CmnMapCli, SketchHelpListsEveryDistortion) {
  const Result r = run("sketch --help");
  ASSERT_EQ(r.code, 0);
  for (const char* flag : {"--cell-size-m", "--seed", "--stretch-x", "--stretch-y", "--random-stretch",
                           "--rotation-deg", "--random-rotation-deg", "--warp-cells", "--warp-length-m",
                           "--drop-furniture", "--furniture-max-m2", "--thick-walls", "--thin-walls",
                           "--wrong-cells", "--moderate", "--preview", "--reg"}) {
    EXPECT_THAT(r.out, HasSubstr(flag));
  }
  EXPECT_THAT(r.out, HasSubstr("0.4"));  // defaults are shown
}

TEST_F(CmnMapCli, SketchWritesTheMapItsRegistrationAndAPreview) {
  const std::string world = (kMaps / "aws_small_house.yaml").string();
  const Result r = run("sketch " + world + " " + work("s.cmap").string() + " --moderate --seed 3 --preview " +
                       work("s.png").string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("m per cell"));
  EXPECT_THAT(r.err, HasSubstr("3 cells flipped"));
  const CoarseMap m = read_cmap(work("s.cmap"));
  EXPECT_FALSE(m.metadata().nominal_cell_size_m.has_value());
  EXPECT_THAT(m.metadata().processing, HasSubstr("sketch seed=3"));
  EXPECT_THAT(m.metadata().processing, HasSubstr("random_stretch=0.2"));
  EXPECT_THAT(m.metadata().processing, HasSubstr("warp_cells=1 warp_length_m=3"));
  const Registration reg = read_registration(work("s.reg.yaml"));
  EXPECT_EQ(fs::canonical(reg.world), fs::canonical(kMaps / "aws_small_house.yaml"));
  EXPECT_EQ(fs::canonical(reg.coarse), fs::canonical(work("s.cmap")));
  EXPECT_FALSE(reg.warp.empty());
  const std::array<double, 2> mpc = metres_per_cell(reg);
  for (const double v : mpc) {
    EXPECT_GE(v, 0.4 / 1.2 - 1e-9);
    EXPECT_LE(v, 0.4 / 0.8 + 1e-9);
  }
  EXPECT_TRUE(fs::exists(work("s.png")));
  // Same seed, same bytes; another seed, another sketch. --reg puts the registration elsewhere.
  ASSERT_EQ(run("sketch " + world + " " + work("t.cmap").string() + " --moderate --seed 3 --reg " +
                work("t-reg.yaml").string()).code, 0);
  EXPECT_EQ(slurp(work("s.cmap")), slurp(work("t.cmap")));
  EXPECT_FALSE(fs::exists(work("t.reg.yaml")));
  const Registration again = read_registration(work("t-reg.yaml"));
  EXPECT_EQ(again.affine, reg.affine);
  EXPECT_EQ(again.warp.dcol, reg.warp.dcol);
  ASSERT_EQ(run("sketch " + world + " " + work("u.png").string() + " --moderate --seed 4").code, 0);
  const Registration other = read_registration(work("u.reg.yaml"));
  EXPECT_NE(other.affine, reg.affine);
}

TEST_F(CmnMapCli, SketchWithoutDistortionIsTheDerivedMap) {
  const std::string world = (kMaps / "aws_small_house.yaml").string();
  ASSERT_EQ(run("sketch " + world + " " + work("s.cmap").string() + " --cell-size-m 0.4").code, 0);
  ASSERT_EQ(run("derive " + world + " " + work("d.cmap").string() + " --cell-size-m 0.4").code, 0);
  EXPECT_EQ(read_cmap(work("s.cmap")).cells(), read_cmap(work("d.cmap")).cells());
  EXPECT_EQ(read_registration(work("s.reg.yaml")).affine, read_registration(work("d.reg.yaml")).affine);
}

TEST_F(CmnMapCli, SketchBadInputIsOneLineAndExitTwo) {
  const auto before = work_files();
  const std::string world = (kMaps / "aws_small_house.yaml").string();
  const std::string out = work("s.cmap").string();
  expect_bad_input(run("sketch " + (dir_ / "missing.yaml").string() + " " + out), "missing.yaml",
                   "no such file", before);
  expect_bad_input(run("sketch " + world), "OUT", "required", before);
  expect_bad_input(run("sketch " + world + " " + out + " --stretch-x 0.6"), "--stretch-x", "range", before);
  expect_bad_input(run("sketch " + world + " " + out + " --stretch-y -0.51"), "--stretch-y", "range", before);
  expect_bad_input(run("sketch " + world + " " + out + " --random-stretch 0.3"), "--random-stretch", "range", before);
  expect_bad_input(run("sketch " + world + " " + out + " --warp-cells -1"), "--warp-cells", "range", before);
  expect_bad_input(run("sketch " + world + " " + out + " --warp-length-m 0"), "--warp-length-m", "", before);
  expect_bad_input(run("sketch " + world + " " + out + " --rotation-deg 5"), "--rotation-deg", "range", before);
  expect_bad_input(run("sketch " + world + " " + out + " --wrong-cells -2"), "--wrong-cells", "", before);
  expect_bad_input(run("sketch " + world + " " + out + " --stretch-x 0.1 --random-stretch 0.1"), "--random-stretch",
                   "excludes", before);
  expect_bad_input(run("sketch " + world + " " + out + " --thick-walls 0.7 --thin-walls 0.7"), "thin_walls",
                   "at most 1", before);
  expect_bad_input(run("sketch " + world + " " + out + " --warp-cells 2 --warp-length-m 0.5"), "warp_cells",
                   "too strong", before);
  expect_bad_input(run("sketch " + world + " " + work("s.txt").string()), "s.txt", "extension", before);
  expect_bad_input(run("sketch " + world + " " + out + " --reg " + work("no/dir/s.reg.yaml").string()),
                   "s.reg.yaml", "does not exist", before);
  expect_bad_input(run("sketch " + world + " " + out + " --preview " + work("p.jpg").string()), "p.jpg", ".png",
                   before);
}

}  // namespace
// The scale a run learned goes back into the map, so the next run's prior starts there.
TEST_F(CmnMapCli, SetScaleWritesTheLearnedCellSizeIntoTheMap) {
  fs::copy_file(kMaps / "aws_small_house_0.4m.cmap", work("house.cmap"));
  const auto status = [&](const std::string& scale) {
    std::ofstream(work("status.json")) << R"({"mode": "arrived", "scale": )" << scale << "}\n";
  };
  status(R"({"estimated": true, "m_per_cell": [0.42, 0.40], "log_spread": [0.03, 0.04], "layers": 13, "active_layers": 3})");
  const Result r = run("set-scale " + work("house.cmap").string() + " --from-status " + work("status.json").string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("nominal cell size 0.410 m (learned 0.420 x 0.400 m per cell (+-4%))"));
  const CoarseMap back = load_coarse_map(work("house.cmap"));
  ASSERT_TRUE(back.metadata().nominal_cell_size_m.has_value());
  EXPECT_NEAR(*back.metadata().nominal_cell_size_m, std::sqrt(0.42 * 0.40), 1e-12);
  EXPECT_EQ(back.cells(), load_coarse_map(kMaps / "aws_small_house_0.4m.cmap").cells()) << "only the metadata changes";

  ASSERT_EQ(run("set-scale " + work("house.cmap").string() + " --cell-size-m 0.55 --out " + work("out.cmap").string()).code, 0);
  EXPECT_EQ(*load_coarse_map(work("out.cmap")).metadata().nominal_cell_size_m, 0.55);
}

TEST_F(CmnMapCli, SetScaleRefusesWhatWasNotLearned) {
  fs::copy_file(kMaps / "aws_small_house_0.4m.cmap", work("house.cmap"));
  const std::string map = work("house.cmap").string();
  const auto status = [&](const std::string& body) { std::ofstream(work("status.json")) << body; };
  const MapMetadata meta_before = load_coarse_map(work("house.cmap")).metadata();
  status(R"({"scale": {"estimated": true, "m_per_cell": [0.42, 0.40], "log_spread": [0.3, 0.2]}})");
  std::vector<std::string> files = work_files();
  expect_bad_input(run("set-scale " + map + " --from-status " + work("status.json").string()), "status.json",
                   "still spread by +-35%", files);
  status(R"({"scale": {"estimated": false, "m_per_cell": [0.4, 0.4], "log_spread": [0, 0]}})");
  expect_bad_input(run("set-scale " + map + " --from-status " + work("status.json").string()), "status.json",
                   "not estimated", files);
  status("not json");
  expect_bad_input(run("set-scale " + map + " --from-status " + work("status.json").string()), "status.json",
                   "not JSON", files);
  status(R"({"mode": "idle"})");
  expect_bad_input(run("set-scale " + map + " --from-status " + work("status.json").string()), "status.json",
                   "no \"scale\"", files);
  expect_bad_input(run("set-scale " + map), "set-scale", "--cell-size-m or --from-status", files);
  EXPECT_EQ(run("set-scale " + map + " --cell-size-m -1").code, 2);
  EXPECT_EQ(load_coarse_map(work("house.cmap")).metadata(), meta_before) << "the map is untouched";
}

}  // namespace cmn

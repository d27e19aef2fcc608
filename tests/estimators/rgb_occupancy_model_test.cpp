// The RGB panorama network's adapter (issue 13) on models python3-onnx writes at test time
// (tests/support/make_onnx_model.py), whose outputs are computed here by hand: the input layout
// (views side by side, front|right|back|left), RGB order, ImageNet normalisation, the output's
// polarity (p(occupied) -> 1 - p free); and every kind of bad model file.

#include "estimators/rgb/rgb_occupancy_model.hpp"

#include <gtest/gtest.h>

#include <dlfcn.h>
#include <stdlib.h>

#include <cmath>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include "estimators/rgb/onnx_io.hpp"
#include "tests/support/onnx_models.hpp"
#include "tests/support/temp_dir.hpp"

namespace cmn {
namespace {

namespace fs = std::filesystem;

class RgbOccupancyModelTest : public ::testing::Test {
 protected:
  // Writes the model KIND into the temp dir.
  fs::path model(const std::string& kind) { return testing::make_onnx_model(kind, dir_.path()); }
  fs::path write(const std::string& name, const std::string& bytes) {
    const fs::path p = dir_.path() / name;
    std::ofstream(p, std::ios::binary) << bytes;
    return p;
  }
  static std::string error_of(const fs::path& file) {
    try {
      RgbOccupancyModel m(file);
    } catch (const RgbModelError& e) {
      return e.what();
    }
    return "";
  }
  testing::TempDir dir_{"cmn_rgb"};
};

// Four uniform views of 320 x 240 (any size: each is resized to 224 x 224), one colour each.
struct Views {
  std::vector<std::vector<std::uint8_t>> pixels;
  std::vector<RgbView> views;
  explicit Views(const std::vector<std::array<std::uint8_t, 3>>& colours) {
    for (const auto& c : colours) {
      std::vector<std::uint8_t> img;
      for (int i = 0; i < 320 * 240; ++i) img.insert(img.end(), c.begin(), c.end());
      pixels.push_back(std::move(img));
    }
    for (const auto& p : pixels) views.push_back({p.data(), 320, 240, 320 * 3});
  }
};

double sigmoid(double x) { return 1.0 / (1.0 + std::exp(-x)); }

TEST_F(RgbOccupancyModelTest, TheInputIsTheFourViewsSideBySideInRgbImagenetNormalised) {
  const Views v({{200, 50, 10}, {30, 120, 240}, {0, 0, 0}, {255, 255, 255}});
  // Per model: the channel and view it reads, and what the grid then holds (1 - p(occupied)).
  const struct {
    const char* kind;
    double value, mean, std;
  } cases[] = {{"crop", 200, 0.485, 0.229}, {"crop_right", 30, 0.485, 0.229}, {"crop_blue", 10, 0.406, 0.225}};
  for (const auto& c : cases) {
    RgbOccupancyModel m(model(c.kind));
    LocalOccupancy grid;
    m.predict(v.views.data(), 4, grid);
    ASSERT_EQ(grid.size_px(), 128) << c.kind;
    EXPECT_DOUBLE_EQ(grid.m_per_px(), 0.01);
    const double want = 1.0 - sigmoid((c.value / 255.0 - c.mean) / c.std);
    for (int r = 0; r < 128; r += 17)
      for (int col = 0; col < 128; col += 13) ASSERT_NEAR(grid.at(r, col), want, 1e-5) << c.kind << " " << r << "," << col;
  }
}

TEST_F(RgbOccupancyModelTest, ReadsTheDeclaredShapesOfAModel) {
  std::ifstream in(model("crop"), std::ios::binary);
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const OnnxGraphIo io = read_onnx_io(bytes);
  ASSERT_EQ(io.inputs.size(), 1u);  // the Slice's starts and ends are initializers, not inputs
  EXPECT_EQ(io.inputs[0].name, "x");
  EXPECT_EQ(shape_text(io.inputs[0].dims), "1x3x224x896");
  ASSERT_EQ(io.outputs.size(), 1u);
  EXPECT_EQ(shape_text(io.outputs[0].dims), "1x1x128x128");
  // Cut anywhere, the bytes are refused with where, never read past.
  for (std::size_t n : {std::size_t{1}, std::size_t{7}, bytes.size() / 2, bytes.size() - 1}) {
    EXPECT_THROW(read_onnx_io(std::span<const std::uint8_t>(bytes.data(), n)), OnnxFormatError) << n;
  }
}

TEST_F(RgbOccupancyModelTest, BadModelFilesAreRefusedNamingTheFileAndTheShapeExpected) {
  const fs::path missing = dir_.path() / "none.onnx";
  EXPECT_EQ(error_of(missing), missing.string() + ": cannot read the model file");
  EXPECT_EQ(error_of(write("empty.onnx", "")), (dir_.path() / "empty.onnx").string() + ": the model file is empty");
  const std::string corrupt = error_of(write("corrupt.onnx", std::string("\x0a\xff\xff\xff\x7f garbage", 13)));
  EXPECT_NE(corrupt.find("corrupt.onnx: not an ONNX model ("), std::string::npos) << corrupt;
  const std::string text = error_of(write("text.onnx", "this is not a model\n"));
  EXPECT_NE(text.find("text.onnx: not an ONNX model"), std::string::npos) << text;
  const std::string in = error_of(model("wrong_input"));
  EXPECT_NE(in.find("wrong_input.onnx: the model takes input 'x' of 1x3x224x224; cmn feeds 1x3x224x896 (4 RGB views "
                    "of 224 x 224 side by side: front|right|back|left)"),
            std::string::npos)
      << in;
  const std::string out = error_of(model("wrong_output"));
  EXPECT_NE(out.find("wrong_output.onnx: the model gives 1x1x64x64; cmn expects 1x1x128x128"), std::string::npos) << out;
}

TEST_F(RgbOccupancyModelTest, WrongViewsAreRefused) {
  RgbOccupancyModel m(model("crop"));
  const Views v({{1, 2, 3}, {1, 2, 3}, {1, 2, 3}, {1, 2, 3}});
  LocalOccupancy grid;
  EXPECT_THROW(m.predict(v.views.data(), 3, grid), RgbModelError);
  std::vector<RgbView> bad = v.views;
  bad[2].rgb = nullptr;
  EXPECT_THROW(m.predict(bad.data(), 4, grid), RgbModelError);
  bad = v.views;
  bad[1].stride_bytes = 100;  // shorter than 3 x 320
  EXPECT_THROW(m.predict(bad.data(), 4, grid), RgbModelError);
}

// CMN_RGB_PLUGIN set for one test, restored after.
class PluginOverride {
 public:
  explicit PluginOverride(const std::string& path) {
    if (const char* old = std::getenv("CMN_RGB_PLUGIN")) old_ = old;
    ::setenv("CMN_RGB_PLUGIN", path.c_str(), 1);
  }
  ~PluginOverride() {
    if (old_) ::setenv("CMN_RGB_PLUGIN", old_->c_str(), 1);
    else ::unsetenv("CMN_RGB_PLUGIN");
  }
  PluginOverride(const PluginOverride&) = delete;
  PluginOverride& operator=(const PluginOverride&) = delete;

 private:
  std::optional<std::string> old_;
};

// The network runs in cmn-rgb-dnn.so, beside the build's binaries in lib/cmn (the package cmn-rgb
// installs it in /usr/lib/<triplet>/cmn); the model's file and the plugin's trouble are both named.
TEST_F(RgbOccupancyModelTest, TheNetworkRunsInThePluginAndAMissingOrForeignPluginIsNamed) {
  std::string looked_in;
  const fs::path found = find_rgb_plugin(looked_in);
  EXPECT_EQ(found, fs::path(CMN_BIN_DIR).parent_path() / "lib" / "cmn" / "cmn-rgb-dnn.so") << looked_in;
  const fs::path crop = model("crop");
  {
    const PluginOverride none("/nonexistent/cmn-rgb-dnn.so");
    const std::string e = error_of(crop);
    EXPECT_NE(e.find("crop.onnx: cannot load /nonexistent/cmn-rgb-dnn.so: "), std::string::npos) << e;
  }
  {
    const fs::path text = write("text.so", "not a shared object\n");
    const PluginOverride junk(text.string());
    const std::string e = error_of(crop);
    EXPECT_NE(e.find("cannot load " + text.string()), std::string::npos) << e;
  }
  {
    // A real shared library that is not the plugin: the C library this test runs on.
    Dl_info info{};
    ASSERT_NE(::dladdr(reinterpret_cast<void*>(&::dladdr), &info), 0);
    const PluginOverride foreign(info.dli_fname);
    const std::string e = error_of(crop);
    EXPECT_NE(e.find(std::string(info.dli_fname) + " is not cmn's RGB plugin (no cmn_rgb_network_open_v1)"),
              std::string::npos)
        << e;
  }
  EXPECT_EQ(error_of(crop), "") << "the build's plugin again";
}

}  // namespace
}  // namespace cmn

// The worker's colour views (perception.mode rgb): four images after rest, handed to the network
// in its order (front, right, back, left) whichever way the panorama turned; what goes wrong is
// said, not crashed on.

#include "daemon/runtime/rgb_views.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <numbers>
#include <string>
#include <vector>

#include "tests/support/onnx_models.hpp"
#include "tests/support/temp_dir.hpp"

namespace cmn::daemon {
namespace {

constexpr double kPi = std::numbers::pi;

// A colour camera whose next image is the colour the test set, stamped with a counter.
class FakeColor final : public hal::ColorCamera {
 public:
  void open() override {}
  void start() override {}
  void stop() noexcept override {}
  void close() noexcept override {}
  hal::DeviceState state() const noexcept override { return hal::DeviceState::kRunning; }
  std::string name() const override { return "fake colour"; }
  bool latest_image(hal::ColorImage& out) override {
    if (!delivers) return false;
    out.stamp_ns = ++stamp;
    out.width_px = 32;
    out.height_px = 24;
    out.rgb.assign(3 * 32 * 24, 0);
    for (std::size_t i = 0; i < out.rgb.size(); i += 3) {
      out.rgb[i] = red;
      out.rgb[i + 1] = 128;
      out.rgb[i + 2] = 128;
    }
    return true;
  }
  std::uint8_t red = 0;
  bool delivers = true;
  hal::TimeNs stamp = 100;
};

float mean_of(const LocalOccupancy& g) {
  double sum = 0.0;
  for (int r = 0; r < g.size_px(); ++r)
    for (int c = 0; c < g.size_px(); ++c) sum += g.at(r, c);
  return static_cast<float>(sum / (g.size_px() * g.size_px()));
}

TEST(RgbViews, TheViewsGoToTheNetworkInItsOrderWhicheverWayThePanoramaTurned) {
  testing::TempDir dir("cmn_rgbviews");
  // crop_right reads only the second view of the contract's order: the robot's right.
  RgbViews views(testing::make_onnx_model("crop_right", dir.path()));
  FakeColor camera;
  const auto keep_waiting = [] { return false; };
  // The executor's panorama turns left: front, left (+90), back, right (-90 wrapped).
  const std::array<double, 4> yaws{0.0, kPi / 2, kPi, -kPi / 2};
  for (const bool right_is_red : {true, false}) {
    views.clear();
    for (int k = 0; k < 4; ++k) {
      camera.red = (k == 3) == right_is_red ? 255 : 0;
      ASSERT_EQ(views.capture(camera, 0, yaws[static_cast<std::size_t>(k)], keep_waiting), "");
    }
    ASSERT_EQ(views.predict(), "");
    ASSERT_EQ(views.grid().size_px(), 128);
    EXPECT_DOUBLE_EQ(views.grid().m_per_px(), 0.01);
    // Red 255 normalised is (1 - 0.485) / 0.229 = 2.25: p(occupied) = sigmoid(2.25) = 0.905, so
    // 0.095 free; red 0 is -2.12: 0.107 occupied, 0.893 free.
    EXPECT_NEAR(mean_of(views.grid()), right_is_red ? 0.095f : 0.893f, 0.002f);
  }
}

TEST(RgbViews, SaysWhatIsMissing) {
  testing::TempDir dir("cmn_rgbviews");
  RgbViews views(testing::make_onnx_model("crop", dir.path()));
  FakeColor camera;
  camera.delivers = false;
  int waits = 0;
  EXPECT_EQ(views.capture(camera, 0, 0.0, [&] { return ++waits < 3; }), "no image since the robot came to rest");
  EXPECT_EQ(waits, 3);
  camera.delivers = true;
  // An image from before the robot came to rest is not taken.
  EXPECT_EQ(views.capture(camera, camera.stamp + 1000, 0.0, [] { return false; }), "no image since the robot came to rest");
  ASSERT_EQ(views.capture(camera, 0, 0.0, [] { return false; }), "");
  EXPECT_EQ(views.predict(), "a panorama of 1 views, the network needs 4");
  for (int k = 1; k < 4; ++k) ASSERT_EQ(views.capture(camera, 0, 0.0, [] { return false; }), "");
  EXPECT_EQ(views.predict(), "two views at the same heading");
  EXPECT_EQ(views.capture(camera, 0, 0.0, [] { return false; }), "four views taken already");
  // A model that does not fit the contract is refused when the views are built, naming the file.
  try {
    RgbViews bad(testing::make_onnx_model("wrong_input", dir.path()));
    ADD_FAILURE() << "a one-view model accepted";
  } catch (const RgbModelError& e) {
    EXPECT_NE(std::string(e.what()).find("wrong_input.onnx"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("1x3x224x896"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace cmn::daemon

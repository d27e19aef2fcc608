// ControllerParams: thesis defaults and validation messages that name the field.

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include "rt/controllers/params.hpp"

namespace cmn::rt {
namespace {

std::string validation_error(const ControllerParams& p) {
  try {
    p.validate();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(ControllerParams, DefaultsAreTheThesisValuesAndValid) {
  const ControllerParams p;
  EXPECT_DOUBLE_EQ(p.min_linear_mps, 0.05);
  EXPECT_DOUBLE_EQ(p.max_linear_mps, 0.3);
  EXPECT_DOUBLE_EQ(p.min_angular_radps, 0.2);
  EXPECT_DOUBLE_EQ(p.max_angular_radps, 1.0);
  EXPECT_NEAR(p.pivot_tolerance_rad * 180.0 / std::numbers::pi, 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(p.forward_tolerance_m, 0.01);
  EXPECT_NO_THROW(p.validate());
}

TEST(ControllerParams, ValidateNamesTheFieldAndTheReason) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  struct Case {
    std::function<void(ControllerParams&)> spoil;
    std::string field, reason;
  };
  const Case cases[] = {
      {[](ControllerParams& p) { p.min_linear_mps = 0.0; }, "min_linear_mps", "> 0"},
      {[](ControllerParams& p) { p.max_linear_mps = 0.01; }, "max_linear_mps", ">= min_linear_mps"},
      {[](ControllerParams& p) { p.max_angular_radps = 0.1; }, "max_angular_radps", ">= min_angular_radps"},
      {[nan](ControllerParams& p) { p.angular_accel_radps2 = nan; }, "angular_accel_radps2", "finite"},
      {[](ControllerParams& p) { p.pivot_tolerance_rad = 1.0; }, "pivot_tolerance_rad", "pi/4"},
      {[](ControllerParams& p) { p.overturn_margin_rad = 0.001; }, "overturn_margin_rad", ">= pivot_tolerance_rad"},
      {[](ControllerParams& p) { p.max_overturns = -1; }, "max_overturns", ">= 0"},
      {[](ControllerParams& p) { p.forward_slowdown_m = -1.0; }, "forward_slowdown_m", "> 0"},
      {[](ControllerParams& p) { p.heading_gain_radps_per_rad = -2.0; }, "heading_gain_radps_per_rad", ">= 0"},
  };
  for (const Case& c : cases) {
    ControllerParams p;
    c.spoil(p);
    const std::string what = validation_error(p);
    EXPECT_NE(what.find(c.field), std::string::npos) << what;
    EXPECT_NE(what.find(c.reason), std::string::npos) << what;
  }
}

}  // namespace
}  // namespace cmn::rt

#include "daemon/runtime/rgb_views.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace cmn::daemon {

RgbViews::RgbViews(const std::filesystem::path& model) : model_(std::make_unique<RgbOccupancyModel>(model)) {}

std::string RgbViews::capture(hal::ColorCamera& camera, hal::TimeNs after_ns, double yaw_rad,
                              const std::function<bool()>& keep_waiting) {
  if (count_ >= static_cast<int>(images_.size())) return "four views taken already";
  hal::ColorImage& image = images_[static_cast<std::size_t>(count_)];
  while (!(camera.latest_image(image) && image.stamp_ns > after_ns)) {
    if (!keep_waiting()) return "no image since the robot came to rest";
  }
  if (image.width_px <= 0 || image.height_px <= 0 ||
      image.rgb.size() < 3 * static_cast<std::size_t>(image.width_px) * static_cast<std::size_t>(image.height_px)) {
    return "an image shorter than its size says";
  }
  yaw_rad_[static_cast<std::size_t>(count_)] = yaw_rad;
  ++count_;
  return {};
}

std::string RgbViews::predict() {
  if (count_ != 4) return "a panorama of " + std::to_string(count_) + " views, the network needs 4";
  // The contract's order is the robot's clockwise turn: front (0), right (-90 deg), back, left.
  std::array<int, 4> slot_of{};
  std::array<bool, 4> taken{};
  for (int k = 0; k < 4; ++k) {
    const double quarter = -yaw_rad_[static_cast<std::size_t>(k)] / (std::numbers::pi / 2);
    const int slot = static_cast<int>(((std::lround(quarter) % 4) + 4) % 4);
    if (taken[static_cast<std::size_t>(slot)]) return "two views at the same heading";
    taken[static_cast<std::size_t>(slot)] = true;
    slot_of[static_cast<std::size_t>(slot)] = k;
  }
  std::array<RgbView, 4> views;
  for (std::size_t s = 0; s < 4; ++s) {
    const hal::ColorImage& im = images_[static_cast<std::size_t>(slot_of[s])];
    views[s] = {im.rgb.data(), im.width_px, im.height_px, 3 * static_cast<std::size_t>(im.width_px)};
  }
  try {
    model_->predict(views.data(), 4, grid_);
  } catch (const RgbModelError& e) {
    return e.what();
  }
  return {};
}

}  // namespace cmn::daemon

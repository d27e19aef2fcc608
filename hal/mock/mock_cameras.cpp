#include "hal/mock/mock_cameras.hpp"

#include <stdexcept>
#include <string>
#include <utility>

#include "hal/mock/replay.hpp"

namespace cmn::hal::mock {
namespace {

template <class Frame>
bool replay(const MockLifecycle& life, const std::vector<Frame>& frames, Frame& out) {
  if (!life.streaming()) return false;
  const Frame* latest = latest_at(frames, life.rt_replay_time());
  if (latest == nullptr) return false;
  out = *latest;
  return true;
}

}  // namespace

MockDepthCamera::MockDepthCamera(std::string name, std::vector<DepthFrameSample> frames, DepthGeometry geometry,
                                 ClockFn clock)
    : life_(std::move(name), std::move(clock)), frames_(std::move(frames)), geometry_(geometry) {
  require_sorted_by_stamp(frames_, "MockDepthCamera " + life_.name());
  for (const DepthFrameSample& f : frames_) {
    if (f.width_px != geometry_.width_px || f.height_px != geometry_.height_px || f.stride_bytes < 2u * static_cast<std::size_t>(f.width_px) ||
        f.z16.size() < f.stride_bytes * static_cast<std::size_t>(f.height_px)) {
      throw std::invalid_argument("MockDepthCamera " + life_.name() + ": a frame is not " +
                                  std::to_string(geometry_.width_px) + " x " + std::to_string(geometry_.height_px) +
                                  " Z16 with a stride of at least twice its width");
    }
  }
}

bool MockDepthCamera::latest_depth(DepthFrameSample& out) { return replay(life_, frames_, out); }

MockColorCamera::MockColorCamera(std::string name, std::vector<ColorImage> images, ClockFn clock)
    : life_(std::move(name), std::move(clock)), images_(std::move(images)) {
  require_sorted_by_stamp(images_, "MockColorCamera " + life_.name());
}

bool MockColorCamera::latest_image(ColorImage& out) { return replay(life_, images_, out); }

}  // namespace cmn::hal::mock

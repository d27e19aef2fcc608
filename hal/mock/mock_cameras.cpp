#include "hal/mock/mock_cameras.hpp"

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

MockDepthCamera::MockDepthCamera(std::string name, std::vector<PointCloudSample> clouds,
                                 ClockFn clock)
    : life_(std::move(name), std::move(clock)), clouds_(std::move(clouds)) {
  require_sorted_by_stamp(clouds_, "MockDepthCamera " + life_.name());
}

bool MockDepthCamera::latest_cloud(PointCloudSample& out) { return replay(life_, clouds_, out); }

MockColorCamera::MockColorCamera(std::string name, std::vector<ColorImage> images, ClockFn clock)
    : life_(std::move(name), std::move(clock)), images_(std::move(images)) {
  require_sorted_by_stamp(images_, "MockColorCamera " + life_.name());
}

bool MockColorCamera::latest_image(ColorImage& out) { return replay(life_, images_, out); }

}  // namespace cmn::hal::mock

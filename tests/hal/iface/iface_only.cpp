// Compiled against cmn_hal_iface alone (tests/CMakeLists.txt): the HAL's interface headers must
// build without the simulator, the mocks or any driver, since that is all rt/ may see.
#include "hal/deadman.hpp"
#include "hal/devices.hpp"
#include "hal/latest_slot.hpp"
#include "hal/types.hpp"
#include "rt/latest_slot.hpp"

namespace cmn::hal {

// Instantiates the slot and the deadman the way rt or a driver would, so the check is not only
// the includes.
bool iface_only_check(LatestSlot<ScanSample>& slot, ScanSample& out, Deadman& deadman) {
  return slot.read_latest(out) == SlotRead::kNew &&
         deadman.rt_filter({0.1, 0.0}, 0, out.stamp_ns) == Twist{};
}

}  // namespace cmn::hal

// Compiled against cmn_hal_iface alone (tests/CMakeLists.txt): the HAL's interface headers must
// build without the simulator, the mocks or any driver, since that is all rt/ may see.
#include "hal/devices.hpp"
#include "hal/latest_slot.hpp"
#include "hal/types.hpp"
#include "rt/latest_slot.hpp"

namespace cmn::hal {

// Instantiates the slot the way rt would, so the check is not only the includes.
bool iface_only_check(LatestSlot<ScanSample>& slot, ScanSample& out) {
  return slot.read_latest(out) == SlotRead::kNew;
}

}  // namespace cmn::hal

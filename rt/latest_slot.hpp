#pragma once
// The latest-value slot of rt/ is the HAL's (hal/latest_slot.hpp): one seqlock with scratch-copy
// semantics for hal and rt alike. rt may depend on the HAL's interfaces, not the reverse, so the
// slot lives there and is re-exported here for the rt and daemon code that names it cmn::rt.

#include "hal/latest_slot.hpp"

namespace cmn::rt {

using hal::LatestSlot;
using hal::SlotRead;

}  // namespace cmn::rt

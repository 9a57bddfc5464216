// The job engine's Clock (lease expiry, heartbeats, backoff, polls, the times written to the
// store) is the common one, gyrocal/common/clock.h, shared with the hardware layer; these
// names keep gyrocal::server::Clock, SystemClock and ManualClock working.
#pragma once

#include "gyrocal/common/clock.h"

namespace gyrocal::server {

using gyrocal::Clock;
using gyrocal::ManualClock;
using gyrocal::SystemClock;

}  // namespace gyrocal::server

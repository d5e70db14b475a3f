#pragma once
// The one wall clock for the timings the tools report (episode splits, benches).
#include <chrono>

namespace adfield {

using Clock = std::chrono::steady_clock;
/// Seconds elapsed since t0.
inline double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

}  // namespace adfield

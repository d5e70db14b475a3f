#pragma once
// bench/smoother's test track: a lawnmower-like sweep of the four robots, measured exactly.
#include <vector>

#include "field/types.hpp"
#include "recon/smoother.hpp"

namespace adfield::bench {

/// Steps 0..steps of the four robots in rows of 11 cells apart over z0 propagated with truth,
/// added to sm.
void feed(Smoother& sm, const Grid& g, int steps, const Frame& z0, const FieldParams& truth, double ts);

}  // namespace adfield::bench

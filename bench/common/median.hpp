#pragma once
// The benches' median: the upper middle of an even count (the figures they print are medians of
// an odd number of rounds).
#include <algorithm>
#include <vector>

namespace adfield::bench {

inline double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace adfield::bench

#pragma once
// A bench's main behind one guard: bad input (a missing field file, an unreadable weights file)
// ends with a one-line error and exit 1, as the tools do, instead of std::terminate.
#include <cstdio>
#include <exception>

namespace adfield::bench {

template <class Body>
int guarded(const char* name, Body&& body) {
  try {
    return body();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", name, e.what());
    return 1;
  }
}

}  // namespace adfield::bench

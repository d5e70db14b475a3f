#pragma once
// What lib/io/h5.cpp (the writers) and h5_read.cpp (InFile) share; not part of the interface.
#include <H5Cpp.h>

#include <string>

namespace adfield::io::detail {

// HDF5's own error stack goes to stderr unless switched off, and (the library being built
// thread-safe) the switch is per thread: every file operation switches it off for its thread, so
// a tool's one-line message is all that is printed, from the main thread or a worker's.
inline void quiet_hdf5() { H5::Exception::dontPrint(); }

inline std::string h5msg(const H5::Exception& e) {
  std::string m = e.getDetailMsg();
  return m.empty() ? "HDF5 error" : m;
}

}  // namespace adfield::io::detail

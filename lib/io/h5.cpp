// Writing the project's HDF5 files atomically (OutFile, the writers), and the output checks (io/h5.hpp).
#include "io/h5.hpp"

#include <fcntl.h>
#include <hdf5.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>

#include "common/errors.hpp"
#include "io/h5_detail.hpp"

namespace adfield::io {

using detail::h5msg;
using detail::quiet_hdf5;

namespace {

// Temporary outputs alive now, for the signal handler (fixed storage: no allocation there).
constexpr int kMaxTemps = 16;
constexpr int kMaxPath = 4096;
char g_temps[kMaxTemps][kMaxPath];
volatile sig_atomic_t g_temp_used[kMaxTemps];

int register_temp(const std::string& path) {
  for (int i = 0; i < kMaxTemps; ++i)
    if (!g_temp_used[i] && path.size() < kMaxPath) {
      std::memcpy(g_temps[i], path.c_str(), path.size() + 1);
      g_temp_used[i] = 1;
      return i;
    }
  return -1;
}
void unregister_temp(int slot) {
  if (slot >= 0) g_temp_used[slot] = 0;
}

extern "C" void on_signal(int sig) {
  for (int i = 0; i < kMaxTemps; ++i)
    if (g_temp_used[i]) unlink(g_temps[i]);
  _exit(128 + sig);
}

std::string dirname_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

// Datasets of fewer than 8192 values and uncompressed ones are contiguous; the others chunked and
// compressed. A small dataset saves a few kilobytes by deflate and costs a compressor's setup:
// an episode file's ~60 small rows took a quarter of its writing time (30 insert episodes, 1.02 ->
// 0.99 s, files 1 % larger).
H5::DSetCreatPropList dataset_plist(const std::vector<hsize_t>& dims, bool compress = true) {
  H5::DSetCreatPropList plist;
  H5Pset_obj_track_times(plist.getId(), 0);
  hsize_t total = 1;
  for (hsize_t d : dims) total *= d;
  if (!compress || dims.empty() || total < 8192) return plist;
  std::vector<hsize_t> chunk = dims;
  // A stack of frames (3-D, frames of at least 1024 values: fields, maps, uncertainty) is stored a
  // frame per chunk; a 3-D dataset of small rows (robot_cells [steps][4][2], poses) like a table,
  // since a chunk of a few values costs more to index and compress than it holds.
  const hsize_t frame = dims.size() == 3 ? dims[1] * dims[2] : 0;
  if (frame >= 1024) {
    // One frame per chunk (f["z"][k] reads one chunk) while a frame holds at most 2^20 values
    // (8 MiB); larger frames are split into bands of whole rows (or of columns, for rows of more
    // than 2^20), so compression keeps working and HDF5's 4 GiB chunk limit is never reached.
    constexpr hsize_t kMax = hsize_t(1) << 20;
    chunk[0] = 1;
    chunk[1] = std::max<hsize_t>(1, std::min<hsize_t>(dims[1], kMax / std::max<hsize_t>(dims[2], 1)));
    chunk[2] = std::min<hsize_t>(dims[2], kMax);
  } else {
    // Chunks of at most ~64k elements along the first axis.
    hsize_t row = total / dims[0];
    chunk[0] = std::max<hsize_t>(1, std::min<hsize_t>(dims[0], 65536 / std::max<hsize_t>(row, 1)));
  }
  for (hsize_t& c : chunk) c = std::max<hsize_t>(c, 1);
  plist.setChunk(static_cast<int>(chunk.size()), chunk.data());
  // Level 1: on episode files 0.7 % larger than level 4 and a third less time compressing (30
  // lawnmower episodes with insert, compression about 40 % of their time: 2.17 -> 2.02 s).
  plist.setShuffle();
  plist.setDeflate(1);
  return plist;
}

H5::Attribute make_attr(H5::H5Object& obj, const std::string& name, const H5::DataType& type,
                        const H5::DataSpace& space) {
  if (obj.attrExists(name)) obj.removeAttr(name);
  return obj.createAttribute(name, type, space);
}

}  // namespace

int whole_number(double value, const std::string& what) {
  if (!(std::isfinite(value) && value == std::floor(value) && value >= std::numeric_limits<int>::min() &&
        value <= std::numeric_limits<int>::max()))
    throw InputError(what + " is " + fmt_num(value) + ", not a whole number within an int's range");
  return static_cast<int>(value);
}

void install_interrupt_cleanup() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

std::string check_output_path(const std::string& path) {
  const std::string dir = dirname_of(path);
  struct stat st {};
  if (stat(dir.c_str(), &st) != 0) throw OutputError(path + ": output directory '" + dir + "' does not exist");
  if (!S_ISDIR(st.st_mode)) throw OutputError(path + ": '" + dir + "' is not a directory");
  if (access(dir.c_str(), W_OK) != 0) throw OutputError(path + ": output directory '" + dir + "' is not writable");
  const auto slash = path.find_last_of('/');
  const std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
  if (base.empty()) throw OutputError(path + ": output path names a directory, not a file");
  if (stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) throw OutputError(path + ": is a directory");
  const std::string tmp =
      (slash == std::string::npos ? std::string() : dir + "/") + "." + base + ".tmp-" + std::to_string(getpid());
  // Permission bits say little to root or on a read-only or special file system: create the
  // temporary file once and remove it, so an unwritable output fails before any work.
  const int fd = open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0644);
  if (fd < 0 && errno != EEXIST)
    throw OutputError(path + ": cannot create a file in '" + dir + "' (" + std::strerror(errno) + ")");
  if (fd >= 0) {
    close(fd);
    unlink(tmp.c_str());
  }
  return tmp;
}

void write_text_atomic(const std::string& path, const std::string& text) {
  const std::string tmp = check_output_path(path);
  const int slot = register_temp(tmp);
  bool ok = false;
  {
    std::ofstream f(tmp, std::ios::binary);
    ok = f && (f << text) && f.flush();
  }
  if (!ok || std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(tmp.c_str());
    unregister_temp(slot);
    throw OutputError(path + ": cannot write (" + why + ")");
  }
  unregister_temp(slot);
}

// ---------------------------------------------------------------------------------------------
// OutFile

OutFile::OutFile(const std::string& path, const std::string& schema, int schema_version, const std::string& tool)
    : path_(path), tmp_(check_output_path(path)) {
  quiet_hdf5();
  try {
    H5::FileCreatPropList fcpl;
    H5Pset_obj_track_times(fcpl.getId(), 0);
    file_ = std::make_unique<H5::H5File>(tmp_, H5F_ACC_TRUNC, fcpl);
    root_ = std::make_unique<H5::Group>(file_->openGroup("/"));
  } catch (const H5::Exception& e) {
    std::remove(tmp_.c_str());
    throw OutputError(path + ": cannot create output file (" + h5msg(e) + ")");
  }
  slot_guard_ = register_temp(tmp_);
  set_attr(*root_, "schema", schema);
  set_attr(*root_, "schema_version", static_cast<long long>(schema_version));
  set_attr(*root_, "tool", tool);
  set_attr(*root_, "tool_version", std::string(adfield::version()));
}

OutFile::~OutFile() {
  if (!committed_) {
    root_.reset();
    try {
      if (file_) file_->close();
    } catch (const H5::Exception&) {
    }
    std::remove(tmp_.c_str());
  }
  unregister_temp(slot_guard_);
}

void OutFile::commit() {
  try {
    root_.reset();
    file_->flush(H5F_SCOPE_GLOBAL);
    file_->close();
  } catch (const H5::Exception& e) {
    throw OutputError(path_ + ": failed writing output (" + h5msg(e) + ")");
  }
  if (std::rename(tmp_.c_str(), path_.c_str()) != 0)
    throw OutputError(path_ + ": cannot rename temporary file into place (" + std::strerror(errno) + ")");
  committed_ = true;
}

// ---------------------------------------------------------------------------------------------
// Writers

void set_attr(H5::H5Object& obj, const std::string& name, const std::string& value) {
  // Variable-length UTF-8, which h5py reads as str rather than bytes.
  H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
  type.setCset(H5T_CSET_UTF8);
  make_attr(obj, name, type, H5::DataSpace(H5S_SCALAR)).write(type, value);
}
void set_attr(H5::H5Object& obj, const std::string& name, const char* value) {
  set_attr(obj, name, std::string(value));
}
void set_attr(H5::H5Object& obj, const std::string& name, double value) {
  make_attr(obj, name, H5::PredType::IEEE_F64LE, H5::DataSpace(H5S_SCALAR)).write(H5::PredType::NATIVE_DOUBLE, &value);
}
void set_attr(H5::H5Object& obj, const std::string& name, long long value) {
  make_attr(obj, name, H5::PredType::STD_I64LE, H5::DataSpace(H5S_SCALAR)).write(H5::PredType::NATIVE_LLONG, &value);
}
void set_attr(H5::H5Object& obj, const std::string& name, int value) {
  set_attr(obj, name, static_cast<long long>(value));
}
void set_attr(H5::H5Object& obj, const std::string& name, const std::vector<double>& value) {
  const hsize_t n = value.size();
  make_attr(obj, name, H5::PredType::IEEE_F64LE, H5::DataSpace(1, &n)).write(H5::PredType::NATIVE_DOUBLE, value.data());
}

namespace {
// A numeric dataset of the given shape, stored as file_type, with a `units` attribute.
H5::DataSet write_numeric(H5::Group& g, const std::string& name, const void* data, const std::vector<hsize_t>& dims,
                          const std::string& units, const H5::PredType& file_type, const H5::PredType& mem_type) {
  H5::DataSpace space(static_cast<int>(dims.size()), dims.data());
  H5::DataSet ds = g.createDataSet(name, file_type, space, dataset_plist(dims));
  hsize_t total = 1;
  for (hsize_t d : dims) total *= d;
  if (total > 0) ds.write(data, mem_type);
  set_attr(ds, "units", units);
  return ds;
}
}  // namespace

H5::DataSet write_doubles(H5::Group& g, const std::string& name, const double* data, const std::vector<hsize_t>& dims,
                          const std::string& units) {
  return write_numeric(g, name, data, dims, units, H5::PredType::IEEE_F64LE, H5::PredType::NATIVE_DOUBLE);
}

H5::DataSet write_floats(H5::Group& g, const std::string& name, const float* data, const std::vector<hsize_t>& dims,
                         const std::string& units) {
  return write_numeric(g, name, data, dims, units, H5::PredType::IEEE_F32LE, H5::PredType::NATIVE_FLOAT);
}

H5::DataSet write_ints(H5::Group& g, const std::string& name, const long long* data, const std::vector<hsize_t>& dims,
                       const std::string& units) {
  return write_numeric(g, name, data, dims, units, H5::PredType::STD_I64LE, H5::PredType::NATIVE_LLONG);
}

void write_bytes(H5::Group& g, const std::string& name, const std::string& bytes) {
  const hsize_t n = bytes.size();
  H5::DataSpace space(1, &n);
  H5::DataSet ds = g.createDataSet(name, H5::PredType::STD_U8LE, space, dataset_plist({n}));
  if (n > 0) ds.write(bytes.data(), H5::PredType::NATIVE_UINT8);
}

H5::DataSet create_frames(H5::Group& g, const std::string& name, hsize_t frames, hsize_t rows, hsize_t cols,
                          const std::string& units, FrameStorage storage) {
  const std::vector<hsize_t> dims = {frames, rows, cols};
  H5::DataSpace space(3, dims.data());
  const bool f64 = storage != FrameStorage::f32_plain;
  H5::DataSet ds = g.createDataSet(name, f64 ? H5::PredType::IEEE_F64LE : H5::PredType::IEEE_F32LE, space,
                                   dataset_plist(dims, storage == FrameStorage::f64_deflate));
  set_attr(ds, "units", units);
  return ds;
}

void write_frame(H5::DataSet& ds, hsize_t k, const double* data, hsize_t rows, hsize_t cols) {
  H5::DataSpace file_space = ds.getSpace();
  hsize_t start[3] = {k, 0, 0}, count[3] = {1, rows, cols};
  file_space.selectHyperslab(H5S_SELECT_SET, count, start);
  H5::DataSpace mem(3, count);
  ds.write(data, H5::PredType::NATIVE_DOUBLE, mem, file_space);
}

}  // namespace adfield::io

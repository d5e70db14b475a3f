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

namespace adfield::io {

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

// HDF5's own error stack goes to stderr unless switched off, and (the library being built
// thread-safe) the switch is per thread: every file operation switches it off for its thread, so
// a tool's one-line message is all that is printed, from the main thread or a worker's.
void quiet_hdf5() { H5::Exception::dontPrint(); }

std::string h5msg(const H5::Exception& e) {
  std::string m = e.getDetailMsg();
  return m.empty() ? "HDF5 error" : m;
}

std::string dirname_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

H5::DSetCreatPropList dataset_plist(const std::vector<hsize_t>& dims) {
  H5::DSetCreatPropList plist;
  H5Pset_obj_track_times(plist.getId(), 0);
  hsize_t total = 1;
  for (hsize_t d : dims) total *= d;
  if (dims.empty() || total < 512) return plist;
  std::vector<hsize_t> chunk = dims;
  if (dims.size() == 3) {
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
  plist.setShuffle();
  plist.setDeflate(4);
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
// InFile

InFile::InFile(const std::string& path, const std::string& schema, int max_version) : path_(path) {
  quiet_hdf5();
  struct stat st {};
  if (stat(path.c_str(), &st) != 0) throw InputError(path + ": " + std::strerror(errno));
  if (S_ISDIR(st.st_mode)) throw InputError(path + ": is a directory, not an HDF5 file");
  if (H5Fis_hdf5(path.c_str()) <= 0) throw InputError(path + ": not an HDF5 file (or corrupt)");
  try {
    file_ = std::make_unique<H5::H5File>(path, H5F_ACC_RDONLY);
    root_ = std::make_unique<H5::Group>(file_->openGroup("/"));
  } catch (const H5::Exception& e) {
    throw InputError(path + ": cannot open HDF5 file (" + h5msg(e) + ")");
  }
  if (schema.empty()) return;
  if (!has_attr("schema"))
    throw InputError(path + ": no 'schema' attribute at the root (expected schema '" + schema + "')");
  const std::string got = attr_string("schema");
  if (got != schema) throw InputError(path + ": schema is '" + got + "', expected '" + schema + "'");
  const long long v = has_attr("schema_version") ? attr_int("schema_version") : -1;
  if (v < 1 || v > max_version)
    throw InputError(path + ": schema_version " + std::to_string(v) + " of '" + schema +
                     "' is not supported (this build reads 1.." + std::to_string(max_version) + ")");
}

bool InFile::has_attr(const std::string& name) const { return root_->attrExists(name); }

bool InFile::has_dataset(const std::string& name) const {
  if (!H5Lexists(root_->getId(), name.c_str(), H5P_DEFAULT)) return false;
  H5O_info_t info;
#if H5_VERSION_GE(1, 12, 0)
  if (H5Oget_info_by_name(root_->getId(), name.c_str(), &info, H5O_INFO_BASIC, H5P_DEFAULT) < 0) return false;
#else
  if (H5Oget_info_by_name(root_->getId(), name.c_str(), &info, H5P_DEFAULT) < 0) return false;
#endif
  return info.type == H5O_TYPE_DATASET;
}

std::string InFile::attr_string(const std::string& name) const {
  try {
    H5::Attribute a = root_->openAttribute(name);
    if (a.getTypeClass() != H5T_STRING) throw InputError(path_ + ": attribute '" + name + "' is not a string");
    std::string s;
    a.read(a.getStrType(), s);
    return s;
  } catch (const H5::Exception& e) {
    throw InputError(path_ + ": cannot read attribute '" + name + "' (" + h5msg(e) + ")");
  }
}

double InFile::attr_double(const std::string& name) const {
  const auto v = attr_doubles(name);
  if (v.size() != 1) throw InputError(path_ + ": attribute '" + name + "' is not a scalar");
  return v[0];
}

long long InFile::attr_int(const std::string& name) const {
  try {
    H5::Attribute a = root_->openAttribute(name);
    if (a.getTypeClass() != H5T_INTEGER) throw InputError(path_ + ": attribute '" + name + "' is not an integer");
    long long v = 0;
    a.read(H5::PredType::NATIVE_LLONG, &v);
    return v;
  } catch (const H5::Exception& e) {
    throw InputError(path_ + ": cannot read attribute '" + name + "' (" + h5msg(e) + ")");
  }
}

int InFile::attr_int(const std::string& name, int lo, int hi) const {
  const long long v = attr_int(name);
  if (v < lo || v > hi)
    throw InputError(path_ + ": attribute '" + name + "' is " + std::to_string(v) + ", outside " + std::to_string(lo) +
                     ".." + std::to_string(hi));
  return static_cast<int>(v);
}

std::vector<int> InFile::read_ints(const std::string& name, std::vector<hsize_t>& dims, int rank, int lo,
                                   int hi) const {
  const std::vector<long long> v = read_ints(name, dims, rank);
  std::vector<int> out(v.size());
  for (size_t i = 0; i < v.size(); ++i) {
    if (v[i] < lo || v[i] > hi)
      throw InputError(path_ + ": dataset '" + name + "' holds " + std::to_string(v[i]) + " at index " +
                       std::to_string(i) + ", outside " + std::to_string(lo) + ".." + std::to_string(hi));
    out[i] = static_cast<int>(v[i]);
  }
  return out;
}

std::vector<double> InFile::attr_doubles(const std::string& name) const {
  try {
    H5::Attribute a = root_->openAttribute(name);
    const auto cls = a.getTypeClass();
    if (cls != H5T_FLOAT && cls != H5T_INTEGER) throw InputError(path_ + ": attribute '" + name + "' is not numeric");
    std::vector<double> v(static_cast<size_t>(a.getSpace().getSimpleExtentNpoints()));
    a.read(H5::PredType::NATIVE_DOUBLE, v.data());
    return v;
  } catch (const H5::Exception& e) {
    throw InputError(path_ + ": cannot read attribute '" + name + "' (" + h5msg(e) + ")");
  }
}

namespace {
template <typename T>
std::vector<T> read_numeric(const H5::Group& root, const std::string& path, const std::string& name,
                            std::vector<hsize_t>& dims, int rank, const H5::PredType& mem) {
  if (!H5Lexists(root.getId(), name.c_str(), H5P_DEFAULT))
    throw InputError(path + ": dataset '" + name + "' is missing");
  try {
    H5::DataSet ds = root.openDataSet(name);
    const auto cls = ds.getTypeClass();
    if (cls != H5T_FLOAT && cls != H5T_INTEGER) throw InputError(path + ": dataset '" + name + "' is not numeric");
    H5::DataSpace sp = ds.getSpace();
    const int r = sp.getSimpleExtentNdims();
    if (rank > 0 && r != rank)
      throw InputError(path + ": dataset '" + name + "' has rank " + std::to_string(r) + ", expected " +
                       std::to_string(rank));
    dims.assign(static_cast<size_t>(r), 0);
    if (r > 0) sp.getSimpleExtentDims(dims.data());
    std::vector<T> v(static_cast<size_t>(sp.getSimpleExtentNpoints()));
    if (!v.empty()) ds.read(v.data(), mem);
    return v;
  } catch (const H5::Exception& e) {
    throw InputError(path + ": cannot read dataset '" + name + "' (" + h5msg(e) + ")");
  }
}
}  // namespace

std::vector<double> InFile::read_doubles(const std::string& name, std::vector<hsize_t>& dims, int rank) const {
  return read_numeric<double>(*root_, path_, name, dims, rank, H5::PredType::NATIVE_DOUBLE);
}

std::vector<float> InFile::read_floats(const std::string& name, std::vector<hsize_t>& dims, int rank) const {
  return read_numeric<float>(*root_, path_, name, dims, rank, H5::PredType::NATIVE_FLOAT);
}

std::vector<long long> InFile::read_ints(const std::string& name, std::vector<hsize_t>& dims, int rank) const {
  return read_numeric<long long>(*root_, path_, name, dims, rank, H5::PredType::NATIVE_LLONG);
}

void InFile::read_frame(const std::string& name, hsize_t k, std::vector<double>& out) const {
  try {
    H5::DataSet ds = root_->openDataSet(name);
    H5::DataSpace sp = ds.getSpace();
    if (sp.getSimpleExtentNdims() != 3)
      throw InputError(path_ + ": dataset '" + name + "' is not [frames][rows][cols]");
    hsize_t dims[3];
    sp.getSimpleExtentDims(dims);
    if (k >= dims[0]) throw InputError(path_ + ": frame " + std::to_string(k) + " of '" + name + "' does not exist");
    hsize_t start[3] = {k, 0, 0}, count[3] = {1, dims[1], dims[2]};
    sp.selectHyperslab(H5S_SELECT_SET, count, start);
    H5::DataSpace mem(3, count);
    out.resize(dims[1] * dims[2]);
    ds.read(out.data(), H5::PredType::NATIVE_DOUBLE, mem, sp);
  } catch (const H5::Exception& e) {
    throw InputError(path_ + ": cannot read frame " + std::to_string(k) + " of '" + name + "' (" + h5msg(e) + ")");
  }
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

std::string InFile::read_bytes(const std::string& name) const {
  if (!has_dataset(name)) throw InputError(path_ + ": dataset '" + name + "' is missing");
  try {
    H5::DataSet ds = root_->openDataSet(name);
    if (ds.getSpace().getSimpleExtentNdims() != 1) throw InputError(path_ + ": dataset '" + name + "' is not 1-D");
    std::string s(static_cast<size_t>(ds.getSpace().getSimpleExtentNpoints()), '\0');
    if (!s.empty()) ds.read(&s[0], H5::PredType::NATIVE_UINT8);
    return s;
  } catch (const H5::Exception& e) {
    throw InputError(path_ + ": cannot read dataset '" + name + "' (" + h5msg(e) + ")");
  }
}

H5::DataSet create_frames(H5::Group& g, const std::string& name, hsize_t frames, hsize_t rows, hsize_t cols,
                          const std::string& units) {
  const std::vector<hsize_t> dims = {frames, rows, cols};
  H5::DataSpace space(3, dims.data());
  H5::DataSet ds = g.createDataSet(name, H5::PredType::IEEE_F64LE, space, dataset_plist(dims));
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

std::vector<double> read_2d_dataset(const std::string& spec, hsize_t& rows, hsize_t& cols) {
  const auto colon = spec.find_last_of(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == spec.size())
    throw InputError(spec + ": expected FILE:DATASET");
  const std::string file = spec.substr(0, colon), name = spec.substr(colon + 1);
  InFile in(file);
  std::vector<hsize_t> dims;
  if (!H5Lexists(in.root().getId(), name.c_str(), H5P_DEFAULT))
    throw InputError(file + ": dataset '" + name + "' is missing");
  std::vector<double> v = in.read_doubles(name, dims);
  if (dims.size() != 2)
    throw InputError(file + ": dataset '" + name + "' is not 2-D (rank " + std::to_string(dims.size()) + ")");
  if (dims[0] < 2 || dims[1] < 2) throw InputError(file + ": dataset '" + name + "' is smaller than 2x2");
  for (double x : v)
    if (!std::isfinite(x)) throw InputError(file + ": dataset '" + name + "' holds NaN or Inf values");
  rows = dims[0];
  cols = dims[1];
  return v;
}

}  // namespace adfield::io

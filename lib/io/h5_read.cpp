// InFile: reading the project's HDF5 files (io/h5.hpp), and a 2-D dataset named FILE:DATASET.
#include <hdf5.h>
#include <sys/stat.h>

#include <cerrno>
#include <cmath>
#include <cstring>

#include "common/errors.hpp"
#include "io/h5.hpp"
#include "io/h5_detail.hpp"

namespace adfield::io {

using detail::h5msg;
using detail::quiet_hdf5;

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

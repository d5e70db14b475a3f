#pragma once
// The HDF5 layer every tool uses (layout in docs/hdf5.md).
//  * OutFile writes to a temporary file beside the target and renames it on commit(): a failed or
//    interrupted run never leaves a half-written file under the requested name.
//  * InFile opens a file and checks its root `schema` attribute, naming the file in every error.
//  * Object modification times are not recorded, so the same content gives the same bytes.
#include <H5Cpp.h>

#include <memory>
#include <string>
#include <vector>

namespace adfield::io {

/// Removes registered temporary outputs on SIGINT/SIGTERM and exits 130/143. Call once in main.
void install_interrupt_cleanup();

/// A whole number stored as a float (a cell index, a grid size) as an int: InputError naming
/// `what` unless it is finite, integral and within int's range (a cast of 1e20 would be undefined).
int whole_number(double value, const std::string& what);

/// Checks that `path` can be created: its directory exists and is writable and it names a file.
/// Returns the temporary name beside it that an atomic write uses. Throws OutputError.
std::string check_output_path(const std::string& path);

/// Writes text to `path` atomically (temporary file beside it, renamed on success; removed on
/// failure or interrupt). Throws OutputError.
void write_text_atomic(const std::string& path, const std::string& text);

class OutFile {
 public:
  /// Creates a temporary file next to `path` with root attributes schema, schema_version, tool
  /// and tool_version. Throws OutputError when the directory is missing or not writable.
  OutFile(const std::string& path, const std::string& schema, int schema_version, const std::string& tool);
  ~OutFile();
  OutFile(const OutFile&) = delete;
  OutFile& operator=(const OutFile&) = delete;

  H5::Group& root() { return *root_; }
  const std::string& path() const { return path_; }
  /// Flushes, closes and renames the temporary file to path(). Throws OutputError on failure.
  void commit();

 private:
  std::string path_;
  std::string tmp_;
  std::unique_ptr<H5::H5File> file_;
  std::unique_ptr<H5::Group> root_;
  bool committed_ = false;
  int slot_guard_ = -1;
};

class InFile {
 public:
  /// Opens an existing file. When `schema` is non-empty the root attribute must name it and its
  /// schema_version must be <= max_version; otherwise InputError names the file and the mismatch.
  InFile(const std::string& path, const std::string& schema = "", int max_version = 1);

  H5::Group& root() { return *root_; }
  const std::string& path() const { return path_; }
  bool has_attr(const std::string& name) const;
  bool has_dataset(const std::string& name) const;
  std::string attr_string(const std::string& name) const;
  double attr_double(const std::string& name) const;
  long long attr_int(const std::string& name) const;
  /// An integer attribute read at its stored width (64 bits) and required to lie in [lo, hi]
  /// before anyone narrows it: 2^32 + 4 is refused, not read as 4. InputError names it.
  int attr_int(const std::string& name, int lo, int hi) const;
  std::vector<double> attr_doubles(const std::string& name) const;

  /// Reads a whole numeric dataset as doubles; dims receives its shape. Throws InputError when
  /// it is missing, not numeric, or its rank differs from `rank` (when rank > 0).
  std::vector<double> read_doubles(const std::string& name, std::vector<hsize_t>& dims, int rank = 0) const;
  std::vector<float> read_floats(const std::string& name, std::vector<hsize_t>& dims, int rank = 0) const;
  std::vector<long long> read_ints(const std::string& name, std::vector<hsize_t>& dims, int rank = 0) const;
  /// read_ints with every value required to lie in [lo, hi], narrowed to int (InputError naming
  /// the dataset, the index and the value otherwise).
  std::vector<int> read_ints(const std::string& name, std::vector<hsize_t>& dims, int rank, int lo, int hi) const;
  /// Reads a 1-D uint8 dataset written by write_bytes.
  std::string read_bytes(const std::string& name) const;
  /// Reads frame k of a [K][rows][cols] dataset into out (rows*cols doubles).
  void read_frame(const std::string& name, hsize_t k, std::vector<double>& out) const;

 private:
  std::string path_;
  std::unique_ptr<H5::H5File> file_;
  std::unique_ptr<H5::Group> root_;
};

// Attribute helpers (scalar string, double, integer, and a 1-D double array).
void set_attr(H5::H5Object& obj, const std::string& name, const std::string& value);
void set_attr(H5::H5Object& obj, const std::string& name, const char* value);
void set_attr(H5::H5Object& obj, const std::string& name, double value);
void set_attr(H5::H5Object& obj, const std::string& name, long long value);
void set_attr(H5::H5Object& obj, const std::string& name, int value);
void set_attr(H5::H5Object& obj, const std::string& name, const std::vector<double>& value);

/// Writes a dataset of doubles with the given shape and a `units` attribute. Datasets of rank 3
/// are chunked one frame per chunk (bands of rows for frames of more than 2^20 values); everything
/// larger than a few KiB is gzip-compressed.
H5::DataSet write_doubles(H5::Group& g, const std::string& name, const double* data, const std::vector<hsize_t>& dims,
                          const std::string& units);
/// The same in single precision (network parameters, replay buffers).
H5::DataSet write_floats(H5::Group& g, const std::string& name, const float* data, const std::vector<hsize_t>& dims,
                         const std::string& units);
H5::DataSet write_ints(H5::Group& g, const std::string& name, const long long* data, const std::vector<hsize_t>& dims,
                       const std::string& units);

/// Opaque bytes (e.g. a serialized optimizer) as a 1-D uint8 dataset; InFile::read_bytes reads it.
void write_bytes(H5::Group& g, const std::string& name, const std::string& bytes);

/// How a stack of frames is stored. A true field (a field file's z) is float64 as it is: every
/// episode-run process reads it whole, and inflating shuffle + deflate took 0.13 s of a 301-frame
/// 100 x 100 field (0.02 s plain) to save 18 % of its size; field files written before 2026-12-25
/// are deflated (f64_deflate), which readers take as well. An estimate (a map, its standard
/// deviation) is float32 without compression: its mantissas are noise that deflate cannot shrink
/// (float64 maps compressed 1.15:1 for the smoother), so float32 halves the file and the time zlib
/// took goes (30 lawnmower episodes with insert: 1.19 -> 1.02 s; 0.99 s with small datasets
/// undeflated), at a rounding of 6e-8 relative, far below any estimate's error.
/// The metrics are computed in double before writing; readers convert either type.
enum class FrameStorage { f64_plain, f64_deflate, f32_plain };

/// Creates a [frames][rows][cols] dataset to be filled frame by frame with write_frame().
H5::DataSet create_frames(H5::Group& g, const std::string& name, hsize_t frames, hsize_t rows, hsize_t cols,
                          const std::string& units, FrameStorage storage = FrameStorage::f64_plain);
void write_frame(H5::DataSet& ds, hsize_t k, const double* data, hsize_t rows, hsize_t cols);

/// Parses "FILE:DATASET" (the last ':' separates them) and reads a 2-D numeric dataset.
/// Throws InputError when the file, the dataset or its rank is wrong, or it holds NaN/Inf.
std::vector<double> read_2d_dataset(const std::string& spec, hsize_t& rows, hsize_t& cols);

}  // namespace adfield::io

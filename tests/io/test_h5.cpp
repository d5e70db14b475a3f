#include <sys/stat.h>
#include <unistd.h>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>

#include "common/errors.hpp"
#include "field/initial.hpp"
#include "io/field_file.hpp"
#include "io/h5.hpp"

using namespace adfield;

namespace {
bool exists(const std::string& p) {
  struct stat st {};
  return stat(p.c_str(), &st) == 0;
}
std::string slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}
FieldConfig small_config() {
  FieldConfig c;
  c.name = "small";
  c.grid = {30, 40, 0.8};
  c.steps = 12;
  c.params = {1.0, Vec2(0.5, -0.5)};
  c.blobs = {{15, 20, 10.0, 4, 5}};
  return c;
}
}  // namespace

TEST_CASE("a field file round-trips with its parameters and frames", "[io]") {
  const std::string path = "/tmp/adfield_test_io_field.h5";
  const FieldConfig c = small_config();
  const Frame z0 = gaussian_blobs(c.grid, c.blobs);
  int last = -1;
  io::write_field_file(path, c, z0, "test", [&](int k) { last = k; });
  CHECK(last == 12);
  const io::FieldFile f = io::read_field_file(path);
  CHECK(f.name == "small");
  CHECK(f.grid.same_as(c.grid));
  CHECK(f.steps == 12);
  CHECK(f.params.v.y() == -0.5);
  CHECK((f.frame(0) - z0).abs().maxCoeff() == 0.0);
  CHECK(f.frame(12).maxCoeff() < f.frame(0).maxCoeff());
  io::InFile in(path, io::kFieldSchema);
  CHECK(in.attr_string("tool") == "test");
  CHECK(in.attr_string("tool_version") == adfield::version());
  CHECK(in.attr_string("config").find("[physics]") != std::string::npos);
}

TEST_CASE("the same content gives the same bytes", "[io]") {
  const FieldConfig c = small_config();
  const Frame z0 = gaussian_blobs(c.grid, c.blobs);
  io::write_field_file("/tmp/adfield_test_det_a.h5", c, z0, "test");
  io::write_field_file("/tmp/adfield_test_det_b.h5", c, z0, "test");
  CHECK(slurp("/tmp/adfield_test_det_a.h5") == slurp("/tmp/adfield_test_det_b.h5"));
}

TEST_CASE("an output that fails is never left under its name", "[io]") {
  const std::string path = "/tmp/adfield_test_atomic.h5";
  std::remove(path.c_str());
  {
    io::OutFile out(path, "adfield.test", 1, "test");
    io::set_attr(out.root(), "x", 1.0);
    CHECK_FALSE(exists(path));  // only the temporary exists while writing
  }                             // destroyed without commit(): as when a run fails half-way
  CHECK_FALSE(exists(path));
  CHECK_THROWS_AS(io::OutFile("/nonexistent-dir/x.h5", "adfield.test", 1, "test"), OutputError);
  {
    io::OutFile out(path, "adfield.test", 1, "test");
    out.commit();
  }
  CHECK(exists(path));
}

TEST_CASE("reading checks the schema and names it", "[io]") {
  const std::string path = "/tmp/adfield_test_schema.h5";
  {
    io::OutFile out(path, "adfield.other", 1, "test");
    out.commit();
  }
  CHECK_THROWS_WITH(io::read_field_file(path), Catch::Contains("schema is 'adfield.other', expected 'adfield.field'"));
  CHECK_THROWS_WITH(io::InFile(path, "adfield.other", 0), Catch::Contains("schema_version"));
  std::ofstream("/tmp/adfield_test_garbage.h5") << "not hdf5 at all";
  CHECK_THROWS_WITH(io::read_field_file("/tmp/adfield_test_garbage.h5"), Catch::Contains("not an HDF5 file"));
  CHECK_THROWS_AS(io::read_field_file("/tmp/adfield_does_not_exist.h5"), InputError);
}

TEST_CASE("read_2d_dataset reads any 2-D dataset and rejects the rest", "[io]") {
  const std::string path = "/tmp/adfield_test_2d.h5";
  {
    io::OutFile out(path, "anything", 1, "test");
    const std::vector<double> a = {1, 2, 3, 4, 5, 6};
    io::write_doubles(out.root(), "a", a.data(), {2, 3}, "1");
    io::write_doubles(out.root(), "v", a.data(), {6}, "1");
    const std::vector<double> bad = {1, NAN, 3, 4};
    io::write_doubles(out.root(), "bad", bad.data(), {2, 2}, "1");
    out.commit();
  }
  hsize_t r = 0, c = 0;
  const auto v = io::read_2d_dataset(path + ":a", r, c);
  CHECK(r == 2);
  CHECK(c == 3);
  CHECK(v[5] == 6);
  CHECK_THROWS_WITH(io::read_2d_dataset(path + ":v", r, c), Catch::Contains("not 2-D"));
  CHECK_THROWS_WITH(io::read_2d_dataset(path + ":missing", r, c), Catch::Contains("'missing' is missing"));
  CHECK_THROWS_WITH(io::read_2d_dataset(path + ":bad", r, c), Catch::Contains("NaN"));
  CHECK_THROWS_WITH(io::read_2d_dataset(path, r, c), Catch::Contains("FILE:DATASET"));
}

TEST_CASE("text outputs are written atomically and checked like HDF5 ones", "[io]") {
  const std::string path = "/tmp/adfield_test_text.csv";
  std::remove(path.c_str());
  io::write_text_atomic(path, "a,b\n1,2\n");
  CHECK(slurp(path) == "a,b\n1,2\n");
  CHECK_THROWS_WITH(io::write_text_atomic("/nonexistent-dir/x.csv", "x"), Catch::Contains("does not exist"));
  CHECK_THROWS_WITH(io::check_output_path("/tmp/"), Catch::Contains("names a directory"));
  CHECK(io::check_output_path("rel.h5") == ".rel.h5.tmp-" + std::to_string(getpid()));
  CHECK(io::check_output_path("/tmp/x.h5") == "/tmp/.x.h5.tmp-" + std::to_string(getpid()));
}

TEST_CASE("integers are read at their stored width and checked before they are narrowed", "[io]") {
  const std::string path = "/tmp/adfield_test_ints_" + std::to_string(getpid()) + ".h5";
  {
    io::OutFile out(path, "adfield.test", 1, "test");
    io::set_attr(out.root(), "small", 7LL);
    io::set_attr(out.root(), "wide", (1LL << 32) + 4);  // 4 through a 32-bit int
    const std::vector<long long> v = {1, 2, (1LL << 32) + 3};
    io::write_ints(out.root(), "values", v.data(), {3}, "");
    out.commit();
  }
  io::InFile in(path, "adfield.test", 1);
  CHECK(in.attr_int("small", 0, 10) == 7);
  CHECK(in.attr_int("wide") == (1LL << 32) + 4);
  CHECK_THROWS_WITH(in.attr_int("wide", 0, std::numeric_limits<int>::max()),
                    Catch::Contains("attribute 'wide' is 4294967300, outside 0..2147483647"));
  CHECK_THROWS_WITH(in.attr_int("small", 8, 10), Catch::Contains("outside 8..10"));
  std::vector<hsize_t> dims;
  CHECK_THROWS_WITH(in.read_ints("values", dims, 1, 0, std::numeric_limits<int>::max()),
                    Catch::Contains("dataset 'values' holds 4294967299 at index 2"));
  std::remove(path.c_str());
  // A whole number stored as a float: a cast of 1e20 or NaN to int would be undefined.
  CHECK(io::whole_number(42.0, "start") == 42);
  CHECK_THROWS_WITH(io::whole_number(1e20, "f.h5: attribute 'start'"),
                    Catch::Contains("f.h5: attribute 'start' is 1e+20"));
  CHECK_THROWS_AS(io::whole_number(NAN, "x"), InputError);
  CHECK_THROWS_AS(io::whole_number(2.5, "x"), InputError);
}

TEST_CASE("a true field's frames are float64 and plain, an old field's deflated, an estimate's float32 and plain",
          "[io]") {
  const std::string path = "/tmp/adfield_test_frames_" + std::to_string(getpid()) + ".h5";
  const hsize_t R = 100, C = 100;  // a grid's frames: above the size under which nothing is compressed
  std::vector<double> frame(R * C);
  for (size_t i = 0; i < frame.size(); ++i) frame[i] = std::sin(0.37 * static_cast<double>(i)) * 1e3 / 3.0;
  frame[5] = NAN;    // an uncertainty may hold NaN
  frame[6] = 1e300;  // beyond float32's range: infinite, not its largest finite value
  frame[7] = -1e300;
  {
    io::OutFile out(path, "adfield.test", 1, "test");
    H5::DataSet t = io::create_frames(out.root(), "truth", 2, R, C, "concentration");
    H5::DataSet d = io::create_frames(out.root(), "deflated", 2, R, C, "concentration", io::FrameStorage::f64_deflate);
    H5::DataSet e = io::create_frames(out.root(), "estimate", 2, R, C, "concentration", io::FrameStorage::f32_plain);
    for (hsize_t k = 0; k < 2; ++k)
      io::write_frame(t, k, frame.data(), R, C), io::write_frame(d, k, frame.data(), R, C),
          io::write_frame(e, k, frame.data(), R, C);
    out.commit();
  }
  H5::H5File f(path, H5F_ACC_RDONLY);
  H5::DataSet t = f.openDataSet("truth"), d = f.openDataSet("deflated"), e = f.openDataSet("estimate");
  CHECK(t.getDataType().getSize() == 8);
  CHECK(t.getCreatePlist().getNfilters() == 0);
  CHECK(t.getCreatePlist().getLayout() == H5D_CONTIGUOUS);
  CHECK(d.getDataType().getSize() == 8);
  CHECK(d.getCreatePlist().getNfilters() == 2);  // shuffle, deflate: the field files before 2026-12-25
  CHECK(e.getDataType().getSize() == 4);
  CHECK(e.getDataType().getClass() == H5T_FLOAT);
  CHECK(e.getCreatePlist().getNfilters() == 0);
  CHECK(e.getCreatePlist().getLayout() == H5D_CONTIGUOUS);
  f.close();
  io::InFile in(path, "adfield.test", 1);
  std::vector<double> a, b, c;
  in.read_frame("truth", 1, a);
  in.read_frame("estimate", 1, b);
  in.read_frame("deflated", 1, c);
  REQUIRE(c.size() == frame.size());
  REQUIRE(b.size() == frame.size());
  double worst = 0;
  for (size_t i = 0; i < frame.size(); ++i) {
    if (i >= 5 && i <= 7) continue;
    CHECK(a[i] == frame[i]);
    CHECK(c[i] == frame[i]);
    CHECK(b[i] == static_cast<double>(static_cast<float>(frame[i])));
    worst = std::max(worst, std::abs(b[i] - frame[i]) / std::abs(frame[i]));
  }
  CHECK(worst <= 6e-8);
  CHECK(std::isnan(b[5]));
  CHECK(b[6] == INFINITY);
  CHECK(b[7] == -INFINITY);
  std::remove(path.c_str());
}

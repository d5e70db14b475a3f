#include <unistd.h>
#include <catch2/catch.hpp>
#include <cstdio>
#include <fstream>
#include <string>

#include "common/errors.hpp"
#include "field/field_config.hpp"

using namespace adfield;

namespace {
std::string write_tmp(const std::string& text) {
  // ctest runs test cases in parallel processes: the pid keeps their files apart.
  static int n = 0;
  const std::string path = "/tmp/adfield_test_config_" + std::to_string(getpid()) + "_" + std::to_string(n++) + ".toml";
  std::ofstream(path) << text;
  return path;
}
}  // namespace

TEST_CASE("the shipped configs load with the DESIGN table's values", "[field]") {
  const FieldConfig c = load_field_config(std::string(ADFIELD_SOURCE_DIR) + "/configs/field-1.toml");
  CHECK(c.name == "field-1");
  CHECK(c.grid.rows == 100);
  CHECK(c.grid.dx == 0.8);
  CHECK(c.ts == 0.1);
  CHECK(c.steps == 300);
  CHECK(c.params.theta == 1.0);
  CHECK(c.params.v.x() == 0.6);
  CHECK(c.params.v.y() == -0.8);
  REQUIRE(c.blobs.size() == 2);
  CHECK(c.blobs[1].row == 72);
  CHECK(c.blobs[1].col == 69);
  CHECK(c.blobs[1].amplitude == 20.9);
  for (const char* name : {"field-2", "field-3", "test-field-1", "test-field-2"})
    CHECK_NOTHROW(load_field_config(std::string(ADFIELD_SOURCE_DIR) + "/configs/" + name + ".toml").validate());
}

TEST_CASE("to_toml round-trips through the loader", "[field]") {
  FieldConfig c;
  c.name = "rt";
  c.grid = {40, 60, 0.5};
  c.params = {0.3, Vec2(-0.25, 0.125)};
  c.blobs = {{10, 20, 5, 3, 4}};
  const FieldConfig d = load_field_config(write_tmp(to_toml(c)));
  CHECK(d.name == "rt");
  CHECK(d.grid.cols == 60);
  CHECK(d.params.v.x() == -0.25);
  CHECK(d.blobs.at(0).sigma_col == 4);
}

TEST_CASE("config errors name the file, the line and the key", "[field]") {
  CHECK_THROWS_AS(load_field_config("/nonexistent/x.toml"), InputError);
  CHECK_THROWS_WITH(load_field_config(write_tmp("[grid]\nrows = 10\ncolz = 3\n")),
                    Catch::Contains(":3") && Catch::Contains("unknown key 'grid.colz'"));
  CHECK_THROWS_WITH(load_field_config(write_tmp("[physics]\ntheta = \"big\"\n")),
                    Catch::Contains("'physics.theta' must be a number"));
  CHECK_THROWS_WITH(load_field_config(write_tmp("[physics\n")), Catch::Contains(":1"));
  CHECK_THROWS_WITH(load_field_config(write_tmp("[[blob]]\nrow = 1\n")), Catch::Contains("missing 'col'"));
  FieldConfig c = load_field_config(write_tmp("[physics]\ntheta = -1.0\n[[blob]]\nrow=1\ncol=1\namplitude=1\n"));
  CHECK_THROWS_AS(c.validate(), ParameterError);
  CHECK_THROWS_WITH(
      load_field_config(write_tmp("[physics]\ntheta = nan\n[[blob]]\nrow=1\ncol=1\namplitude=1\n")).validate(),
      Catch::Contains("theta"));
}

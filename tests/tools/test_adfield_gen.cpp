#include <catch2/catch.hpp>
#include <fstream>

#include "common/errors.hpp"
#include "io/field_file.hpp"
#include "io/h5.hpp"
#include "rejected.hpp"
#include "run.hpp"

using namespace adfield;

namespace {
const std::string kConfigs = std::string(ADFIELD_SOURCE_DIR) + "/configs/";
// A quick variant of field-1: every option can be overridden on the command line.
const std::string kQuick = "-q -c " + kConfigs + "field-1.toml --steps 20";
}  // namespace

TEST_CASE("adfield-gen writes a field file with every frame and what produced it", "[tools]") {
  const std::string d = fresh_dir("gen_ok");
  const RunResult r = run_tool("adfield-gen", kQuick + " --theta 0.5 --vy 0.25 -o " + d + "/f.h5");
  REQUIRE(r.status == 0);
  CHECK(r.stdout_text.empty());  // data goes to files, messages to stderr
  const io::FieldFile f = io::read_field_file(d + "/f.h5");
  CHECK(f.name == "field-1");
  CHECK(f.frames() == 21);
  CHECK(f.params.theta == 0.5);
  CHECK(f.params.v.x() == 0.6);   // from the config
  CHECK(f.params.v.y() == 0.25);  // overridden
  CHECK(f.frame(0)(17, 41) == Approx(20.9).epsilon(1e-3));
}

TEST_CASE("adfield-gen is deterministic", "[tools]") {
  const std::string d = fresh_dir("gen_det");
  REQUIRE(run_tool("adfield-gen", kQuick + " -o " + d + "/a.h5").status == 0);
  REQUIRE(run_tool("adfield-gen", kQuick + " -o " + d + "/b.h5").status == 0);
  CHECK(std::system(("cmp -s " + d + "/a.h5 " + d + "/b.h5").c_str()) == 0);
}

TEST_CASE("adfield-gen resamples an initial condition from any HDF5 dataset", "[tools]") {
  const std::string d = fresh_dir("gen_initial");
  {
    io::OutFile out(d + "/ic.h5", "whatever", 1, "test");
    std::vector<double> v(50 * 50, 0.0);
    v[25 * 50 + 25] = 100.0;
    io::write_doubles(out.root(), "grp_ic", v.data(), {50, 50}, "1");
    const std::vector<double> line(10, 1.0);
    io::write_doubles(out.root(), "line", line.data(), {10}, "1");
    out.commit();
  }
  const RunResult r =
      run_tool("adfield-gen", "-q --rows 99 --cols 99 --steps 3 --initial " + d + "/ic.h5:grp_ic -o " + d + "/f.h5");
  REQUIRE(r.status == 0);
  const io::FieldFile f = io::read_field_file(d + "/f.h5");
  CHECK(f.grid.rows == 99);
  // The corner-aligned resampling maps source cell 25 of 0..49 to 25*98/49 = 50.
  CHECK(f.frame(0)(50, 50) == Approx(100.0));
  const RunResult bad = run_tool("adfield-gen", "-q --initial " + d + "/ic.h5:line -o " + d + "/g.h5");
  CHECK(bad.status == 3);
  CHECK(bad.stderr_text.find("not 2-D") != std::string::npos);
  CHECK_FALSE(file_exists(d + "/g.h5"));
}

TEST_CASE("adfield-gen rejects bad input with one line, a documented status and no output", "[tools]") {
  const std::string d = fresh_dir("gen_bad");
  std::ofstream(d + "/unknown.toml") << "[grid]\nrows = 10\nspeed = 3\n";
  struct Case {
    std::string args;
    int status;
    std::string says;
  };
  const Case cases[] = {
      {"-c " + d + "/missing.toml", 3, "cannot open config file"},
      {"-c " + d + "/unknown.toml", 3, "unknown key 'grid.speed'"},
      {"-c " + kConfigs + "field-1.toml --theta nan", 4, "theta"},
      {"-c " + kConfigs + "field-1.toml --theta -1", 4, "adfield-gen: --theta: must be finite and >= 0 (got -1)"},
      {"-c " + kConfigs + "field-1.toml --rows 0", 4, "adfield-gen: --rows: must be >= 3 (got 0)"},
      {"-c " + kConfigs + "field-1.toml --rows -5", 4, "adfield-gen: --rows: must be >= 3 (got -5)"},
      {"-c " + kConfigs + "field-1.toml --initial " + d + "/none.h5:z", 3, "none.h5"},
      {"-c " + kConfigs + "field-1.toml --blob 1,2", 2, "--blob"},
      {"-c " + kConfigs + "field-1.toml --no-such-option 3", 2, "no-such-option"},
  };
  for (const Case& c : cases) check_rejected(BadInput{"adfield-gen", c.args, c.status, c.says}, d + "/out.h5");
  const RunResult r = run_tool("adfield-gen", "-c " + kConfigs + "field-1.toml -o " + d + "/no/such/dir/out.h5");
  CHECK(r.status == 5);
  CHECK(r.stderr_text.find("does not exist") != std::string::npos);
}

TEST_CASE("adfield-gen answers --help and --version", "[tools]") {
  const RunResult h = run_tool("adfield-gen", "--help");
  CHECK(h.status == 0);
  CHECK(h.stdout_text.find("--theta") != std::string::npos);
  CHECK(h.stdout_text.find("Exit status") != std::string::npos);
  const RunResult v = run_tool("adfield-gen", "--version");
  CHECK(v.status == 0);
  CHECK(v.stdout_text.find(adfield::version()) != std::string::npos);
}

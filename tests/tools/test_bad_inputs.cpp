// The bad-input corpus: each tool x missing, empty, truncated, wrong-schema and wrong-shape inputs,
// NaN / infinite / negative values, unknown config keys, unwritable and missing outputs, huge
// sizes. Every case must give one line on stderr naming the tool, the documented exit status and
// no output file (rejected.hpp). dqn-train's cases are in test_dqn_train.cpp (it needs LibTorch).
#include <catch2/catch.hpp>
#include <fstream>

#include "io/h5.hpp"
#include "rejected.hpp"
#include "run.hpp"

using namespace adfield;

namespace {
const std::string kConfigs = std::string(ADFIELD_SOURCE_DIR) + "/configs/";
// The regression gate's committed model (a dqn-train weights file, 100 x 100 grids).
const std::string kModel = std::string(ADFIELD_SOURCE_DIR) + "/tests/regress/model-field-3.h5";

struct Inputs {
  std::string dir, field, empty, truncated, text, episode, wrong_shape, unknown_key, bad_value;
};

// One set of bad inputs shared by the cases below, made once.
const Inputs& inputs() {
  static const Inputs in = [] {
    Inputs i;
    i.dir = fresh_dir("bad_corpus");
    i.field = i.dir + "/field.h5";
    REQUIRE(run_tool("adfield-gen", "-q -c " + kConfigs + "field-1.toml --steps 40 -o " + i.field).status == 0);
    i.empty = i.dir + "/empty.h5";
    std::ofstream(i.empty).flush();
    i.text = i.dir + "/text.h5";
    std::ofstream(i.text) << "not hdf5\n";
    // The first 4 KiB of a real field file: an HDF5 signature with nothing behind it.
    i.truncated = i.dir + "/truncated.h5";
    REQUIRE(std::system(("head -c 4096 " + i.field + " > " + i.truncated).c_str()) == 0);
    i.episode = i.dir + "/ep.h5";
    REQUIRE(run_tool("episode-run", "-q -f " + i.field + " --start 40,40 -o " + i.episode).status == 0);
    // A field file whose frames have the wrong rank.
    i.wrong_shape = i.dir + "/shape.h5";
    {
      io::OutFile out(i.wrong_shape, "adfield.field", 1, "test");
      for (const char* a : {"rows", "cols", "steps"}) io::set_attr(out.root(), a, 10);
      io::set_attr(out.root(), "dx", 0.8);
      io::set_attr(out.root(), "ts", 0.1);
      io::set_attr(out.root(), "theta", 1.0);
      io::set_attr(out.root(), "v", std::vector<double>{0.0, 0.0});
      io::set_attr(out.root(), "name", "shape");
      io::set_attr(out.root(), "config", "");
      const std::vector<double> z(100, 1.0);
      io::write_doubles(out.root(), "z", z.data(), {10, 10}, "concentration");
      out.commit();
    }
    i.unknown_key = i.dir + "/unknown.toml";
    std::ofstream(i.unknown_key) << "sigmaa = 0.2\n";
    i.bad_value = i.dir + "/bad-value.toml";
    std::ofstream(i.bad_value) << "sigma = -1\n";
    return i;
  }();
  return in;
}
}  // namespace

TEST_CASE("adfield-gen: the bad-input corpus", "[tools]") {
  const Inputs& in = inputs();
  const std::string base = "-c " + kConfigs + "field-1.toml ", cfg = base + "--steps 5 ";
  std::ofstream(in.dir + "/gen-unknown.toml") << "name = \"x\"\nsteps = 3\n";
  const BadInput cases[] = {
      {"adfield-gen", "-c " + in.dir + "/none.toml", 3, "none.toml"},
      {"adfield-gen", "-c " + in.empty + " --steps 5", 4, "no initial condition"},  // an empty config is valid TOML
      {"adfield-gen", "-c " + in.dir + "/gen-unknown.toml --blob 5,5,1", 3, "unknown key 'steps'"},
      {"adfield-gen", cfg + "--initial " + in.text + ":z", 3, "not an HDF5 file"},
      {"adfield-gen", cfg + "--initial " + in.empty + ":z", 3, "empty.h5"},
      {"adfield-gen", cfg + "--initial " + in.truncated + ":z", 3, "truncated.h5"},
      {"adfield-gen", cfg + "--initial " + in.field + ":nothing", 3, "nothing"},
      {"adfield-gen", cfg + "--theta inf", 4, "theta"},
      {"adfield-gen", cfg + "--vx nan", 4, "v"},
      {"adfield-gen", cfg + "--dx -0.8", 4, "dx"},
      {"adfield-gen", cfg + "--ts 0", 4, "ts"},
      {"adfield-gen", base + "--steps -3", 4, "adfield-gen: --steps: must be >= 0 (got -3)"},
      {"adfield-gen", cfg + "--blob 5,5,nan", 4, "amplitude"},
      {"adfield-gen", cfg + "--rows 20000 --cols 20000", 4, "--rows, --cols: a 20000x20000 grid: needs"},
      {"adfield-gen", cfg + "--rows 1000000 --cols 1000000", 4, "above the limit"},
      {"adfield-gen", base + "--rows 2000 --cols 2000 --steps 400 --max-output-gib 1", 4, "--max-output-gib"},
      {"adfield-gen", cfg + "--max-memory-gib nan", 4, "--max-memory-gib"},
  };
  for (const BadInput& c : cases) check_rejected(c, in.dir + "/out.h5");
  for (const auto& [out, says, status] :
       {std::tuple<std::string, std::string, int>{"/proc/adfield-out.h5", "cannot", 5},
        {in.dir + "/no/dir/out.h5", "does not exist", 5},
        {in.field + "/out.h5", "is not a directory", 5},
        {in.dir, "is a directory", 5}}) {
    const RunResult r = run_tool("adfield-gen", cfg + "-q -o " + out);
    INFO(out << " -> " << r.stderr_text);
    CHECK(r.status == status);
    CHECK(r.stderr_text.find(says) != std::string::npos);
    CHECK(std::count(r.stderr_text.begin(), r.stderr_text.end(), '\n') == 1);
  }
}

TEST_CASE("episode-run: the bad-input corpus", "[tools]") {
  const Inputs& in = inputs();
  const std::string ok = "-f " + in.field + " --start 40,40 ";
  const BadInput cases[] = {
      {"episode-run", "-f " + in.dir + "/none.h5 --start 40,40", 3, "none.h5"},
      {"episode-run", "-f " + in.empty + " --start 40,40", 3, "empty.h5"},
      {"episode-run", "-f " + in.truncated + " --start 40,40", 3, "truncated.h5"},
      {"episode-run", "-f " + in.text + " --start 40,40", 3, "not an HDF5 file"},
      {"episode-run", "-f " + in.episode + " --start 40,40", 3, "expected 'adfield.field'"},
      {"episode-run", "-f " + in.wrong_shape + " --start 5,5", 3, "shape.h5"},
      {"episode-run", ok + "--config " + in.unknown_key, 3, "unknown key 'sigmaa'"},
      {"episode-run", ok + "--config " + in.dir + "/none.toml", 3, "none.toml"},
      {"episode-run", ok + "--config " + in.bad_value, 4, "sigma"},
      {"episode-run", ok + "--sigma inf", 4, "sigma"},
      {"episode-run", ok + "--sigma -0.1", 4, "sigma"},
      {"episode-run", ok + "--steps -1", 4, "episode-run: --steps: must be >= 1 (got -1)"},
      {"episode-run", ok + "--steps 0", 4, "episode-run: --steps: must be >= 1 (got 0)"},
      {"episode-run", ok + "--seed -1", 4, "episode-run: --seed: must be >= 0 (got -1)"},
      {"episode-run", ok + "--seed x7", 2, "--seed: expected an integer (got 'x7')"},
      {"episode-run", ok + "--h 0", 4, "episode-run: --h: must be >= 1 (got 0)"},
      {"episode-run", ok + "--h 60", 4, "closer than h"},
      {"episode-run", ok + "--rerun-dv nan", 4, "episode-run: --rerun-dv: must be finite and >= 0 (got nan)"},
      {"episode-run", ok + "--gate-max-v-std -1", 4, "episode-run: --gate-max-v-std: must be finite and > 0 (got -1)"},
      {"episode-run", ok + "--threads 0", 4, "episode-run: --threads: must be >= 1 (got 0)"},
      {"episode-run", "-f " + in.field + " --starts 0", 4, "episode-run: --starts: must be >= 1 (got 0)"},
      {"episode-run", "-f " + in.field + " --starts 4 --only 2-4", 2,
       "episode-run: --only 2-4: needs FIRST <= LAST <= 3 (--starts 4)"},
      {"episode-run", "-f " + in.field + " --starts 4 --only 3-1", 2, "needs FIRST <= LAST"},
      {"episode-run", "-f " + in.field + " --starts 4 --only 2", 2, "--only 2: give FIRST-LAST"},
      {"episode-run", "-f " + in.field + " --starts 4 --only -1-2", 2, "give FIRST-LAST"},
      {"episode-run", ok + "--only 0-0", 2, "--only requires --starts"},
      {"episode-run", "-f " + in.field + " --starts 100000 --save-every 1", 4, "--max-output-gib"},
      {"episode-run", ok + "--max-memory-gib 0.0001", 4, "needs"},
      {"episode-run", ok + "--recon kriging", 2, "--recon"},
      {"episode-run", ok + "--recon insert --destination-rule uncertainty", 2, "--recon smoother"},
      {"episode-run", ok + "--recon insert --estimator marginal", 4, "--recon smoother"},
      {"episode-run", ok + "--recon smoother --smoother-every 0", 4,
       "episode-run: --smoother-every: must be >= 1 (got 0)"},
      {"episode-run", ok + "--recon smoother --uncertainty-every 0", 4,
       "episode-run: --uncertainty-every: must be >= 1 (got 0)"},
      {"episode-run", ok + "--recon smoother --prior-length -3", 4, "length"},
      {"episode-run", ok + "--recon smoother --prior-amplitude nan", 4, "amplitude"},
      {"episode-run", ok + "--recon smoother --prior-fit-measurements 2", 4,
       "episode-run: --prior-fit-measurements: must be >= 8 (got 2)"},
      {"episode-run", ok + "--recon smoother --polish-measurements -1", 4,
       "episode-run: --polish-measurements: must be >= 0 (got -1)"},
      {"episode-run", ok + "--marginal-schedule sometimes", 2,
       "episode-run: --marginal-schedule: unknown schedule 'sometimes' (off, unidentified, always)"},
      {"episode-run", ok + "--prior-amplitude-min 0", 4,
       "episode-run: --prior-amplitude-min: must be finite and > 0 (got 0)"},
      {"episode-run", ok + "--prior-amplitude-min 1e5", 4,
       "episode-run: --prior-amplitude-min: must be at most the amplitude's upper search bound 10000 (got 100000)"},
      {"episode-run", ok + "--sd-floor -1", 4, "episode-run: --sd-floor: must be finite and >= 0 (got -1)"},
      {"episode-run", ok + "--sd-plume-gain -1", 4, "episode-run: --sd-plume-gain: must be finite and >= 0 (got -1)"},
      {"episode-run", ok + "--sd-background 0", 4, "episode-run: --sd-background: must be finite and > 0 (got 0)"},
      {"episode-run", ok + "--unidentified-memory -5", 4,
       "episode-run: --unidentified-memory: must be finite and >= 0 (got -5)"},
      {"episode-run", ok + "--unidentified-memory -1", 4,
       "episode-run: --unidentified-memory: must be finite and >= 0 (got -1)"},
      {"episode-run", ok + "--unidentified-memory soon", 2, "--unidentified-memory: 'soon' is not auto or a number"},
      {"episode-run", ok + "--unidentified-memory 1,2", 2, "--unidentified-memory: '1,2' is not auto or a number"},
      {"episode-run", ok + "--prior-refit-data-growth 1", 4,
       "episode-run: --prior-refit-data-growth: must be a finite number > 1 (got 1)"},
      {"episode-run", ok + "--unidentified-v-sd -1", 4,
       "episode-run: --unidentified-v-sd: must be finite and >= 0 (got -1)"},
      {"episode-run", ok + "--marginal-at-end yes", 2,
       "episode-run: --marginal-at-end: unknown schedule 'yes' (off, unidentified, always)"},
      {"episode-run", ok + "--marginal-search bfgs", 2,
       "episode-run: --marginal-search: unknown method 'bfgs' (newton, simplex)"},
      {"episode-run", ok + "--fit-degree 9", 4, "episode-run: --fit-degree: must be in 2..6 (got 9)"},
      {"episode-run", ok + "--fit-steps 5", 4, "episode-run: --fit-steps: must be >= 10 (got 5)"},
      {"episode-run", ok + "--gate-min-samples 2", 4, "episode-run: --gate-min-samples: must be >= 3 (got 2)"},
      {"episode-run", ok + "--identify-window 1", 4, "episode-run: --identify-window: must be >= 2 (got 1)"},
      {"episode-run", ok + "--planner dqn --weights " + kModel + " --destination-distance 0", 4,
       "episode-run: --destination-distance: must be >= 1 (got 0)"},
      {"episode-run", ok + "--planner dqn --weights " + kModel + " --detector-window 0", 4,
       "episode-run: --detector-window: must be >= 1 (got 0)"},
      {"episode-run", ok + "--estimator marginal --recon insert", 4,
       "needs --recon smoother and --marginal-every >= 1"},
  };
  for (const BadInput& c : cases) check_rejected(c, in.dir + "/out.h5");
  for (const auto& [out, says] : {std::pair<std::string, std::string>{"/proc/adfield-out.h5", "cannot"},
                                  {in.dir + "/no/dir/out.h5", "does not exist"},
                                  {in.field + "/out.h5", "is not a directory"}}) {
    const RunResult r = run_tool("episode-run", ok + "-q -o " + out);
    INFO(out << " -> " << r.stderr_text);
    CHECK(r.status == 5);
    CHECK(r.stderr_text.find(says) != std::string::npos);
    CHECK(std::count(r.stderr_text.begin(), r.stderr_text.end(), '\n') == 1);  // no HDF5 stack from the workers
  }
}

TEST_CASE("recon-eval: the bad-input corpus", "[tools]") {
  const Inputs& in = inputs();
  // A valid comparison table of the episode, one that has the header only, and one of another layout.
  const std::string table = in.dir + "/table.csv", header_only = in.dir + "/header.csv",
                    foreign = in.dir + "/foreign.csv";
  REQUIRE(run_tool("recon-eval", "-q --table " + in.episode + " --table-csv " + table).status == 0);
  REQUIRE(std::system(("head -n 1 " + table + " > " + header_only).c_str()) == 0);
  std::ofstream(foreign) << "field,planner,final\nfield-1,dqn,0.1\n";
  const struct {
    std::string args;
    int status;
    std::string says;
  } cases[] = {
      {in.dir + "/none.h5", 3, "none.h5"},
      {in.empty, 3, "empty.h5"},
      {in.truncated, 3, "truncated.h5"},
      {in.field, 3, "expected 'adfield.episode'"},
      {in.episode + " --config " + in.unknown_key, 3, "unknown key 'sigmaa'"},
      {in.episode + " --max-final-error nan", 4, "--max-final-error"},
      {in.episode + " --max-final-error-norm inf", 4, "--max-final-error-norm"},
      {in.episode + " --horizon -5", 2, "--horizon"},
      {in.episode + " --truth " + in.text, 3, "not an HDF5 file"},
      {in.episode + " --truth " + in.episode, 3, "expected 'adfield.field'"},
      {in.episode + " --out-csv /proc/m.csv", 5, "cannot"},
      {in.episode + " --out-h5 " + in.dir + "/no/m.h5", 5, "does not exist"},
      {in.episode + " --baseline " + in.dir + "/none.csv", 3, "none.csv"},
      {in.episode + " --baseline " + in.text, 3, "not an HDF5 file"},
      {in.episode + " --baseline " + foreign, 3, "not a comparison table"},
      {in.episode + " --baseline " + header_only + " --table-csv " + in.dir + "/t2.csv", 3, "has no row"},
      {in.episode + " --baseline " + table + " --tolerance 0", 4, "--tolerance"},
      {in.episode + " --baseline " + table + " --tolerance nan", 4, "--tolerance"},
      {in.episode + " --table --max-final-error 1", 2, "--max-final-error"},
      {in.episode + " --table-csv /proc/t.csv", 5, "cannot"},
  };
  for (const auto& c : cases) {
    const RunResult r = run_tool("recon-eval", "-q " + c.args);
    INFO(c.args << " -> " << r.stderr_text);
    CHECK(r.status == c.status);
    CHECK(r.stderr_text.rfind("recon-eval: ", 0) == 0);
    CHECK(r.stderr_text.find(c.says) != std::string::npos);
    CHECK(std::count(r.stderr_text.begin(), r.stderr_text.end(), '\n') == 1);
  }
  CHECK_FALSE(std::ifstream(in.dir + "/t2.csv").good());  // the failed gate wrote no table
  // The episode gates as its own reference.
  CHECK(run_tool("recon-eval", "-q --table " + in.episode + " --baseline " + table).status == 0);
  // The metrics file records what produced it.
  REQUIRE(run_tool("recon-eval", "-q " + in.episode + " --out-h5 " + in.dir + "/m.h5").status == 0);
  io::InFile m(in.dir + "/m.h5", "adfield.metrics");
  CHECK(m.attr_string("options").find("--out-h5") != std::string::npos);
  CHECK(m.attr_string("field_ids").size() == 16);
}

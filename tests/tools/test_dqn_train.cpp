#include <catch2/catch.hpp>
#include <csignal>
#include <fstream>
#include <thread>

#include "io/h5.hpp"
#include "rejected.hpp"
#include "rl/mlp.hpp"
#include "run.hpp"

using namespace adfield;

namespace {
const std::string kConfigs = std::string(ADFIELD_SOURCE_DIR) + "/configs/";
std::string field(const std::string& name, const std::string& extra = "") {
  static const std::string d = fresh_dir("dqn_fields");
  const std::string path = d + "/" + name + (extra.empty() ? "" : "-x") + ".h5";
  if (!file_exists(path))
    REQUIRE(run_tool("adfield-gen", "-q -c " + kConfigs + name + ".toml --steps 60 " + extra + " -o " + path).status ==
            0);
  return path;
}
const std::string kTiny = " --steps 3000 --restarts 1 --hidden 16,16 --seed 3 -q";

// Waits (up to 6 s) for dqn-train's "preset" line on stderr, which follows the installation of
// its signal handlers.
bool wait_for_start(const std::string& err_path) {
  const auto started = [&] {
    std::ifstream err(err_path);
    return std::string(std::istreambuf_iterator<char>(err), {}).find("preset") != std::string::npos;
  };
  for (int i = 0; i < 300 && !started(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  return started();
}
}  // namespace

TEST_CASE("dqn-train writes weights episode-run can use, reproducibly", "[tools][dqn]") {
  const std::string d = fresh_dir("dqn_ok");
  const std::string f1 = field("field-1"), f2 = field("field-2");
  REQUIRE(run_tool("dqn-train", "-f " + f1 + " -f " + f2 + kTiny + " -o " + d + "/w.h5").status == 0);
  REQUIRE(run_tool("dqn-train", "-f " + f1 + " -f " + f2 + kTiny + " -o " + d + "/w2.h5").status == 0);
  CHECK(std::system(("cmp -s " + d + "/w.h5 " + d + "/w2.h5").c_str()) == 0);
  WeightsMeta meta;
  const Mlp net = read_weights_file(d + "/w.h5", &meta);
  CHECK(meta.steps == 3000);
  CHECK(meta.fields.find("field-2") != std::string::npos);
  CHECK(net.weight.size() == 3);
  io::InFile log(d + "/w-log.h5", "adfield.trainlog");
  std::vector<hsize_t> dims;
  CHECK(!log.read_doubles("episode_return", dims, 1).empty());
  const RunResult r = run_tool(
      "episode-run", "-q -f " + f1 + " --planner dqn-only --weights " + d + "/w.h5 --start 30,30 -o " + d + "/ep.h5");
  CHECK(r.status == 0);
  CHECK(file_exists(d + "/ep.h5"));
}

TEST_CASE("dqn-train stops on Ctrl-C with a checkpoint and resumes it", "[tools][dqn]") {
  const std::string d = fresh_dir("dqn_int");
  const std::string f1 = field("field-1");
  // Long enough to be interrupted (~4 s of training here); the checkpoint goes next to the output.
  // Not quiet: the "preset" line on stderr comes right after the Ctrl-C handler is installed.
  const std::string cmd = std::string(ADFIELD_BIN_DIR) + "/dqn-train -f " + f1 +
                          " --steps 300000 --restarts 1 --hidden 16,16 -o " + d + "/w.h5 2>" + d + "/err & echo $! > " +
                          d + "/pid";
  REQUIRE(std::system(cmd.c_str()) == 0);
  REQUIRE(wait_for_start(d + "/err"));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  std::ifstream pidf(d + "/pid");
  int pid = 0;
  pidf >> pid;
  REQUIRE(pid > 0);
  kill(pid, SIGINT);
  int waited = 0;
  while (kill(pid, 0) == 0 && waited++ < 100) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  CHECK(file_exists(d + "/w-ckpt.h5"));
  CHECK_FALSE(file_exists(d + "/w.h5"));
  // Resuming finishes the run with the same weights as one never interrupted.
  const std::string opts = "-q -f " + f1 + " --steps 300000 --restarts 1 --hidden 16,16";
  REQUIRE(run_tool("dqn-train", opts + " --resume " + d + "/w-ckpt.h5 -o " + d + "/w.h5").status == 0);
  REQUIRE(run_tool("dqn-train", opts + " -o " + d + "/straight.h5").status == 0);
  CHECK(std::system(("cmp -s " + d + "/w.h5 " + d + "/straight.h5").c_str()) == 0);
  // A checkpoint of another configuration is refused.
  const RunResult r = run_tool("dqn-train", "-q -f " + f1 + " --steps 50000 --restarts 1 --hidden 16,16 --resume " + d +
                                                "/w-ckpt.h5 -o " + d + "/w3.h5");
  CHECK(r.status == 3);
  CHECK(r.stderr_text.find("different configuration") != std::string::npos);
}

TEST_CASE("dqn-train and episode-run reject bad input with one line and no output", "[tools][dqn]") {
  const std::string d = fresh_dir("dqn_bad");
  const std::string f1 = field("field-1"), small = field("field-1", "--rows 60 --cols 60");
  std::ofstream(d + "/junk.h5") << "junk";
  REQUIRE(run_tool("dqn-train", "-f " + f1 + kTiny + " -o " + d + "/w.h5").status == 0);
  REQUIRE(run_tool("episode-run", "-q -f " + f1 + " --start 30,30 -o " + d + "/ep.h5").status == 0);
  const BadInput cases[] = {
      {"dqn-train", "-f " + d + "/ep.h5" + kTiny, 3, "expected 'adfield.field'"},
      {"dqn-train", "-f " + f1 + " -f " + small + kTiny, 3, "different grids"},
      {"dqn-train", "-f " + f1 + kTiny + " --resume " + d + "/junk.h5", 3, "not an HDF5 file"},
      {"dqn-train", "-f " + f1 + kTiny + " --preset huge", 2, "unknown preset"},
      {"dqn-train", "-f " + f1 + kTiny + " --gamma 1.5", 4, "gamma"},
      {"episode-run", "-f " + small + " --planner dqn-only --weights " + d + "/w.h5 --start 30,30", 3, "grid"},
      {"episode-run", "-f " + f1 + " --planner dqn-only --weights " + d + "/ep.h5 --start 30,30", 3,
       "expected 'adfield.weights'"},
      {"episode-run", "-f " + f1 + " --planner dqn-only --start 30,30", 2, "needs --weights"},
  };
  for (const BadInput& c : cases) check_rejected(c, d + "/out.h5");
  const RunResult nodir = run_tool("dqn-train", "-f " + f1 + kTiny + " -o " + d + "/no/dir/w.h5");
  CHECK(nodir.status == 5);
}

TEST_CASE("dqn-train: the bad-input corpus", "[tools][dqn]") {
  const std::string d = fresh_dir("dqn_corpus");
  const std::string f1 = field("field-1"), f2 = field("field-2");
  std::ofstream(d + "/unknown.toml") << "lrr = 0.1\n";
  std::ofstream(d + "/empty.h5").flush();
  // A checkpoint made on field-1, to be resumed on field-2 (same grid, same options).
  REQUIRE(run_tool("dqn-train", "-f " + f1 + kTiny + " --checkpoint-every 1000 -o " + d + "/w.h5").status == 0);
  REQUIRE(file_exists(d + "/w-ckpt.h5"));
  const BadInput cases[] = {
      {"dqn-train", "-f " + d + "/none.h5" + kTiny, 3, "none.h5"},
      {"dqn-train", "-f " + d + "/empty.h5" + kTiny, 3, "empty.h5"},
      {"dqn-train", "-f " + f1 + kTiny + " --threads 3", 4, "--threads: must be 1 or 2"},
      {"dqn-train", "-f " + f1 + kTiny + " --episode-steps 1000", 4, "--episode-steps 1000 exceeds the 60 steps"},
      {"dqn-train", "-f " + f1 + kTiny + " --seed -1", 4, "dqn-train: --seed: must be >= 0 (got -1)"},
      {"dqn-train", "-f " + f1 + kTiny + " --lr nan", 4, "--lr"},
      {"dqn-train", "-f " + f1 + kTiny + " --sigma -1", 4, "dqn-train: --sigma: must be finite and >= 0 (got -1)"},
      {"dqn-train", "-f " + f1 + kTiny + " --episode-steps 0", 4,
       "dqn-train: --episode-steps: must be in 1..1000000 (got 0)"},
      {"dqn-train", "-f " + f1 + kTiny + " --config " + d + "/unknown.toml", 3, "unknown key 'lrr'"},
      {"dqn-train", "-f " + f1 + kTiny + " --config " + d + "/none.toml", 3, "none.toml"},
      {"dqn-train", "-f " + f2 + kTiny + " --resume " + d + "/w-ckpt.h5", 3, "other fields"},
      {"dqn-train", "-f " + f1 + kTiny + " --max-memory-gib 0.00001", 4, "--max-memory-gib"},
      {"dqn-train", "-f " + f1 + kTiny + " --replay 100000000 --max-output-gib 1", 4, "--max-output-gib"},
  };
  for (const BadInput& c : cases) check_rejected(c, d + "/out.h5");
  // An unwritable log is found before training, not after it.
  const RunResult log = run_tool("dqn-train", "-f " + f1 + kTiny + " --log /proc/adfield-log.h5 -o " + d + "/w2.h5");
  CHECK(log.status == 5);
  CHECK(log.stderr_text.find("/proc/adfield-log.h5") != std::string::npos);
  CHECK_FALSE(file_exists(d + "/w2.h5"));
}

TEST_CASE("dqn-train exits 143 on SIGTERM, as every tool", "[tools][dqn]") {
  const std::string d = fresh_dir("dqn_term");
  const std::string f1 = field("field-1");
  // The shell waits for dqn-train and records its exit status; dqn-train's own pid goes to pid.
  const std::string cmd = "sh -c '" + std::string(ADFIELD_BIN_DIR) + "/dqn-train -f " + f1 +
                          " --steps 300000 --restarts 1 --hidden 16,16 -o " + d + "/w.h5 2>" + d + "/err & echo $! > " +
                          d + "/pid; wait $!; echo $? > " + d + "/status' &";
  REQUIRE(std::system(cmd.c_str()) == 0);
  REQUIRE(wait_for_start(d + "/err"));
  std::ifstream pidf(d + "/pid");
  int pid = 0;
  pidf >> pid;
  REQUIRE(pid > 0);
  kill(pid, SIGTERM);
  for (int i = 0; i < 100 && !file_exists(d + "/status"); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  std::ifstream st(d + "/status");
  int status = -1;
  st >> status;
  CHECK(status == 143);
  CHECK(file_exists(d + "/w-ckpt.h5"));
  CHECK_FALSE(file_exists(d + "/w.h5"));
}

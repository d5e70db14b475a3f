#include "run.hpp"

#include <sys/stat.h>
#include <sys/wait.h>

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>
#include <vector>

namespace {
// The test process's directories, removed when it exits (each ran under its own pid, so without
// this every run of the suite left some 170 of them, 1.3 GB, in /tmp). ADFIELD_KEEP_TEST_FILES=1
// keeps them to look at.
struct ScratchDirs {
  std::vector<std::string> dirs;
  ~ScratchDirs() {
    const char* keep = std::getenv("ADFIELD_KEEP_TEST_FILES");
    if (keep && *keep && std::string(keep) != "0") return;
    std::error_code ec;
    for (const std::string& d : dirs) std::filesystem::remove_all(d, ec);
  }
};
ScratchDirs& scratch_dirs() {
  static ScratchDirs s;
  return s;
}

std::string slurp(const std::string& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}
}  // namespace

RunResult run_tool(const std::string& tool, const std::string& args) {
  static int n = 0;
  const std::string base = "/tmp/adfield_run_" + std::to_string(::getpid()) + "_" + std::to_string(n++);
  const std::string cmd =
      std::string(ADFIELD_BIN_DIR) + "/" + tool + " " + args + " >" + base + ".out 2>" + base + ".err";
  const int raw = std::system(cmd.c_str());
  RunResult r{WIFEXITED(raw) ? WEXITSTATUS(raw) : -1, slurp(base + ".out"), slurp(base + ".err")};
  std::remove((base + ".out").c_str());
  std::remove((base + ".err").c_str());
  return r;
}

bool file_exists(const std::string& path) {
  struct stat st {};
  return stat(path.c_str(), &st) == 0;
}

std::string fresh_dir(const std::string& name) {
  const std::string d = "/tmp/adfield_e2e_" + std::to_string(::getpid()) + "_" + name;
  std::system(("rm -rf '" + d + "' && mkdir -p '" + d + "'").c_str());
  scratch_dirs().dirs.push_back(d);
  return d;
}

#include "run.hpp"

#include <sys/stat.h>
#include <sys/wait.h>

#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

namespace {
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
  return d;
}

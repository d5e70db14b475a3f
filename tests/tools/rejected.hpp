#pragma once
// The shared check of the bad-input contract: one line on stderr starting with the tool's name
// and naming the problem, a documented exit status, and no output file.
#include <algorithm>
#include <catch2/catch.hpp>
#include <string>

#include "run.hpp"

struct BadInput {
  std::string tool, args;
  int status;
  std::string says;
};

inline void check_rejected(const BadInput& c, const std::string& out) {
  const RunResult r = run_tool(c.tool, c.args + " -o " + out);
  INFO(c.tool << " " << c.args << " -> " << r.stderr_text);
  CHECK(r.status == c.status);
  CHECK(r.stderr_text.rfind(c.tool + ": ", 0) == 0);
  CHECK(r.stderr_text.rfind(c.tool + ": " + c.tool + ": ", 0) != 0);  // the tool's name once
  CHECK(r.stderr_text.find(c.says) != std::string::npos);
  CHECK(std::count(r.stderr_text.begin(), r.stderr_text.end(), '\n') == 1);
  CHECK_FALSE(file_exists(out));
}

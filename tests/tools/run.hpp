#pragma once
// Runs a tool binary from the build tree for end-to-end tests.
#include <string>

struct RunResult {
  int status;  ///< exit status, or -1 when the process did not exit normally
  std::string stdout_text;
  std::string stderr_text;
};

/// Runs "<bin dir>/<tool> <args>" through /bin/sh; args are passed as written.
RunResult run_tool(const std::string& tool, const std::string& args);
bool file_exists(const std::string& path);
/// A fresh empty directory under /tmp for one test, removed when the test process exits
/// (ADFIELD_KEEP_TEST_FILES=1 keeps it).
std::string fresh_dir(const std::string& name);

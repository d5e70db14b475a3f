#pragma once
// What every tool's main shares: one error-to-exit-status mapping, stderr logging, --version.
#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

namespace adfield::cli {

/// Sets up an app with the shared --version flag and footer text on exit statuses.
void init_app(CLI::App& app, const std::string& tool);

/// Parses argv and runs body(); maps CLI11 errors to status 2 (or 0 for --help/--version; 4 for
/// a number outside its option's range), adfield::Error to its ExitCode, anything else to 1. A
/// named ParameterError whose parameter is one of the app's options is reported as that option
/// ("--fit-degree: must be in 2..6 (got 9)"). Every message is one line "tool: message" on stderr.
int run(CLI::App& app, int argc, char** argv, const std::function<int()>& body);

/// Routes spdlog to stderr with the pattern "tool: message"; quiet raises the level to warn.
void setup_logging(const std::string& tool, bool quiet);

/// What a run may take before it is refused (io/budget.hpp; docs/cli.md "Limits").
struct Limits {
  double max_memory_gib = 8.0;
  double max_output_gib = 8.0;
};
/// Adds --max-memory-gib (what: what the memory holds) and, when output is non-empty,
/// --max-output-gib (output: what is written), in the option group "limits".
void add_limit_options(CLI::App& app, Limits& limits, const std::string& memory, const std::string& output);

/// A check that an integer option is at least lo: "must be >= lo (got X)" (CLI11's own
/// NonNegativeNumber and PositiveNumber print their upper bound, a number of 300 digits). run()
/// exits 4 (an invalid parameter) on a value out of range, 2 on text that is not an integer.
CLI::Validator at_least(long long lo);
/// A check that an integer option is in lo..hi: "must be in lo..hi (got X)"; exit statuses as at_least.
CLI::Validator in_range(long long lo, long long hi);

/// Parses comma-separated numbers "A,B,..."; throws UsageError "<option>: '<text>' is not
/// <expected>" on anything else.
std::vector<double> parse_numbers(const std::string& option, const std::string& text, const std::string& expected);
/// Parses "A,B" into two numbers; throws UsageError naming the option.
void parse_pair(const std::string& option, const std::string& text, double& a, double& b);

}  // namespace adfield::cli

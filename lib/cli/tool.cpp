#include "cli/tool.hpp"

#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <iostream>
#include <sstream>

#include "common/errors.hpp"
#include "common/heap.hpp"

namespace adfield::cli {

void init_app(CLI::App& app, const std::string& tool) {
  app.name(tool);
  app.set_version_flag("--version", tool + " " + adfield::version());
  // A key of a --config file that names no option is an error, not silently ignored.
  app.allow_config_extras(CLI::config_extras_mode::error);
  app.footer(
      "Exit status: 0 success, 1 internal failure, 2 bad command line, 3 bad input file, 4 invalid parameter, "
      "5 output not writable or too large, 6 regression threshold exceeded (recon-eval), 130 interrupted (SIGINT), "
      "143 terminated (SIGTERM).");
}

void setup_logging(const std::string& tool, bool quiet) {
  auto logger = spdlog::stderr_logger_st(tool);
  logger->set_pattern("%n: %v");
  logger->set_level(quiet ? spdlog::level::warn : spdlog::level::info);
  spdlog::set_default_logger(logger);
}

namespace {
/// A library's named ParameterError in the tool's words: "--fit-degree: must be in 2..6 (got 9)"
/// when the tool has that option and the value came from it (typed, or its default); a value
/// from a tool's own config file (adfield-gen -c) keeps the file's name and key.
std::string parameter_message(const CLI::App& app, const ParameterError& e) {
  const CLI::Option* opt = e.param().empty() ? nullptr : app.get_option_no_throw("--" + e.param());
  if (opt == nullptr || (opt->count() == 0 && e.where() != "options")) return e.what();
  return "--" + e.param() + ": " + e.detail();
}
}  // namespace

int run(CLI::App& app, int argc, char** argv, const std::function<int()>& body) {
  const std::string tool = app.get_name();
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::FileError& e) {  // a --config file that does not exist: a bad input file
    std::cerr << tool << ": " << e.what() << "\n";
    return static_cast<int>(ExitCode::input);
  } catch (const CLI::ConfigError& e) {
    std::string what = e.what();
    const std::string extras = "INI was not able to parse ";
    if (what.rfind(extras, 0) == 0)
      what = "unknown key '" + what.substr(extras.size()) + "' (keys are the long option names)";
    const CLI::Option* cfg = app.get_config_ptr();
    const std::string file = cfg && cfg->count() ? cfg->as<std::string>() : "--config";
    std::cerr << tool << ": " << file << ": " << what << "\n";
    return static_cast<int>(ExitCode::input);
  } catch (const CLI::ValidationError& e) {
    // A number outside its option's range is an invalid parameter (4), as a library check would
    // say; anything else a validator refuses (not a number, not a choice) is a bad command line.
    const std::string what = e.what();
    const bool range = what.find(": must be ") != std::string::npos;
    std::cerr << tool << ": " << what << (range ? "" : " (see " + tool + " --help)") << "\n";
    return static_cast<int>(range ? ExitCode::parameter : ExitCode::usage);
  } catch (const CLI::ParseError& e) {
    std::string what = e.what();
    std::cerr << tool << ": " << what << " (see " << tool << " --help)\n";
    return static_cast<int>(ExitCode::usage);
  }
  try {
    retain_freed_memory();
    return body();
  } catch (const ParameterError& e) {
    std::cerr << tool << ": " << parameter_message(app, e) << "\n";
    return static_cast<int>(e.code());
  } catch (...) {  // every other exception, by the one rule (common/errors.hpp current_error)
    const Error e = current_error(std::current_exception());
    std::cerr << tool << ": " << e.what() << "\n";
    return static_cast<int>(e.code());
  }
}

void add_limit_options(CLI::App& app, Limits& limits, const std::string& memory, const std::string& output) {
  app.add_option("--max-memory-gib", limits.max_memory_gib,
                 "refuse a run whose " + memory + " need more memory than this")
      ->capture_default_str()
      ->group("limits");
  if (output.empty()) return;
  app.add_option("--max-output-gib", limits.max_output_gib,
                 "refuse a run that would write more than this to " + output + " (before compression)")
      ->capture_default_str()
      ->group("limits");
}

std::vector<double> parse_numbers(const std::string& option, const std::string& text, const std::string& expected) {
  std::vector<double> v;
  std::stringstream s(text);
  std::string part;
  while (std::getline(s, part, ',')) {
    try {
      size_t used = 0;
      v.push_back(std::stod(part, &used));
      if (used != part.size()) throw std::invalid_argument(part);
    } catch (const std::exception&) {
      throw UsageError(option + ": '" + text + "' is not " + expected);
    }
  }
  if (v.empty()) throw UsageError(option + ": '" + text + "' is not " + expected);
  return v;
}

void parse_pair(const std::string& option, const std::string& text, double& a, double& b) {
  const std::vector<double> v = parse_numbers(option, text, "two numbers A,B");
  if (v.size() != 2) throw UsageError(option + ": '" + text + "' is not two numbers A,B");
  a = v[0];
  b = v[1];
}

CLI::Validator in_range(long long lo, long long hi) {
  const std::string range = std::to_string(lo) + ".." + std::to_string(hi);
  return CLI::Validator(
      [lo, hi, range](std::string& text) -> std::string {
        long long v = 0;
        if (!CLI::detail::lexical_cast(text, v)) return "expected an integer (got '" + text + "')";
        return v < lo || v > hi ? "must be in " + range + " (got " + text + ")" : "";
      },
      "in " + range);
}

CLI::Validator at_least(long long lo) {
  const std::string bound = ">= " + std::to_string(lo);
  return CLI::Validator(
      [lo, bound](std::string& text) -> std::string {
        long long v = 0;
        unsigned long long big = 0;  // a seed above 2^63
        if (CLI::detail::lexical_cast(text, v)) return v < lo ? "must be " + bound + " (got " + text + ")" : "";
        if (CLI::detail::lexical_cast(text, big)) return "";
        return "expected an integer (got '" + text + "')";
      },
      lo == 0   ? "NONNEGATIVE"
      : lo == 1 ? "POSITIVE"
                : bound);
}

}  // namespace adfield::cli

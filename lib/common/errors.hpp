#pragma once
// Typed errors shared by the library and the tools. Library code throws; each tool catches at
// the top, prints "tool-name: message" on stderr and returns the exit status of the error.
#include <exception>
#include <stdexcept>
#include <string>

namespace adfield {

/// Exit statuses shared by every tool (documented in docs/cli.md).
enum class ExitCode : int {
  ok = 0,
  failure = 1,        ///< internal or unexpected failure
  usage = 2,          ///< bad command line: unknown option, missing argument
  input = 3,          ///< an input file is missing, unreadable, corrupt or of the wrong schema
  parameter = 4,      ///< a parameter value is invalid (NaN, negative, out of the domain, ...)
  output = 5,         ///< an output could not be written, or would exceed the free space
  regression = 6,     ///< recon-eval: a regression threshold was exceeded
  interrupted = 130,  ///< stopped by SIGINT (128 + 2)
  terminated = 143,   ///< stopped by SIGTERM (128 + 15)
};

class Error : public std::runtime_error {
 public:
  Error(ExitCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
  ExitCode code() const { return code_; }

 private:
  ExitCode code_;
};

/// An input file or dataset is missing, unreadable or not what it should be.
struct InputError : Error {
  explicit InputError(const std::string& m) : Error(ExitCode::input, m) {}
};
/// A parameter has a value the model cannot use. The named form keeps the parameter and what is
/// wrong with it apart ("<where>: <param> <detail>"): a library names a parameter by the long
/// option that sets it, without the dashes ("fit-degree"), so a tool that has the option reports
/// "--fit-degree: <detail>" (cli::run), and the library's own callers still read a whole message.
struct ParameterError : Error {
  explicit ParameterError(const std::string& m) : Error(ExitCode::parameter, m) {}
  ParameterError(const std::string& where, const std::string& param, const std::string& detail)
      : Error(ExitCode::parameter, where + ": " + param + " " + detail),
        where_(where),
        param_(param),
        detail_(detail) {}
  const std::string& where() const { return where_; }
  const std::string& param() const { return param_; }    ///< empty for a free-form message
  const std::string& detail() const { return detail_; }  ///< "must be >= 1 (got 0)"

 private:
  std::string where_, param_, detail_;
};
/// An output file could not be created or written.
struct OutputError : Error {
  explicit OutputError(const std::string& m) : Error(ExitCode::output, m) {}
};
/// The command line is malformed in a way the option parser cannot see.
struct UsageError : Error {
  explicit UsageError(const std::string& m) : Error(ExitCode::usage, m) {}
};

/// Whatever was thrown, as the tools report it (the one place that decides): an adfield::Error as
/// it is; std::bad_alloc as the resource limit's status (4, a run too large for the memory there
/// is: "out of memory ..."); any other exception as an internal failure (1, "internal error:
/// <what>"). For a catch (...) block: current_error(std::current_exception()).
Error current_error(std::exception_ptr e);

/// Throws the named ParameterError "<where>: <name> must be >= lo (got <value>)" unless value >= lo.
void require_at_least(const char* where, const char* name, long long value, long long lo);
/// Throws the named ParameterError "<where>: <name> must be in lo..hi (got <value>)" unless inside.
void require_in(const char* where, const char* name, long long value, long long lo, long long hi);
/// Throws ParameterError "<where>: <name> must be finite and >= 0 (got <value>)" unless ok.
void require_finite_nonnegative(const char* where, const char* name, double value);
/// Throws ParameterError unless value is finite and > 0.
void require_finite_positive(const char* where, const char* name, double value);
/// Throws ParameterError unless value is finite.
void require_finite(const char* where, const char* name, double value);

/// Formats a double the way every message does (shortest round-trip-ish, %g with 10 digits).
std::string fmt_num(double value);

inline const char* version() { return ADFIELD_VERSION; }

}  // namespace adfield

// Every exception becomes the tool's one-line error with its exit status: current_error decides,
// run_episodes (the worker pool of episode-run and diffdrive-sim) and cli::run apply it.
#include <catch2/catch.hpp>

#include <new>
#include <stdexcept>
#include <string>

#include "cli/tool.hpp"
#include "common/errors.hpp"
#include "episode_cli/episode_options.hpp"

using namespace adfield;

namespace {
// The exit status and message of run_episodes when episode 3 of 8 throws what throw_it throws.
template <typename Thrower>
std::pair<ExitCode, std::string> pool_error(Thrower throw_it, int threads) {
  try {
    run_episodes(8, threads, [&](int i) {
      if (i == 3) throw_it();
    });
  } catch (const Error& e) {
    return {e.code(), e.what()};
  }
  return {ExitCode::ok, ""};
}
}  // namespace

TEST_CASE("current_error: the tools' one rule for whatever was thrown", "[cli]") {
  const auto of = [](auto thrower) {
    try {
      thrower();
    } catch (...) {
      return current_error(std::current_exception());
    }
    return Error(ExitCode::ok, "");
  };
  const Error own = of([] { throw InputError("f.h5: truncated"); });
  CHECK(own.code() == ExitCode::input);
  CHECK(std::string(own.what()) == "f.h5: truncated");
  const Error oom = of([] { throw std::bad_alloc(); });
  CHECK(oom.code() == ExitCode::parameter);
  CHECK(std::string(oom.what()).rfind("out of memory", 0) == 0);
  const Error foreign = of([] { throw std::runtime_error("disk on fire"); });
  CHECK(foreign.code() == ExitCode::failure);
  CHECK(std::string(foreign.what()) == "internal error: disk on fire");
  const Error odd = of([] { throw 42; });
  CHECK(odd.code() == ExitCode::failure);
}

TEST_CASE("run_episodes turns a foreign exception in a worker into the tool's error, not a crash", "[cli]") {
  // Before, anything but an adfield::Error escaped the worker thread and called std::terminate.
  for (int threads : {1, 2}) {
    INFO("threads " << threads);
    auto oom = pool_error([] { throw std::bad_alloc(); }, threads);
    CHECK(oom.first == ExitCode::parameter);
    CHECK(oom.second.find("out of memory") != std::string::npos);
    auto foreign = pool_error([] { throw std::logic_error("bad state"); }, threads);
    CHECK(foreign.first == ExitCode::failure);
    CHECK(foreign.second == "internal error: bad state");
    auto own = pool_error([] { throw OutputError("out.h5: disk full"); }, threads);
    CHECK(own.first == ExitCode::output);
    auto none = pool_error([] {}, threads);
    CHECK(none.first == ExitCode::ok);
  }
}

TEST_CASE("cli::run: std::bad_alloc in a tool's body is status 4 with one line", "[cli]") {
  CLI::App app;
  cli::init_app(app, "tool-x");
  char name[] = "tool-x";
  char* argv[] = {name};
  CHECK(cli::run(app, 1, argv, []() -> int { throw std::bad_alloc(); }) == 4);
  CHECK(cli::run(app, 1, argv, []() -> int { throw std::runtime_error("x"); }) == 1);
  CHECK(cli::run(app, 1, argv, []() -> int { throw ParameterError("options", "fit-degree", "must be in 2..6"); }) == 4);
  CHECK(cli::run(app, 1, argv, [] { return 0; }) == 0);
}

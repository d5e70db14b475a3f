// dqn-train's options: the preset with the values given over it, the paths beside --out, the
// environment and the observation scale.
#include <catch2/catch.hpp>

#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include "cli/dqn_options.hpp"
#include "common/errors.hpp"

using namespace adfield;

namespace {
// opt after parsing "dqn-train ARGS" (the required -f and -o given); the app it was added to,
// which must outlive opt's use (config() asks it which options were given).
std::unique_ptr<CLI::App> parse(cli::DqnTrainOptions& opt, std::vector<std::string> args) {
  auto app = std::make_unique<CLI::App>();
  opt.add(*app);
  args.insert(args.begin(), {"-f", "field.h5", "-o", "runs/w.h5"});
  std::reverse(args.begin(), args.end());  // CLI11 parses a vector from its back
  app->parse(args);
  return app;
}
}  // namespace

TEST_CASE("dqn-train's options: single values over the preset, paths beside --out", "[cli]") {
  cli::DqnTrainOptions opt;
  const auto app = parse(opt, {"--preset", "thesis", "--steps", "1234", "--hidden", "8,4", "--loss", "huber"});
  const DqnConfig thesis = DqnConfig::preset_named("thesis");
  const DqnConfig cfg = opt.config();
  CHECK(cfg.preset == "thesis");
  CHECK(cfg.total_steps == 1234);
  CHECK(cfg.lr == thesis.lr);  // not given: the preset's
  CHECK(cfg.batch == thesis.batch);
  CHECK(cfg.hidden == std::vector<int>{8, 4});
  CHECK(cfg.loss == "huber");  // the thesis preset's is mse
  opt.default_paths();
  CHECK(opt.log == "runs/w-log.h5");
  CHECK(opt.checkpoint == "runs/w-ckpt.h5");

  // 3 -> 8 -> 4 -> 9: (3*8+8) + (8*4+4) + (4*9+9) = 113 parameters.
  CHECK(cli::checkpoint_bytes(cfg) == Approx(36.0 * cfg.replay + 20.0 * 113));
  CHECK(cli::replay_bytes(cfg) == Approx(40.0 * cfg.replay));
}

TEST_CASE("dqn-train's options: the environment and the observation scale, checked", "[cli]") {
  cli::DqnTrainOptions whole;
  const auto app_whole = parse(whole, {});
  const EnvParams env = whole.environment({300}, {"field.h5"});
  CHECK_FALSE(env.random_start_frame);
  CHECK(whole.obs_scale().scale == ObsScale{}.scale);

  cli::DqnTrainOptions part;
  const auto app_part = parse(part, {"--episode-steps", "120", "--obs-scale", "0.2,1,2"});
  const EnvParams short_env = part.environment({300, 200}, {"a.h5", "b.h5"});
  CHECK(short_env.steps == 120);
  CHECK(short_env.random_start_frame);
  CHECK(part.obs_scale().scale[0] == 0.2f);
  CHECK(part.obs_scale().scale[2] == 2.0f);
  CHECK_THROWS_WITH(part.environment({300, 100}, {"a.h5", "b.h5"}),
                    Catch::Contains("--episode-steps 120 exceeds the 100 steps of b.h5"));

  cli::DqnTrainOptions bad;
  const auto app_bad = parse(bad, {"--obs-scale", "1,-1,1", "--hidden", "4,x"});
  CHECK_THROWS_AS(bad.obs_scale(), UsageError);
  CHECK_THROWS_AS(bad.config(), UsageError);
}

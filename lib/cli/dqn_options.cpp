#include "cli/dqn_options.hpp"

#include <cmath>

#include "cli/tool.hpp"
#include "common/errors.hpp"

namespace adfield::cli {

namespace {

std::string sibling(const std::string& out, const std::string& suffix) {
  const auto dot = out.rfind(".h5");
  return (dot != std::string::npos && dot + 3 == out.size() ? out.substr(0, dot) : out) + suffix;
}

std::vector<int> parse_widths(const std::string& text) {
  std::vector<int> w;
  for (double x : parse_numbers("--hidden", text, "widths like 512,512,512")) {
    if (x != std::floor(x) || x < 1 || x > 65536)
      throw UsageError("--hidden: '" + text + "' is not widths like 512,512,512");
    w.push_back(static_cast<int>(x));
  }
  return w;
}

}  // namespace

template <typename T>
CLI::Option* DqnTrainOptions::override_option(CLI::App& app, const std::string& name, T DqnConfig::*field,
                                              const std::string& help) {
  CLI::Option* o = app.add_option(name, given_.*field, help)->group("hyper-parameters");
  copy_.push_back([this, o, field](DqnConfig& c) {
    if (o->count()) c.*field = given_.*field;
  });
  return o;
}

void DqnTrainOptions::add(CLI::App& app) {
  app.add_option("-f,--field", fields, "field file(s) to train on; repeat for several")->required();
  app.add_option("-o,--out", out, "output weights file (.h5)")->required();
  app.add_option("--log", log, "training log (default: OUT-log.h5)");
  app.add_option("--preset", preset_, "fast | thesis")->capture_default_str();
  override_option(app, "--steps", &DqnConfig::total_steps, "environment interactions");
  override_option(app, "--lr", &DqnConfig::lr, "Adam learning rate");
  override_option(app, "--gamma", &DqnConfig::gamma, "discount");
  override_option(app, "--batch", &DqnConfig::batch, "minibatch size");
  override_option(app, "--replay", &DqnConfig::replay, "replay capacity");
  override_option(app, "--target-sync", &DqnConfig::target_sync, "steps between target syncs");
  override_option(app, "--eps-end", &DqnConfig::eps_end, "final epsilon");
  override_option(app, "--eps-fraction", &DqnConfig::eps_fraction, "fraction of the run over which epsilon falls");
  app.add_option("--loss", loss_, "mse | huber")->group("hyper-parameters");
  override_option(app, "--double-dqn", &DqnConfig::double_dqn, "true | false");
  override_option(app, "--train-every", &DqnConfig::train_every, "steps per update");
  app.add_option("--hidden", hidden_, "hidden widths, e.g. 512,512,512")->group("hyper-parameters");
  override_option(app, "--dropout", &DqnConfig::dropout, "dropout rate in training");
  override_option(app, "--threads", &DqnConfig::threads,
                  "learner lanes, 1 or 2 (default 2; the results do not depend on it)");
  override_option(app, "--gemm", &DqnConfig::gemm, "onednn (default) | aten: who multiplies the learner's matrices")
      ->check(CLI::IsMember({"onednn", "aten"}));
  override_option(app, "--seed", &DqnConfig::seed, "seed (>= 0)")->check(at_least(0));
  override_option(app, "--reward-scale", &DqnConfig::reward_scale, "rewards times this inside the learner");
  override_option(app, "--dueling", &DqnConfig::dueling, "true | false: dueling head");
  override_option(
      app, "--restarts", &DqnConfig::restarts,
      "independent runs of --steps each (seeds seed, seed+1, ...); the best evaluated network over all is kept");
  override_option(app, "--n-step", &DqnConfig::n_step, "n-step returns (1: the source's one-step target)");
  override_option(app, "--timeout-bootstrap", &DqnConfig::timeout_bootstrap,
                  "true | false: T_max is a time-out the learner bootstraps through (docs/dqn.md)");
  override_option(app, "--grad-clip", &DqnConfig::grad_clip, "max gradient norm (0: none)");
  override_option(app, "--eval-every", &DqnConfig::eval_every,
                  "steps between greedy evaluations; the best network is kept (0: keep the last)");
  override_option(app, "--eval-masked", &DqnConfig::eval_masked,
                  "true | false: evaluations pick the best move that stays inside, as episode-run's dqn-only does");
  override_option(app, "--eval-episodes", &DqnConfig::eval_episodes, "episodes per greedy evaluation");
  app.add_option("--obs-scale", obs_scale_,
                 "observation scale Z,GX,GY: the network sees these times [z_c, dz/dx, dz/dy] (default 0.1,1,1; stored "
                 "with the weights)")
      ->group("environment");
  app.add_option("--episode-steps", episode_steps_,
                 "training episodes of this many steps from a random frame (default: whole fields from k = 0); "
                 "greedy evaluations always run whole episodes")
      ->check(in_range(1, 1000000))
      ->group("environment");
  app.add_option("--sigma", env_.sigma, "measurement noise std")->capture_default_str()->group("environment");
  app.add_option("--h", env_.formation.h_cells, "formation half side, cells")
      ->capture_default_str()
      ->group("environment");
  app.add_option("--checkpoint-every", checkpoint_every, "write a checkpoint every N steps (0: only on Ctrl-C)")
      ->group("checkpoints");
  app.add_option("--checkpoint", checkpoint, "checkpoint file (default: OUT-ckpt.h5)")->group("checkpoints");
  app.add_option("--resume", resume, "continue from a checkpoint of the same configuration")->group("checkpoints");
  app.add_flag("-q,--quiet", quiet, "no progress messages");
}

DqnConfig DqnTrainOptions::config() const {
  DqnConfig cfg = DqnConfig::preset_named(preset_);
  for (const auto& f : copy_) f(cfg);
  if (!loss_.empty()) cfg.loss = loss_;
  if (!hidden_.empty()) cfg.hidden = parse_widths(hidden_);
  cfg.validate();
  return cfg;
}

void DqnTrainOptions::default_paths() {
  if (log.empty()) log = sibling(out, "-log.h5");
  if (checkpoint.empty()) checkpoint = sibling(out, "-ckpt.h5");
}

EnvParams DqnTrainOptions::environment(const std::vector<int>& field_steps,
                                       const std::vector<std::string>& field_paths) const {
  for (size_t i = 0; i < field_steps.size(); ++i)
    if (episode_steps_ > field_steps[i])
      throw ParameterError("--episode-steps " + std::to_string(episode_steps_) + " exceeds the " +
                           std::to_string(field_steps[i]) + " steps of " + field_paths[i]);
  EnvParams env = env_;
  if (episode_steps_ > 0) {
    env.steps = episode_steps_;
    env.random_start_frame = true;
  }
  env.validate("options");
  return env;
}

ObsScale DqnTrainOptions::obs_scale() const {
  ObsScale scale;
  if (obs_scale_.empty()) return scale;
  const std::vector<double> v = parse_numbers("--obs-scale", obs_scale_, "three scales like 0.1,1,1");
  if (v.size() != 3 || !(v[0] > 0 && v[1] > 0 && v[2] > 0 && std::isfinite(v[0] + v[1] + v[2])))
    throw UsageError("--obs-scale: '" + obs_scale_ + "' is not three positive scales like 0.1,1,1");
  for (int i = 0; i < 3; ++i) scale.scale[static_cast<size_t>(i)] = static_cast<float>(v[static_cast<size_t>(i)]);
  return scale;
}

double checkpoint_bytes(const DqnConfig& cfg) {
  double params = 0;
  for (size_t i = 0, in = 3; i <= cfg.hidden.size(); ++i) {
    const size_t out = i < cfg.hidden.size() ? static_cast<size_t>(cfg.hidden[i]) : 9;
    params += static_cast<double>(in * out + out);
    in = out;
  }
  return 36.0 * static_cast<double>(cfg.replay) + 20.0 * params;
}

double replay_bytes(const DqnConfig& cfg) { return 40.0 * static_cast<double>(cfg.replay); }

}  // namespace adfield::cli

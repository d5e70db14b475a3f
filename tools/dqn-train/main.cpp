// dqn-train: train the formation's DQN controller on one or more field files (LibTorch).
#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <functional>
#include <sstream>

#include "cli/tool.hpp"
#include "common/errors.hpp"
#include "dqn/trainer.hpp"
#include "io/budget.hpp"
#include "io/field_file.hpp"
#include "io/h5.hpp"

using namespace adfield;

namespace {

std::atomic<bool> g_stop{false};
std::atomic<int> g_signal{0};
extern "C" void on_interrupt(int sig) {
  g_signal = sig;
  g_stop = true;
  std::signal(SIGINT, SIG_DFL);  // a second Ctrl-C ends at once
}

std::string sibling(const std::string& out, const std::string& suffix) {
  const auto dot = out.rfind(".h5");
  return (dot != std::string::npos && dot + 3 == out.size() ? out.substr(0, dot) : out) + suffix;
}

std::vector<int> parse_widths(const std::string& text) {
  std::vector<int> w;
  for (double x : cli::parse_numbers("--hidden", text, "widths like 512,512,512")) {
    if (x != std::floor(x) || x < 1 || x > 65536)
      throw UsageError("--hidden: '" + text + "' is not widths like 512,512,512");
    w.push_back(static_cast<int>(x));
  }
  return w;
}

// Options that replace single values of the preset: each writes into its own DqnConfig, and
// apply() copies the ones given on the command line into the preset's configuration.
class Overrides {
 public:
  explicit Overrides(CLI::App& app) : app_(app) {}
  Overrides(const Overrides&) = delete;
  Overrides& operator=(const Overrides&) = delete;

  template <typename T>
  CLI::Option* add(const std::string& name, T DqnConfig::*field, const std::string& help) {
    CLI::Option* o = app_.add_option(name, given_.*field, help)->group("hyper-parameters");
    copy_.push_back([this, o, field](DqnConfig& c) {
      if (o->count()) c.*field = given_.*field;
    });
    return o;
  }
  void apply(DqnConfig& c) const {
    for (const auto& f : copy_) f(c);
  }

 private:
  CLI::App& app_;
  DqnConfig given_;
  std::vector<std::function<void(DqnConfig&)>> copy_;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Train the DQN controller: input [z_c, dz/dx, dz/dy] from the cooperative filter, 9 actions, reward\n"
      "a * sum over the view scope of z, -R_max when a robot would leave, +R_max at T_max (DESIGN \"Training\").\n"
      "Presets: 'thesis' (the source's hyper-parameters, 4M steps) and 'fast' (the default). Options after\n"
      "--preset override single values. Ctrl-C (SIGTERM) writes a checkpoint and exits 130 (143); --resume continues "
      "it."};
  cli::init_app(app, "dqn-train");
  app.set_config("--config", "", "read options from a TOML/INI file (keys are the long option names)");
  std::vector<std::string> field_paths;
  std::string out_path, log_path, ckpt_path, resume_path, preset = "fast", hidden, loss;
  long long checkpoint_every = 0;
  bool quiet = false;
  EnvParams env;
  app.add_option("-f,--field", field_paths, "field file(s) to train on; repeat for several")->required();
  app.add_option("-o,--out", out_path, "output weights file (.h5)")->required();
  app.add_option("--log", log_path, "training log (default: OUT-log.h5)");
  app.add_option("--preset", preset, "fast | thesis")->capture_default_str();
  Overrides over(app);
  over.add("--steps", &DqnConfig::total_steps, "environment interactions");
  over.add("--lr", &DqnConfig::lr, "Adam learning rate");
  over.add("--gamma", &DqnConfig::gamma, "discount");
  over.add("--batch", &DqnConfig::batch, "minibatch size");
  over.add("--replay", &DqnConfig::replay, "replay capacity");
  over.add("--target-sync", &DqnConfig::target_sync, "steps between target syncs");
  over.add("--eps-end", &DqnConfig::eps_end, "final epsilon");
  over.add("--eps-fraction", &DqnConfig::eps_fraction, "fraction of the run over which epsilon falls");
  app.add_option("--loss", loss, "mse | huber")->group("hyper-parameters");
  over.add("--double-dqn", &DqnConfig::double_dqn, "true | false");
  over.add("--train-every", &DqnConfig::train_every, "steps per update");
  app.add_option("--hidden", hidden, "hidden widths, e.g. 512,512,512")->group("hyper-parameters");
  over.add("--dropout", &DqnConfig::dropout, "dropout rate in training");
  over.add("--threads", &DqnConfig::threads, "learner lanes, 1 or 2 (default 2; the results do not depend on it)");
  over.add("--gemm", &DqnConfig::gemm, "onednn (default) | aten: who multiplies the learner's matrices")
      ->check(CLI::IsMember({"onednn", "aten"}));
  over.add("--seed", &DqnConfig::seed, "seed (>= 0)")->check(cli::at_least(0));
  over.add("--reward-scale", &DqnConfig::reward_scale, "rewards times this inside the learner");
  over.add("--dueling", &DqnConfig::dueling, "true | false: dueling head");
  over.add("--restarts", &DqnConfig::restarts,
           "independent runs of --steps each (seeds seed, seed+1, ...); the best evaluated network over all is kept");
  over.add("--n-step", &DqnConfig::n_step, "n-step returns (1: the source's one-step target)");
  over.add("--timeout-bootstrap", &DqnConfig::timeout_bootstrap,
           "true | false: T_max is a time-out the learner bootstraps through (docs/dqn.md)");
  over.add("--grad-clip", &DqnConfig::grad_clip, "max gradient norm (0: none)");
  over.add("--eval-every", &DqnConfig::eval_every,
           "steps between greedy evaluations; the best network is kept (0: keep the last)");
  over.add("--eval-masked", &DqnConfig::eval_masked,
           "true | false: evaluations pick the best move that stays inside, as episode-run's dqn-only does");
  over.add("--eval-episodes", &DqnConfig::eval_episodes, "episodes per greedy evaluation");
  std::string obs_scale;
  app.add_option("--obs-scale", obs_scale,
                 "observation scale Z,GX,GY: the network sees these times [z_c, dz/dx, dz/dy] (default 0.1,1,1; stored "
                 "with the weights)")
      ->group("environment");
  int episode_steps = -1;
  app.add_option("--episode-steps", episode_steps,
                 "training episodes of this many steps from a random frame (default: whole fields from k = 0); "
                 "greedy evaluations always run whole episodes")
      ->check(cli::in_range(1, 1000000))
      ->group("environment");
  app.add_option("--sigma", env.sigma, "measurement noise std")->capture_default_str()->group("environment");
  app.add_option("--h", env.formation.h_cells, "formation half side, cells")
      ->capture_default_str()
      ->group("environment");
  app.add_option("--checkpoint-every", checkpoint_every, "write a checkpoint every N steps (0: only on Ctrl-C)")
      ->group("checkpoints");
  app.add_option("--checkpoint", ckpt_path, "checkpoint file (default: OUT-ckpt.h5)")->group("checkpoints");
  app.add_option("--resume", resume_path, "continue from a checkpoint of the same configuration")->group("checkpoints");
  app.add_flag("-q,--quiet", quiet, "no progress messages");
  cli::Limits limits;
  cli::add_limit_options(app, limits, "fields and replay buffer", "the checkpoint (the replay buffer)");

  return cli::run(app, argc, argv, [&] {
    cli::setup_logging("dqn-train", quiet);
    DqnConfig cfg = DqnConfig::preset_named(preset);
    over.apply(cfg);
    if (!loss.empty()) cfg.loss = loss;
    if (!hidden.empty()) cfg.hidden = parse_widths(hidden);
    cfg.validate();
    if (log_path.empty()) log_path = sibling(out_path, "-log.h5");
    if (ckpt_path.empty()) ckpt_path = sibling(out_path, "-ckpt.h5");
    for (const auto& p : {out_path, log_path, ckpt_path}) io::check_output_path(p);

    std::vector<io::FieldFile> files;
    double need = 40.0 * static_cast<double>(cfg.replay);  // replay: two observations, action, reward, done
    for (const auto& p : field_paths) need += io::field_file_shape(p).bytes();
    io::check_memory(need, limits.max_memory_gib, "training on " + std::to_string(field_paths.size()) + " field(s)");
    // The checkpoint holds the replay buffer (~36 bytes a transition) and five parameter copies.
    double params = 0;
    for (size_t i = 0, in = 3; i <= cfg.hidden.size(); ++i) {
      const size_t out = i < cfg.hidden.size() ? static_cast<size_t>(cfg.hidden[i]) : 9;
      params += static_cast<double>(in * out + out);
      in = out;
    }
    io::check_output_size(ckpt_path, 36.0 * static_cast<double>(cfg.replay) + 20.0 * params, limits.max_output_gib,
                          "a checkpoint of --replay " + std::to_string(cfg.replay));
    for (const auto& p : field_paths) files.push_back(io::read_field_file(p));
    std::vector<const FieldSeries*> fields;
    std::string names;
    for (const auto& f : files) {
      fields.push_back(&f);
      names += (names.empty() ? "" : "\n") + f.name + " " + f.path;
    }
    for (const auto& f : files)
      if (episode_steps > f.steps)
        throw ParameterError("--episode-steps " + std::to_string(episode_steps) + " exceeds the " +
                             std::to_string(f.steps) + " steps of " + f.path);
    if (episode_steps > 0) {
      env.steps = episode_steps;
      env.random_start_frame = true;
    }
    ObsScale scale;
    if (!obs_scale.empty()) {
      const std::vector<double> v = cli::parse_numbers("--obs-scale", obs_scale, "three scales like 0.1,1,1");
      if (v.size() != 3 || !(v[0] > 0 && v[1] > 0 && v[2] > 0 && std::isfinite(v[0] + v[1] + v[2])))
        throw UsageError("--obs-scale: '" + obs_scale + "' is not three positive scales like 0.1,1,1");
      for (int i = 0; i < 3; ++i) scale.scale[static_cast<size_t>(i)] = static_cast<float>(v[static_cast<size_t>(i)]);
    }
    env.validate("options");
    Trainer trainer(cfg, env, fields, scale);
    if (!resume_path.empty()) {
      trainer.load_checkpoint(resume_path);
      spdlog::info("resumed {} at step {} ({} episodes)", resume_path, trainer.step(), trainer.episodes());
    }
    std::signal(SIGINT, on_interrupt);
    std::signal(SIGTERM, on_interrupt);
    std::string widths;
    for (int w : cfg.hidden) widths += (widths.empty() ? "" : ",") + std::to_string(w);
    spdlog::info("preset {}: {} x {} steps, hidden {}, {} field(s), {} thread(s)", cfg.preset, cfg.restarts,
                 cfg.total_steps, widths, fields.size(), cfg.threads);
    const auto t0 = std::chrono::steady_clock::now();
    auto last = t0;
    const bool finished = trainer.run(g_stop, checkpoint_every, ckpt_path, [&](const TrainProgress& p) {
      const auto now = std::chrono::steady_clock::now();
      if (std::chrono::duration<double>(now - last).count() < 5.0 && p.step < p.total) return;
      last = now;
      spdlog::info(
          "step {}/{} ({:.0f}%), {:.0f} steps/s, {} episodes, mean return (last 20) {:.1f}, eps {:.3f}, ETA {:.0f} s",
          p.step, p.total, 100.0 * double(p.step) / double(p.total), p.steps_per_s, p.episodes, p.mean_return, p.eps,
          p.eta_s);
    });
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!finished) {
      trainer.save_checkpoint(ckpt_path);
      spdlog::warn("interrupted at step {}: checkpoint {} (continue with --resume {})", trainer.step(), ckpt_path,
                   ckpt_path);
      // 128 + the signal, as every tool: 130 for SIGINT, 143 for SIGTERM.
      return g_signal == SIGTERM ? static_cast<int>(ExitCode::terminated) : static_cast<int>(ExitCode::interrupted);
    }
    WeightsMeta meta;
    meta.preset = cfg.preset;
    meta.config_toml = cfg.to_toml();
    meta.fields = names;
    meta.seed = static_cast<long long>(cfg.seed);
    meta.steps = trainer.step();
    meta.episodes = trainer.episodes();
    meta.final_mean_return = trainer.mean_return(100);
    meta.grid = files.front().grid;
    write_weights_file(out_path, trainer.export_mlp(), meta, "dqn-train");
    write_train_log(log_path, trainer.log(), cfg, seconds);
    spdlog::info("wrote {} and {} ({:.1f} s, {} episodes, mean return of the last 100: {:.1f})", out_path, log_path,
                 seconds, trainer.episodes(), meta.final_mean_return);
    return 0;
  });
}

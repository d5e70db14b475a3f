// dqn-train: train the formation's DQN controller on one or more field files (LibTorch).
#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <csignal>

#include "cli/dqn_options.hpp"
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
  cli::DqnTrainOptions opt;
  opt.add(app);
  cli::Limits limits;
  cli::add_limit_options(app, limits, "fields and replay buffer", "the checkpoint (the replay buffer)");

  return cli::run(app, argc, argv, [&] {
    cli::setup_logging("dqn-train", opt.quiet);
    const DqnConfig cfg = opt.config();
    opt.default_paths();
    for (const auto& p : {opt.out, opt.log, opt.checkpoint}) io::check_output_path(p);

    double need = cli::replay_bytes(cfg);
    for (const auto& p : opt.fields) need += io::field_file_shape(p).bytes();
    io::check_memory(need, limits.max_memory_gib, "training on " + std::to_string(opt.fields.size()) + " field(s)");
    io::check_output_size(opt.checkpoint, cli::checkpoint_bytes(cfg), limits.max_output_gib,
                          "a checkpoint of --replay " + std::to_string(cfg.replay));
    std::vector<io::FieldFile> files;
    for (const auto& p : opt.fields) files.push_back(io::read_field_file(p));
    std::vector<const FieldSeries*> fields;
    std::vector<int> steps;
    std::string names;
    for (const auto& f : files) {
      fields.push_back(&f);
      steps.push_back(f.steps);
      names += (names.empty() ? "" : "\n") + f.name + " " + f.path;
    }
    const EnvParams env = opt.environment(steps, opt.fields);
    const ObsScale scale = opt.obs_scale();
    Trainer trainer(cfg, env, fields, scale);
    if (!opt.resume.empty()) {
      trainer.load_checkpoint(opt.resume);
      spdlog::info("resumed {} at step {} ({} episodes)", opt.resume, trainer.step(), trainer.episodes());
    }
    std::signal(SIGINT, on_interrupt);
    std::signal(SIGTERM, on_interrupt);
    std::string widths;
    for (int w : cfg.hidden) widths += (widths.empty() ? "" : ",") + std::to_string(w);
    spdlog::info("preset {}: {} x {} steps, hidden {}, {} field(s), {} thread(s)", cfg.preset, cfg.restarts,
                 cfg.total_steps, widths, fields.size(), cfg.threads);
    const auto t0 = std::chrono::steady_clock::now();
    auto last = t0;
    const bool finished = trainer.run(g_stop, opt.checkpoint_every, opt.checkpoint, [&](const TrainProgress& p) {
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
      trainer.save_checkpoint(opt.checkpoint);
      spdlog::warn("interrupted at step {}: checkpoint {} (continue with --resume {})", trainer.step(), opt.checkpoint,
                   opt.checkpoint);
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
    write_weights_file(opt.out, trainer.export_mlp(), meta, "dqn-train");
    write_train_log(opt.log, trainer.log(), cfg, seconds);
    spdlog::info("wrote {} and {} ({:.1f} s, {} episodes, mean return of the last 100: {:.1f})", opt.out, opt.log,
                 seconds, trainer.episodes(), meta.final_mean_return);
    return 0;
  });
}

#include "episode_cli/episode_options.hpp"

#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <thread>

#include "cli/tool.hpp"
#include "common/errors.hpp"
#include "episode_cli/episode_option_groups.hpp"
#include "io/budget.hpp"
#include "rl/dqn_planner.hpp"

namespace adfield {

void add_episode_options(CLI::App& app, EpisodeOptions& o) {
  app.add_option("--planner", o.planner,
                 "dqn (the full algorithm: DQN, stationary-state detector, identification, destinations, transit) | "
                 "dqn-only | lawnmower | gradient | random (default: dqn with --weights, else lawnmower)");
  app.add_option("--weights", o.weights_path, "weights file (dqn-train output) for --planner dqn and dqn-only");
  app.add_flag("--dqn-unmasked", o.unmasked,
               "dqn-only may pick a move that takes a robot off the grid (ending the episode with -R_max), as the "
               "network alone would; by default it is greedy over the moves that stay inside, like the baselines");
  o.o_start = app.add_option("--start", o.start_text, "start centre ROW,COL in cells");
  o.o_starts = app.add_option("--starts", o.starts, "number of random starts (reproducible with --seed)")
                   ->check(cli::at_least(1));
  o.o_start->excludes(o.o_starts);
  o.o_only = app.add_option("--only", o.only_text,
                            "FIRST-LAST: run and write only episodes FIRST..LAST (0-based, inclusive) of --starts N; "
                            "each file is byte for byte the one the whole run writes (the Slurm engine's blocks)")
                 ->needs(o.o_starts);
  app.add_option("--seed", o.seed, "seed (>= 0) for starts, noise, the random planner and destinations")
      ->capture_default_str()
      ->check(cli::at_least(0));
  app.add_option("--steps", o.p.steps, "T_max, >= 1 (default: the field file's steps)")->check(cli::at_least(1));
  app.add_option("--sigma", o.p.sigma, "measurement noise std")->capture_default_str()->group("sensing");
  app.add_option("--h", o.p.formation.h_cells, "formation half side, cells")->capture_default_str()->group("sensing");
  app.add_option("--view-scope", o.view_scope,
                 "insert: estimate (from the measurements and the filter) | oracle (true values); the smoother reads "
                 "the raw measurements")
      ->capture_default_str()
      ->group("sensing");
  add_identification_options(app, o);
  add_dqn_planner_options(app, o);
  add_smoother_options(app, o);
  add_marginal_options(app, o);
  add_prior_options(app, o);
  app.add_option("--save-every", o.p.save_every, "keep every N-th reconstructed frame (0: none)")
      ->capture_default_str()
      ->group("output");
  app.add_option("--threads", o.threads, "episodes run in parallel")->capture_default_str()->check(cli::at_least(1));
  app.add_flag("-q,--quiet", o.quiet, "no progress messages");
}

void resolve_episode_options(EpisodeOptions& o) {
  if (o.view_scope == "oracle")
    o.p.view_scope = ViewScopeMode::oracle;
  else if (o.view_scope != "estimate")
    throw UsageError("--view-scope: expected estimate or oracle (got '" + o.view_scope + "')");
  o.p.recon = parse_recon_method("--recon", o.recon_name);
  o.p.smoother.fit = !o.fixed_prior;
  o.p.smoother.fit_model_error = !o.no_model_error;
  o.p.smoother.fit_memory = !o.no_memory;
  o.p.smoother.fit_anisotropic = o.anisotropic;
  o.fp.detector.search_when_settled = !o.no_settled_search;
  o.p.marginal_starts = !o.no_marginal_starts;
  o.p.mirror_check = !o.no_mirror_check;
  if (o.unidentified_memory_name != "auto") {
    const std::string& text = o.unidentified_memory_name;
    const std::vector<double> n = cli::parse_numbers("--unidentified-memory", text, "auto or a number");
    if (n.size() != 1) throw UsageError("--unidentified-memory: '" + text + "' is not auto or a number");
    o.p.unidentified_memory = n[0];
    require_finite_nonnegative("options", "unidentified-memory", o.p.unidentified_memory);
  }
  o.p.marginal_schedule = parse_marginal_schedule("--marginal-schedule", o.marginal_schedule_name);
  o.p.marginal_at_end = parse_marginal_schedule("--marginal-at-end", o.marginal_at_end_name);
  o.p.marginal_search = parse_marginal_search("--marginal-search", o.marginal_search_name);
  o.p.param_uncertainty = !o.no_param_uncertainty;
  o.p.smoother.polish_scaled_hessian = !o.polish_full_stencil;
  o.p.empty_test = !o.no_empty_test;
  o.p.nonnegative_map = !o.signed_field;
  const bool smoother = o.p.recon == ReconMethod::smoother;
  const std::string default_method = method_name(smoother ? Method::marginal : Method::spacetime);
  o.p.v_estimator = parse_method("--estimator", o.v_estimator.empty() ? default_method : o.v_estimator);
  o.p.theta_estimator =
      parse_method("--theta-estimator", o.theta_estimator.empty() ? default_method : o.theta_estimator);
  if (o.p.v_estimator == Method::rls_source)
    throw UsageError("--estimator: rls-source estimates theta only (use it with --theta-estimator)");
  if (o.p.theta_estimator == Method::eq21)
    throw UsageError("--theta-estimator: eq21 estimates v only (the source takes theta from rls-source)");
  const RerunThresholds rerun = default_rerun(o.p.recon);
  if (!o.o_rerun_dv->count()) o.p.rerun.dv = rerun.dv;
  if (!o.o_rerun_dtheta->count()) o.p.rerun.dtheta = rerun.dtheta;
  if (o.destination_rule.empty()) o.destination_rule = smoother ? "uncertainty" : "toward";
  o.fp.destination.rule = parse_destination_rule("--destination-rule", o.destination_rule);
  if (!o.o_destination_distance->count())
    o.fp.destination.distance_cells = default_destination_distance(o.fp.destination.rule);
  if (o.fp.destination.rule == DestinationRule::uncertainty && o.p.recon != ReconMethod::smoother)
    throw UsageError("--destination-rule uncertainty needs --recon smoother (it plans on the smoother's uncertainty)");
  if (o.planner.empty()) o.planner = o.weights_path.empty() ? "lawnmower" : "dqn";
  const bool uses_net = o.planner == "dqn" || o.planner == "dqn-only";
  if (uses_net) {
    if (o.weights_path.empty()) throw UsageError("--planner " + o.planner + " needs --weights FILE");
    WeightsMeta wmeta;
    o.net = read_weights_file(o.weights_path, &wmeta);
    o.weights_grid = wmeta.grid;
  } else {
    make_baseline_planner(o.planner, 0);  // rejects an unknown name before any work
  }
  o.p.validate("options");
  if (o.planner == "dqn") o.fp.validate("options");
  if (!o.o_start->count() && !o.o_starts->count()) throw UsageError("give --start ROW,COL or --starts N");
}

std::vector<Cell> episode_starts(const EpisodeOptions& o, const io::FieldFile& field, const std::string& field_path) {
  const bool uses_net = o.planner == "dqn" || o.planner == "dqn-only";
  if (uses_net && !o.weights_grid.same_as(field.grid))
    throw InputError(o.weights_path + ": trained on a " + std::to_string(o.weights_grid.rows) + "x" +
                     std::to_string(o.weights_grid.cols) + " grid (dx " + fmt_num(o.weights_grid.dx) + "), " +
                     field_path + " is " + std::to_string(field.grid.rows) + "x" + std::to_string(field.grid.cols) +
                     " (dx " + fmt_num(field.grid.dx) + ")");
  std::vector<Cell> cells;
  if (o.o_start->count()) {
    double r = 0, c = 0;
    cli::parse_pair("--start", o.start_text, r, c);
    if (r != std::floor(r) || c != std::floor(c)) throw UsageError("--start: ROW,COL must be whole cells");
    cells.push_back(Cell{static_cast<int>(r), static_cast<int>(c)});
    check_start(field.grid, o.p.formation, cells[0], "--start " + o.start_text);
  } else {
    cells = random_starts(field.grid, o.p.formation, o.starts, o.seed);
  }
  if (o.p.steps > field.steps)
    throw ParameterError("--steps " + std::to_string(o.p.steps) + " exceeds the field file's " +
                         std::to_string(field.steps));
  const int t_max = o.p.steps < 0 ? field.steps : o.p.steps;
  if (o.planner == "dqn") {
    if (o.fp.detector.window > t_max)
      throw ParameterError("--detector-window " + std::to_string(o.fp.detector.window) + " exceeds T_max " +
                           std::to_string(t_max));
    if (o.fp.identify_steps > t_max)
      throw ParameterError("--identify-steps " + std::to_string(o.fp.identify_steps) + " exceeds T_max " +
                           std::to_string(t_max));
    const int reach = std::max(field.grid.rows, field.grid.cols);
    if (o.fp.destination.distance_cells >= reach)
      throw ParameterError(
          "--destination-distance " + std::to_string(o.fp.destination.distance_cells) + " cells does not fit the " +
          std::to_string(field.grid.rows) + "x" + std::to_string(field.grid.cols) + " grid" +
          (o.o_destination_distance->count() ? "" : " (the default with this rule): give a smaller one"));
  }
  return cells;
}

std::unique_ptr<Planner> make_episode_planner(const EpisodeOptions& o, std::uint64_t s) {
  if (o.planner == "dqn")
    return std::make_unique<FullPlanner>(std::make_unique<DqnOnlyPlanner>(o.net, !o.unmasked), o.fp, s, "dqn");
  if (o.planner == "dqn-only") return std::make_unique<DqnOnlyPlanner>(o.net, !o.unmasked);
  return make_baseline_planner(o.planner, s);
}

void check_episode_budget(const EpisodeOptions& o, const std::string& field_path, const std::string& out_path,
                          const cli::Limits& limits, double extra_memory, double extra_output,
                          const std::string& extra_what) {
  const EpisodeParams& p = o.p;
  const bool smoother = p.recon == ReconMethod::smoother;
  // The field is read whole; each running episode keeps a few frames and its saved ones.
  const io::FieldShape shape = io::field_file_shape(field_path);
  const int t_shape = p.steps < 0 ? static_cast<int>(shape.steps) : p.steps;
  const double saved = (p.save_every > 0 ? t_shape / p.save_every + 2.0 : 0.0) + 1.0 +  // + recon_final
                       (smoother ? t_shape / p.uncertainty_every + 2.0 : 0.0);          // + uncertainty maps
  const int n_episodes = o.o_starts->count() ? o.starts : 1;
  // The smoother's factor: m = 4 (T + 1) measurements, an m x m matrix, and as much again while
  // an uncertainty map is made.
  const double m_meas = 4.0 * (t_shape + 1.0);
  const double smoother_bytes = smoother ? 2.0 * m_meas * m_meas * 8.0 : 0.0;
  const std::string extra = extra_what.empty() ? "" : " and " + extra_what;
  io::check_memory(shape.bytes() + std::min(o.threads, n_episodes) *
                                       ((saved + 6.0) * shape.frame_bytes() + smoother_bytes + extra_memory),
                   limits.max_memory_gib,
                   field_path + " (" + std::to_string(shape.rows) + "x" + std::to_string(shape.cols) + ", " +
                       std::to_string(shape.steps + 1) + " frames)" + extra);
  io::check_output_size(out_path, n_episodes * (saved * shape.frame_bytes() + extra_output), limits.max_output_gib,
                        std::to_string(n_episodes) + " episode files of " + fmt_num(saved) + " frames" + extra);
}

std::string numbered_path(const std::string& out, int i, int n) {
  if (n == 1) return out;
  const auto dot = out.rfind(".h5");
  const std::string stem = dot != std::string::npos && dot + 3 == out.size() ? out.substr(0, dot) : out;
  char buf[16];
  std::snprintf(buf, sizeof buf, "-%03d.h5", i);
  return stem + buf;
}

std::vector<int> episode_indices(const EpisodeOptions& o, int n) {
  int first = 0, last = n - 1;
  if (o.o_only->count()) {
    const std::string& t = o.only_text;
    const auto dash = t.find('-');
    auto whole = [&](const std::string& s) {
      if (dash == std::string::npos || s.empty() || s.size() > 9 ||
          s.find_first_not_of("0123456789") != std::string::npos)
        throw UsageError("--only " + t + ": give FIRST-LAST, two whole numbers from 0 (say 10-19)");
      return std::stoi(s);
    };
    first = whole(t.substr(0, dash));
    last = whole(t.substr(dash + 1));
    if (first > last || last >= n)
      throw UsageError("--only " + t + ": needs FIRST <= LAST <= " + std::to_string(n - 1) + " (--starts " +
                       std::to_string(n) + ")");
  }
  std::vector<int> idx;
  for (int i = first; i <= last; ++i) idx.push_back(i);
  return idx;
}

std::string recorded_command(int argc, char** argv) {
  std::string out;
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--only") {
      ++i;  // and its value
      continue;
    }
    if (a.rfind("--only=", 0) == 0) continue;
    out += (out.empty() ? "" : " ") + a;
  }
  return out;
}

void run_episodes(int n, int threads, const std::function<void(int)>& job) {
  std::atomic<int> next{0}, done{0};
  std::mutex mu;
  std::string first_error;
  ExitCode first_code = ExitCode::ok;
  const auto t0 = std::chrono::steady_clock::now();
  auto worker = [&] {
    for (int i = next++; i < n; i = next++) {
      try {
        job(i);
        const int d = ++done;
        std::lock_guard<std::mutex> lock(mu);
        if (n > 1 && (d % 10 == 0 || d == n))
          spdlog::info("{}/{} episodes, {:.2f} s", d, n,
                       std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      } catch (...) {  // anything at all: an escaping exception would terminate the process
        const Error e = current_error(std::current_exception());
        std::lock_guard<std::mutex> lock(mu);
        if (first_error.empty()) first_error = e.what(), first_code = e.code();
        next = n;
      }
    }
  };
  // The calling thread is one of the workers: with one thread the episodes run on the main
  // thread, whose heap keeps freed memory (common/heap.hpp); a spawned thread's glibc arena
  // unmaps its sub-heaps whenever they are free (docs/recon.md).
  std::vector<std::thread> pool;
  for (int t = 1; t < std::min(threads, n); ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  if (!first_error.empty()) throw Error(first_code, first_error);
}

}  // namespace adfield

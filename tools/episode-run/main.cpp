// episode-run: run a planner over a field from one or many starts; write one episode file each.
#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>

#include "cli/tool.hpp"
#include "common/errors.hpp"
#include "episode/episode.hpp"
#include "episode/episode_file.hpp"
#include "io/budget.hpp"
#include "io/field_file.hpp"
#include "io/h5.hpp"
#include "planning/full_planner.hpp"
#include "rl/dqn_planner.hpp"

using namespace adfield;

namespace {

std::string numbered(const std::string& out, int i) {
  const auto dot = out.rfind(".h5");
  const std::string stem = dot != std::string::npos && dot + 3 == out.size() ? out.substr(0, dot) : out;
  char buf[16];
  std::snprintf(buf, sizeof buf, "-%03d.h5", i);
  return stem + buf;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Run the formation over a true field with a planner from one start (--start) or many random starts\n"
      "(--starts N --seed S): measure, filter, identify theta and v, reconstruct, and write one episode file per\n"
      "start (docs/hdf5.md). With --starts N, OUT.h5 becomes OUT-000.h5 ... OUT-<N-1>.h5."};
  cli::init_app(app, "episode-run");
  app.set_config("--config", "", "read options from a TOML/INI file (keys are the long option names)");
  std::string field_path, out_path, start_text, planner, view_scope = "estimate";
  // Empty: the default for the reconstruction (marginal and uncertainty with the smoother,
  // spacetime and toward with insert).
  std::string v_estimator, theta_estimator, destination_rule;
  int starts = 0, threads = 2;
  Grid weights_grid;
  std::uint64_t seed = 1;
  bool quiet = false;
  EpisodeParams p;
  FullPlannerParams fp;
  app.add_option("-f,--field", field_path, "true field file (adfield-gen output)")->required();
  app.add_option("-o,--out", out_path, "output episode file (.h5)")->required();
  std::string weights_path;
  app.add_option("--planner", planner, "lawnmower | gradient | random | dqn-only")->capture_default_str();
  app.add_option("--weights", weights_path, "weights file (dqn-train output) for --planner dqn-only");
  bool unmasked = false;
  app.add_flag("--dqn-unmasked", unmasked,
               "dqn-only may pick a move that takes a robot off the grid (ending the episode with -R_max), as the "
               "network alone would; by default it is greedy over the moves that stay inside, like the baselines");
  auto* o_start = app.add_option("--start", start_text, "start centre ROW,COL in cells");
  auto* o_starts = app.add_option("--starts", starts, "number of random starts (reproducible with --seed)");
  o_start->excludes(o_starts);
  app.add_option("--seed", seed, "seed (>= 0) for starts, noise, the random planner and destinations")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--steps", p.steps, "T_max, >= 1 (default: the field file's steps)")->check(CLI::PositiveNumber);
  app.add_option("--sigma", p.sigma, "measurement noise std")->capture_default_str()->group("sensing");
  app.add_option("--h", p.formation.h_cells, "formation half side, cells")->capture_default_str()->group("sensing");
  app.add_option("--view-scope", view_scope,
                 "insert: estimate (from the measurements and the filter) | oracle (true values); the smoother reads "
                 "the raw measurements")
      ->capture_default_str()
      ->group("sensing");
  app.add_option("--estimator", v_estimator, "whose accepted v drives the filter and the reconstruction: spacetime | "
                 "peak | eq21 | rls-joint | marginal (the smoother's marginal likelihood, needs --recon smoother); default: "
                 "marginal with the smoother, spacetime with insert")
      ->group("estimation");
  app.add_option("--theta-estimator", theta_estimator,
                 "whose accepted theta: spacetime | peak | rls-joint | rls-source | marginal (needs --recon smoother); "
                 "default as --estimator")
      ->group("estimation");
  app.add_flag("--known-params", p.known_params, "use the field's true theta and v instead of the estimates")
      ->group("estimation");
  app.add_option("--fit-steps", p.estimators.fit_steps, "spacetime: steps fitted (the last of each window)")
      ->capture_default_str()->group("estimation");
  app.add_option("--fit-degree", p.estimators.degree, "spacetime: degree of the polynomial shape")
      ->capture_default_str()->group("estimation");
  app.add_option("--gate-min-samples", p.estimators.min_samples, "gate: usable steps in a window")
      ->capture_default_str()->group("estimation");
  app.add_option("--gate-max-v-std", p.estimators.max_v_std, "gate: standard error of v (peak, spacetime) at most this")
      ->capture_default_str()->group("estimation");
  app.add_option("--gate-max-v-std-rel", p.estimators.max_v_std_rel, "... or at most this fraction of |v_hat|")
      ->capture_default_str()->group("estimation");
  app.add_option("--gate-max-residual", p.estimators.max_residual, "gate: spacetime rms residual, in units of sigma")
      ->capture_default_str()->group("estimation");
  app.add_option("--gate-v-max", p.estimators.v_max, "gate: largest |v| accepted")->capture_default_str()->group("estimation");
  app.add_option("--gate-theta-max", p.estimators.theta_max, "gate: largest theta accepted")
      ->capture_default_str()->group("estimation");
  app.add_option("--identify-every", p.schedule.every, "planners without an identification phase: steps between windows")
      ->capture_default_str()->group("estimation");
  app.add_option("--identify-window", p.schedule.window, "... and the window's length")
      ->capture_default_str()->group("estimation");
  app.add_option("--identify-after", p.identify_after, "rls-joint: samples at rest before its v passes the gate")
      ->capture_default_str()
      ->group("estimation");
  app.add_option("--rerun-dv", p.rerun_dv, "re-run the reconstruction when v_used moves by more than this")
      ->capture_default_str()->group("estimation");
  app.add_option("--rerun-dtheta", p.rerun_dtheta, "... or theta_used by more than this fraction")
      ->capture_default_str()->group("estimation");
  app.add_option("--detector-window", fp.detector.window, "dqn: W, states in the detector's moving means")
      ->capture_default_str()->group("dqn planner");
  app.add_option("--detector-zmin", fp.detector.z_min, "dqn: stationary when the mean z >= this")
      ->capture_default_str()->group("dqn planner");
  app.add_option("--detector-eps", fp.detector.epsilon, "dqn: ... and both mean gradient components within +-this")
      ->capture_default_str()->group("dqn planner");
  app.add_option("--detector-zlost", fp.detector.z_lost,
                 "dqn: when the mean z over W states stays below this, search elsewhere (a destination)")
      ->capture_default_str()->group("dqn planner");
  app.add_option("--identify-steps", fp.identify_steps, "dqn: M, DQN steps after a detection before identifying")
      ->capture_default_str()->group("dqn planner");
  app.add_option("--identify-phases", fp.identify_phases,
                 "dqn: detections that start an identification phase; later ones go to a new destination (0: all, "
                 "as the source)")
      ->capture_default_str()->group("dqn planner");
  app.add_option("--destination-distance", fp.destination.distance_cells, "dqn: d, candidates' distance, cells")
      ->capture_default_str()->group("dqn planner");
  app.add_option("--destination-candidates", fp.destination.candidates, "dqn: directions tried")
      ->capture_default_str()->group("dqn planner");
  app.add_option("--destination-temperature", fp.destination.temperature, "dqn: draw with probability ~ exp(w / this)")
      ->capture_default_str()->group("dqn planner");
  app.add_option("--destination-rule", destination_rule,
                 "dqn: source (the thesis' eq. 22) | toward (cosine towards the unvisited centroid) | uncertainty (most "
                 "posterior variance weighted by the expected concentration; needs --recon smoother); default: uncertainty "
                 "with the smoother, toward with insert")
      ->group("dqn planner");
  std::string recon_name = recon_method_name(ReconMethod::smoother);
  app.add_option("--recon", recon_name,
                 "insert (the source's: write the view scope, propagate) | smoother (every measurement under the "
                 "PDE, with an uncertainty map)")
      ->capture_default_str()->group("reconstruction");
  app.add_option("--smoother-every", p.smoother_every, "smoother: solve every N steps, propagate in between")
      ->capture_default_str()->group("reconstruction");
  app.add_option("--marginal-every", p.marginal_every,
                 "smoother: the marginal-likelihood estimate of theta, v at most every N steps (0: never)")
      ->capture_default_str()->group("estimation");
  app.add_option("--uncertainty-every", p.uncertainty_every, "smoother: uncertainty map every N steps and at the end")
      ->capture_default_str()->group("reconstruction");
  app.add_option("--prior-length", p.smoother.length, "smoother: prior correlation length, cells (start of the fit)")
      ->capture_default_str()->group("reconstruction");
  app.add_option("--prior-amplitude", p.smoother.amplitude, "smoother: prior standard deviation (start of the fit)")
      ->capture_default_str()->group("reconstruction");
  bool fixed_prior = false;
  app.add_flag("--fixed-prior", fixed_prior, "smoother: keep --prior-length/--prior-amplitude (no marginal-likelihood fit)")
      ->group("reconstruction");
  app.add_option("--prior-fit-measurements", p.smoother.fit_max_measurements,
                 "smoother: the fit uses every q-th step so that at most this many measurements enter")
      ->capture_default_str()->group("reconstruction");
  bool no_param_uncertainty = false;
  app.add_flag("--no-parameter-uncertainty", no_param_uncertainty,
               "smoother: the uncertainty map leaves out that of theta_hat, v_hat (Laplace, delta method)")
      ->group("reconstruction");
  bool no_model_error = false;
  app.add_flag("--no-model-error", no_model_error,
               "smoother: do not fit the model-error sd tau (added to the sensor noise) with the prior")
      ->group("reconstruction");
  app.add_option("--variance-stride", p.smoother.variance_stride,
                 "smoother: variance exact every N-th cell, bilinear between (0: length / 4)")
      ->capture_default_str()->group("reconstruction");
  app.add_option("--save-every", p.save_every, "keep every N-th reconstructed frame (0: none)")
      ->capture_default_str()
      ->group("output");
  app.add_option("--threads", threads, "episodes run in parallel")->capture_default_str();
  app.add_flag("-q,--quiet", quiet, "no progress messages");
  cli::Limits limits;
  cli::add_limit_options(app, limits, "field and reconstruction frames", "the episode files");

  return cli::run(app, argc, argv, [&] {
    cli::setup_logging("episode-run", quiet);
    io::install_interrupt_cleanup();
    if (view_scope == "oracle")
      p.view_scope = ViewScopeMode::oracle;
    else if (view_scope != "estimate")
      throw UsageError("--view-scope: expected estimate or oracle (got '" + view_scope + "')");
    p.recon = parse_recon_method("--recon", recon_name);
    p.smoother.fit = !fixed_prior;
    p.smoother.fit_model_error = !no_model_error;
    p.param_uncertainty = !no_param_uncertainty;
    const bool smoother = p.recon == ReconMethod::smoother;
    const std::string default_method = method_name(smoother ? Method::marginal : Method::spacetime);
    p.v_estimator = parse_method("--estimator", v_estimator.empty() ? default_method : v_estimator);
    p.theta_estimator = parse_method("--theta-estimator", theta_estimator.empty() ? default_method : theta_estimator);
    if (p.v_estimator == Method::rls_source)
      throw UsageError("--estimator: rls-source estimates theta only (use it with --theta-estimator)");
    if (p.theta_estimator == Method::eq21)
      throw UsageError("--theta-estimator: eq21 estimates v only (the source takes theta from rls-source)");
    if (destination_rule.empty()) destination_rule = smoother ? "uncertainty" : "toward";
    fp.destination.rule = parse_destination_rule("--destination-rule", destination_rule);
    if (fp.destination.rule == DestinationRule::uncertainty && p.recon != ReconMethod::smoother)
      throw UsageError("--destination-rule uncertainty needs --recon smoother (it plans on the smoother's uncertainty)");
    if (planner.empty()) planner = weights_path.empty() ? "lawnmower" : "dqn";
    const bool uses_net = planner == "dqn" || planner == "dqn-only";
    if (threads < 1) throw UsageError("--threads: must be >= 1");
    Mlp net;
    if (uses_net) {
      if (weights_path.empty()) throw UsageError("--planner " + planner + " needs --weights FILE");
      WeightsMeta wmeta;
      net = read_weights_file(weights_path, &wmeta);
      weights_grid = wmeta.grid;
    } else {
      make_baseline_planner(planner, 0);  // rejects an unknown name before any work
    }
    p.validate("options");
    if (planner == "dqn") fp.validate("options");
    if (!o_start->count() && !o_starts->count()) throw UsageError("give --start ROW,COL or --starts N");
    if (o_starts->count() && starts < 1) throw UsageError("--starts: must be >= 1");

    // The field is read whole; each running episode keeps a few frames and its saved ones.
    const io::FieldShape shape = io::field_file_shape(field_path);
    const int t_shape = p.steps < 0 ? static_cast<int>(shape.steps) : p.steps;
    // smoother: see above
    const double saved = (p.save_every > 0 ? t_shape / p.save_every + 2.0 : 0.0) + 1.0 +  // + recon_final
                         (smoother ? t_shape / p.uncertainty_every + 2.0 : 0.0);        // + uncertainty maps
    const int n_episodes = o_starts->count() ? starts : 1;
    // The smoother's factor: m = 4 (T + 1) measurements, an m x m matrix, and as much again while
    // an uncertainty map is made.
    const double m_meas = 4.0 * (t_shape + 1.0);
    const double smoother_bytes = smoother ? 2.0 * m_meas * m_meas * 8.0 : 0.0;
    io::check_memory(shape.bytes() + std::min(threads, n_episodes) * ((saved + 6.0) * shape.frame_bytes() + smoother_bytes), limits.max_memory_gib,
                     field_path + " (" + std::to_string(shape.rows) + "x" + std::to_string(shape.cols) + ", " +
                         std::to_string(shape.steps + 1) + " frames)");
    io::check_output_size(out_path, n_episodes * saved * shape.frame_bytes(), limits.max_output_gib,
                          std::to_string(n_episodes) + " episode files of " + fmt_num(saved) + " frames");
    const io::FieldFile field = io::read_field_file(field_path);
    if (uses_net && !weights_grid.same_as(field.grid))
      throw InputError(weights_path + ": trained on a " + std::to_string(weights_grid.rows) + "x" +
                       std::to_string(weights_grid.cols) + " grid (dx " + fmt_num(weights_grid.dx) + "), " + field_path +
                       " is " + std::to_string(field.grid.rows) + "x" + std::to_string(field.grid.cols) + " (dx " +
                       fmt_num(field.grid.dx) + ")");
    std::vector<Cell> cells;
    if (o_start->count()) {
      double r = 0, c = 0;
      cli::parse_pair("--start", start_text, r, c);
      if (r != std::floor(r) || c != std::floor(c)) throw UsageError("--start: ROW,COL must be whole cells");
      cells.push_back(Cell{static_cast<int>(r), static_cast<int>(c)});
      check_start(field.grid, p.formation, cells[0], "--start " + start_text);
    } else {
      cells = random_starts(field.grid, p.formation, starts, seed);
    }
    if (p.steps > field.steps)
      throw ParameterError("--steps " + std::to_string(p.steps) + " exceeds the field file's " + std::to_string(field.steps));
    const int t_max = p.steps < 0 ? field.steps : p.steps;
    if (planner == "dqn") {
      if (fp.detector.window > t_max)
        throw ParameterError("--detector-window " + std::to_string(fp.detector.window) + " exceeds T_max " + std::to_string(t_max));
      if (fp.identify_steps > t_max)
        throw ParameterError("--identify-steps " + std::to_string(fp.identify_steps) + " exceeds T_max " + std::to_string(t_max));
      const int reach = std::max(field.grid.rows, field.grid.cols);
      if (fp.destination.distance_cells >= reach)
        throw ParameterError("--destination-distance " + std::to_string(fp.destination.distance_cells) +
                             " cells does not fit the " + std::to_string(field.grid.rows) + "x" +
                             std::to_string(field.grid.cols) + " grid");
    }
    // Fail on an unwritable destination before running anything.
    io::check_output_path(cells.size() == 1 ? out_path : numbered(out_path, 0));

    EpisodeMeta meta;
    meta.field_path = field_path;
    meta.field_name = field.name;
    meta.field_id = io::field_id(field);
    meta.field_params = field.params;
    meta.grid = field.grid;
    meta.ts = field.ts;
    for (int i = 0; i < argc; ++i) meta.options += (i ? " " : "") + std::string(argv[i]);

    const int n = static_cast<int>(cells.size());
    std::atomic<int> next{0}, done{0};
    std::mutex mu;
    std::string first_error;
    ExitCode first_code = ExitCode::ok;
    const auto t0 = std::chrono::steady_clock::now();
    auto worker = [&] {
      for (int i = next++; i < n; i = next++) {
        try {
          const std::uint64_t s = derive_seed(seed, static_cast<std::uint64_t>(i));
          std::unique_ptr<Planner> pl;
          if (planner == "dqn")
            pl = std::make_unique<FullPlanner>(std::make_unique<DqnOnlyPlanner>(net, !unmasked), fp, s, "dqn");
          else if (planner == "dqn-only")
            pl = std::make_unique<DqnOnlyPlanner>(net, !unmasked);
          else
            pl = make_baseline_planner(planner, s);
          const EpisodeRecord rec = run_episode(field, p, *pl, cells[static_cast<size_t>(i)], s);
          write_episode_file(n == 1 ? out_path : numbered(out_path, i), rec, p, meta);
          const int d = ++done;
          std::lock_guard<std::mutex> lock(mu);
          if (n > 1 && (d % 10 == 0 || d == n))
            spdlog::info("{}/{} episodes, {:.2f} s", d, n,
                         std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        } catch (const Error& e) {
          std::lock_guard<std::mutex> lock(mu);
          if (first_error.empty()) first_error = e.what(), first_code = e.code();
          next = n;
        }
      }
    };
    std::vector<std::thread> pool;
    for (int t = 0; t < std::min(threads, n); ++t) pool.emplace_back(worker);
    for (auto& t : pool) t.join();
    if (!first_error.empty()) throw Error(first_code, first_error);
    if (n == 1) spdlog::info("wrote {}", out_path);
    else spdlog::info("wrote {} ... {}", numbered(out_path, 0), numbered(out_path, n - 1));
    return 0;
  });
}

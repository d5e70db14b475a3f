#include "episode/episode.hpp"

#include <algorithm>
#include <cmath>

#include "common/errors.hpp"

namespace adfield {

RerunThresholds default_rerun(ReconMethod recon) {
  if (recon == ReconMethod::smoother) return RerunThresholds{0.0, 0.0};
  return RerunThresholds{};
}

void EpisodeParams::validate(const char* where) const {
  formation.validate(where);
  filter.validate(where);
  require_finite_nonnegative(where, "sigma", sigma);
  identifier.validate(where);
  require_at_least(where, "identify-after", identify_after, 1);
  require_at_least(where, "refine_every", refine_every, 1);
  require_at_least(where, "save-every", save_every, 0);
  estimators.validate(where);
  require_at_least(where, "identify-every", schedule.every, 1);
  require_at_least(where, "identify-window", schedule.window, 2);
  require_finite_nonnegative(where, "rerun-dv", rerun.dv);
  require_finite_nonnegative(where, "rerun-dtheta", rerun.dtheta);
  smoother.validate(where);
  require_at_least(where, "smoother-every", smoother_every, 1);
  require_finite_nonnegative(where, "prior-refit-growth", prior_refit_growth);
  if (!(prior_refit_data_growth > 1) || !std::isfinite(prior_refit_data_growth))
    throw ParameterError(where, "prior-refit-data-growth",
                         "must be a finite number > 1 (got " + fmt_num(prior_refit_data_growth) + ")");
  if (prior_refit_growth > 0 && prior_refit_growth <= 1)
    throw ParameterError(where, "prior-refit-growth",
                         "must be 0 (off) or > 1 (got " + fmt_num(prior_refit_growth) + ")");
  require_at_least(where, "marginal-every", marginal_every, 0);
  require_at_least(where, "marginal-every-first", marginal_every_first, 0);
  require_at_least(where, "marginal-confirm-after", marginal_confirm_after, 0);
  if ((v_estimator == Method::marginal || theta_estimator == Method::marginal) &&
      (recon != ReconMethod::smoother || marginal_every == 0))
    throw ParameterError(std::string(where) +
                         ": the marginal estimator (--estimator or --theta-estimator marginal) needs --recon smoother "
                         "and --marginal-every >= 1");
  require_at_least(where, "uncertainty-every", uncertainty_every, 1);
  require_finite_positive(where, "parameter-sd-scale", param_sd_scale);
  require_finite_nonnegative(where, "unidentified-v-sd", unidentified_v_sd);
  if (unidentified_memory != kDerivedMemory)
    require_finite_nonnegative(where, "unidentified-memory", unidentified_memory);
}

double EpisodeParams::unidentified_memory_steps(double dx, double ts) const {
  if (unidentified_memory != kDerivedMemory) return unidentified_memory;
  // The time a drift of one standard deviation takes to carry the plume one correlation length.
  return unidentified_v_sd > 0 ? smoother.length * dx / (unidentified_v_sd * ts) : 0.0;
}

const char* recon_method_name(ReconMethod m) { return m == ReconMethod::smoother ? "smoother" : "insert"; }

ReconMethod parse_recon_method(const std::string& what, const std::string& name) {
  if (name == "insert") return ReconMethod::insert;
  if (name == "smoother") return ReconMethod::smoother;
  throw UsageError(what + ": unknown reconstruction '" + name + "' (insert, smoother)");
}

const char* marginal_schedule_name(MarginalSchedule m) {
  switch (m) {
    case MarginalSchedule::off:
      return "off";
    case MarginalSchedule::always:
      return "always";
    default:
      return "unidentified";
  }
}

MarginalSchedule parse_marginal_schedule(const std::string& what, const std::string& name) {
  if (name == "off") return MarginalSchedule::off;
  if (name == "unidentified") return MarginalSchedule::unidentified;
  if (name == "always") return MarginalSchedule::always;
  throw UsageError(what + ": unknown schedule '" + name + "' (off, unidentified, always)");
}

const char* marginal_search_name(MarginalSearch m) { return m == MarginalSearch::simplex ? "simplex" : "newton"; }

MarginalSearch parse_marginal_search(const std::string& what, const std::string& name) {
  if (name == "newton") return MarginalSearch::newton;
  if (name == "simplex") return MarginalSearch::simplex;
  throw UsageError(what + ": unknown method '" + name + "' (newton, simplex)");
}

std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t index) {
  std::uint64_t x = seed + 0x9E3779B97F4A7C15ULL * (index + 1);
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

std::vector<Cell> random_starts(const Grid& grid, const FormationParams& f, int n, std::uint64_t seed) {
  const int h = f.h_cells;
  if (grid.rows < 2 * h + 1 || grid.cols < 2 * h + 1)
    throw ParameterError("--h: the formation (" + std::to_string(2 * h + 1) + " cells wide) does not fit the " +
                         std::to_string(grid.rows) + "x" + std::to_string(grid.cols) + " grid");
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> row(h, grid.rows - 1 - h), col(h, grid.cols - 1 - h);
  std::vector<Cell> out;
  for (int i = 0; i < n; ++i) {
    const int r = row(rng);
    out.push_back(Cell{r, col(rng)});
  }
  return out;
}

void check_start(const Grid& g, const FormationParams& f, Cell start, const std::string& what) {
  if (formation_inside(g, f, start)) return;
  const int h = f.h_cells;
  throw ParameterError(what + ": outside the domain or closer than h = " + std::to_string(h) +
                       " cells to the edge (valid rows " + std::to_string(h) + ".." + std::to_string(g.rows - 1 - h) +
                       ", cols " + std::to_string(h) + ".." + std::to_string(g.cols - 1 - h) + ")");
}

}  // namespace adfield

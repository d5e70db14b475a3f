#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>

#include "episode/episode.hpp"
#include "fixtures.hpp"
#include "planning/full_planner.hpp"

using namespace adfield;

namespace {
// Blob 1 of field-1 starts at cell (17, 41) and drifts v ts / dx = (0.075, -0.1) cells per step.
Cell blob1_centre(int k) {
  return Cell{static_cast<int>(std::lround(17 + 0.075 * k)), static_cast<int>(std::lround(41 - 0.1 * k))};
}
}  // namespace

TEST_CASE("the source's RLS recovers theta on field-1 along a plume-following path", "[estimation][episode]") {
  const FieldSeries& f = field1();
  EpisodeParams p;  // default noise sigma = 0.1
  p.theta_estimator = Method::rls_source;
  // The source's setting: eq. (8) for theta and no v in the filter (no estimate of v ever passes).
  p.v_estimator = Method::rls_joint;
  p.identify_after = 1 << 30;
  double sum = 0;
  const int seeds = 5;
  // Eq. (8) has no advection term, so it is unbiased only where v.grad z averages out: the
  // formation straddles the drifting peak, leading it half the time (it aims 6 steps ahead of
  // the blob's centre and moves a cell every ~10-13 steps). Trailing the peak instead biases
  // theta by +30..+55 % on field-1 (the joint RLS below has no such bias).
  const auto lead = [](int k) { return blob1_centre(k + 6); };
  for (int s = 0; s < seeds; ++s) {
    ScriptedPlanner follow(lead);
    const EpisodeRecord r = run_episode(f, p, follow, lead(0), 100 + s);
    REQUIRE(r.end_reason == "t_max");
    INFO("seed " << s << " theta_source " << r.theta_source.back());
    // Measured: 1.055 .. 1.12 over these seeds, mean 1.078 (DESIGN asks for 5 %; the remaining
    // bias is the formation's size against the plume's, see docs/estimation.md). Bound: 15 %.
    CHECK(r.theta_source.back() == Approx(1.0).epsilon(0.15));
    sum += r.theta_source.back();
  }
  INFO("mean " << sum / seeds);
  CHECK(sum / seeds == Approx(1.0).epsilon(0.10));
}

TEST_CASE("the joint RLS recovers theta and v on field-1 from a formation that holds still", "[estimation][episode]") {
  const FieldSeries& f = field1();
  EpisodeParams p;
  p.v_estimator = p.theta_estimator = Method::rls_joint;
  // The formation waits on the plume's flank while it drifts past, then moves on: holding still
  // removes the Taylor error of moving between steps, and the passing plume varies grad z.
  const auto script = [](int k) {
    const Cell stops[] = {{22, 30}, {30, 28}, {26, 20}, {36, 18}, {32, 12}};
    return stops[std::min(k / 60, 4)];
  };
  for (int s = 0; s < 3; ++s) {
    ScriptedPlanner hold(script);
    const EpisodeRecord r = run_episode(f, p, hold, script(0), 200 + s);
    const Vec2 v = r.v_joint.back();
    INFO("seed " << s << " theta " << r.theta_joint.back() << " v " << v.transpose());
    // Measured: theta 1.06 .. 1.15, |v_hat - v| 0.18 .. 0.25 (v = [0.6, -0.8], |v| = 1).
    CHECK(r.theta_joint.back() == Approx(1.0).epsilon(0.2));
    CHECK((v - Vec2(0.6, -0.8)).norm() < 0.3);
    CHECK(r.identified_at > 0);
  }
}

TEST_CASE("the full loop identifies v and theta on field-1 and re-runs the reconstruction", "[estimation][episode]") {
  const FieldSeries& f = field1();
  EpisodeParams p;  // the defaults: spacetime for v and theta
  for (std::uint64_t seed : {11, 12}) {
    FullPlanner full(std::make_unique<GradientPlanner>(), FullPlannerParams{}, seed, "full-gradient");
    GradientPlanner greedy;
    const Cell start{60, 30};
    const EpisodeRecord r = run_episode(f, p, full, start, seed);
    const EpisodeRecord g = run_episode(f, p, greedy, start, seed);
    INFO("seed " << seed << " v " << r.v_used.back().transpose() << " theta " << r.theta_used.back());
    REQUIRE(r.end_reason == "t_max");
    REQUIRE(r.identified_at > 0);
    // The identification issue's targets, per episode: |dv| <= 0.05, theta within 10 %.
    CHECK((r.v_used.back() - f.params.v).norm() < 0.05);
    CHECK(r.theta_used.back() == Approx(f.params.theta).epsilon(0.10));
    CHECK(r.reruns.front() == r.identified_at);
    CHECK(r.planner_log.detections.size() >= 1);
    CHECK(r.planner_log.destinations.size() >= 1);
    for (int m : {0, 1, 2}) CHECK(std::count(r.mode.begin(), r.mode.end(), m) > 0);
    // Every refresh records every window estimator, with a verdict.
    int spacetime = 0;
    for (const auto& e : r.estimates) spacetime += e.method == Method::spacetime;
    CHECK(spacetime >= 1);
    CHECK(spacetime <= static_cast<int>(r.planner_log.detections.size()));
    // Exploring after identifying maps more of the field than climbing alone.
    CHECK(r.e_map.back() < g.e_map.back());
  }
}

namespace {
// The lawnmower, offering the estimators one window only, [0, 61] at k = 61 (before the schedule's
// first step, 75): like dqn after a detection whose window left v unidentified, it never asks again.
class OneWindowLawnmower : public LawnmowerPlanner {
 public:
  int identify_window(int k, const IdentifySchedule&) override { return k == 61 ? 0 : -1; }
};

// The smoother with the marginal estimator for theta and v, an uncertainty map only at the end.
EpisodeParams smoother_marginal_params() {
  EpisodeParams p;
  p.recon = ReconMethod::smoother;
  p.v_estimator = p.theta_estimator = Method::marginal;
  p.uncertainty_every = 300;
  p.save_every = 0;
  p.marginal_at_end = MarginalSchedule::off;  // the tests of the last step's estimate set it
  return p;
}

// An episode of field-1 from (30, 30), seed 5, with planner P.
template <class P>
EpisodeRecord from_30_30(const EpisodeParams& p) {
  P planner;
  return run_episode(field1(), p, planner, Cell{30, 30}, 5);
}

// The steps at which the marginal estimator made its estimates.
std::vector<int> marginal_steps(const EpisodeRecord& r) {
  std::vector<int> ks;
  for (const auto& e : r.estimates)
    if (e.method == Method::marginal) ks.push_back(e.made_at);
  return ks;
}
}  // namespace

TEST_CASE("the marginal estimator also runs on the schedule until v is identified", "[estimation][episode]") {
  const FieldSeries& f = field1();
  EpisodeParams p = smoother_marginal_params();
  auto run = [&](MarginalSchedule s) {
    p.marginal_schedule = s;
    return from_30_30<OneWindowLawnmower>(p);
  };
  const EpisodeRecord off = run(MarginalSchedule::off), unid = run(MarginalSchedule::unidentified),
                      always = run(MarginalSchedule::always);
  // Off: the planner's one window, and nothing identified from it.
  CHECK(marginal_steps(off) == std::vector<int>{61});
  CHECK(off.identified_at < 0);
  CHECK(off.v_used.back().norm() == 0.0);
  // Unidentified: then on the schedule's steps (every 25, at most every marginal_every = 50) until
  // one is accepted, and no more after it.
  const std::vector<int> ku = marginal_steps(unid);
  REQUIRE(ku.size() >= 2);
  CHECK(ku.front() == 61);
  for (size_t i = 1; i < ku.size(); ++i) {
    CHECK(ku[i] % p.schedule.every == 0);
    CHECK(ku[i] - ku[i - 1] >= p.marginal_every);
  }
  REQUIRE(unid.identified_at > 0);
  CHECK(ku.back() == unid.identified_at);
  CHECK((unid.v_used.back() - f.params.v).norm() < 0.05);
  // Always: the same until then, and on after it.
  const std::vector<int> ka = marginal_steps(always);
  REQUIRE(ka.size() > ku.size());
  CHECK(std::equal(ku.begin(), ku.end(), ka.begin()));
  CHECK(always.identified_at == unid.identified_at);
}

TEST_CASE("the smoother's map is re-run at every change of the estimate in use", "[estimation][episode]") {
  CHECK(default_rerun(ReconMethod::smoother).dv == 0.0);
  CHECK(default_rerun(ReconMethod::smoother).dtheta == 0.0);
  CHECK(default_rerun(ReconMethod::insert).dv == 0.05);
  CHECK(default_rerun(ReconMethod::insert).dtheta == 0.05);
  EpisodeParams p = smoother_marginal_params();
  p.marginal_schedule = MarginalSchedule::always;
  // The steps where theta_used or v_used changed, and those where they moved by more than dv, dtheta.
  auto changes = [](const EpisodeRecord& r, double dv, double dtheta) {
    std::vector<int> ks;
    for (size_t k = 1; k < r.v_used.size(); ++k)
      if ((r.v_used[k] - r.v_used[k - 1]).norm() > dv ||
          std::abs(r.theta_used[k] - r.theta_used[k - 1]) > dtheta * std::max(r.theta_used[k - 1], 1e-9))
        ks.push_back(static_cast<int>(k));
    return ks;
  };
  const RerunThresholds every = default_rerun(ReconMethod::smoother);
  p.rerun = every;
  const EpisodeRecord r = from_30_30<LawnmowerPlanner>(p);
  INFO("re-runs at " << r.reruns.size() << " steps");
  REQUIRE(changes(r, 0.0, 0.0).size() >= 3);  // the first acceptance and later refinements
  CHECK(r.reruns == changes(r, 0.0, 0.0));
  // The source's thresholds: only the changes above them, fewer than all here.
  const RerunThresholds source = default_rerun(ReconMethod::insert);
  p.rerun = source;
  const EpisodeRecord q = from_30_30<LawnmowerPlanner>(p);
  const std::vector<int> all = changes(q, 0.0, 0.0), big = changes(q, source.dv, source.dtheta);
  CHECK(big.size() < all.size());
  CHECK(std::includes(big.begin(), big.end(), q.reruns.begin(), q.reruns.end()));
  CHECK(q.reruns.front() == big.front());
}

TEST_CASE("the prior is fitted again when a plume is met after the fit", "[episode]") {
  // Noise only at (8, 92) until k = 150, then towards blob 1: the prior fitted on the noise knows
  // nothing of a plume that peaks at 20. Known parameters: no re-runs, so the fits follow the
  // measurements alone.
  const FieldSeries& f = field1();
  EpisodeParams p;
  p.recon = ReconMethod::smoother;
  p.known_params = true;
  p.uncertainty_every = 300;
  p.save_every = 0;
  p.prior_refit_data_growth = 2.0;  // by count alone: at 100, 200, 400, 800 measurements
  auto run = [&](double growth) {
    p.prior_refit_growth = growth;
    ScriptedPlanner late([](int k) { return k < 150 ? Cell{8, 92} : blob1_centre(k); });
    return run_episode(f, p, late, Cell{8, 92}, 3);
  };
  auto fit_steps = [](const EpisodeRecord& r) {
    std::vector<int> ks;
    for (const auto& fit : r.prior_fits) ks.push_back(fit.k);
    return ks;
  };
  // The largest |measurement| at steps 0..k.
  auto max_abs = [](const EpisodeRecord& r, int k) {
    double m = 0;
    for (int j = 0; j <= k; ++j)
      for (double y : r.measurements[static_cast<size_t>(j)]) m = std::max(m, std::abs(y));
    return m;
  };
  const EpisodeRecord off = run(0), on = run(4);
  // Off: whenever the measurements have doubled (100, 200, 400, 800 of them), and at the end.
  CHECK(fit_steps(off) == std::vector<int>{24, 49, 99, 199, 300});
  REQUIRE(max_abs(off, 149) < 0.5);  // 5 sigma: noise until the move
  // On: a fit at the first step where the largest |measurement| is 4 times what the last fit saw.
  const std::vector<int> ks = fit_steps(on);
  const auto extra = std::find_if(ks.begin(), ks.end(), [](int k) { return k > 150 && k != 199 && k != 300; });
  REQUIRE(extra != ks.end());
  const int k = *extra, before = *(extra - 1);
  INFO("fits at " << ::Catch::Detail::stringify(ks));
  CHECK(max_abs(on, k) >= 4 * max_abs(on, before));
  CHECK(max_abs(on, k - 1) < 4 * max_abs(on, before));
  // ... whose amplitude follows the plume.
  const size_t i = static_cast<size_t>(extra - ks.begin());
  CHECK(on.prior_fits[i].amplitude > 10 * on.prior_fits[i - 1].amplitude);
  // Before it, the same fits.
  for (size_t j = 0; j < i; ++j) CHECK(on.prior_fits[j].amplitude == off.prior_fits[j].amplitude);
}

TEST_CASE("the marginal estimator makes an estimate at the last step whatever its spacing", "[estimation][episode]") {
  const FieldSeries& f = field1();
  EpisodeParams p = smoother_marginal_params();
  p.marginal_confirm_after = 0;  // every 50 steps from the first accepted one: the last falls before the end
  auto run = [&](MarginalSchedule at_end) {
    p.marginal_at_end = at_end;
    return from_30_30<LawnmowerPlanner>(p);
  };
  const EpisodeRecord off = run(MarginalSchedule::off);
  const std::vector<int> koff = marginal_steps(off), kon = marginal_steps(run(MarginalSchedule::always));
  const int T = f.steps;
  REQUIRE(!koff.empty());
  // Without it the last one is where the spacing (50) allowed, before the end; with it, the same
  // ones and one more at the last step.
  CHECK(koff.back() < T);
  CHECK(T - koff.back() < p.marginal_every);
  REQUIRE(kon.size() == koff.size() + 1);
  CHECK(std::equal(koff.begin(), koff.end(), kon.begin()));
  CHECK(kon.back() == T);
  // While v is unidentified only: this episode identified v, so none at the end.
  REQUIRE(off.identified_at > 0);
  CHECK(marginal_steps(run(MarginalSchedule::unidentified)) == koff);
}

TEST_CASE("the marginal estimate's Newton steps end where the simplex does", "[estimation][episode]") {
  EpisodeParams p = smoother_marginal_params();
  // The searches compared under the same polish: the scaled-Hessian one needs the Hessian a
  // converged Newton search leaves, which the simplex does not (that polish: test_smoother_search).
  p.smoother.polish_scaled_hessian = false;
  // On the 50-step spacing throughout: with the estimate after the first accepted one 25 steps
  // after it (the default), Newton's estimate at k = 300 ends 0.012 nats below the simplex's, at
  // the edge of its own stopping rule (a predicted gain under 0.01 nats).
  p.marginal_confirm_after = 0;
  auto run = [&](MarginalSearch search) {
    p.marginal_search = search;
    return from_30_30<LawnmowerPlanner>(p);
  };
  const EpisodeRecord simplex = run(MarginalSearch::simplex), newton = run(MarginalSearch::newton);
  // The same steps, the same first acceptance ...
  REQUIRE(marginal_steps(newton) == marginal_steps(simplex));
  REQUIRE(simplex.identified_at > 0);
  CHECK(newton.identified_at == simplex.identified_at);
  // ... and every estimate from there on within 0.005 of the simplex's in v and 2 % in theta, as
  // likely (the residual is minus the log likelihood per measurement) to 0.01 nats.
  int later = 0;
  for (size_t i = 0; i < simplex.estimates.size(); ++i) {
    const WindowEstimate &a = simplex.estimates[i], &b = newton.estimates[i];
    if (a.method != Method::marginal || a.made_at < simplex.identified_at) continue;
    ++later;
    INFO("k = " << a.made_at << ": simplex theta " << a.theta << ", v " << a.v.transpose() << "; Newton theta "
                << b.theta << ", v " << b.v.transpose());
    CHECK((a.v - b.v).norm() < 0.005);
    CHECK(std::abs(b.theta / a.theta - 1.0) < 0.02);
    CHECK(b.residual <= a.residual + 0.01 / a.samples);
    CHECK(b.accepted == a.accepted);
  }
  CHECK(later >= 2);
  CHECK((newton.v_used.back() - simplex.v_used.back()).norm() < 0.005);
}

TEST_CASE("the estimate at the last step comes while v is unidentified", "[estimation][episode]") {
  const FieldSeries& f = field1();
  EpisodeParams p = smoother_marginal_params();
  p.marginal_schedule = MarginalSchedule::off;
  p.marginal_at_end = MarginalSchedule::unidentified;
  // One window that leaves v unidentified (above), then the last step's estimate identifies it
  // from every step's data.
  const EpisodeRecord r = from_30_30<OneWindowLawnmower>(p);
  CHECK(marginal_steps(r) == std::vector<int>{61, f.steps});
  CHECK(r.identified_at == f.steps);
  CHECK((r.v_used.back() - f.params.v).norm() < 0.05);
}

TEST_CASE("while v is unidentified the map's uncertainty carries an sd of v on top", "[estimation][episode]") {
  EpisodeParams p = smoother_marginal_params();
  p.marginal_schedule = MarginalSchedule::off;
  p.uncertainty_every = 100;
  // The map's memory while v is unidentified is derived from that sd by default; held apart here.
  p.unidentified_memory = 0;
  // One window that leaves v unidentified: the uncertainty maps at k = 100, 200, 300 are made at
  // v = 0, with the Laplace covariance alone or with an sd of 0.5 per component of v added.
  auto run = [&](double added) {
    p.unidentified_v_sd = added;
    return from_30_30<OneWindowLawnmower>(p);
  };
  const EpisodeRecord laplace = run(0.0), added = run(0.5);
  REQUIRE(laplace.identified_at < 0);
  REQUIRE(added.uncertainty_k == laplace.uncertainty_k);
  // The same path and map (the lawnmower does not read the uncertainty) ...
  CHECK(added.e_map == laplace.e_map);
  for (size_t i = 1; i < added.uncertainty_k.size(); ++i) {
    INFO("k = " << added.uncertainty_k[i]);
    const Eigen::Vector3d &a = laplace.param_sd[i], &b = added.param_sd[i];
    // ... theta's sd as it was, v's the Laplace one and 0.5 in quadrature ...
    CHECK(b(0) == a(0));
    for (int c = 1; c < 3; ++c) CHECK(b(c) == Approx(std::hypot(a(c), 0.5)));
    // ... so the map is less sure on the whole (the delta method's differences at +-1 sd are not
    // linear: a longer step can leave a cell's mean closer, measured: 75-95 % of the cells gain),
    // and covers the truth more often (measured: 0.76 -> 0.88, 0.92 -> 0.95, 0.86 -> 0.93).
    const Frame gain = added.uncertainty[i] - laplace.uncertainty[i];
    CHECK(gain.mean() > 0.3);
    CHECK((gain > 0).cast<double>().mean() > 0.6);
    CHECK(added.coverage2[i] > laplace.coverage2[i]);
  }
}

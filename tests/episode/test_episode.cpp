#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdint>
#include <memory>

#include "common/errors.hpp"
#include "episode/episode.hpp"
#include "fixtures.hpp"
#include "planning/full_planner.hpp"

using namespace adfield;

namespace {
// The smoother with the marginal estimator and its re-runs, as episode-run's defaults have it.
EpisodeParams smoother_episode(int steps, int uncertainty_every) {
  EpisodeParams p;
  p.recon = ReconMethod::smoother;
  p.v_estimator = p.theta_estimator = Method::marginal;
  p.rerun = default_rerun(ReconMethod::smoother);
  p.steps = steps;
  p.uncertainty_every = uncertainty_every;
  return p;
}

// The marginal estimator's row made at step k.
WindowEstimate marginal_at(const EpisodeRecord& r, int k) {
  for (const WindowEstimate& e : r.estimates)
    if (e.method == Method::marginal && e.made_at == k) return e;
  FAIL("no marginal estimate at k = " << k);
  return WindowEstimate{};
}

// The largest e_M / sum|z| of the episode from step `from` on.
double worst_map(const EpisodeRecord& r, size_t from = 0) {
  double w = 0;
  for (size_t k = from; k < r.e_map.size(); ++k) w = std::max(w, r.e_map[k] / r.field_mass[k]);
  return w;
}

// Start i of seed 1 on f with planner, as episode-run --starts 30 --seed 1 draws and runs it.
EpisodeRecord start_of_30(const FieldSeries& f, const EpisodeParams& p, Planner& planner, int i) {
  const Cell start = random_starts(f.grid, p.formation, 30, 1)[static_cast<size_t>(i)];
  return run_episode(f, p, planner, start, derive_seed(1, static_cast<std::uint64_t>(i)));
}
}  // namespace

TEST_CASE("baseline planners keep the formation inside and are reproducible", "[episode]") {
  const FieldSeries& f = field1();
  EpisodeParams p;
  p.steps = 120;
  for (const std::string& name : baseline_planner_names()) {
    auto a = make_baseline_planner(name, 9), b = make_baseline_planner(name, 9);
    const EpisodeRecord ra = run_episode(f, p, *a, Cell{50, 50}, 9);
    const EpisodeRecord rb = run_episode(f, p, *b, Cell{50, 50}, 9);
    INFO(name);
    CHECK(ra.end_reason == "t_max");
    CHECK(ra.steps() == 121);
    CHECK(ra.e_map == rb.e_map);
    for (size_t k = 0; k < ra.centre.size(); ++k) {
      REQUIRE(formation_inside(f.grid, p.formation, ra.centre[k]));
      if (k > 0) {
        REQUIRE(std::abs(ra.centre[k].row - ra.centre[k - 1].row) <= 1);
        REQUIRE(std::abs(ra.centre[k].col - ra.centre[k - 1].col) <= 1);
      }
    }
  }
  CHECK_THROWS_AS(make_baseline_planner("dijkstra", 1), UsageError);
}

TEST_CASE("the lawnmower sweeps lanes one view-scope width apart", "[episode]") {
  const FieldSeries& f = field1();
  EpisodeParams p;
  LawnmowerPlanner lm;
  const EpisodeRecord r = run_episode(f, p, lm, Cell{5, 5}, 1);
  // From a corner it runs the first lane to the far edge, steps 11 rows, and comes back.
  CHECK(r.centre[89] == Cell{5, 94});
  CHECK(r.centre[100] == Cell{16, 94});
  CHECK(r.centre[189] == Cell{16, 5});
  CHECK(r.centre[200] == Cell{27, 5});
}

TEST_CASE("the oracle view scope with true parameters beats the estimate, which beats nothing", "[episode]") {
  const FieldSeries& f = field1();
  EpisodeParams est, oracle;
  est.known_params = oracle.known_params = true;
  oracle.view_scope = ViewScopeMode::oracle;
  auto a = make_baseline_planner("lawnmower", 1), b = make_baseline_planner("lawnmower", 1);
  const EpisodeRecord re = run_episode(f, est, *a, Cell{20, 20}, 3);
  const EpisodeRecord ro = run_episode(f, oracle, *b, Cell{20, 20}, 3);
  CHECK(ro.e_map.back() < re.e_map.back());
  CHECK(re.e_map.back() < re.field_mass.back());  // better than z_hat = 0
}

TEST_CASE("a start where the formation does not fit is rejected", "[episode]") {
  const FieldSeries& f = field1();
  EpisodeParams p;
  RandomPlanner pl(1);
  CHECK_THROWS_WITH(run_episode(f, p, pl, Cell{3, 50}, 1), Catch::Contains("closer than h = 5"));
  CHECK_THROWS_AS(run_episode(f, p, pl, Cell{-20, 50}, 1), ParameterError);
  p.steps = 400;
  CHECK_THROWS_WITH(run_episode(f, p, pl, Cell{50, 50}, 1), Catch::Contains("exceeds"));
}

TEST_CASE("random starts are reproducible and fit the formation", "[episode]") {
  const Grid g{100, 100, 0.8};
  const auto a = random_starts(g, FormationParams{5}, 30, 4), b = random_starts(g, FormationParams{5}, 30, 4);
  const auto c = random_starts(g, FormationParams{5}, 30, 5);
  CHECK(a.size() == 30);
  bool same = true, differ = false;
  for (size_t i = 0; i < a.size(); ++i) {
    same = same && a[i] == b[i];
    differ = differ || a[i] != c[i];
    CHECK(formation_inside(g, FormationParams{5}, a[i]));
  }
  CHECK(same);
  CHECK(differ);
}

TEST_CASE("the smoother's map is the empty one while its measurements favour no field", "[episode]") {
  // Held where field-1 is 0 (rows 46-56, cols 1-11: sensor noise only) the smoother's mean
  // would be a trace of the noise, a map worse than the empty one; moved onto the plume at
  // once, the data favour a field from the start. The mean itself (nonnegative_map off): max(mean,
  // 0) hides the trace's negative half, and this one's positive half then errs less than the
  // empty map does.
  const FieldSeries& f = field1();
  EpisodeParams p;
  p.recon = ReconMethod::smoother;
  p.nonnegative_map = false;
  p.steps = 30;
  auto run = [&](Cell at, bool empty_test) {
    EpisodeParams q = p;
    q.empty_test = empty_test;
    ScriptedPlanner hold([&](int) { return at; });
    return run_episode(f, q, hold, at, 5);
  };
  const EpisodeRecord with = run(Cell{51, 6}, true), without = run(Cell{51, 6}, false);
  // The solve at k = 0 favours no field, so the map is empty until the next solve at k = 10.
  REQUIRE_FALSE(with.empty_map_k.empty());
  REQUIRE(with.empty_map_k.front() == 0);
  CHECK(without.empty_map_k.empty());
  for (int k = 0; k < p.smoother_every; ++k) {
    INFO("k = " << k);
    CHECK(with.e_map[static_cast<size_t>(k)] == Approx(with.field_mass[static_cast<size_t>(k)]).epsilon(1e-12));
    CHECK(without.e_map[static_cast<size_t>(k)] > without.field_mass[static_cast<size_t>(k)]);
  }
  const EpisodeRecord plume = run(Cell{17, 41}, true);
  CHECK(plume.empty_map_k.empty());
  CHECK(plume.e_map.back() < plume.field_mass.back());
}

TEST_CASE("the smoother's prior is fitted again each time its measurements grow by the stated factor", "[episode]") {
  // Known parameters (no re-runs) and no refit on the largest measurement's growth: the fits come
  // from the count alone, the first at 100 measurements, then whenever it has grown g-fold (four
  // measurements a step), and at the last step.
  const FieldSeries& f = field1();
  EpisodeParams p;
  p.recon = ReconMethod::smoother;
  p.known_params = true;
  p.prior_refit_growth = 0;
  p.steps = 150;
  auto fits = [&](double g) {
    EpisodeParams q = p;
    q.prior_refit_data_growth = g;
    LawnmowerPlanner lm;
    return run_episode(f, q, lm, Cell{20, 20}, 2).prior_fits;
  };
  for (double g : {2.0, 1.2}) {
    INFO("growth " << g);
    const auto pf = fits(g);
    REQUIRE(pf.size() >= 2);
    CHECK(pf.front().measurements == 100);
    CHECK(pf.back().k == p.steps);
    for (size_t i = 1; i + 1 < pf.size(); ++i) {
      INFO("fit " << i << " at k = " << pf[i].k);
      CHECK(pf[i].measurements >= g * pf[i - 1].measurements);
      CHECK(pf[i].measurements < g * pf[i - 1].measurements + 4);
    }
  }
  CHECK(fits(1.2).size() > fits(2.0).size() + 2);
  EpisodeParams bad = p;
  bad.prior_refit_data_growth = 1.0;
  LawnmowerPlanner lm;
  CHECK_THROWS_AS(run_episode(f, bad, lm, Cell{20, 20}, 2), ParameterError);
}

TEST_CASE("the smoother's reported map is max(mean, 0): never farther from a concentration, the rest unchanged",
          "[episode]") {
  // Start 13 of seed 1 on field-1, the lawnmower (as episode-run --starts 30 draws it): between
  // k = 130 and 175 the mean extrapolates a negative lobe (-22 at k = 170) beside the plume.
  const FieldSeries& f = field1();
  EpisodeParams p = smoother_episode(180, 60);
  p.save_every = 10;
  auto run = [&](bool nonnegative) {
    EpisodeParams q = p;
    q.nonnegative_map = nonnegative;
    LawnmowerPlanner lm;
    return start_of_30(f, q, lm, 13);
  };
  const EpisodeRecord clipped = run(true), mean = run(false);
  // The trajectory, the estimates and the calibration are the Gaussian predictive's either way.
  CHECK(clipped.centre == mean.centre);
  CHECK(clipped.v_used == mean.v_used);
  CHECK(clipped.coverage2 == mean.coverage2);
  CHECK(clipped.nlpd == mean.nlpd);
  REQUIRE(clipped.saved_frames.size() == mean.saved_frames.size());
  double lowest = 0;
  for (size_t i = 0; i < mean.saved_frames.size(); ++i) {
    INFO("frame at k = " << mean.saved_k[i]);
    lowest = std::min(lowest, mean.saved_frames[i].minCoeff());
    CHECK((clipped.saved_frames[i] == mean.saved_frames[i].max(0.0)).all());
  }
  REQUIRE(lowest < -1.0);  // the case this test is about
  CHECK(clipped.final_frame.minCoeff() >= 0.0);
  bool lower = false;
  for (size_t k = 0; k < mean.e_map.size(); ++k) {
    INFO("k = " << k);
    CHECK(clipped.e_map[k] <= mean.e_map[k] + 1e-12 * mean.field_mass[k]);
    CHECK(clipped.rmse[k] <= mean.rmse[k] + 1e-12);
    lower = lower || clipped.e_map[k] < 0.9 * mean.e_map[k];
  }
  CHECK(lower);
}

TEST_CASE("the sd's amplitude floor widens what is reported and moves no path", "[episode]") {
  // Start 11 of seed 1 on field-1: the lawnmower's controller under the full planner's
  // uncertainty destination rule, whose two destination choices read the sd. At an uncertainty
  // step the fitted amplitude is below the floor of 4.5. Were the planner to read the floored sd,
  // this start's path would move (as those of starts 1, 3 and 9 do).
  const FieldSeries& f = field1();
  const EpisodeParams p = smoother_episode(120, 40);
  auto run = [&](double floor) {
    EpisodeParams q = p;
    q.smoother.sd_floor_fraction = floor;
    FullPlannerParams fp;
    fp.destination.rule = DestinationRule::uncertainty;
    fp.destination.distance_cells = default_destination_distance(fp.destination.rule);
    // The destination draws' own seed (with derive_seed(1, 11) the floor binds 1.26 times, not 1.34).
    FullPlanner planner(std::make_unique<LawnmowerPlanner>(), fp, derive_seed(1, 3), "full");
    return start_of_30(f, q, planner, 11);
  };
  const EpisodeRecord floored = run(0.45), fitted = run(0.0);
  REQUIRE_FALSE(fitted.planner_log.destinations.empty());  // the planner read the sd
  CHECK(floored.centre == fitted.centre);
  CHECK(floored.v_used == fitted.v_used);
  CHECK(floored.e_map == fitted.e_map);
  REQUIRE(floored.uncertainty.size() == fitted.uncertainty.size());
  double widest = 1;
  for (size_t i = 0; i < floored.uncertainty.size(); ++i) {
    INFO("k = " << floored.uncertainty_k[i]);
    CHECK((floored.uncertainty[i] >= fitted.uncertainty[i] - 1e-9).all());
    CHECK(floored.coverage2[i] >= fitted.coverage2[i]);
    widest = std::max(widest, (floored.uncertainty[i] / fitted.uncertainty[i].max(1e-12)).maxCoeff());
  }
  CHECK(widest > 1.25);  // the case this test is about: the floor binds (1.34 times at its widest)
}

TEST_CASE("while v is unidentified the map forgets, and from the identification on it is the map as before",
          "[episode]") {
  // Start 4 of seed 1 on field-1, the lawnmower: its prior fits never forget (lambda at its bound)
  // and, at v = 0, the map holds the plume where the robots saw it; at k = 80-84, before the first
  // estimate (k = 125), it is worse than the empty map (1.31). With the map's memory capped at 120
  // steps until then it is not; the path, the estimates and every map from the identification on
  // are the same.
  const FieldSeries& f = field1();
  const EpisodeParams p = smoother_episode(150, 50);
  auto run = [&](double memory) {
    EpisodeParams q = p;
    q.unidentified_memory = memory;
    LawnmowerPlanner lm;
    return start_of_30(f, q, lm, 4);
  };
  const EpisodeRecord capped = run(120.0), kept = run(0.0);
  CHECK(capped.centre == kept.centre);
  CHECK(capped.v_used == kept.v_used);
  REQUIRE(kept.identified_at > 84);
  REQUIRE(capped.identified_at == kept.identified_at);
  double worst_kept = 0, worst_capped = 0;
  for (int k = 0; k < kept.identified_at; ++k) {
    const size_t u = static_cast<size_t>(k);
    worst_kept = std::max(worst_kept, kept.e_map[u] / kept.field_mass[u]);
    worst_capped = std::max(worst_capped, capped.e_map[u] / capped.field_mass[u]);
  }
  CHECK(worst_kept > 1.0);  // the case this test is about
  CHECK(worst_capped < 1.0);
  for (size_t k = static_cast<size_t>(kept.identified_at); k < kept.e_map.size(); ++k) {
    INFO("k = " << k);
    CHECK(capped.e_map[k] == kept.e_map[k]);
  }
  CHECK((capped.final_frame == kept.final_frame).all());
}

TEST_CASE(
    "the map's memory while v is unidentified is by default the time a drift of its sd takes to move a "
    "plume one prior length",
    "[episode]") {
  EpisodeParams p;
  // The repository's fields: dx = 0.8, ts = 0.1; the prior length 14 cells, the drift's sd 0.5.
  CHECK(p.unidentified_memory_steps(0.8, 0.1) == Approx(224.0).epsilon(1e-12));
  p.smoother.length = 7;
  CHECK(p.unidentified_memory_steps(0.8, 0.1) == Approx(112.0).epsilon(1e-12));
  p.unidentified_v_sd = 1.0;
  CHECK(p.unidentified_memory_steps(0.8, 0.2) == Approx(28.0).epsilon(1e-12));
  p.unidentified_v_sd = 0;  // no drift to fear: no cap
  CHECK(p.unidentified_memory_steps(0.8, 0.1) == 0.0);
  p.unidentified_memory = 120;  // a number given is the cap
  CHECK(p.unidentified_memory_steps(0.8, 0.1) == 120.0);
  p.unidentified_memory = -5;
  CHECK_THROWS_AS(p.validate("test"), ParameterError);
}

TEST_CASE("a first marginal estimate on the drift's mirror image gives way to the better optimum", "[episode]") {
  // Start 29 of seed 1 on field-1, the lawnmower, the Newton search stepping past saddles: at
  // k = 75 (152 measurements in the fit subset) its search converges at v = (-0.52, -0.90), the
  // truth (0.6, -0.8) with its first component's sign flipped. Accepted first, it held the later
  // estimates, and the map is worse than the empty one from k = 110 on (4.5 at k = 174). The image
  // (0.52, -0.90) is already more likely than that optimum; the search from it ends at
  // (0.85, -0.75), 23 nats better, which is the candidate (not yet precise enough to be accepted).
  const FieldSeries& f = field1();
  EpisodeParams p = smoother_episode(180, 60);
  p.smoother.newton_saddle_free = true;
  auto run = [&](bool check) {
    EpisodeParams q = p;
    q.mirror_check = check;
    LawnmowerPlanner lm;
    return start_of_30(f, q, lm, 29);
  };
  const Vec2 truth(0.6, -0.8);
  const EpisodeRecord unchecked = run(false), checked = run(true);
  const WindowEstimate u = marginal_at(unchecked, 75), c = marginal_at(checked, 75);
  REQUIRE(u.accepted);  // the case this test is about
  REQUIRE(u.v.x() < -0.3);
  CHECK((u.v - truth).norm() > 1.0);
  CHECK(worst_map(unchecked) > 2.0);
  CHECK(c.v.x() > 0.3);
  CHECK((c.v - truth).norm() < 0.3);
  CHECK(worst_map(checked) < 1.0);
  CHECK((checked.v_used.back() - truth).norm() < 0.05);
}

TEST_CASE("the marginal estimate after the first accepted one comes sooner and corrects a rough first", "[episode]") {
  // Start 0 of seed 1 on test-field-1, the lawnmower: the first estimate accepted, at k = 125, has
  // theta 1.42 (truth 1.0). Left until the next one at k = 175, every solve with more data under
  // it made the map worse (0.38 at k = 140 to 0.72 at k = 165); the one 25 steps later has theta
  // 1.12, and the map improves instead.
  const FieldSeries& f = test_field1();
  EpisodeParams p = smoother_episode(180, 60);
  auto run = [&](int confirm_after) {
    EpisodeParams q = p;
    q.marginal_confirm_after = confirm_after;
    LawnmowerPlanner lm;
    return start_of_30(f, q, lm, 0);
  };
  auto marginal_steps = [](const EpisodeRecord& r) {
    std::vector<int> k;
    for (const WindowEstimate& e : r.estimates)
      if (e.method == Method::marginal) k.push_back(e.made_at);
    return k;
  };
  const EpisodeRecord before = run(0), now = run(25);
  const WindowEstimate first = marginal_at(before, 125);
  REQUIRE(first.accepted);  // the case this test is about
  REQUIRE(first.theta > 1.3);
  CHECK(marginal_steps(before) == std::vector<int>{75, 125, 175, 180});
  CHECK(marginal_steps(now) == std::vector<int>{75, 125, 150, 180});
  const WindowEstimate second = marginal_at(now, 150);
  CHECK(second.accepted);
  CHECK(std::abs(second.theta - 1.0) < std::abs(first.theta - 1.0) - 0.2);
  CHECK(worst_map(before, 135) > 0.6);
  CHECK(worst_map(now, 135) < 0.4);
}

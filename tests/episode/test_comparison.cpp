#include <catch2/catch.hpp>

#include <unistd.h>
#include <cmath>

#include "common/errors.hpp"
#include "episode/comparison.hpp"
#include "io/h5.hpp"

using namespace adfield;

namespace {

// An episode summary with a given final error curve and identification, as read from a file.
EpisodeSummary episode(const std::string& field, const std::string& planner, const std::string& recon,
                       std::vector<double> norm, double coverage = NAN, double ret = 1000) {
  EpisodeSummary e;
  e.field_name = field;
  e.planner = planner;
  e.recon = recon;
  e.e_map_norm = norm;
  e.e_map = norm;
  e.coverage2 = coverage;
  e.nlpd = std::isfinite(coverage) ? -1.0 : NAN;
  e.episode_return = ret;
  return e;
}

IdentScore ident(double v_err, double th_err, int first) {
  IdentScore s;
  s.identified = first >= 0;
  s.v_err = v_err;
  s.theta_err = th_err;
  s.first_k = first;
  return s;
}

size_t col(const char* name) {
  const auto& d = comparison_metrics();
  for (size_t c = 0; c < d.size(); ++c)
    if (std::string(d[c].name) == name) return c;
  FAIL("no metric " << name);
  return 0;
}

// 30 episodes of one row whose final errors are 0.1 + 0.01 i, with 27 of 30 identified within 0.05.
void fill(std::vector<EpisodeSummary>& eps, std::vector<IdentScore>& id, const std::string& planner, double shift) {
  for (int i = 0; i < 30; ++i) {
    const double fin = 0.1 + 0.01 * i + shift;
    eps.push_back(episode("field-1", planner, "smoother", {0.9, 1.2 - 0.5 * (i % 2), fin}, 0.90));
    id.push_back(ident(i < 27 ? 0.01 : 0.2, 0.02, 80 + i));
  }
}

// The dqn row of fill() and one insert lawnmower episode on field-2 that never identified.
std::vector<ComparisonRow> two_rows() {
  std::vector<EpisodeSummary> eps;
  std::vector<IdentScore> id;
  fill(eps, id, "dqn", 0);
  eps.push_back(episode("field-2", "lawnmower", "insert", {0.9, 0.8}));
  id.push_back(ident(0.3, 0.5, -1));
  return compare_episodes(eps, id);
}

}  // namespace

TEST_CASE("the comparison groups by field, planner and reconstruction with standard errors", "[episode]") {
  const auto rows = two_rows();
  REQUIRE(rows.size() == 2);
  const ComparisonRow& r = rows[0];
  CHECK(r.key() == "field-1 | dqn | smoother");
  CHECK(r.n == 30);
  // Mean 0.245 of 0.10..0.39, and sd/sqrt(n) in closed form: sd of an arithmetic sequence.
  CHECK(r.m[col("final_mean")].value == Approx(0.245));
  const double sd = 0.01 * std::sqrt(30.0 * 31.0 / 12.0);
  CHECK(r.m[col("final_mean")].se == Approx(sd / std::sqrt(30.0)).epsilon(1e-9));
  CHECK(r.m[col("final_median")].value == Approx(0.245));
  // The bootstrap SE of a median is of the order of the mean's (1.25x for a normal sample).
  CHECK(r.m[col("final_median")].se > 0.5 * r.m[col("final_mean")].se);
  CHECK(r.m[col("final_median")].se < 3.0 * r.m[col("final_mean")].se);
  // Half the episodes go above 1 at step 1.
  CHECK(r.m[col("above_empty")].value == Approx(0.5));
  CHECK(r.m[col("v_within")].value == Approx(0.9));
  const double p = 29.0 / 34.0;  // Agresti-Coull (27 + 2) / (30 + 4)
  CHECK(r.m[col("v_within")].se == Approx(std::sqrt(p * (1 - p) / 30)));
  CHECK(r.m[col("theta_within")].value == 1.0);
  CHECK(r.m[col("theta_within")].se > 0.03);  // never zero at a share of 1
  CHECK(r.m[col("first_k")].value == Approx(94.5));
  CHECK(r.m[col("coverage")].value == Approx(0.90));
  // The insert row has no uncertainty and no identification: undefined, not zero.
  const ComparisonRow& ins = rows[1];
  CHECK(ins.recon == "insert");
  CHECK(std::isnan(ins.m[col("coverage")].value));
  CHECK(std::isnan(ins.m[col("first_k")].value));
  CHECK(ins.m[col("v_within")].value == 0.0);
  // Markdown: a header, a rule and a line per row.
  const std::string md = comparison_markdown(rows);
  CHECK(std::count(md.begin(), md.end(), '\n') == 4);
  CHECK(md.find("| field-2 | lawnmower | insert | 1 |") != std::string::npos);
}

TEST_CASE("the map along the episode: rise above the running minimum, coverage by step, NLPD three ways", "[episode]") {
  // fill()'s curves {0.9, 1.2 or 0.7, final}: the mean is 0.9, 0.95, 0.245, so it climbs 0.05
  // above its running minimum at k = 1; one insert episode 0.9, 0.8 never climbs.
  const auto rows = two_rows();
  CHECK(rows[0].m[col("rise")].value == Approx(0.05));
  CHECK(rows[0].m[col("rise")].se > 0.0);
  CHECK(rows[1].m[col("rise")].value == 0.0);
  const EpisodeSummary a = episode("f", "p", "smoother", {0.9, 1.2, 0.3}),
                       b = episode("f", "p", "smoother", {1.1, 0.2});
  const std::vector<double> curve = mean_error_curve({&a, &b});
  REQUIRE(curve.size() == 3);
  CHECK(curve[1] == Approx(0.7));  // both episodes reached k = 1
  CHECK(curve[2] == Approx(0.3));  // only a reached k = 2
  const Rise r = rise_above_running_min({0.5, 0.4, 0.8, 0.3, 0.6});
  CHECK(r.rise == Approx(0.4));
  CHECK(r.k == 2);

  // Ten episodes with uncertainty maps at k = 100, 200, 299; one failed identification has an
  // NLPD of 1e10: the mean is ruined by it, the median and the 10 % trimmed mean are not.
  std::vector<EpisodeSummary> eps;
  std::vector<IdentScore> id;
  for (int i = 0; i < 10; ++i) {
    EpisodeSummary e = episode("field-1", "lawnmower", "smoother", {0.9, 0.5}, 0.8);
    e.uncertainty_k = {100, 200, 299};
    e.coverage2_k = {0.70 + 0.01 * i, 0.85, 0.8};
    e.nlpd = i == 9 ? 1e10 : -1.0 - 0.1 * i;
    eps.push_back(e);
    id.push_back(ident(0.01, 0.01, 60));
  }
  const ComparisonRow row = compare_episodes(eps, id).at(0);
  CHECK(row.m[col("coverage_100")].value == Approx(0.745));
  CHECK(row.m[col("coverage_200")].value == Approx(0.85));
  CHECK(row.m[col("coverage")].value == Approx(0.8));
  CHECK(row.m[col("nlpd_mean")].value > 1e8);
  CHECK(row.m[col("nlpd_median")].value == Approx(-1.35));
  CHECK(row.m[col("nlpd_trimmed")].value == Approx(-1.35));  // -1.7 .. -1.0, without -1.8 and 1e10
  CHECK(metric_value(row, "coverage_200") == Approx(0.85));
  CHECK(coverage_at(eps[0], 100) == Approx(0.70));
  CHECK(std::isnan(coverage_at(eps[0], 150)));
  CHECK(trimmed_mean({1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 1000}, 0.1) == Approx(6.0));
  CHECK(trimmed_mean({3, 1}, 0.5) == Approx(2.0));  // nothing left to average: the median
  CHECK(std::isnan(trimmed_mean({}, 0.1)));
}

TEST_CASE("the gate names every metric that got worse beyond its standard errors", "[episode]") {
  std::vector<EpisodeSummary> eps;
  std::vector<IdentScore> id;
  fill(eps, id, "dqn", 0);
  const auto ref = compare_episodes(eps, id);
  GateOptions opt;
  CHECK(gate(ref, ref, opt).empty());

  // Better everywhere: nothing to report.
  std::vector<EpisodeSummary> better;
  std::vector<IdentScore> bid;
  fill(better, bid, "dqn", -0.05);
  CHECK(gate(ref, compare_episodes(better, bid), opt).empty());

  // Within the allowance (3 x sqrt 2 x se of the mean 0.0160 = 0.068): not a regression.
  std::vector<EpisodeSummary> slightly;
  std::vector<IdentScore> sid;
  fill(slightly, sid, "dqn", 0.03);
  for (const auto& r : gate(ref, compare_episodes(slightly, sid), opt)) CHECK(r.metric != "final_mean");

  // Worse by 0.15 in every final error, and identification lost in 10 more episodes.
  std::vector<EpisodeSummary> worse;
  std::vector<IdentScore> wid;
  fill(worse, wid, "dqn", 0.15);
  for (int i = 0; i < 10; ++i) wid[static_cast<size_t>(i)].v_err = 0.5;
  const auto regs = gate(ref, compare_episodes(worse, wid), opt);
  std::vector<std::string> names;
  for (const auto& r : regs) names.push_back(r.metric);
  CHECK(std::find(names.begin(), names.end(), "final_mean") != names.end());
  CHECK(std::find(names.begin(), names.end(), "final_median") != names.end());
  CHECK(std::find(names.begin(), names.end(), "v_within") != names.end());
  CHECK(std::find(names.begin(), names.end(), "theta_within") == names.end());
  for (const auto& r : regs)
    if (r.metric == "final_mean") {
      CHECK(r.old_value == Approx(0.245));
      CHECK(r.new_value == Approx(0.395));
      CHECK(r.allowed == Approx(3 * std::sqrt(2.0) * ref[0].m[col("final_mean")].se));
      CHECK(describe(r).rfind("field-1 | dqn | smoother | final_mean: 0.245 -> 0.395, allowed change ", 0) == 0);
    }
  // A tighter tolerance catches the small shift too.
  opt.tolerance = 1;
  bool caught = false;
  for (const auto& r : gate(ref, compare_episodes(slightly, sid), opt)) caught |= r.metric == "final_mean";
  CHECK(caught);
  opt.tolerance = 0;
  CHECK_THROWS_AS(gate(ref, ref, opt), ParameterError);
}

TEST_CASE("coverage regresses when it moves away from the nominal 95 %, either way", "[episode]") {
  auto run = [](double coverage) {
    std::vector<EpisodeSummary> eps;
    std::vector<IdentScore> id;
    for (int i = 0; i < 30; ++i) {
      eps.push_back(episode("f", "dqn", "smoother", {0.5}, coverage + 0.001 * (i % 3)));
      id.push_back(ident(0.01, 0.01, 50));
    }
    return compare_episodes(eps, id);
  };
  const auto ref = run(0.955);
  auto has_coverage = [](const std::vector<Regression>& r) {
    return std::any_of(r.begin(), r.end(), [](const Regression& x) { return x.metric == "coverage"; });
  };
  CHECK_FALSE(has_coverage(gate(ref, run(0.957), {})));       // as near nominal, within the allowance
  CHECK(has_coverage(gate(ref, run(0.90), {})));              // overconfident
  CHECK(has_coverage(gate(ref, run(1.00), {})));              // too wide: as wrong the other way
  CHECK_FALSE(has_coverage(gate(run(0.85), run(0.95), {})));  // towards nominal is better
}

TEST_CASE("rows missing from either side are reported, not skipped", "[episode]") {
  std::vector<EpisodeSummary> eps;
  std::vector<IdentScore> id;
  fill(eps, id, "dqn", 0);
  fill(eps, id, "random", 0.3);
  const auto ref = compare_episodes(eps, id);
  const std::vector<ComparisonRow> only_dqn{ref[0]};
  CHECK(gate(ref, only_dqn, {}).empty());
  GateOptions all;
  all.require_all = true;
  const auto regs = gate(ref, only_dqn, all);
  REQUIRE(regs.size() == 1);
  CHECK(regs[0].key == "field-1 | random | smoother");
  CHECK(regs[0].kind == Regression::Kind::missing_row);
  CHECK(describe(regs[0]) == "field-1 | random | smoother: missing from this run");
  // A run row the reference does not know is an input error: the reference must be updated on purpose.
  CHECK_THROWS_AS(gate(only_dqn, ref, {}), InputError);
  // Another number of episodes is not the same experiment.
  std::vector<ComparisonRow> fewer{ref[0]};
  fewer[0].n = 29;
  const auto n_regs = gate(only_dqn, fewer, {});
  REQUIRE(n_regs.size() == 1);
  CHECK(describe(n_regs[0]) == "field-1 | dqn | smoother: 29 episodes, the reference has 30");
}

TEST_CASE("the comparison table round-trips through CSV and HDF5", "[episode]") {
  const auto rows = two_rows();
  const std::string dir = "/tmp/adfield-test-comparison-" + std::to_string(getpid());
  REQUIRE(std::system(("mkdir -p " + dir).c_str()) == 0);
  write_comparison_csv(dir + "/t.csv", rows);
  write_comparison_h5(dir + "/t.h5", rows, "test");
  for (const std::string name : {"t.csv", "t.h5"}) {
    const auto back = read_comparison(dir + "/" + name);
    INFO(name);
    REQUIRE(back.size() == rows.size());
    for (size_t i = 0; i < rows.size(); ++i) {
      CHECK(back[i].key() == rows[i].key());
      CHECK(back[i].n == rows[i].n);
      for (size_t c = 0; c < rows[i].m.size(); ++c) {
        if (std::isnan(rows[i].m[c].value)) {
          CHECK(std::isnan(back[i].m[c].value));
          continue;
        }
        CHECK(back[i].m[c].value == Approx(rows[i].m[c].value).epsilon(1e-5));  // CSV keeps 6 digits
        CHECK(back[i].m[c].se == Approx(rows[i].m[c].se).epsilon(1e-2));        // ... and 3 of the se
      }
    }
    // A table read back gates as its own reference.
    CHECK(gate(back, rows, {}).empty());
  }
  // A file that is not a table, and a truncated row, are input errors naming the file.
  io::write_text_atomic(dir + "/bad.csv", "field,planner\nx,y\n");
  CHECK_THROWS_AS(read_comparison(dir + "/bad.csv"), InputError);
  CHECK_THROWS_AS(read_comparison(dir + "/missing.csv"), InputError);
  std::system(("rm -rf " + dir).c_str());
}

TEST_CASE("a map at the empty map's error up to round-off is not worse than it", "[episode]") {
  // The empty map's own e_M / sum|z| comes out 1 + 3e-15 when the two sums run in different
  // orders; a map 0.1 % worse than the empty one is counted.
  std::vector<EpisodeSummary> eps{episode("field-1", "dqn", "smoother", {1.0 + 3e-15, 0.5}, 0.9),
                                  episode("field-1", "dqn", "smoother", {1.001, 0.5}, 0.9),
                                  episode("field-1", "dqn", "smoother", {1.0, 0.4}, 0.9)};
  std::vector<IdentScore> id{ident(0.01, 0.01, 50), ident(0.01, 0.01, 50), ident(0.01, 0.01, 50)};
  const auto rows = compare_episodes(eps, id);
  REQUIRE(rows.size() == 1);
  CHECK(rows[0].m[col("above_empty")].value == Approx(1.0 / 3.0));
}

#include <catch2/catch.hpp>

#include <sstream>

#include "episode/eval_report.hpp"

using namespace adfield;

namespace {

// An episode summary with a final error, the theta and v it used against the truth (1, (0.6, -0.8)).
EpisodeSummary episode(const std::string& planner, const std::string& recon, const std::string& tool, double fin,
                       double theta_used, Vec2 v_used) {
  EpisodeSummary e;
  e.path = planner + "-" + recon + ".h5";
  e.field_name = "field-1";
  e.planner = planner;
  e.recon = recon;
  e.tool = tool;
  e.steps = 2;
  e.start = Cell{3, 4};
  e.e_map = {10 * fin, 5 * fin, fin};
  e.e_map_norm = {1.0, 0.5, fin / 10};
  e.true_theta = 1.0;
  e.true_v = Vec2(0.6, -0.8);
  e.theta_used = theta_used;
  e.v_used = v_used;
  e.episode_return = 100;
  return e;
}

// The lines of text that start with prefix.
std::vector<std::string> lines_starting(const std::string& text, const std::string& prefix) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (line.rfind(prefix, 0) == 0) out.push_back(line);
  return out;
}

}  // namespace

TEST_CASE("recon-eval's report groups planners by reconstruction and simulator and averages within them",
          "[episode][report]") {
  std::vector<EpisodeSummary> eps{
      episode("dqn", "smoother", "episode-run", 1.0, 1.1, Vec2(0.6, -0.8)),
      episode("dqn", "smoother", "episode-run", 3.0, 0.8, Vec2(0.6, -0.5)),
      episode("dqn", "insert", "episode-run", 7.0, 1.0, Vec2(0.6, -0.8)),
      episode("dqn", "smoother", "diffdrive-sim", 5.0, 1.0, Vec2(0.2, -0.8)),
  };
  EpisodeScores scores;
  scores.ident.resize(eps.size());
  const PlannerGroups groups = group_by_planner(eps, scores);

  REQUIRE(groups.size() == 3);
  CHECK(planner_group(eps[2]) == "dqn/insert");
  CHECK(planner_group(eps[3]) == "dqn/hifi");
  const PlannerGroup& dqn = groups.at("dqn");
  CHECK(dqn.n == 2);
  CHECK(dqn.eps.size() == 2);
  CHECK(dqn.e == Approx(4.0));
  CHECK(dqn.te == Approx(0.1 + 0.2));
  CHECK(dqn.ve == Approx(0.3));

  const std::string table = planner_table(groups, false);
  const auto dqn_rows = lines_starting(table, "dqn ");
  REQUIRE(dqn_rows.size() == 1);
  // n, mean final e_M (1 + 3) / 2, mean e_M/sum|z| 0.2, mean theta error 0.15, mean v error 0.15.
  std::istringstream row(dqn_rows[0]);
  std::string name;
  int n = 0;
  double e = 0, en = 0, te = 0, ve = 0;
  row >> name >> n >> e >> en >> te >> ve;
  CHECK(n == 2);
  CHECK(e == Approx(2.0));
  CHECK(en == Approx(0.2));
  CHECK(te == Approx(0.15));
  CHECK(ve == Approx(0.15));
  CHECK(table.find("mean_forecast_err") == std::string::npos);
  CHECK(planner_table(groups, true).find("mean_forecast_err") != std::string::npos);
  CHECK(lines_starting(table, "dqn/insert ").size() == 1);
  CHECK(lines_starting(table, "dqn/hifi ").size() == 1);

  CHECK(mean_final_error(eps, false) == Approx((1.0 + 3.0 + 7.0 + 5.0) / 4));
  CHECK(mean_final_error(eps, true) == Approx(1.6 / 4));
}

TEST_CASE("recon-eval's report prints one row per episode and, on request, one per estimator", "[episode][report]") {
  std::vector<EpisodeSummary> eps{episode("lawnmower", "smoother", "episode-run", 2.0, 1.5, Vec2(0.6, -0.8))};
  EpisodeScores scores;
  scores.ident.resize(1);
  const PlannerGroups groups = group_by_planner(eps, scores);

  const std::string rows = episode_rows(eps);
  const auto row = lines_starting(rows, "lawnmower-smoother.h5");
  REQUIRE(row.size() == 1);
  CHECK(row[0].find("3,4") != std::string::npos);
  CHECK(row[0].find("[0.600,-0.800]") != std::string::npos);
  CHECK(row[0].find("0.5000") != std::string::npos);  // theta used 50 % off

  const std::string own = identification_tables(groups, false);
  CHECK(lines_starting(own, "lawnmower ").size() == 1);
  CHECK(lines_starting(own, "lawnmower / ").empty());
  const std::string every = identification_tables(groups, true);
  CHECK(lines_starting(every, "lawnmower / ").size() == static_cast<size_t>(kNumMethods));
  CHECK(lines_starting(calibration_table(groups), "lawnmower ").size() == 1);
}

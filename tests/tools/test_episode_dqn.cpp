// episode-run --planner dqn end to end with a hand-made network (no training needed, so the
// sanitizer build runs it too), and its bad inputs.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>

#include "episode/episode_file.hpp"
#include "io/h5.hpp"
#include "rejected.hpp"
#include "rl/mlp.hpp"
#include "run.hpp"

using namespace adfield;

namespace {
const std::string kConfigs = std::string(ADFIELD_SOURCE_DIR) + "/configs/";

// One linear layer whose action values are the gradient's component along each move: greedy
// ascent written as a Q network (stay scores 0).
std::string climbing_weights(const std::string& dir, const Grid& grid, int inputs = 3) {
  Mlp net;
  Eigen::MatrixXf w = Eigen::MatrixXf::Zero(9, inputs);
  for (int a = 1; a < 9; ++a) {
    const Cell d = action_delta(a);
    const double n = std::hypot(d.row, d.col);
    w(a, 1) = static_cast<float>(d.row / n);
    w(a, 2) = static_cast<float>(d.col / n);
  }
  net.weight.push_back(w);
  net.bias.push_back(Eigen::VectorXf::Zero(9));
  WeightsMeta meta;
  meta.preset = "hand-made";
  meta.grid = grid;
  const std::string path = dir + "/climb-" + std::to_string(grid.rows) + "-" + std::to_string(inputs) + ".h5";
  write_weights_file(path, net, meta, "test");
  return path;
}
}  // namespace

TEST_CASE("episode-run --planner dqn runs the full loop and records it", "[tools]") {
  const std::string d = fresh_dir("episode_dqn");
  const std::string f1 = d + "/field-1.h5";
  REQUIRE(run_tool("adfield-gen", "-q -c " + kConfigs + "field-1.toml --steps 200 -o " + f1).status == 0);
  const std::string w = climbing_weights(d, Grid{100, 100, 0.8});
  // --weights alone selects the full algorithm.
  const std::string cmd = "-q -f " + f1 + " --weights " + w + " --start 30,30 --seed 5 -o " + d + "/ep.h5";
  REQUIRE(run_tool("episode-run", cmd).status == 0);
  const EpisodeSummary s = read_episode_summary(d + "/ep.h5");
  CHECK(s.planner == "dqn");
  CHECK(s.recon == "smoother");  // the defaults: the smoother, its marginal estimator, the uncertainty rule
  CHECK(s.v_estimator == Method::marginal);
  REQUIRE(s.identified_at > 0);
  CHECK((s.v_used - s.true_v).norm() < 0.1);
  io::InFile in(d + "/ep.h5", kEpisodeSchema, kEpisodeSchemaVersion);
  std::vector<hsize_t> dims;
  const auto mode = in.read_ints("mode", dims, 1);
  CHECK(std::count(mode.begin(), mode.end(), 1) > 0);  // identification
  CHECK(std::count(mode.begin(), mode.end(), 2) > 0);  // transit
  CHECK(!in.read_ints("detections", dims, 1).empty());
  const auto off = in.read_ints("destination_offsets", dims, 1);
  CHECK(off.back() == static_cast<long long>(in.read_doubles("destination_weights", dims, 1).size()));
  CHECK(in.read_ints("ident_method", dims, 1).size() == in.read_doubles("ident_theta", dims, 1).size());
  // Same command, same bytes.
  REQUIRE(std::rename((d + "/ep.h5").c_str(), (d + "/first.h5").c_str()) == 0);
  REQUIRE(run_tool("episode-run", cmd).status == 0);
  CHECK(std::system(("cmp -s " + d + "/first.h5 " + d + "/ep.h5").c_str()) == 0);
  // The uncertainty rule's weights are scaled to the best candidate.
  {
    const auto w = in.read_doubles("destination_weights", dims, 1);
    CHECK(*std::max_element(w.begin(), w.end()) == 1.0);
  }
  // The source's destination rule is another choice: other destinations.
  REQUIRE(run_tool("episode-run", cmd + " --destination-rule source").status == 0);
  {
    io::InFile a(d + "/first.h5", kEpisodeSchema, kEpisodeSchemaVersion),
        b(d + "/ep.h5", kEpisodeSchema, kEpisodeSchemaVersion);
    CHECK(a.read_ints("destination_cells", dims) != b.read_ints("destination_cells", dims));
    // Each rule's default distance d from the centre where the destination was chosen: 55 cells
    // with the uncertainty rule, the source's 35 with its own.
    for (auto [file, want] : {std::pair<io::InFile*, double>{&a, 55.0}, {&b, 35.0}}) {
      const auto dk = file->read_ints("destination_k", dims, 1);
      const auto dc = file->read_ints("destination_cells", dims, 2);
      const auto centre = file->read_ints("centre_cells", dims, 2);
      REQUIRE(!dk.empty());
      for (size_t i = 0; i < dk.size(); ++i) {
        const size_t k = static_cast<size_t>(dk[i]);
        const double dist = std::hypot(double(dc[2 * i] - centre[2 * k]), double(dc[2 * i + 1] - centre[2 * k + 1]));
        INFO("destination " << i << " at k = " << k << ", " << dist << " cells away");
        CHECK(std::abs(dist - want) < 1.0);
      }
    }
  }
  REQUIRE(run_tool("episode-run", cmd).status == 0);
  // recon-eval: identification table, per-estimator table, and the forecast against a longer truth.
  const std::string longer = d + "/field-1-long.h5";
  REQUIRE(run_tool("adfield-gen", "-q -c " + kConfigs + "field-1.toml --steps 260 -o " + longer).status == 0);
  const RunResult r = run_tool("recon-eval", "-q " + d + "/ep.h5 --by-estimator --truth " + longer + " --horizon 50");
  INFO(r.stdout_text << r.stderr_text);
  REQUIRE(r.status == 0);
  CHECK(r.stdout_text.find("mean_forecast_err") != std::string::npos);
  CHECK(r.stdout_text.find("dqn / spacetime") != std::string::npos);
  const RunResult short_truth = run_tool("recon-eval", "-q " + d + "/ep.h5 --truth " + longer + " --horizon 100");
  CHECK(short_truth.status == 3);
  CHECK(short_truth.stderr_text.find("needs T + horizon = 300") != std::string::npos);
  const std::string other = d + "/field-2-long.h5";
  REQUIRE(run_tool("adfield-gen", "-q -c " + kConfigs + "field-2.toml --steps 260 -o " + other).status == 0);
  const RunResult wrong_truth = run_tool("recon-eval", "-q " + d + "/ep.h5 --truth " + other);
  CHECK(wrong_truth.status == 3);
  CHECK(wrong_truth.stderr_text.find("another grid, ts, theta or v") != std::string::npos);
}

TEST_CASE("episode-run --planner dqn rejects bad input with one line and no output", "[tools]") {
  const std::string d = fresh_dir("episode_dqn_bad");
  const std::string f1 = d + "/field-1.h5";
  REQUIRE(run_tool("adfield-gen", "-q -c " + kConfigs + "field-1.toml --steps 60 -o " + f1).status == 0);
  const std::string w = climbing_weights(d, Grid{100, 100, 0.8});
  const std::string small = climbing_weights(d, Grid{50, 50, 0.8});
  const std::string four = climbing_weights(d, Grid{100, 100, 0.8}, 4);
  const std::string base = "-f " + f1 + " --start 50,50 ";
  const BadInput cases[] = {
      {"episode-run", base + "--planner dqn", 2, "--planner dqn needs --weights"},
      {"episode-run", base + "--weights " + small, 3, "trained on a 50x50 grid"},
      {"episode-run", base + "--weights " + four, 3, "expected [*][3]"},
      {"episode-run", base + "--weights " + w + " --destination-distance 100", 4, "--destination-distance 100"},
      {"episode-run", base + "--weights " + w + " --detector-window 61", 4, "--detector-window 61 exceeds T_max 60"},
      {"episode-run", base + "--weights " + w + " --identify-steps 70", 4, "--identify-steps 70 exceeds T_max 60"},
      {"episode-run", base + "--weights " + w + " --estimator kalman", 2, "--estimator: unknown estimator 'kalman'"},
      {"episode-run", base + "--weights " + w + " --theta-estimator eq21", 2, "--theta-estimator: eq21"},
      {"episode-run", base + "--weights " + w + " --destination-rule nearest", 2, "--destination-rule"},
      {"episode-run", base + "--weights " + w + " --fit-degree 9", 4, "degree"},
  };
  for (const BadInput& c : cases) check_rejected(c, d + "/out.h5");
}

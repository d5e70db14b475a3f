#include <algorithm>
#include <catch2/catch.hpp>

#include "common/errors.hpp"
#include "rl/env.hpp"
#include "rl/mlp.hpp"

using namespace adfield;

namespace {
FieldSeries ramp_field(int rows, int cols, int steps) {
  FieldSeries f;
  f.name = "ramp";
  f.grid = Grid{rows, cols, 0.8};
  f.steps = steps;
  for (int k = 0; k <= steps; ++k)
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) f.z.push_back(1.0 + 0.1 * r + 0.01 * k);
  return f;
}
}  // namespace

TEST_CASE("the environment pays a * sum over the view scope, -R_max on leaving, +R_max at T_max", "[rl]") {
  const FieldSeries f = ramp_field(30, 30, 5);
  EnvParams p;
  p.sigma = 0.0;
  FormationEnv env({&f}, p, ObsScale{}, 3);
  const Obs o = env.reset();
  // The ramp's gradient along x is 0.1 per cell = 0.125 per length unit; exact without noise.
  CHECK(o[1] == Approx(0.125).epsilon(1e-5));
  CHECK(std::abs(o[2]) < 1e-5);
  const Cell c0 = env.centre();
  StepResult s = env.step(static_cast<int>(Action::stay));
  // Stay: 121 cells of 1 + 0.1 row + 0.01 k at k = 1.
  double sum = 0;
  for (int r = c0.row - 5; r <= c0.row + 5; ++r) sum += 11 * (1.0 + 0.1 * r + 0.01);
  CHECK(s.reward == Approx(0.01 * sum));
  CHECK_FALSE(s.done);
  for (int k = 2; k < 5; ++k) CHECK_FALSE(env.step(0).done);
  s = env.step(0);
  CHECK(s.done);
  CHECK(s.reward > 1000.0);
  // Walk up until the formation would leave (a field long enough not to end first).
  const FieldSeries longer = ramp_field(30, 30, 50);
  FormationEnv walk({&longer}, p, ObsScale{}, 3);
  walk.reset();
  StepResult last{};
  for (int i = 0; i < 40 && !last.done; ++i) last = walk.step(static_cast<int>(Action::up));
  CHECK(last.left);
  CHECK(last.reward == -1000.0);
}

TEST_CASE("training fields must share a grid", "[rl]") {
  const FieldSeries a = ramp_field(30, 30, 5), b = ramp_field(40, 30, 5);
  CHECK_THROWS_WITH(FormationEnv({&a, &b}, EnvParams{}, ObsScale{}, 1), Catch::Contains("different grids"));
}

TEST_CASE("the environment's generator state restores the same episodes", "[rl]") {
  const FieldSeries f = ramp_field(30, 30, 5);
  FormationEnv a({&f}, EnvParams{}, ObsScale{}, 9), b({&f}, EnvParams{}, ObsScale{}, 123);
  a.reset();
  b.set_rng_state(a.rng_state());
  const Obs oa = a.reset(), ob = b.reset();
  CHECK(oa == ob);
  CHECK(a.centre() == b.centre());
}

TEST_CASE("the plain forward pass matches a hand computation and round-trips through a file", "[rl]") {
  Mlp net;
  net.weight.push_back((Eigen::MatrixXf(2, 3) << 1, 0, -1, 0.5, 0.5, 0.5).finished());
  net.bias.push_back((Eigen::VectorXf(2) << 0.0f, -1.0f).finished());
  Eigen::MatrixXf w2 = Eigen::MatrixXf::Zero(9, 2);
  w2(4, 0) = 1.0f;
  w2(7, 1) = 2.0f;
  net.weight.push_back(w2);
  net.bias.push_back(Eigen::VectorXf::Zero(9));
  // h = relu([1*1 - 3, 0.5*(1+2+3) - 1]) = [0, 2]; q7 = 4 is the largest.
  const Eigen::VectorXf q = net.q({1.0f, 2.0f, 3.0f});
  CHECK(q(7) == Approx(4.0));
  CHECK(net.greedy({1.0f, 2.0f, 3.0f}) == 7);
  CHECK(net.greedy({3.0f, 0.0f, 0.0f}) == 4);  // h = [3, 0.5]: q4 = 3, q7 = 1
  const std::string path = "/tmp/adfield_test_weights.h5";
  WeightsMeta meta;
  meta.preset = "test";
  meta.grid = Grid{30, 40, 0.8};
  write_weights_file(path, net, meta, "test");
  WeightsMeta back;
  const Mlp r = read_weights_file(path, &back);
  CHECK(r.weight.size() == 2);
  CHECK((r.q({1.0f, 2.0f, 3.0f}) - q).cwiseAbs().maxCoeff() == 0.0f);
  CHECK(back.grid.cols == 40);
  // A network that does not end in 9 actions is rejected.
  Mlp bad = net;
  bad.weight.back() = Eigen::MatrixXf::Zero(5, 2);
  bad.bias.back() = Eigen::VectorXf::Zero(5);
  write_weights_file(path, bad, meta, "test");
  CHECK_THROWS_WITH(read_weights_file(path), Catch::Contains("expected 9 actions"));
}

TEST_CASE("shorter training episodes start at random frames and end after their steps", "[rl]") {
  const FieldSeries f = ramp_field(30, 30, 40);
  EnvParams p;
  p.sigma = 0.0;
  p.steps = 10;
  p.random_start_frame = true;
  p.r_max = 0.0;
  FormationEnv env({&f}, p, ObsScale{}, 7);
  std::vector<int> starts;
  for (int e = 0; e < 30; ++e) {
    env.reset();
    const int k0 = env.k();
    REQUIRE(k0 >= 0);
    REQUIRE(k0 <= 30);
    starts.push_back(k0);
    const Cell c = env.centre();
    const StepResult s = env.step(static_cast<int>(Action::stay));
    // The reward is the view sum of frame k0 + 1: the episode really runs on those frames.
    double sum = 0;
    for (int r = c.row - 5; r <= c.row + 5; ++r) sum += 11 * (1.0 + 0.1 * r + 0.01 * (k0 + 1));
    CHECK(s.reward == Approx(0.01 * sum));
    int n = 1;
    for (bool done = s.done; !done; ++n) done = env.step(static_cast<int>(Action::stay)).done;
    CHECK(n == 10);
  }
  std::sort(starts.begin(), starts.end());
  CHECK(starts.back() - starts.front() >= 15);  // spread over the window, not one frame
}

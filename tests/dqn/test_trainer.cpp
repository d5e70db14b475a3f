#include <algorithm>
#include <catch2/catch.hpp>
#include <fstream>

#include "common/errors.hpp"
#include "dqn/nstep.hpp"
#include "dqn/trainer.hpp"
#include "field/initial.hpp"
#include "field/solver.hpp"

using namespace adfield;

namespace {
FieldSeries small_field() {
  FieldSeries f;
  f.name = "small";
  f.grid = Grid{40, 40, 0.8};
  f.steps = 60;
  Frame z = gaussian_blobs(f.grid, {{20, 20, 20.0, 6, 8}});
  Solver s(f.grid, FieldParams{1.0, Vec2(0.3, 0.2)}, 0.1);
  for (int k = 0; k <= f.steps; ++k) {
    if (k > 0) s.step(z);
    f.z.insert(f.z.end(), z.data(), z.data() + z.size());
  }
  return f;
}
DqnConfig tiny() {
  DqnConfig c;
  c.total_steps = 3000;
  c.restarts = 1;
  c.hidden = {16, 16};
  c.learning_starts = 200;
  c.replay = 2000;
  c.target_sync = 250;
  c.seed = 5;
  return c;
}
std::string slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}
}  // namespace

TEST_CASE("the same seed gives the same weights file, with one learner lane or two", "[dqn]") {
  const FieldSeries f = small_field();
  std::atomic<bool> stop{false};
  for (const char* out : {"/tmp/adfield_test_dqn_a.h5", "/tmp/adfield_test_dqn_b.h5"}) {
    Trainer t(tiny(), EnvParams{}, {&f}, ObsScale{});
    REQUIRE(t.run(stop, 0, "", {}));
    CHECK(t.step() == 3000);
    CHECK(t.episodes() > 10);
    write_weights_file(out, t.export_mlp(), WeightsMeta{}, "test");
  }
  CHECK(slurp("/tmp/adfield_test_dqn_a.h5") == slurp("/tmp/adfield_test_dqn_b.h5"));
  {  // the learner's lanes never change the result
    DqnConfig one = tiny();
    one.threads = 1;
    Trainer t(one, EnvParams{}, {&f}, ObsScale{});
    REQUIRE(t.run(stop, 0, "", {}));
    write_weights_file("/tmp/adfield_test_dqn_d.h5", t.export_mlp(), WeightsMeta{}, "test");
    CHECK(tiny().threads == 2);
    CHECK(slurp("/tmp/adfield_test_dqn_a.h5") == slurp("/tmp/adfield_test_dqn_d.h5"));
  }
  DqnConfig other = tiny();
  other.seed = 6;
  Trainer t(other, EnvParams{}, {&f}, ObsScale{});
  REQUIRE(t.run(stop, 0, "", {}));
  write_weights_file("/tmp/adfield_test_dqn_c.h5", t.export_mlp(), WeightsMeta{}, "test");
  CHECK(slurp("/tmp/adfield_test_dqn_a.h5") != slurp("/tmp/adfield_test_dqn_c.h5"));
}

TEST_CASE("a resumed run continues the same schedule", "[dqn]") {
  const FieldSeries f = small_field();
  std::atomic<bool> stop{false};
  Trainer straight(tiny(), EnvParams{}, {&f}, ObsScale{});
  REQUIRE(straight.run(stop, 0, "", {}));
  // Stop after the first checkpoint (checked between episodes), then resume in a new trainer.
  const std::string ckpt = "/tmp/adfield_test_dqn_ckpt.h5";
  {
    Trainer first(tiny(), EnvParams{}, {&f}, ObsScale{});
    std::atomic<bool> halt{false};
    const bool done = first.run(halt, 1000, ckpt, [&](const TrainProgress& p) {
      if (p.step >= 1000) halt = true;
    });
    REQUIRE_FALSE(done);
    first.save_checkpoint(ckpt);
  }
  Trainer resumed(tiny(), EnvParams{}, {&f}, ObsScale{});
  resumed.load_checkpoint(ckpt);
  CHECK(resumed.step() >= 1000);
  REQUIRE(resumed.run(stop, 0, "", {}));
  const Mlp a = straight.export_mlp(), b = resumed.export_mlp();
  REQUIRE(a.weight.size() == b.weight.size());
  for (size_t l = 0; l < a.weight.size(); ++l) CHECK((a.weight[l] - b.weight[l]).cwiseAbs().maxCoeff() == 0.0f);
  CHECK(straight.log().episode_return == resumed.log().episode_return);
}

TEST_CASE("checkpoints of another configuration or corrupt ones are rejected", "[dqn]") {
  const FieldSeries f = small_field();
  const std::string ckpt = "/tmp/adfield_test_dqn_ckpt2.h5";
  Trainer t(tiny(), EnvParams{}, {&f}, ObsScale{});
  t.save_checkpoint(ckpt);
  DqnConfig other = tiny();
  other.lr = 1e-3;
  Trainer u(other, EnvParams{}, {&f}, ObsScale{});
  CHECK_THROWS_WITH(u.load_checkpoint(ckpt), Catch::Contains("different configuration"));
  EnvParams noisier;
  noisier.sigma = 0.2;
  Trainer w(tiny(), noisier, {&f}, ObsScale{});
  CHECK_THROWS_WITH(w.load_checkpoint(ckpt), Catch::Contains("different environment settings"));
  ObsScale wider;
  wider.scale[1] = 2.0f;
  Trainer x(tiny(), EnvParams{}, {&f}, wider);
  CHECK_THROWS_WITH(x.load_checkpoint(ckpt), Catch::Contains("different --obs-scale"));
  Trainer same(tiny(), EnvParams{}, {&f}, ObsScale{});
  CHECK_NOTHROW(same.load_checkpoint(ckpt));
  DqnConfig one_lane = tiny();  // the lane count never changes the results, so it may differ
  one_lane.threads = 1;
  Trainer lanes(one_lane, EnvParams{}, {&f}, ObsScale{});
  CHECK_NOTHROW(lanes.load_checkpoint(ckpt));
  std::ofstream("/tmp/adfield_test_dqn_junk.h5") << "junk";
  CHECK_THROWS_AS(u.load_checkpoint("/tmp/adfield_test_dqn_junk.h5"), InputError);
}

TEST_CASE("presets are the source's and the fast default", "[dqn]") {
  const DqnConfig th = DqnConfig::preset_named("thesis");
  CHECK(th.total_steps == 4000000);
  CHECK(th.lr == 1e-4);
  CHECK(th.batch == 64);
  CHECK(th.replay == 200000);
  CHECK(th.target_sync == 900);
  CHECK(th.eps_end == 0.0);
  CHECK(th.eps_fraction == 1.0);
  CHECK(th.loss == "mse");
  CHECK(th.hidden == std::vector<int>{512, 512, 512});
  CHECK_THROWS_AS(DqnConfig::preset_named("huge"), UsageError);
  DqnConfig bad;
  bad.gamma = 1.0;
  CHECK_THROWS_AS(bad.validate(), ParameterError);
}

TEST_CASE("n-step transitions sum discounted rewards and bootstrap with gamma^m, not after a terminal", "[dqn]") {
  struct T {
    float o;
    int a;
    double ret;
    float o2;
    double disc;
  };
  std::vector<T> got;
  const auto emit = [&](const Obs& o, int a, double ret, const Obs& o2, double d) {
    got.push_back(T{o[0], a, ret, o2[0], d});
  };
  const auto obs = [](float k) { return Obs{k, 0.f, 0.f}; };
  NStepBuffer b(3, 0.5);
  // Rewards 1, 2, 4, 8 from states 0..3; the episode times out after state 4 (bootstraps).
  for (int k = 0; k < 4; ++k) b.push(obs(float(k)), k, double(1 << k), obs(float(k + 1)), k == 3, false, emit);
  REQUIRE(got.size() == 4);
  CHECK(got[0].ret == Approx(1 + 0.5 * 2 + 0.25 * 4));  // three steps from state 0 to state 3
  CHECK(got[0].o2 == 3.f);
  CHECK(got[0].disc == Approx(0.125));
  CHECK(got[1].o == 1.f);  // the time-out flushes the rest, each with its own number of steps
  CHECK(got[1].ret == Approx(2 + 0.5 * 4 + 0.25 * 8));
  CHECK(got[1].disc == Approx(0.125));
  CHECK(got[2].ret == Approx(4 + 0.5 * 8));
  CHECK(got[2].disc == Approx(0.25));
  CHECK(got[3].ret == Approx(8));
  CHECK(got[3].disc == Approx(0.5));
  CHECK(got[3].o2 == 4.f);
  CHECK(b.empty());
  got.clear();
  // A terminal state after two steps: nothing bootstraps.
  b.push(obs(0), 0, 1.0, obs(1), false, false, emit);
  b.push(obs(1), 1, -10.0, obs(2), true, true, emit);
  REQUIRE(got.size() == 2);
  CHECK(got[0].ret == Approx(1 - 5.0));
  CHECK(got[0].disc == 0.0);
  CHECK(got[1].disc == 0.0);
  // n = 1 is the one-step target.
  got.clear();
  NStepBuffer one(1, 0.9);
  one.push(obs(0), 4, 2.0, obs(1), false, false, emit);
  REQUIRE(got.size() == 1);
  CHECK(got[0].ret == 2.0);
  CHECK(got[0].disc == Approx(0.9));
}

TEST_CASE("restarts keep the best evaluation over all members and resume across a member boundary", "[dqn]") {
  const FieldSeries f = small_field();
  std::atomic<bool> stop{false};
  DqnConfig c = tiny();
  c.total_steps = 1500;
  c.eval_every = 500;
  c.eval_episodes = 3;
  c.restarts = 3;
  Trainer straight(c, EnvParams{}, {&f}, ObsScale{});
  REQUIRE(straight.run(stop, 0, "", {}));
  CHECK(straight.step() == 4500);
  const TrainLog& L = straight.log();
  REQUIRE(L.eval_return.size() == 9);  // three per member
  CHECK(straight.best_eval_return() == *std::max_element(L.eval_return.begin(), L.eval_return.end()));
  // The members differ (their own seeds), so the restarts are not three copies of one run.
  size_t second = 0;
  while (second < L.episode_end_step.size() && L.episode_end_step[second] <= 1500) ++second;
  REQUIRE(second < L.episode_return.size());
  CHECK(L.episode_return[0] != L.episode_return[second]);
  write_weights_file("/tmp/adfield_test_dqn_r1.h5", straight.export_mlp(), WeightsMeta{}, "test");
  // Stopped after the first member's checkpoint, then resumed: the same weights.
  const std::string ckpt = "/tmp/adfield_test_dqn_rckpt.h5";
  {
    Trainer first(c, EnvParams{}, {&f}, ObsScale{});
    std::atomic<bool> stop_after{false};
    first.run(stop_after, 1700, ckpt, [&](const TrainProgress& p) {
      if (p.step >= 1700) stop_after = true;
    });
  }
  Trainer resumed(c, EnvParams{}, {&f}, ObsScale{});
  resumed.load_checkpoint(ckpt);
  CHECK(resumed.step() > 1500);
  CHECK(resumed.step() < 4500);
  REQUIRE(resumed.run(stop, 0, "", {}));
  write_weights_file("/tmp/adfield_test_dqn_r2.h5", resumed.export_mlp(), WeightsMeta{}, "test");
  CHECK(slurp("/tmp/adfield_test_dqn_r1.h5") == slurp("/tmp/adfield_test_dqn_r2.h5"));
}

TEST_CASE("masked evaluations deploy the network as dqn-only does: no evaluation episode leaves", "[dqn]") {
  const FieldSeries f = small_field();
  std::atomic<bool> stop{false};
  DqnConfig c = tiny();
  c.total_steps = 2000;
  c.eval_every = 500;
  c.eval_episodes = 5;
  for (const bool masked : {true, false}) {
    c.eval_masked = masked;
    Trainer t(c, EnvParams{}, {&f}, ObsScale{});
    REQUIRE(t.run(stop, 0, "", {}));
    const auto& r = t.log().eval_return;
    REQUIRE(r.size() == 4);
    // Every episode that reaches T_max earns +R_max (1000) and the field is non-negative.
    const double worst = *std::min_element(r.begin(), r.end());
    if (masked)
      CHECK(worst >= 1000.0);
    else
      CHECK(worst < 1000.0);  // this tiny network walks off the grid from some start
  }
}

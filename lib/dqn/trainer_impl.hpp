#pragma once
// Trainer::Impl, the training loop's state (dqn/trainer.hpp), shared by trainer.cpp (the loop) and
// trainer_files.cpp (checkpoints and the training log); not part of the interface.
#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "dqn/learner.hpp"
#include "dqn/nstep.hpp"
#include "dqn/trainer.hpp"
#include "rl/dqn_planner.hpp"

namespace adfield {

inline LearnerOptions learner_options(const DqnConfig& c) {
  LearnerOptions o;
  o.hidden = c.hidden;
  o.lr = c.lr;
  o.dropout = c.dropout;
  o.grad_clip = c.grad_clip;
  o.huber = c.loss == "huber";
  o.double_dqn = c.double_dqn;
  o.dueling = c.dueling;
  o.batch = c.batch;
  o.lanes = std::min(c.threads, 2);
  o.gemm = c.gemm == "aten" ? GemmBackend::aten : GemmBackend::onednn;
  return o;
}

struct Trainer::Impl {
  DqnConfig cfg;
  ObsScale scale;
  EnvParams env_params;
  std::vector<const FieldSeries*> fields;
  // The live restart ("member") of the run: its environment, learner and replay buffer.
  int member = 0;
  std::unique_ptr<FormationEnv> env;
  std::unique_ptr<QLearner> learner;
  std::vector<float> best;  // parameters of the best greedy evaluation, over all members
  double best_return = NAN;
  std::mt19937_64 rng;
  // Replay ring buffer.
  std::vector<float> obs, next;
  std::vector<long long> action;
  std::vector<float> reward, disc;  // disc: discount of the bootstrap, gamma^n or 0 (terminal)
  long long head = 0, size = 0;
  long long step = 0, episodes = 0, updates = 0;
  TrainLog log;
  // The sampled batch.
  std::vector<float> bs, bs2, br, bd;
  std::vector<long long> ba;

  Impl(const DqnConfig& c, const EnvParams& e, std::vector<const FieldSeries*> fields, const ObsScale& s)
      : cfg(validated(c)),
        scale(s),
        env_params(e),
        fields(std::move(fields)),
        env(std::make_unique<FormationEnv>(this->fields, e, s, c.seed)),
        learner(std::make_unique<QLearner>(learner_options(c), c.seed)),
        best(learner->online()),
        rng(c.seed ^ 0xA5A5A5A5ULL) {
    obs.assign(3 * static_cast<size_t>(cfg.replay), 0.f);
    next = obs;
    action.assign(static_cast<size_t>(cfg.replay), 0);
    reward.assign(static_cast<size_t>(cfg.replay), 0.f);
    disc = reward;
    const size_t B = static_cast<size_t>(cfg.batch);
    bs.assign(3 * B, 0.f);
    bs2 = bs;
    br.assign(B, 0.f);
    bd = br;
    ba.assign(B, 0);
  }

  /// Starts member k (when it is not the live one): fresh environment, learner, generator and
  /// replay buffer, all seeded from seed + k. The best network so far is kept.
  void enter_member(int k) {
    if (k == member) return;
    member = k;
    const std::uint64_t sk = cfg.seed + static_cast<std::uint64_t>(k);
    env = std::make_unique<FormationEnv>(fields, env_params, scale, sk);
    learner = std::make_unique<QLearner>(learner_options(cfg), sk);
    rng.seed(sk ^ 0xA5A5A5A5ULL);
    head = size = 0;
    nstep.clear();
  }
  /// Steps into the live member.
  long long local() const { return step - static_cast<long long>(member) * cfg.total_steps; }

  static const DqnConfig& validated(const DqnConfig& c) {
    c.validate();
    return c;
  }

  /// Mean return of the greedy policy over eval_episodes from the same starts every time (an
  /// environment of its own with a fixed seed), so evaluations compare. With eval_masked the
  /// policy is deployed as episode-run deploys it: greedy over the moves that keep the robots in.
  double evaluate() {
    EnvParams whole = env_params;  // evaluations run whole episodes from k = 0, as episode-run does
    whole.steps = -1;
    whole.random_start_frame = false;
    FormationEnv ev(fields, whole, scale, cfg.seed + 7919);
    double total = 0;
    for (int e = 0; e < cfg.eval_episodes; ++e) {
      Obs o = ev.reset();
      for (bool done = false; !done;) {
        const float x[3] = {static_cast<float>(o[0]), static_cast<float>(o[1]), static_cast<float>(o[2])};
        const int a = cfg.eval_masked  // as episode-run's dqn-only: greedy over the moves that stay inside
                          ? best_inside(learner->q_values(x, 1).data(), ev.grid(), env_params.formation, ev.centre())
                          : learner->greedy(x);
        const StepResult r = ev.step(a);
        total += r.reward;
        done = r.done;
        o = r.obs;
      }
    }
    return total / cfg.eval_episodes;
  }

  double epsilon() const {
    const double frac = std::min(1.0, double(local()) / (cfg.eps_fraction * double(cfg.total_steps)));
    return cfg.eps_start + frac * (cfg.eps_end - cfg.eps_start);
  }

  int act(const Obs& o) {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    if (u(rng) < epsilon()) return std::uniform_int_distribution<int>(0, kNumActions - 1)(rng);
    const float x[3] = {static_cast<float>(o[0]), static_cast<float>(o[1]), static_cast<float>(o[2])};
    return learner->greedy(x);
  }

  NStepBuffer nstep{cfg.n_step, cfg.gamma};

  /// One environment step into the n-step buffer, which stores what it completes.
  void record(const Obs& o, int a, const StepResult& sr) {
    const bool timeout = sr.done && !sr.left && cfg.timeout_bootstrap;
    const double r = timeout ? sr.reward - env_params.r_max : sr.reward;  // a time-out, not an end
    nstep.push(o, a, r, sr.obs, sr.done, sr.done && !timeout,
               [&](const Obs& so, int sa, double ret, const Obs& so2, double d) { store(so, sa, ret, so2, d); });
  }

  void store(const Obs& o, int a, double r, const Obs& o2, double discount) {
    const size_t i = static_cast<size_t>(head);
    for (int j = 0; j < 3; ++j) {
      obs[3 * i + j] = static_cast<float>(o[static_cast<size_t>(j)]);
      next[3 * i + j] = static_cast<float>(o2[static_cast<size_t>(j)]);
    }
    action[i] = a;
    reward[i] = static_cast<float>(r * cfg.reward_scale);
    disc[i] = static_cast<float>(discount);
    head = (head + 1) % cfg.replay;
    size = std::min<long long>(size + 1, cfg.replay);
  }

  double update() {
    std::uniform_int_distribution<long long> pick(0, size - 1);
    for (size_t b = 0; b < static_cast<size_t>(cfg.batch); ++b) {
      const size_t i = static_cast<size_t>(pick(rng));
      for (size_t j = 0; j < 3; ++j) {
        bs[3 * b + j] = obs[3 * i + j];
        bs2[3 * b + j] = next[3 * i + j];
      }
      ba[b] = action[i];
      br[b] = reward[i];
      bd[b] = disc[i];
    }
    ++updates;
    return learner->update(Batch{bs.data(), bs2.data(), ba.data(), br.data(), bd.data()});
  }
};

}  // namespace adfield

// dqn-train's training loop: epsilon-greedy interaction with the environment, the replay buffer,
// target syncs, greedy evaluations (checkpoints and the log: trainer_files.cpp). The learner (dqn/learner.hpp) owns the
// networks and the update. Everything random comes from seeded generators whose states are
// checkpointed, so a resumed run continues the same schedule.
#include "dqn/trainer.hpp"

#include <chrono>
#include <cmath>
#include <random>

#include "common/errors.hpp"
#include "dqn/trainer_impl.hpp"

extern "C" char* openblas_get_corename() __attribute__((weak));

namespace adfield {

Trainer::Trainer(const DqnConfig& cfg, const EnvParams& env, std::vector<const FieldSeries*> fields,
                 const ObsScale& scale)
    : impl_(std::make_unique<Impl>(cfg, env, std::move(fields), scale)) {}
Trainer::~Trainer() = default;

const TrainLog& Trainer::log() const { return impl_->log; }
long long Trainer::step() const { return impl_->step; }
long long Trainer::episodes() const { return impl_->episodes; }

double Trainer::mean_return(int n) const {
  const auto& r = impl_->log.episode_return;
  if (r.empty()) return 0.0;
  const size_t m = std::min(r.size(), static_cast<size_t>(n));
  double s = 0;
  for (size_t i = r.size() - m; i < r.size(); ++i) s += r[i];
  return s / double(m);
}

bool Trainer::run(const std::atomic<bool>& stop, long long checkpoint_every, const std::string& checkpoint_path,
                  const std::function<void(const TrainProgress&)>& progress) {
  Impl& m = *impl_;
  const auto t0 = std::chrono::steady_clock::now();
  const long long step0 = m.step, total = m.cfg.total_steps * m.cfg.restarts;
  long long next_checkpoint = checkpoint_every > 0 ? (m.step / checkpoint_every + 1) * checkpoint_every : -1;
  while (m.step < total) {
    if (stop) return false;
    m.enter_member(static_cast<int>(m.step / m.cfg.total_steps));
    const long long end = (m.member + 1LL) * m.cfg.total_steps;
    Obs o = m.env->reset();
    double ret = 0;
    bool done = false;
    while (!done && m.step < end) {
      const int a = m.act(o);
      const StepResult sr = m.env->step(a);
      m.record(o, a, sr);
      ret += sr.reward;
      done = sr.done;
      o = sr.obs;
      ++m.step;
      const long long k = m.local();
      if (k >= m.cfg.learning_starts && m.size >= m.cfg.batch && k % m.cfg.train_every == 0) {
        const double l = m.update();
        if (m.updates % 100 == 0) {
          m.log.loss_step.push_back(m.step);
          m.log.loss.push_back(l);
        }
      }
      if (k % m.cfg.target_sync == 0) m.learner->sync_target();
      if (m.cfg.eval_every > 0 && k % m.cfg.eval_every == 0) {
        const double r = m.evaluate();
        m.log.eval_step.push_back(m.step);
        m.log.eval_return.push_back(r);
        if (!(r <= m.best_return)) {  // also true for the first, NaN
          m.best_return = r;
          m.best = m.learner->online();
        }
      }
    }
    if (!done) {  // the member's step budget ended mid-episode: what is pending is dropped
      m.nstep.clear();
      continue;
    }
    ++m.episodes;
    m.log.episode_end_step.push_back(m.step);
    m.log.episode_return.push_back(ret);
    m.log.episode_eps.push_back(m.epsilon());
    if (next_checkpoint > 0 && m.step >= next_checkpoint && !checkpoint_path.empty()) {
      save_checkpoint(checkpoint_path);
      next_checkpoint = (m.step / checkpoint_every + 1) * checkpoint_every;
    }
    if (progress) {
      const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const double sps = el > 0 ? double(m.step - step0) / el : 0.0;
      progress(TrainProgress{m.step, total, m.episodes, sps, mean_return(20), m.epsilon(),
                             sps > 0 ? double(total - m.step) / sps : 0.0});
    }
  }
  return true;
}

double Trainer::best_eval_return() const { return impl_->best_return; }

Mlp Trainer::export_mlp() const {
  const Impl& m = *impl_;
  Mlp out;
  out.scale = m.scale;
  const bool use_best = m.cfg.eval_every > 0 && !std::isnan(m.best_return);
  const std::vector<float>& p = use_best ? m.best : m.learner->online();
  for (const auto& [W, b] : m.learner->plain_layers(p)) {
    const Eigen::Index rows = static_cast<Eigen::Index>(b.size()),
                       cols = static_cast<Eigen::Index>(W.size() / b.size());
    out.weight.push_back(
        Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(W.data(), rows, cols));
    out.bias.push_back(Eigen::Map<const Eigen::VectorXf>(b.data(), rows));
  }
  return out;
}

void Trainer::bench_updates(int n) {
  Impl& m = *impl_;
  std::normal_distribution<float> g(0.f, 1.f);
  while (m.size < m.cfg.batch) {
    const Obs o{g(m.rng), g(m.rng), g(m.rng)}, o2{g(m.rng), g(m.rng), g(m.rng)};
    m.store(o, static_cast<int>(m.rng() % kNumActions), g(m.rng), o2, m.cfg.gamma);
  }
  for (int i = 0; i < n; ++i) {
    const float x[3] = {g(m.rng), g(m.rng), g(m.rng)};
    m.learner->greedy(x);  // the action-selection forward of every step
    m.update();
  }
}

std::string blas_core() { return openblas_get_corename ? std::string(openblas_get_corename()) : std::string(); }

}  // namespace adfield

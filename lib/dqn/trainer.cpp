// dqn-train's training loop: epsilon-greedy interaction with the environment, the replay buffer,
// target syncs, greedy evaluations and checkpoints. The learner (dqn/learner.hpp) owns the
// networks and the update. Everything random comes from seeded generators whose states are
// checkpointed, so a resumed run continues the same schedule.
#include "dqn/trainer.hpp"

#include <cstdio>

#include <malloc.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <random>
#include <sstream>
#include <stdexcept>

#include "common/errors.hpp"
#include "dqn/learner.hpp"
#include "dqn/nstep.hpp"
#include "io/h5.hpp"
#include "rl/dqn_planner.hpp"

extern "C" char* openblas_get_corename() __attribute__((weak));

namespace adfield {

namespace {

LearnerOptions learner_options(const DqnConfig& c) {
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

// The training log's datasets, under names prefixed by prefix (checkpoints use "log_").
void write_log(H5::Group& g, const TrainLog& L, const std::string& prefix) {
  io::write_ints(g, prefix + "episode_end_step", L.episode_end_step.data(), {L.episode_end_step.size()}, "step");
  io::write_doubles(g, prefix + "episode_return", L.episode_return.data(), {L.episode_return.size()}, "reward");
  io::write_doubles(g, prefix + "episode_eps", L.episode_eps.data(), {L.episode_eps.size()}, "1");
  io::write_ints(g, prefix + "loss_step", L.loss_step.data(), {L.loss_step.size()}, "step");
  io::write_doubles(g, prefix + "loss", L.loss.data(), {L.loss.size()}, "scaled reward^2");
  io::write_ints(g, prefix + "eval_step", L.eval_step.data(), {L.eval_step.size()}, "step");
  io::write_doubles(g, prefix + "eval_return", L.eval_return.data(), {L.eval_return.size()}, "reward");
}

TrainLog read_log(const io::InFile& in, const std::string& prefix) {
  std::vector<hsize_t> dims;
  TrainLog L;
  L.episode_end_step = in.read_ints(prefix + "episode_end_step", dims, 1);
  L.episode_return = in.read_doubles(prefix + "episode_return", dims, 1);
  L.episode_eps = in.read_doubles(prefix + "episode_eps", dims, 1);
  L.loss_step = in.read_ints(prefix + "loss_step", dims, 1);
  L.loss = in.read_doubles(prefix + "loss", dims, 1);
  L.eval_step = in.read_ints(prefix + "eval_step", dims, 1);
  L.eval_return = in.read_doubles(prefix + "eval_return", dims, 1);
  return L;
}

}  // namespace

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

namespace {
/// What the training fields were, by content: name, grid, parameters and an FNV-1a hash of every
/// value, one line per field (a checkpoint resumes only on the same fields).
std::string fields_fingerprint(const std::vector<const FieldSeries*>& fields) {
  std::string out;
  for (const FieldSeries* f : fields) {
    std::uint64_t h = 1469598103934665603ULL;
    const auto* bytes = reinterpret_cast<const unsigned char*>(f->z.data());
    for (size_t i = 0; i < f->z.size() * sizeof(double); ++i) h = (h ^ bytes[i]) * 1099511628211ULL;
    char hex[17];
    std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
    out += f->name + " " + std::to_string(f->grid.rows) + "x" + std::to_string(f->grid.cols) + " steps " +
           std::to_string(f->steps) + " " + hex + "\n";
  }
  return out;
}
}  // namespace

void Trainer::save_checkpoint(const std::string& path) const {
  const Impl& m = *impl_;
  io::OutFile out(path, "adfield.checkpoint", 2, "dqn-train");
  H5::Group& root = out.root();
  io::set_attr(root, "config", m.cfg.to_toml());
  io::set_attr(root, "obs_scale", std::vector<double>(m.scale.scale.begin(), m.scale.scale.end()));
  io::set_attr(root, "environment", m.env_params.describe());
  io::set_attr(root, "fields", fields_fingerprint(m.fields));
  io::set_attr(root, "step", m.step);
  io::set_attr(root, "member", static_cast<long long>(m.member));
  io::set_attr(root, "episodes", m.episodes);
  io::set_attr(root, "updates", m.updates);
  io::set_attr(root, "replay_head", m.head);
  io::set_attr(root, "replay_size", m.size);
  std::ostringstream rs;
  rs << m.rng;
  io::set_attr(root, "trainer_rng", rs.str());
  io::set_attr(root, "env_rng", m.env->rng_state());
  const hsize_t P = m.best.size();
  io::write_floats(root, "net", m.learner->online().data(), {P}, "parameter (flat, docs/hdf5.md)");
  io::write_floats(root, "target", m.learner->target().data(), {P}, "parameter");
  io::write_floats(root, "best", m.best.data(), {P}, "parameter");
  io::write_floats(root, "adam_m", m.learner->adam_m().data(), {P}, "1");
  io::write_floats(root, "adam_v", m.learner->adam_v().data(), {P}, "1");
  io::set_attr(root, "adam_steps", m.learner->adam_steps());
  io::set_attr(root, "best_return", m.best_return);
  io::set_attr(root, "learner_rng", m.learner->rng_state());
  const hsize_t R = static_cast<hsize_t>(m.cfg.replay);
  io::write_floats(root, "replay_obs", m.obs.data(), {R, 3}, "scaled observation");
  io::write_floats(root, "replay_next", m.next.data(), {R, 3}, "scaled observation");
  io::write_ints(root, "replay_action", m.action.data(), {R}, "action");
  io::write_floats(root, "replay_reward", m.reward.data(), {R}, "scaled reward");
  io::write_floats(root, "replay_discount", m.disc.data(), {R}, "1");
  write_log(root, m.log, "log_");
  out.commit();
}

void Trainer::load_checkpoint(const std::string& path) {
  Impl& m = *impl_;
  io::InFile in(path, "adfield.checkpoint", 2);
  // Everything but the lane count, which never changes the results.
  const auto without_threads = [](std::string toml) {
    const auto at = toml.find("\nthreads = ");
    if (at != std::string::npos) toml.erase(at, toml.find('\n', at + 1) - at);
    return toml;
  };
  if (without_threads(in.attr_string("config")) != without_threads(m.cfg.to_toml()))
    throw InputError(path + ": checkpoint was made with a different configuration (preset, hyper-parameters or seed)");
  if (in.attr_doubles("obs_scale") != std::vector<double>(m.scale.scale.begin(), m.scale.scale.end()))
    throw InputError(path + ": checkpoint was made with a different --obs-scale");
  if (!in.has_attr("fields") || in.attr_string("fields") != fields_fingerprint(m.fields))
    throw InputError(path + ": checkpoint was made on other fields (or records none): resume with the same -f files");
  if (in.attr_string("environment") != m.env_params.describe())
    throw InputError(path + ": checkpoint was made with different environment settings (" +
                     in.attr_string("environment") + ")");
  m.step = in.attr_int("step");
  const long long member = in.attr_int("member");
  if (member < 0 || member >= m.cfg.restarts || m.step < member * m.cfg.total_steps ||
      m.step > (member + 1) * m.cfg.total_steps)
    throw InputError(path + ": corrupt checkpoint (member out of range)");
  m.enter_member(static_cast<int>(member));
  m.episodes = in.attr_int("episodes");
  m.updates = in.attr_int("updates");
  m.head = in.attr_int("replay_head");
  m.size = in.attr_int("replay_size");
  if (m.step < 0 || m.head < 0 || m.head >= m.cfg.replay || m.size < 0 || m.size > m.cfg.replay)
    throw InputError(path + ": corrupt checkpoint (counters out of range)");
  std::istringstream rs(in.attr_string("trainer_rng"));
  rs >> m.rng;
  if (!rs) throw InputError(path + ": corrupt checkpoint (trainer generator)");
  m.env->set_rng_state(in.attr_string("env_rng"));
  std::vector<hsize_t> dims;
  const std::vector<float> net = in.read_floats("net", dims, 1), target = in.read_floats("target", dims, 1),
                           best = in.read_floats("best", dims, 1), am = in.read_floats("adam_m", dims, 1),
                           av = in.read_floats("adam_v", dims, 1);
  try {
    m.learner->set_state(net, target, am, av, in.attr_int("adam_steps"));
    m.learner->set_rng_state(in.attr_string("learner_rng"));
  } catch (const std::invalid_argument& e) {
    throw InputError(path + ": corrupt checkpoint (" + e.what() + ")");
  }
  if (best.size() != m.best.size()) throw InputError(path + ": corrupt checkpoint (best network size)");
  m.best = best;
  m.best_return = in.attr_double("best_return");
  const auto o = in.read_floats("replay_obs", dims, 2), n = in.read_floats("replay_next", dims, 2);
  const auto r = in.read_floats("replay_reward", dims, 1), d = in.read_floats("replay_discount", dims, 1);
  const auto a = in.read_ints("replay_action", dims, 1);
  if (o.size() != m.obs.size() || n.size() != m.next.size() || r.size() != m.reward.size() ||
      d.size() != m.disc.size() || a.size() != m.action.size())
    throw InputError(path + ": corrupt checkpoint (replay buffer size)");
  m.obs = o;
  m.next = n;
  m.reward = r;
  m.disc = d;
  m.action = a;
  m.log = read_log(in, "log_");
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

void keep_freed_memory() {
  mallopt(M_MMAP_THRESHOLD, 256 * 1024 * 1024);
  mallopt(M_TRIM_THRESHOLD, 512 * 1024 * 1024);
}

void write_train_log(const std::string& path, const TrainLog& L, const DqnConfig& cfg, double seconds) {
  io::OutFile out(path, "adfield.trainlog", 1, "dqn-train");
  H5::Group& root = out.root();
  io::set_attr(root, "config", cfg.to_toml());
  io::set_attr(root, "train_seconds", seconds);
  write_log(root, L, "");
  out.commit();
}

}  // namespace adfield

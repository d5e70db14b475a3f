// The project's one LibTorch translation unit: network, replay, epsilon-greedy DQN updates,
// target sync, checkpoints. Everything random comes from seeded generators whose states are
// checkpointed, so a resumed run continues the same schedule.
#include "dqn/trainer.hpp"

#include <malloc.h>
#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <mutex>
#include <random>
#include <sstream>

#include "common/errors.hpp"
#include "io/h5.hpp"

// OpenBLAS's thread control, when libblas.so.3 is OpenBLAS (weak: absent with another BLAS).
extern "C" void openblas_set_num_threads(int) __attribute__((weak));

namespace adfield {

namespace {

// The GEMMs dominate an update; measured here (3-512-512-512-9, batch 64), giving the threads to
// OpenBLAS and running LibTorch's own intra-op pool single-threaded is fastest: 208 updates/s
// against 192 the other way round and 72 with both pools at 2 threads (they oversubscribe the
// two cores). OpenBLAS's GEMM is deterministic for a fixed thread count.
void set_threads(int n) {
  at::set_num_threads(1);
  if (openblas_set_num_threads) openblas_set_num_threads(n);
}

torch::nn::Sequential make_net(const DqnConfig& c) {
  torch::nn::Sequential net;
  int in = 3;
  for (int h : c.hidden) {
    net->push_back(torch::nn::Linear(in, h));
    net->push_back(torch::nn::ReLU());
    if (c.dropout > 0) net->push_back(torch::nn::Dropout(c.dropout));
    in = h;
  }
  net->push_back(torch::nn::Linear(in, kNumActions));
  return net;
}

template <typename T>
std::string to_bytes(const T& obj) {
  std::ostringstream s;
  torch::save(obj, s);
  return s.str();
}

template <typename T>
void from_bytes(T& obj, const std::string& bytes, const std::string& what, const std::string& path) {
  std::istringstream s(bytes);
  try {
    torch::load(obj, s);
  } catch (const c10::Error& e) {
    throw InputError(path + ": corrupt checkpoint (" + what + ")");
  }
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
  FormationEnv env;
  torch::nn::Sequential net, target, best;
  double best_return = NAN;
  std::unique_ptr<torch::optim::Adam> opt;
  std::mt19937_64 rng;
  // Replay ring buffer.
  std::vector<float> obs, next;
  std::vector<long long> action;
  std::vector<float> reward, done;
  long long head = 0, size = 0;
  long long step = 0, episodes = 0, updates = 0;
  TrainLog log;

  Impl(const DqnConfig& c, const EnvParams& e, std::vector<const FieldSeries*> fields, const ObsScale& s)
      : cfg(c), scale(s), env_params(e), fields(fields), env(std::move(fields), e, s, c.seed),
        rng(c.seed ^ 0xA5A5A5A5ULL) {
    cfg.validate();
    set_threads(cfg.threads);
    torch::manual_seed(cfg.seed);
    net = make_net(cfg);
    target = make_net(cfg);
    best = make_net(cfg);
    copy_params(net, target);
    opt = std::make_unique<torch::optim::Adam>(net->parameters(), torch::optim::AdamOptions(cfg.lr));
    obs.assign(3 * static_cast<size_t>(cfg.replay), 0.f);
    next = obs;
    action.assign(static_cast<size_t>(cfg.replay), 0);
    reward.assign(static_cast<size_t>(cfg.replay), 0.f);
    done = reward;
  }

  static void copy_params(const torch::nn::Sequential& from, torch::nn::Sequential& to) {
    torch::NoGradGuard ng;
    auto src = from->parameters();
    auto dst = to->parameters();
    for (size_t i = 0; i < src.size(); ++i) dst[i].copy_(src[i]);
  }

  /// Mean return of the greedy policy over eval_episodes from the same starts every time (an
  /// environment of its own with a fixed seed), so evaluations compare.
  double evaluate() {
    FormationEnv ev(fields, env_params, scale, cfg.seed + 7919);
    torch::NoGradGuard ng;
    net->eval();
    double total = 0;
    for (int e = 0; e < cfg.eval_episodes; ++e) {
      Obs o = ev.reset();
      for (bool done = false; !done;) {
        const torch::Tensor x = torch::tensor({o[0], o[1], o[2]}).reshape({1, 3});
        const StepResult r = ev.step(static_cast<int>(net->forward(x).argmax(1).item<int64_t>()));
        total += r.reward;
        done = r.done;
        o = r.obs;
      }
    }
    net->train();
    return total / cfg.eval_episodes;
  }

  double epsilon() const {
    const double frac = std::min(1.0, double(step) / (cfg.eps_fraction * double(cfg.total_steps)));
    return cfg.eps_start + frac * (cfg.eps_end - cfg.eps_start);
  }

  int act(const Obs& o) {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    if (u(rng) < epsilon()) return std::uniform_int_distribution<int>(0, kNumActions - 1)(rng);
    torch::NoGradGuard ng;
    net->eval();
    const torch::Tensor x = torch::tensor({o[0], o[1], o[2]}).reshape({1, 3});
    const int a = static_cast<int>(net->forward(x).argmax(1).item<int64_t>());
    net->train();
    return a;
  }

  void store(const Obs& o, int a, double r, const Obs& o2, bool d) {
    const size_t i = static_cast<size_t>(head);
    for (int j = 0; j < 3; ++j) {
      obs[3 * i + j] = o[static_cast<size_t>(j)];
      next[3 * i + j] = o2[static_cast<size_t>(j)];
    }
    action[i] = a;
    reward[i] = static_cast<float>(r * cfg.reward_scale);
    done[i] = d ? 1.f : 0.f;
    head = (head + 1) % cfg.replay;
    size = std::min<long long>(size + 1, cfg.replay);
  }

  double update() {
    const int B = cfg.batch;
    torch::Tensor s = torch::empty({B, 3}), s2 = torch::empty({B, 3}), r = torch::empty({B}), d = torch::empty({B});
    torch::Tensor a = torch::empty({B, 1}, torch::kLong);
    float *ps = s.data_ptr<float>(), *ps2 = s2.data_ptr<float>(), *pr = r.data_ptr<float>(), *pd = d.data_ptr<float>();
    int64_t* pa = a.data_ptr<int64_t>();
    std::uniform_int_distribution<long long> pick(0, size - 1);
    for (int b = 0; b < B; ++b) {
      const size_t i = static_cast<size_t>(pick(rng));
      for (int j = 0; j < 3; ++j) {
        ps[3 * b + j] = obs[3 * i + j];
        ps2[3 * b + j] = next[3 * i + j];
      }
      pa[b] = action[i];
      pr[b] = reward[i];
      pd[b] = done[i];
    }
    torch::Tensor y;
    {
      torch::NoGradGuard ng;
      torch::Tensor qn;
      if (cfg.double_dqn) {
        const torch::Tensor a2 = net->forward(s2).argmax(1, true);
        qn = target->forward(s2).gather(1, a2).squeeze(1);
      } else {
        qn = std::get<0>(target->forward(s2).max(1));
      }
      y = r + cfg.gamma * (1 - d) * qn;
    }
    const torch::Tensor q = net->forward(s).gather(1, a).squeeze(1);
    const torch::Tensor loss = cfg.loss == "huber" ? torch::smooth_l1_loss(q, y) : torch::mse_loss(q, y);
    opt->zero_grad();
    loss.backward();
    if (cfg.grad_clip > 0) torch::nn::utils::clip_grad_norm_(net->parameters(), cfg.grad_clip);
    opt->step();
    ++updates;
    return loss.item<double>();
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
  const long long step0 = m.step;
  long long next_checkpoint = checkpoint_every > 0 ? (m.step / checkpoint_every + 1) * checkpoint_every : -1;
  while (m.step < m.cfg.total_steps) {
    if (stop) return false;
    Obs o = m.env.reset();
    double ret = 0;
    bool done = false;
    while (!done && m.step < m.cfg.total_steps) {
      const int a = m.act(o);
      const StepResult sr = m.env.step(a);
      m.store(o, a, sr.reward, sr.obs, sr.done);
      ret += sr.reward;
      done = sr.done;
      o = sr.obs;
      ++m.step;
      if (m.step >= m.cfg.learning_starts && m.size >= m.cfg.batch && m.step % m.cfg.train_every == 0) {
        const double l = m.update();
        if (m.updates % 100 == 0) {
          m.log.loss_step.push_back(m.step);
          m.log.loss.push_back(l);
        }
      }
      if (m.step % m.cfg.target_sync == 0) Impl::copy_params(m.net, m.target);
      if (m.cfg.eval_every > 0 && m.step % m.cfg.eval_every == 0) {
        const double r = m.evaluate();
        m.log.eval_step.push_back(m.step);
        m.log.eval_return.push_back(r);
        if (!(r <= m.best_return)) {  // also true for the first, NaN
          m.best_return = r;
          Impl::copy_params(m.net, m.best);
        }
      }
    }
    if (!done) break;  // the step budget ended mid-episode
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
      progress(TrainProgress{m.step, m.cfg.total_steps, m.episodes, sps, mean_return(20), m.epsilon(),
                             sps > 0 ? double(m.cfg.total_steps - m.step) / sps : 0.0});
    }
  }
  return true;
}

void Trainer::save_checkpoint(const std::string& path) const {
  const Impl& m = *impl_;
  io::OutFile out(path, "adfield.checkpoint", 1, "dqn-train");
  H5::Group& root = out.root();
  io::set_attr(root, "config", m.cfg.to_toml());
  io::set_attr(root, "step", m.step);
  io::set_attr(root, "episodes", m.episodes);
  io::set_attr(root, "updates", m.updates);
  io::set_attr(root, "replay_head", m.head);
  io::set_attr(root, "replay_size", m.size);
  std::ostringstream rs;
  rs << m.rng;
  io::set_attr(root, "trainer_rng", rs.str());
  io::set_attr(root, "env_rng", m.env.rng_state());
  io::write_bytes(root, "net", to_bytes(m.net));
  io::write_bytes(root, "target", to_bytes(m.target));
  io::write_bytes(root, "best", to_bytes(m.best));
  io::set_attr(root, "best_return", m.best_return);
  io::write_bytes(root, "optimizer", to_bytes(*m.opt));
  {
    auto gen = at::detail::getDefaultCPUGenerator();
    std::lock_guard<std::mutex> lock(gen.mutex());
    const torch::Tensor st = gen.get_state();
    io::write_bytes(root, "torch_rng", std::string(static_cast<const char*>(st.data_ptr()), st.numel()));
  }
  const hsize_t R = static_cast<hsize_t>(m.cfg.replay);
  const std::vector<double> o(m.obs.begin(), m.obs.end()), n(m.next.begin(), m.next.end()),
      r(m.reward.begin(), m.reward.end()), d(m.done.begin(), m.done.end());
  io::write_doubles(root, "replay_obs", o.data(), {R, 3}, "scaled observation");
  io::write_doubles(root, "replay_next", n.data(), {R, 3}, "scaled observation");
  io::write_ints(root, "replay_action", m.action.data(), {R}, "action");
  io::write_doubles(root, "replay_reward", r.data(), {R}, "scaled reward");
  io::write_doubles(root, "replay_done", d.data(), {R}, "1");
  write_log(root, m.log, "log_");
  out.commit();
}

void Trainer::load_checkpoint(const std::string& path) {
  Impl& m = *impl_;
  io::InFile in(path, "adfield.checkpoint", 1);
  if (in.attr_string("config") != m.cfg.to_toml())
    throw InputError(path + ": checkpoint was made with a different configuration (preset, hyper-parameters or seed)");
  m.step = in.attr_int("step");
  m.episodes = in.attr_int("episodes");
  m.updates = in.attr_int("updates");
  m.head = in.attr_int("replay_head");
  m.size = in.attr_int("replay_size");
  if (m.step < 0 || m.head < 0 || m.head >= m.cfg.replay || m.size < 0 || m.size > m.cfg.replay)
    throw InputError(path + ": corrupt checkpoint (counters out of range)");
  std::istringstream rs(in.attr_string("trainer_rng"));
  rs >> m.rng;
  if (!rs) throw InputError(path + ": corrupt checkpoint (trainer generator)");
  m.env.set_rng_state(in.attr_string("env_rng"));
  from_bytes(m.net, in.read_bytes("net"), "network", path);
  from_bytes(m.target, in.read_bytes("target"), "target network", path);
  from_bytes(m.best, in.read_bytes("best"), "best network", path);
  m.best_return = in.attr_double("best_return");
  // The optimizer must refer to the loaded parameters: rebuild it, then load its state.
  m.opt = std::make_unique<torch::optim::Adam>(m.net->parameters(), torch::optim::AdamOptions(m.cfg.lr));
  from_bytes(*m.opt, in.read_bytes("optimizer"), "optimizer", path);
  {
    const std::string st = in.read_bytes("torch_rng");
    auto gen = at::detail::getDefaultCPUGenerator();
    std::lock_guard<std::mutex> lock(gen.mutex());
    torch::Tensor t = torch::empty({static_cast<long long>(st.size())}, torch::kUInt8);
    std::memcpy(t.data_ptr(), st.data(), st.size());
    try {
      gen.set_state(t);
    } catch (const c10::Error&) {
      throw InputError(path + ": corrupt checkpoint (torch generator)");
    }
  }
  std::vector<hsize_t> dims;
  const auto o = in.read_doubles("replay_obs", dims, 2), n = in.read_doubles("replay_next", dims, 2);
  const auto r = in.read_doubles("replay_reward", dims, 1), d = in.read_doubles("replay_done", dims, 1);
  const auto a = in.read_ints("replay_action", dims, 1);
  if (o.size() != m.obs.size() || n.size() != m.next.size() || r.size() != m.reward.size() || a.size() != m.action.size())
    throw InputError(path + ": corrupt checkpoint (replay buffer size)");
  m.obs.assign(o.begin(), o.end());
  m.next.assign(n.begin(), n.end());
  m.reward.assign(r.begin(), r.end());
  m.done.assign(d.begin(), d.end());
  m.action = a;
  m.log = read_log(in, "log_");
}

double Trainer::best_eval_return() const { return impl_->best_return; }

Mlp Trainer::export_mlp() const {
  Mlp out;
  out.scale = impl_->scale;
  const bool use_best = impl_->cfg.eval_every > 0 && !std::isnan(impl_->best_return);
  for (const auto& mod : (use_best ? impl_->best : impl_->net)->modules(false)) {
    if (auto* lin = mod->as<torch::nn::Linear>()) {
      const torch::Tensor w = lin->weight.detach().contiguous(), b = lin->bias.detach().contiguous();
      out.weight.push_back(Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
          w.data_ptr<float>(), w.size(0), w.size(1)));
      out.bias.push_back(Eigen::Map<const Eigen::VectorXf>(b.data_ptr<float>(), b.size(0)));
    }
  }
  return out;
}

void Trainer::bench_updates(int n) {
  Impl& m = *impl_;
  std::normal_distribution<float> g(0.f, 1.f);
  while (m.size < m.cfg.batch) {
    const Obs o{g(m.rng), g(m.rng), g(m.rng)}, o2{g(m.rng), g(m.rng), g(m.rng)};
    m.store(o, static_cast<int>(m.rng() % kNumActions), g(m.rng), o2, false);
  }
  for (int i = 0; i < n; ++i) {
    m.act(Obs{g(m.rng), g(m.rng), g(m.rng)});
    m.update();
  }
}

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

// dqn-train's files: checkpoints (every state of the loop, to resume the same schedule) and the
// training log (dqn/trainer.hpp).
#include <cstdio>
#include <string>
#include <vector>

#include "common/errors.hpp"
#include "dqn/trainer_impl.hpp"
#include "io/h5.hpp"

namespace adfield {

namespace {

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

void write_train_log(const std::string& path, const TrainLog& L, const DqnConfig& cfg, double seconds) {
  io::OutFile out(path, "adfield.trainlog", 1, "dqn-train");
  H5::Group& root = out.root();
  io::set_attr(root, "config", cfg.to_toml());
  io::set_attr(root, "train_seconds", seconds);
  write_log(root, L, "");
  out.commit();
}

}  // namespace adfield

#include "dqn/config.hpp"

#include <sstream>

#include "common/errors.hpp"

namespace adfield {

DqnConfig DqnConfig::preset_named(const std::string& name) {
  DqnConfig c;
  if (name == "fast") return c;
  if (name == "thesis") {
    // The source's stated hyper-parameters; dropout rate and update frequency are not stated
    // there, so: an update every step and dropout 0.1.
    c.preset = "thesis";
    c.total_steps = 4000000;
    c.restarts = 1;
    c.lr = 1e-4;
    c.gamma = 0.99;
    c.n_step = 1;
    c.batch = 64;
    c.replay = 200000;
    c.target_sync = 900;
    c.eps_start = 1.0;
    c.eps_end = 0.0;
    c.eps_fraction = 1.0;
    c.loss = "mse";
    c.double_dqn = false;
    c.dueling = false;
    c.train_every = 1;
    c.learning_starts = 64;
    c.hidden = {512, 512, 512};
    c.dropout = 0.1;
    c.reward_scale = 1.0;
    c.grad_clip = 0.0;
    c.timeout_bootstrap = false;  // the source: T_max ends the episode like any terminal state
    c.eval_every = 0;             // the source keeps the final network
    return c;
  }
  throw UsageError("--preset: unknown preset '" + name + "' (known: fast, thesis)");
}

void DqnConfig::validate() const {
  // Messages name the command-line option of each setting (the config keys are the same names).
  const auto bad = [](const std::string& m) { throw ParameterError(m); };
  if (total_steps < 1) bad("--steps: must be >= 1 (got " + std::to_string(total_steps) + ")");
  if (restarts < 1 || restarts > 1000) bad("--restarts: must be in 1..1000");
  require_finite_positive("--lr", "the learning rate", lr);
  if (!(gamma >= 0.0 && gamma < 1.0)) bad("--gamma: must be in [0, 1)");
  if (batch < 1 || replay < batch) bad("--batch: must be >= 1 and --replay >= --batch");
  if (n_step < 1 || n_step > 100) bad("--n-step: must be in 1..100");
  if (target_sync < 1) bad("--target-sync: must be >= 1 (got " + std::to_string(target_sync) + ")");
  if (train_every < 1) bad("--train-every: must be >= 1 (got " + std::to_string(train_every) + ")");
  if (learning_starts < 0) bad("learning_starts must be >= 0 (got " + std::to_string(learning_starts) + ")");
  if (!(eps_start >= 0 && eps_start <= 1 && eps_end >= 0 && eps_end <= 1))
    bad("--eps-end: must be in [0, 1] (got " + fmt_num(eps_end) + ")");
  if (!(eps_fraction > 0 && eps_fraction <= 1)) bad("--eps-fraction: must be in (0, 1]");
  if (loss != "mse" && loss != "huber") bad("--loss: must be mse or huber (got '" + loss + "')");
  if (hidden.empty()) bad("--hidden: needs at least one hidden layer");
  for (int h : hidden)
    if (h < 1 || h > 65536) bad("--hidden: widths must be in 1..65536");
  if (!(dropout >= 0 && dropout < 1)) bad("--dropout: must be in [0, 1)");
  require_finite_positive("--reward-scale", "the reward scale", reward_scale);
  require_finite_nonnegative("--grad-clip", "the gradient norm bound", grad_clip);
  if (threads < 1 || threads > 2) bad("--threads: must be 1 or 2 (got " + std::to_string(threads) + ")");
  if (gemm != "onednn" && gemm != "aten") bad("--gemm: must be onednn or aten (got '" + gemm + "')");
  if (eval_every < 0) bad("--eval-every: must be >= 0 (got " + std::to_string(eval_every) + ")");
  if (eval_episodes < 1) bad("--eval-episodes: must be >= 1 (got " + std::to_string(eval_episodes) + ")");
}

std::string DqnConfig::to_toml() const {
  std::ostringstream s;
  s.precision(17);
  s << "preset = \"" << preset << "\"\n"
    << "total_steps = " << total_steps << "\nrestarts = " << restarts << "\nlr = " << lr << "\ngamma = " << gamma
    << "\nn_step = " << n_step << "\nbatch = " << batch << "\nreplay = " << replay << "\ntarget_sync = " << target_sync
    << "\neps_start = " << eps_start << "\neps_end = " << eps_end << "\neps_fraction = " << eps_fraction
    << "\nloss = \"" << loss << "\""
    << "\ndouble_dqn = " << (double_dqn ? "true" : "false") << "\ndueling = " << (dueling ? "true" : "false")
    << "\ntrain_every = " << train_every << "\nlearning_starts = " << learning_starts << "\nhidden = [";
  for (size_t i = 0; i < hidden.size(); ++i) s << (i ? ", " : "") << hidden[i];
  s << "]\ndropout = " << dropout << "\nreward_scale = " << reward_scale << "\ngrad_clip = " << grad_clip
    << "\ntimeout_bootstrap = " << (timeout_bootstrap ? "true" : "false") << "\neval_every = " << eval_every
    << "\neval_episodes = " << eval_episodes << "\neval_masked = " << (eval_masked ? "true" : "false")
    << "\nthreads = " << threads << "\ngemm = \"" << gemm << "\""
    << "\nseed = " << seed << "\n";
  return s.str();
}

}  // namespace adfield

// The DQN learner (learner.hpp): the online and target networks on flat float buffers, one
// update a call (forward, loss, backward, Adam), its pieces spread over two lanes. Layout of the
// flat parameter arrays: for each layer l, its weight [out][in] row-major, then its bias [out];
// gradients and Adam moments use the same layout. The pieces it composes have files of their
// own: lanes.hpp (the two lanes), xoshiro.hpp (dropout and initial weights), adam.hpp (the
// optimiser), kernels.hpp (GEMM dispatch and epilogues).
#include "dqn/learner.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "dqn/adam.hpp"
#include "dqn/kernels.hpp"
#include "dqn/lanes.hpp"
#include "dqn/xoshiro.hpp"

namespace adfield {

// Two lanes (LearnerOptions::lanes): the online forward on one and the target forward on the
// other; backward, each layer's input gradient on one and its weight gradient on the other, with
// the previous layer's Adam step (halved) beside them when there is no clipping. Which lane runs
// a piece never changes what it computes, so the result is the same with one lane or two.
struct QLearner::Impl {
  LearnerOptions o;
  std::vector<int> dims;
  int L;  // linear layers
  std::vector<std::size_t> woff, boff;
  std::size_t P = 0;
  std::vector<float> p, tp, g, m, v;
  long long t = 0;
  Xoshiro rng;
  std::uint32_t drop_below = 0;  // a 16-bit draw below this drops the unit
  float keep_scale = 1.0f;
  Lanes lanes;

  int B, R;                                    // batch; rows of the online forward (2B with double DQN: s, then s2)
  std::vector<float> x;                        // [R][3]
  std::vector<float> x2;                       // [B][3], the target's input
  std::vector<std::vector<float>> act, tact;   // layer outputs: online [R][w], target [B][w]
  std::vector<std::vector<float>> dz;          // dL/d(pre-activation) [B][w]
  std::vector<std::vector<float>> mult, drop;  // hidden layers [B][w]: d(out)/d(pre-activation); dropout factor
  std::vector<std::uint16_t> bits;
  std::atomic<bool> masks_ready{false};
  std::vector<float> qon, qtg, qev, dq;  // dueling: Q of the online, target, evaluation forwards; dL/dQ
  std::vector<float> ex;                 // evaluation forward
  std::vector<std::vector<float>> eact;
  int eval_rows = 0;
  double grad_norm = 0;
  AdamStep step;

  Impl(const LearnerOptions& opt, std::uint64_t seed) : o(opt), rng(seed), lanes(opt.lanes >= 2) {
    single_threaded_gemms();
    dims.push_back(3);
    for (int h : o.hidden) dims.push_back(h);
    dims.push_back(o.dueling ? 10 : 9);
    L = static_cast<int>(dims.size()) - 1;
    for (int l = 0; l < L; ++l) {
      woff.push_back(P);
      P += static_cast<std::size_t>(dims[l + 1]) * dims[l];
      boff.push_back(P);
      P += static_cast<std::size_t>(dims[l + 1]);
    }
    p.assign(P, 0.f);
    for (int l = 0; l < L; ++l) {  // as nn.Linear: U(-1/sqrt(fan_in), 1/sqrt(fan_in))
      const float bound = 1.0f / std::sqrt(static_cast<float>(dims[l]));
      for (std::size_t i = woff[l]; i < boff[l] + dims[l + 1]; ++i) p[i] = bound * rng.symmetric();
    }
    tp = p;
    g.assign(P, 0.f);
    m.assign(P, 0.f);
    v.assign(P, 0.f);
    drop_below = static_cast<std::uint32_t>(std::lround(o.dropout * 65536.0));
    keep_scale = static_cast<float>(1.0 / (1.0 - o.dropout));
    B = o.batch;
    R = o.double_dqn ? 2 * B : B;
    if (o.dueling) {
      qon.assign(static_cast<std::size_t>(R) * 9, 0.f);
      qtg.assign(static_cast<std::size_t>(B) * 9, 0.f);
      dq.assign(static_cast<std::size_t>(B) * 9, 0.f);
    }
    x.assign(static_cast<std::size_t>(R) * 3, 0.f);
    x2.assign(static_cast<std::size_t>(B) * 3, 0.f);
    for (int l = 0; l < L; ++l) {
      const std::size_t w = static_cast<std::size_t>(dims[l + 1]);
      act.emplace_back(static_cast<std::size_t>(R) * w);
      tact.emplace_back(static_cast<std::size_t>(B) * w);
      dz.emplace_back(static_cast<std::size_t>(B) * w);
      if (l + 1 < L) {
        mult.emplace_back(static_cast<std::size_t>(B) * w);
        drop.emplace_back(static_cast<std::size_t>(B) * w, 1.0f);
      }
    }
  }

  const float* Wp(const std::vector<float>& q, int l) const { return q.data() + woff[l]; }

  // out[n][w] = in[n][dims[l]] W_l^T (no bias: the epilogues add it).
  void matmul(const std::vector<float>& q, int l, const float* in, int n, float* out) const {
    const int w = dims[l + 1], k = dims[l];
    gemm(o.gemm, false, true, n, w, k, in, k, Wp(q, l), k, 0.0f, out, w);
  }
  // The evaluation-mode layer: bias, then ReLU for hidden layers.
  void linear(const std::vector<float>& q, int l, const float* in, int n, float* out) const {
    matmul(q, l, in, n, out);
    const std::size_t w = static_cast<std::size_t>(dims[l + 1]);
    if (l + 1 < L)
      bias_relu(out, q.data() + boff[l], static_cast<std::size_t>(n), w);
    else
      bias_add(out, q.data() + boff[l], static_cast<std::size_t>(n), w);
  }

  // Dropout factors of hidden layer h: 0 with probability drop_below / 65536, else 1/(1-p); four
  // 16-bit draws per 64-bit number.
  void draw_dropout(std::size_t h) {
    if (drop_below == 0) return;
    const std::size_t n = drop[h].size();
    bits.resize((n + 3) / 4 * 4);
    for (std::size_t i = 0; i < bits.size(); i += 4) {
      const std::uint64_t r = rng.next();
      std::memcpy(&bits[i], &r, sizeof r);
    }
    bits_to_dropout(bits.data(), drop[h].data(), n,
                    static_cast<std::uint16_t>(std::min<std::uint32_t>(drop_below, 65535)), keep_scale);
  }

  // The training forward: rows 0..B-1 with dropout, rows B..R-1 (s2) in evaluation mode. With
  // wait set, the dropout factors of hidden layers 1.. come from the other lane (masks_ready).
  void forward_train(bool wait) {
    const float* cur = x.data();
    for (int l = 0; l < L; ++l) {
      const std::size_t w = static_cast<std::size_t>(dims[l + 1]);
      float* h = act[l].data();
      const float* bias = p.data() + boff[l];
      matmul(p, l, cur, R, h);
      if (l + 1 < L) {
        if (wait && l == 1)
          while (!masks_ready.load(std::memory_order_acquire)) cpu_relax();
        bias_relu_dropout(h, bias, mult[l].data(), drop[l].data(), static_cast<std::size_t>(B), w);
        bias_relu(h + static_cast<std::size_t>(B) * w, bias, static_cast<std::size_t>(R - B), w);
      } else {
        bias_add(h, bias, static_cast<std::size_t>(R), w);
      }
      cur = h;
    }
  }

  void forward_target() {
    const float* cur = x2.data();
    for (int l = 0; l < L; ++l) {
      linear(tp, l, cur, B, tact[l].data());
      cur = tact[l].data();
    }
  }

  double update(const Batch& bt) {
    std::copy(bt.s, bt.s + 3 * B, x.begin());
    std::copy(bt.s2, bt.s2 + 3 * B, x2.begin());
    if (o.double_dqn) std::copy(bt.s2, bt.s2 + 3 * B, x.begin() + 3 * B);

    // The dropout factors are drawn in layer order from one generator, whatever the lanes.
    const bool split = lanes.two();
    draw_dropout(0);
    if (!split)
      for (std::size_t h = 1; h < drop.size(); ++h) draw_dropout(h);
    masks_ready.store(false, std::memory_order_relaxed);
    lanes.run([&] { forward_train(split); },
              [&] {
                if (split)
                  for (std::size_t h = 1; h < drop.size(); ++h) draw_dropout(h);
                masks_ready.store(true, std::memory_order_release);
                forward_target();
              });

    const double loss = td_loss(bt);

    // Backward, layer by layer: the input gradient on one lane, the weight gradient on the other.
    // Without clipping, layer l+1's Adam step runs beside layer l's GEMMs (neither reads it),
    // half on each lane.
    const bool overlap = !(o.grad_clip > 0);
    if (overlap) begin_step(1.0f);
    for (int l = L - 1; l >= 0; --l) {
      const int w = dims[l + 1], k = dims[l];
      const float* in = l == 0 ? x.data() : act[l - 1].data();
      lanes.run(
          [&] {
            if (l > 0) {
              float* dp = dz[l - 1].data();
              gemm(o.gemm, false, false, B, k, w, dz[l].data(), w, Wp(p, l), k, 0.0f, dp, k);
              times(dp, mult[l - 1].data(), static_cast<std::size_t>(B) * k);
            }
            if (overlap && l + 1 < L) adam_layer(l + 1, 0);
          },
          [&] {
            gemm(o.gemm, true, false, w, k, B, dz[l].data(), w, in, k, 0.0f, g.data() + woff[l], k);
            column_sums(dz[l].data(), g.data() + boff[l], static_cast<std::size_t>(B), static_cast<std::size_t>(w));
            if (overlap && l + 1 < L) adam_layer(l + 1, 1);
          });
    }
    if (overlap) {
      adam_layer(0, 0);
      adam_layer(0, 1);
    } else {
      clip_and_step();
    }
    return loss;
  }

  // The TD loss of the batch (MSE or Huber, averaged) and its gradient with respect to the online
  // network's outputs, into dz[L-1] (through the dueling head when there is one).
  double td_loss(const Batch& bt) {
    const float* q = o.dueling ? dueling_q(act[L - 1].data(), R, qon.data()) : act[L - 1].data();
    const float* qt = o.dueling ? dueling_q(tact[L - 1].data(), B, qtg.data()) : tact[L - 1].data();
    float* d = o.dueling ? dq.data() : dz[L - 1].data();
    double loss = 0;
    for (int i = 0; i < B; ++i) {
      const float* qti = qt + 9 * i;
      float qn;
      if (o.double_dqn) {
        const float* qo = q + 9 * (B + i);
        int best = 0;
        for (int k = 1; k < 9; ++k)
          if (qo[k] > qo[best]) best = k;
        qn = qti[best];
      } else {
        qn = qti[0];
        for (int k = 1; k < 9; ++k) qn = std::max(qn, qti[k]);
      }
      const float y = bt.r[i] + bt.disc[i] * qn;
      const float diff = q[9 * i + bt.a[i]] - y;
      for (int k = 0; k < 9; ++k) d[9 * i + k] = 0.0f;
      if (o.huber) {
        const float ad = std::fabs(diff);
        loss += ad < 1.0f ? 0.5 * double(diff) * diff : double(ad) - 0.5;
        d[9 * i + bt.a[i]] = std::max(-1.0f, std::min(1.0f, diff)) / float(B);
      } else {
        loss += double(diff) * diff;
        d[9 * i + bt.a[i]] = 2.0f * diff / float(B);
      }
    }
    loss /= B;
    if (o.dueling) {  // Q_a = V + A_a - mean(A): dV = sum_a dQ_a, dA_a = dQ_a - mean_b dQ_b
      float* out = dz[L - 1].data();
      for (int i = 0; i < B; ++i) {
        float sum = 0.0f;
        for (int k = 0; k < 9; ++k) sum += d[9 * i + k];
        out[10 * i] = sum;
        for (int k = 0; k < 9; ++k) out[10 * i + 1 + k] = d[9 * i + k] - sum / 9.0f;
      }
    }
    return loss;
  }

  // The Adam step (as torch.optim.Adam: betas 0.9/0.999, eps 1e-8, no weight decay) with the
  // gradient scaled by c first (written back, as clip_grad_norm_ does).
  void begin_step(float c) { step = AdamStep::at(++t, o.lr, c); }
  void adam(std::size_t off, std::size_t n) {
    adam_range(p.data() + off, g.data() + off, m.data() + off, v.data() + off, n, step);
  }
  // Half k (0 or 1) of layer l's parameters.
  void adam_layer(int l, int k) {
    const std::size_t n = boff[l] + dims[l + 1] - woff[l], h = n / 2;
    if (k == 0)
      adam(woff[l], h);
    else
      adam(woff[l] + h, n - h);
  }

  // Gradient clipping as torch.nn.utils.clip_grad_norm_ (global norm), then Adam over each half.
  void clip_and_step() {
    const std::size_t half = P / 2;
    double part[2] = {0, 0};
    lanes.run([&] { part[0] = sum_squares(g.data(), half); },
              [&] { part[1] = sum_squares(g.data() + half, P - half); });
    grad_norm = std::sqrt(part[0] + part[1]);
    const double coef = o.grad_clip / (grad_norm + 1e-6);
    begin_step(coef < 1.0 ? static_cast<float>(coef) : 1.0f);
    lanes.run([&] { adam(0, half); }, [&] { adam(half, P - half); });
  }

  // The dueling head's Q values, Q_a = V + A_a - mean(A), from n rows of [V, A_0..A_8].
  static const float* dueling_q(const float* va, int n, float* q) {
    for (int i = 0; i < n; ++i) {
      const float* r = va + 10 * i;
      float mean = 0.0f;
      for (int k = 1; k < 10; ++k) mean += r[k];
      mean /= 9.0f;
      for (int k = 0; k < 9; ++k) q[9 * i + k] = r[0] + r[1 + k] - mean;
    }
    return q;
  }

  // Evaluation-mode forward of the online network on n rows of ex; returns the Q values [n][9].
  const float* forward_eval(int n) {
    const float* cur = ex.data();
    for (int l = 0; l < L; ++l) {
      linear(p, l, cur, n, eact[static_cast<std::size_t>(l)].data());
      cur = eact[static_cast<std::size_t>(l)].data();
    }
    return o.dueling ? dueling_q(cur, n, qev.data()) : cur;
  }
  void size_eval(int n) {
    if (n == eval_rows) return;
    eval_rows = n;
    ex.assign(static_cast<std::size_t>(n) * 3, 0.f);
    eact.clear();
    for (int l = 0; l < L; ++l) eact.emplace_back(static_cast<std::size_t>(n) * dims[l + 1]);
    qev.assign(static_cast<std::size_t>(n) * 9, 0.f);
  }
};

QLearner::QLearner(const LearnerOptions& opt, std::uint64_t seed) : impl_(std::make_unique<Impl>(opt, seed)) {}
QLearner::~QLearner() = default;

const std::vector<int>& QLearner::dims() const { return impl_->dims; }
std::size_t QLearner::weight_offset(int l) const { return impl_->woff.at(static_cast<std::size_t>(l)); }
std::size_t QLearner::bias_offset(int l) const { return impl_->boff.at(static_cast<std::size_t>(l)); }
double QLearner::update(const Batch& b) { return impl_->update(b); }
void QLearner::sync_target() { std::copy(impl_->p.begin(), impl_->p.end(), impl_->tp.begin()); }

std::vector<float> QLearner::q_values(const float* x, int n) {
  Impl& m = *impl_;
  m.size_eval(n);
  std::copy(x, x + 3 * n, m.ex.begin());
  const float* q = m.forward_eval(n);
  return std::vector<float>(q, q + 9 * n);
}

int QLearner::greedy(const float x[3]) {
  Impl& m = *impl_;
  m.size_eval(1);
  std::copy(x, x + 3, m.ex.begin());
  const float* q = m.forward_eval(1);
  int best = 0;
  for (int k = 1; k < 9; ++k)
    if (q[k] > q[best]) best = k;
  return best;
}

std::vector<std::pair<std::vector<float>, std::vector<float>>> QLearner::plain_layers(
    const std::vector<float>& flat) const {
  const Impl& m = *impl_;
  if (flat.size() != m.P) throw std::invalid_argument("parameters of another network size");
  std::vector<std::pair<std::vector<float>, std::vector<float>>> out;
  for (int l = 0; l < m.L; ++l) {
    const std::size_t w = static_cast<std::size_t>(m.dims[l + 1]), k = static_cast<std::size_t>(m.dims[l]);
    std::vector<float> W(flat.begin() + static_cast<std::ptrdiff_t>(m.woff[l]),
                         flat.begin() + static_cast<std::ptrdiff_t>(m.woff[l] + w * k));
    std::vector<float> b(flat.begin() + static_cast<std::ptrdiff_t>(m.boff[l]),
                         flat.begin() + static_cast<std::ptrdiff_t>(m.boff[l] + w));
    if (l + 1 == m.L && m.o.dueling) {  // fold V + A - mean(A) into nine linear outputs
      std::vector<float> W9(9 * k), b9(9), meanW(k, 0.0f);
      float meanb = 0.0f;
      for (std::size_t a = 1; a < 10; ++a) {
        for (std::size_t j = 0; j < k; ++j) meanW[j] += W[a * k + j] / 9.0f;
        meanb += b[a] / 9.0f;
      }
      for (std::size_t a = 0; a < 9; ++a) {
        for (std::size_t j = 0; j < k; ++j) W9[a * k + j] = W[j] + W[(a + 1) * k + j] - meanW[j];
        b9[a] = b[0] + b[a + 1] - meanb;
      }
      W = std::move(W9);
      b = std::move(b9);
    }
    out.emplace_back(std::move(W), std::move(b));
  }
  return out;
}

const std::vector<float>& QLearner::online() const { return impl_->p; }
const std::vector<float>& QLearner::target() const { return impl_->tp; }
const std::vector<float>& QLearner::adam_m() const { return impl_->m; }
const std::vector<float>& QLearner::adam_v() const { return impl_->v; }
long long QLearner::adam_steps() const { return impl_->t; }

void QLearner::set_state(const std::vector<float>& online, const std::vector<float>& target,
                         const std::vector<float>& m, const std::vector<float>& v, long long adam_steps) {
  Impl& s = *impl_;
  if (online.size() != s.P || target.size() != s.P || m.size() != s.P || v.size() != s.P || adam_steps < 0)
    throw std::invalid_argument("learner state of another network size");
  // Copy into the existing arrays: the tensor views point at them.
  std::copy(online.begin(), online.end(), s.p.begin());
  std::copy(target.begin(), target.end(), s.tp.begin());
  std::copy(m.begin(), m.end(), s.m.begin());
  std::copy(v.begin(), v.end(), s.v.begin());
  s.t = adam_steps;
}

std::string QLearner::rng_state() const {
  std::ostringstream os;
  for (int i = 0; i < 4; ++i) os << (i ? " " : "") << impl_->rng.s[i];
  return os.str();
}

void QLearner::set_rng_state(const std::string& text) {
  std::istringstream is(text);
  std::uint64_t s[4];
  for (auto& w : s) is >> w;
  std::string rest;
  if (!is || (is >> rest) || (s[0] | s[1] | s[2] | s[3]) == 0) throw std::invalid_argument("not a generator state");
  std::copy(s, s + 4, impl_->rng.s);
}

const std::vector<float>& QLearner::last_grad() const { return impl_->g; }
double QLearner::last_grad_norm() const { return impl_->grad_norm; }
const std::vector<std::vector<float>>& QLearner::last_dropout() const { return impl_->drop; }

}  // namespace adfield

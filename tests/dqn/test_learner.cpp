// The hand-written learner against LibTorch's autograd and torch::optim::Adam: the same network,
// batch and dropout factors must give the same gradient and the same parameters after the steps.
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <random>

#include "dqn/learner.hpp"

using namespace adfield;

namespace {

struct BatchData {
  std::vector<float> s, s2, r, d;  // d: the bootstrap discount, gamma or 0 (terminal)
  std::vector<long long> a;
  Batch view() const { return Batch{s.data(), s2.data(), a.data(), r.data(), d.data()}; }
};

BatchData random_batch(int n, std::mt19937& rng) {
  std::normal_distribution<float> g(0.f, 1.f);
  BatchData b;
  for (int i = 0; i < 3 * n; ++i) {
    b.s.push_back(g(rng));
    b.s2.push_back(g(rng));
  }
  for (int i = 0; i < n; ++i) {
    b.a.push_back(static_cast<long long>(rng() % 9));
    b.r.push_back(2.0f * g(rng));
    b.d.push_back(rng() % 5 == 0 ? 0.f : 0.99f);
  }
  return b;
}

// The network as torch tensors, copied from a flat parameter array.
struct TorchNet {
  std::vector<torch::Tensor> W, b;
  bool dueling = false;
  TorchNet(const QLearner& L, const std::vector<float>& flat, bool grad) : dueling(L.dims().back() == 10) {
    const auto& dims = L.dims();
    for (size_t l = 0; l + 1 < dims.size(); ++l) {
      const int o = dims[l + 1], in = dims[l];
      W.push_back(torch::from_blob(const_cast<float*>(flat.data()) + L.weight_offset(static_cast<int>(l)), {o, in})
                      .clone()
                      .requires_grad_(grad));
      b.push_back(torch::from_blob(const_cast<float*>(flat.data()) + L.bias_offset(static_cast<int>(l)), {o})
                      .clone()
                      .requires_grad_(grad));
    }
  }
  // masks: per hidden layer [n][width] dropout factors, or none (evaluation mode).
  torch::Tensor forward(torch::Tensor x, const std::vector<torch::Tensor>* masks = nullptr) const {
    for (size_t l = 0; l < W.size(); ++l) {
      x = torch::addmm(b[l], x, W[l].t());
      if (l + 1 < W.size()) {
        x = torch::relu(x);
        if (masks) x = x * (*masks)[l];
      }
    }
    if (dueling) {
      const torch::Tensor a = x.narrow(1, 1, 9);
      x = x.narrow(1, 0, 1) + a - a.mean(1, true);
    }
    return x;
  }
  std::vector<torch::Tensor> params() const {
    std::vector<torch::Tensor> p;
    for (size_t l = 0; l < W.size(); ++l) {
      p.push_back(W[l]);
      p.push_back(b[l]);
    }
    return p;
  }
};

// Loss of the batch by autograd's rules; the reference for QLearner::update.
torch::Tensor reference_loss(const TorchNet& net, const TorchNet& target, const BatchData& bd, const LearnerOptions& o,
                             const std::vector<torch::Tensor>* masks) {
  const long long n = static_cast<long long>(bd.a.size());
  const auto s = torch::from_blob(const_cast<float*>(bd.s.data()), {n, 3});
  const auto s2 = torch::from_blob(const_cast<float*>(bd.s2.data()), {n, 3});
  const auto a = torch::from_blob(const_cast<long long*>(bd.a.data()), {n, 1}, torch::kLong);
  const auto r = torch::from_blob(const_cast<float*>(bd.r.data()), {n});
  const auto d = torch::from_blob(const_cast<float*>(bd.d.data()), {n});
  torch::Tensor y;
  {
    torch::NoGradGuard ng;
    torch::Tensor qn;
    if (o.double_dqn)
      qn = target.forward(s2).gather(1, net.forward(s2).argmax(1, true)).squeeze(1);
    else
      qn = std::get<0>(target.forward(s2).max(1));
    y = r + d * qn;
  }
  const auto q = net.forward(s, masks).gather(1, a).squeeze(1);
  return o.huber ? torch::smooth_l1_loss(q, y) : torch::mse_loss(q, y);
}

std::vector<torch::Tensor> masks_of(const QLearner& L, int batch) {
  std::vector<torch::Tensor> m;
  const auto& dims = L.dims();
  for (size_t h = 0; h < L.last_dropout().size(); ++h)
    m.push_back(torch::from_blob(const_cast<float*>(L.last_dropout()[h].data()), {batch, dims[h + 1]}).clone());
  return m;
}

double max_abs_diff(const std::vector<float>& a, const std::vector<float>& b) {
  double m = 0;
  for (size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(double(a[i]) - double(b[i])));
  return m;
}

double max_abs(const std::vector<float>& a) {
  double m = 0;
  for (float v : a) m = std::max(m, std::abs(double(v)));
  return m;
}

}  // namespace

TEST_CASE("the learner's gradient is autograd's, with dropout, for DQN, double DQN and the dueling head", "[dqn]") {
  for (const bool double_dqn : {false, true})
    for (const bool huber : {false, true})
      for (const bool dueling : {false, true}) {
        CAPTURE(double_dqn, huber, dueling);
        LearnerOptions o;
        o.dueling = dueling;
        o.hidden = {16, 12};
        o.dropout = 0.25;
        o.double_dqn = double_dqn;
        o.huber = huber;
        o.batch = 32;
        o.lr = 1e-2;
        QLearner L(o, 11);
        std::mt19937 rng(5);
        for (int k = 0; k < 3; ++k) L.update(random_batch(o.batch, rng).view());  // online moves away from target
        const std::vector<float> before = L.online(), target = L.target();
        REQUIRE(max_abs_diff(before, target) > 1e-3);
        const BatchData bd = random_batch(o.batch, rng);
        const double loss = L.update(bd.view());

        const std::vector<torch::Tensor> masks = masks_of(L, o.batch);
        // Dropout really dropped about a quarter of the units, and scaled the rest by 1/(1-p).
        const torch::Tensor all = torch::cat({masks[0].flatten(), masks[1].flatten()});
        const double dropped = (all == 0).to(torch::kFloat).mean().item<double>();
        CHECK(dropped > 0.18);
        CHECK(dropped < 0.32);
        CHECK(all.max().item<float>() == Approx(1.0 / 0.75));

        const TorchNet net(L, before, true), tnet(L, target, false);
        const torch::Tensor ref = reference_loss(net, tnet, bd, o, &masks);
        ref.backward();
        CHECK(loss == Approx(ref.item<double>()).epsilon(1e-5));
        std::vector<float> g(L.online().size());
        const auto& dims = L.dims();
        for (size_t l = 0; l + 1 < dims.size(); ++l) {
          const auto gw = net.W[l].grad().contiguous(), gb = net.b[l].grad().contiguous();
          std::copy(gw.data_ptr<float>(), gw.data_ptr<float>() + gw.numel(), g.begin() + L.weight_offset(int(l)));
          std::copy(gb.data_ptr<float>(), gb.data_ptr<float>() + gb.numel(), g.begin() + L.bias_offset(int(l)));
        }
        REQUIRE(max_abs(g) > 1e-4);
        CHECK(max_abs_diff(g, L.last_grad()) <= 1e-5 * max_abs(g));
      }
}

TEST_CASE("the learner's steps are torch::optim::Adam's, with and without clipping", "[dqn]") {
  for (const double clip : {0.0, 0.05}) {
    CAPTURE(clip);
    LearnerOptions o;
    o.hidden = {24, 24};
    o.batch = 16;
    o.lr = 3e-3;
    o.grad_clip = clip;
    o.huber = clip > 0;
    o.double_dqn = clip > 0;
    QLearner L(o, 3);
    const TorchNet net(L, L.online(), true), tnet(L, L.target(), false);
    const std::vector<torch::Tensor> params = net.params();
    torch::optim::Adam adam(params, torch::optim::AdamOptions(o.lr));
    std::mt19937 rng(9);
    double norm_seen = 0;
    for (int k = 0; k < 6; ++k) {
      const BatchData bd = random_batch(o.batch, rng);
      L.update(bd.view());
      adam.zero_grad();
      reference_loss(net, tnet, bd, o, nullptr).backward();
      if (clip > 0) norm_seen = torch::nn::utils::clip_grad_norm_(params, clip);
      adam.step();
      if (clip > 0) CHECK(L.last_grad_norm() == Approx(norm_seen).epsilon(1e-4));
    }
    if (clip > 0) REQUIRE(norm_seen > clip);  // the clipping did act
    std::vector<float> ref(L.online().size());
    const auto& dims = L.dims();
    for (size_t l = 0; l + 1 < dims.size(); ++l) {
      const auto w = net.W[l].detach().contiguous(), b = net.b[l].detach().contiguous();
      std::copy(w.data_ptr<float>(), w.data_ptr<float>() + w.numel(), ref.begin() + L.weight_offset(int(l)));
      std::copy(b.data_ptr<float>(), b.data_ptr<float>() + b.numel(), ref.begin() + L.bias_offset(int(l)));
    }
    // Six steps of lr 3e-3 move parameters by ~1e-2; the two must agree far below that.
    CHECK(max_abs_diff(ref, L.target()) > 5e-3);
    CHECK(max_abs_diff(ref, L.online()) < 2e-5);
  }
}

TEST_CASE("the plain layers of a dueling network give its Q values", "[dqn]") {
  LearnerOptions o;
  o.hidden = {20, 16};
  o.dueling = true;
  o.batch = 8;
  QLearner L(o, 8);
  std::mt19937 rng(1);
  for (int k = 0; k < 5; ++k) L.update(random_batch(o.batch, rng).view());
  const auto layers = L.plain_layers(L.online());
  REQUIRE(layers.back().second.size() == 9);
  const BatchData bd = random_batch(16, rng);
  const std::vector<float> q = L.q_values(bd.s.data(), 16);
  double worst = 0;
  for (int i = 0; i < 16; ++i) {
    std::vector<float> h(bd.s.begin() + 3 * i, bd.s.begin() + 3 * i + 3);
    for (size_t l = 0; l < layers.size(); ++l) {
      const auto& [W, b] = layers[l];
      std::vector<float> next(b);
      for (size_t r = 0; r < b.size(); ++r)
        for (size_t c = 0; c < h.size(); ++c) next[r] += W[r * h.size() + c] * h[c];
      if (l + 1 < layers.size())
        for (float& v : next) v = std::max(v, 0.0f);
      h = next;
    }
    for (int a = 0; a < 9; ++a) worst = std::max(worst, std::abs(double(h[size_t(a)]) - q[size_t(9 * i + a)]));
  }
  CHECK(worst < 1e-5);
}

TEST_CASE("two lanes give the same bits as one; the two GEMM back-ends agree", "[dqn]") {
  LearnerOptions o;
  o.hidden = {64, 48, 32};
  o.dropout = 0.1;
  o.batch = 64;
  o.lr = 1e-3;
  std::vector<std::vector<float>> out;
  for (const auto& [lanes, gemm] :
       {std::pair{1, GemmBackend::onednn}, std::pair{2, GemmBackend::onednn}, std::pair{2, GemmBackend::aten}}) {
    o.lanes = lanes;
    o.gemm = gemm;
    QLearner L(o, 21);
    std::mt19937 rng(2);
    for (int k = 0; k < 30; ++k) {
      L.update(random_batch(o.batch, rng).view());
      if (k % 10 == 9) L.sync_target();
    }
    out.push_back(L.online());
  }
  CHECK(out[0] == out[1]);
  CHECK(out[0] != out[2]);                     // rounding differs between the libraries...
  CHECK(max_abs_diff(out[0], out[2]) < 1e-4);  // ...and nothing more
}

TEST_CASE("the learner's state round-trips; a state of another size is refused", "[dqn]") {
  LearnerOptions o;
  o.hidden = {8};
  o.dropout = 0.2;
  o.batch = 8;
  QLearner a(o, 1), b(o, 2);
  std::mt19937 rng(4);
  for (int k = 0; k < 5; ++k) a.update(random_batch(o.batch, rng).view());
  b.set_state(a.online(), a.target(), a.adam_m(), a.adam_v(), a.adam_steps());
  b.set_rng_state(a.rng_state());
  const BatchData bd = random_batch(o.batch, rng);
  CHECK(a.update(bd.view()) == b.update(bd.view()));
  CHECK(a.online() == b.online());
  CHECK_THROWS_AS(b.set_state(std::vector<float>(3), a.target(), a.adam_m(), a.adam_v(), 1), std::invalid_argument);
  CHECK_THROWS_AS(b.set_rng_state("1 2 3"), std::invalid_argument);
  CHECK_THROWS_AS(b.set_rng_state("0 0 0 0"), std::invalid_argument);
}

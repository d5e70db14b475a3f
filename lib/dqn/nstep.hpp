#pragma once
// n-step transitions from one episode's steps: (s_t, a_t, sum_{i<m} gamma^i r_{t+i}, s_{t+m},
// discount) with m = n, or fewer steps at the episode's end; discount is gamma^m for a bootstrap
// and 0 after a terminal state. A time-out (the step limit of an episode whose state does not hold
// the time) ends the episode without being terminal: it bootstraps.
#include <cmath>
#include <deque>

#include "rl/env.hpp"

namespace adfield {

class NStepBuffer {
 public:
  NStepBuffer(int n, double gamma) : n_(n), gamma_(gamma) {}

  /// One step from o with action a, reward r, to o2. end: the episode ends here; terminal: it
  /// ends in a terminal state (no bootstrap). emit(o, a, ret, o2, discount) receives every
  /// transition completed by this step, oldest first.
  template <typename Emit>
  void push(const Obs& o, int a, double r, const Obs& o2, bool end, bool terminal, Emit&& emit) {
    for (Pending& p : pending_) p.ret += std::pow(gamma_, p.steps++) * r;
    pending_.push_back(Pending{o, a, r, 1});
    if (end) {
      for (const Pending& p : pending_) emit(p.o, p.a, p.ret, o2, terminal ? 0.0 : std::pow(gamma_, p.steps));
      pending_.clear();
    } else if (pending_.front().steps == n_) {
      const Pending& p = pending_.front();
      emit(p.o, p.a, p.ret, o2, std::pow(gamma_, n_));
      pending_.pop_front();
    }
  }
  /// Drops what is pending (an episode cut short by the step budget).
  void clear() { pending_.clear(); }
  bool empty() const { return pending_.empty(); }

 private:
  struct Pending {
    Obs o;
    int a;
    double ret;
    int steps;
  };
  int n_;
  double gamma_;
  std::deque<Pending> pending_;
};

}  // namespace adfield

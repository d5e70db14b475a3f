#pragma once
// The smoother tests' sweep: a 50 x 50 two-blob field with drift (kSweepTruth), swept for 150
// steps by the four robots (lanes 12 apart), exact PDE values plus noise of sd 0.1.
#include <random>
#include <vector>

#include "field/initial.hpp"
#include "field/solver.hpp"
#include "recon/propagator.hpp"
#include "recon/smoother.hpp"

namespace adfield::test {

inline const FieldParams kSweepTruth{1.0, Vec2(0.6, -0.8)};
/// Feeds the sweep to s.
inline void feed_sweep(Smoother& s) {
  const Grid g{50, 50, 0.8};
  Frame z = gaussian_blobs(g, {{15, 30, 20.0, 5, 7}, {35, 20, 15.0, 6, 5}});
  apply_dirichlet(z);
  const Propagator prop(g, kSweepTruth, 0.1);
  std::mt19937_64 rng(9);
  std::normal_distribution<double> n01;
  for (int k = 0; k <= 150; ++k) {
    const Frame zk = prop.forward(z, k);
    const int lane = k % 60, pass = k / 60;
    const int r = 8 + 12 * pass, c = pass % 2 ? 44 - lane / 2 * 1 : 6 + lane / 2;
    std::vector<Vec2> pos{Vec2(r - 5, c - 5), Vec2(r - 5, c + 5), Vec2(r + 5, c - 5), Vec2(r + 5, c + 5)};
    std::vector<double> y;
    for (const Vec2& q : pos) y.push_back(zk(static_cast<int>(q.x()), static_cast<int>(q.y())) + 0.1 * n01(rng));
    s.add(k, pos, y);
  }
}

}  // namespace adfield::test

#include "track.hpp"

#include "recon/propagator.hpp"

namespace adfield::bench {

void feed(Smoother& sm, const Grid& g, int steps, const Frame& z0, const FieldParams& truth, double ts) {
  const Propagator prop(g, truth, ts);
  Frame z = z0;
  const int h = 5, lane = g.cols - 2 * h - 2;
  for (int k = 0; k <= steps; ++k) {
    if (k > 0) z = prop.forward(z, 1);
    const int pass = (k / lane) % ((g.rows - 2 * h - 2) / (2 * h + 1)), t = k % lane;
    const int r = h + 1 + pass * (2 * h + 1), c = (pass % 2 == 0) ? h + 1 + t : g.cols - h - 2 - t;
    std::vector<Vec2> pos{Vec2(r - h, c - h), Vec2(r - h, c + h), Vec2(r + h, c - h), Vec2(r + h, c + h)};
    std::vector<double> y;
    for (const Vec2& q : pos) y.push_back(z(static_cast<int>(q.x()), static_cast<int>(q.y())));
    sm.add(k, pos, y);
  }
}

}  // namespace adfield::bench

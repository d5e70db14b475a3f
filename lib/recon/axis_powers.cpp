#include "recon/axis_powers.hpp"

#include <algorithm>

#include "recon/propagator.hpp"

namespace adfield {

std::size_t AxisPowers::bytes() const {
  std::size_t n = static_cast<std::size_t>(step.size());
  for (const Eigen::MatrixXd& b : bins) n += static_cast<std::size_t>(b.size());
  return n * sizeof(double);
}

std::shared_ptr<AxisPowers> AxisPowersCache::get(const Grid& g, double ts, bool rows, const FieldParams& fp) {
  std::vector<std::shared_ptr<AxisPowers>>& kept = kept_[rows ? 0 : 1];
  const double v = rows ? fp.v.x() : fp.v.y();
  for (auto it = kept.begin(); it != kept.end(); ++it)
    if ((*it)->theta == fp.theta && (*it)->v == v) {
      std::shared_ptr<AxisPowers> hit = *it;
      kept.erase(it);
      kept.push_back(hit);
      ++hits_;
      return hit;
    }
  ++misses_;
  auto made = std::make_shared<AxisPowers>();
  made->theta = fp.theta;
  made->v = v;
  made->step = rows ? Propagator::row_step(g, fp, ts) : Propagator::col_step(g, fp, ts);
  trim();
  kept.push_back(made);
  return made;
}

void AxisPowersCache::trim() {
  // Entries grow after get (their bins are extended by the caller), so the budget is checked
  // before each new one: the least recently used of the axis that holds more go first.
  std::size_t total = 0;
  for (const auto& kept : kept_)
    for (const auto& e : kept) total += e->bytes();
  while (total > budget_ && (!kept_[0].empty() || !kept_[1].empty())) {
    std::vector<std::shared_ptr<AxisPowers>>& from =
        kept_[1].empty() || (!kept_[0].empty() && kept_[0].size() >= kept_[1].size()) ? kept_[0] : kept_[1];
    total -= from.front()->bytes();
    from.erase(from.begin());
  }
}

}  // namespace adfield

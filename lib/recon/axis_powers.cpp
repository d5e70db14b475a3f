#include "recon/axis_powers.hpp"

#include <algorithm>

#include "recon/propagator.hpp"

namespace adfield {

std::size_t AxisPowers::bytes() const {
  std::size_t n = static_cast<std::size_t>(step.size()) + (kernel ? kernel->table_size() : 0);
  for (const Eigen::MatrixXd& b : bins) n += static_cast<std::size_t>(b.size());
  return n * sizeof(double);
}

AxisPowers AxisPowers::make(const Grid& g, double ts, bool rows, const FieldParams& fp, bool closed_form) {
  AxisPowers a;
  a.theta = fp.theta;
  a.v = rows ? fp.v.x() : fp.v.y();
  const AxisTridiagonal t = Propagator::axis_operator(g, fp, ts, rows);
  if (closed_form && AxisKernel::applies(t.lower, t.upper))
    a.kernel.emplace(t.n, t.lower, t.upper);
  else
    a.step = expm_tridiagonal(t.n, t.lower, t.diag, t.upper);
  return a;
}

void AxisPowers::fill(const std::vector<FactorKey>& keys, int n, Eigen::Ref<Eigen::MatrixXd> out) {
  if (kernel)
    kernel->fill(keys, out);
  else
    fill_factors(bins, step, keys, n, out);
}

Eigen::MatrixXd AxisPowers::power(int k) { return kernel ? kernel->power(k) : power_from_bins(bins, step, k); }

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
  auto made = std::make_shared<AxisPowers>(AxisPowers::make(g, ts, rows, fp, closed_form_));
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
  // Closed-form entries are a few kilobytes: at most kMaxKept an axis, so a look-up stays short.
  constexpr size_t kMaxKept = 64;
  while ((total > budget_ || kept_[0].size() >= kMaxKept || kept_[1].size() >= kMaxKept) &&
         (!kept_[0].empty() || !kept_[1].empty())) {
    std::vector<std::shared_ptr<AxisPowers>>& from =
        kept_[1].empty() || (!kept_[0].empty() && kept_[0].size() >= kept_[1].size()) ? kept_[0] : kept_[1];
    total -= from.front()->bytes();
    from.erase(from.begin());
  }
}

}  // namespace adfield

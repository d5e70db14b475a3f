#include "episode/window_rows.hpp"

#include <cmath>
#include <string>

namespace adfield {

void window_estimates(const Track& track, int k0, int k, const FieldSeries& field, const EpisodeParams& p,
                      std::vector<WindowEstimate>& estimates) {
  const double ts = field.ts, dx = field.grid.dx;
  double guess_theta = NAN;
  Vec2 guess_v = Vec2::Constant(NAN);
  for (const auto& e : estimates)
    if (e.method == Method::spacetime && e.accepted) guess_theta = e.theta, guess_v = e.v;
  estimates.push_back(estimate_eq21(track, k0, k, ts, p.estimators));
  const WindowEstimate peak = estimate_peak(track, k0, k, ts, p.estimators);
  estimates.push_back(peak);
  // The spacetime search starts from the peak estimate when it passed its gate, else from the
  // last accepted spacetime estimate, else from a neutral point (estimate_spacetime).
  if (peak.accepted && peak.has_theta()) guess_theta = peak.theta, guess_v = peak.v;
  estimates.push_back(
      estimate_spacetime(track, k0, k, ts, p.formation, dx, p.sigma, p.estimators, guess_theta, guess_v));
}

void rls_rows(const Estimates& est, int k, const EpisodeParams& p, std::vector<WindowEstimate>& out) {
  WindowEstimate j;
  j.method = Method::rls_joint;
  j.made_at = j.k1 = k;
  j.theta = est.theta_joint;
  j.v = est.v_joint;
  j.samples = est.samples;
  WindowEstimate s = j;
  s.method = Method::rls_source;
  s.theta = est.theta_source;
  s.v = Vec2::Constant(NAN);
  for (WindowEstimate* e : {&j, &s}) {
    if (e->samples < p.identify_after)
      e->reason = std::to_string(e->samples) + " samples at rest, need " + std::to_string(p.identify_after);
    else if (within_bounds(*e, p.estimators))
      e->accepted = true;
  }
  out.push_back(j);
  out.push_back(s);
}

}  // namespace adfield

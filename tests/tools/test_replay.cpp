// icp-localize's match quality over a replayed log: what ICP saw alone, without true poses.
#include <catch2/catch.hpp>

#include <cmath>

#include "hifi/replay.hpp"

using namespace adfield;

TEST_CASE("the match quality of a replay counts poor fits and takes medians over the scans ICP tried",
          "[hifi][replay]") {
  Replay r;
  const long long converged = static_cast<long long>(IcpStatus::converged);
  const long long poor = static_cast<long long>(IcpStatus::poor_fit);
  r.status = {converged, poor, converged, converged, poor};
  r.fallback = {0, 1, 0, 1, 1};
  // The second and last scans had too few beams to try (NaN), the rest fit 0.9, 0.3, 0.8.
  r.fit_share = {0.9, NAN, 0.3, 0.8, NAN};
  r.rmse = {0.01, 0.05, NAN, 0.03, 0.02};
  r.constraint = {0.4, 0.1, NAN, 0.5, NAN};
  const MatchQuality q = match_quality(r);
  CHECK(q.poor_fit == 2);
  CHECK(q.tried == 3);
  CHECK(q.fit_median == Approx(0.8));
  CHECK(q.fit_p5 == Approx(0.3 + 0.05 * 2 * (0.8 - 0.3)));  // linear between the order statistics
  CHECK(q.rmse_median == Approx(0.025));
  CHECK(q.constraint_median == Approx(0.4));
  CHECK(r.fallbacks() == 3);
}

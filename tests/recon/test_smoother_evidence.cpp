// What the smoother's data have not seen: its evidence for a field at all (Smoother::favours_empty,
// the empty field's likelihood against the prior's marginal likelihood, each checked against a
// direct computation), the sd's amplitude floor (the variance under a larger amplitude) and the
// map's memory cap while the drift is unknown.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "common/errors.hpp"
#include "field/initial.hpp"
#include "field/solver.hpp"
#include "recon/smoother.hpp"

using namespace adfield;

namespace {
constexpr double kSigma = 0.1;
const std::vector<Vec2> kPos{Vec2(8, 8), Vec2(8, 18), Vec2(18, 8), Vec2(18, 18)};

SmootherParams fixed_prior(double amplitude) {
  SmootherParams sp;
  sp.fit_model_error = false;
  sp.fit_memory = false;
  sp.memory = 0;
  sp.amplitude = amplitude;
  return sp;
}
}  // namespace

TEST_CASE("the empty field's likelihood is the sum of the noise densities", "[recon][smoother]") {
  const Grid g{30, 30, 1.0};
  Smoother sm(g, 0.1, kSigma, fixed_prior(5.0));
  CHECK(sm.log_likelihood_empty() == 0.0);
  CHECK_FALSE(sm.favours_empty());  // no measurements: nothing to favour
  const std::vector<double> y{0.05, -0.12, 0.3, 0.0};
  sm.add(0, kPos, y);
  double direct = 0;
  for (double v : y) direct += std::log(std::exp(-0.5 * v * v / (kSigma * kSigma)) / (kSigma * std::sqrt(2 * M_PI)));
  CHECK(sm.log_likelihood_empty() == Approx(direct).epsilon(1e-12));
}

TEST_CASE("noise alone favours the empty map, a plume does not", "[recon][smoother]") {
  // The same four robots, standing still for 20 steps: once where the field is 0 (sensor noise
  // only), once over a blob of peak 10. With noise alone the prior's marginal likelihood pays for
  // an amplitude the data never use (the Occam factor); with the plume the empty field cannot
  // explain readings 50 sigma high.
  const Grid g{30, 30, 1.0};
  Frame blob = gaussian_blobs(g, {{13, 13, 10.0, 6, 6}});
  apply_dirichlet(blob);
  for (double amplitude : {1.0, 5.0, 20.0}) {
    INFO("prior amplitude " << amplitude);
    Smoother noise(g, 0.1, kSigma, fixed_prior(amplitude)), plume(g, 0.1, kSigma, fixed_prior(amplitude));
    noise.set_field_params(FieldParams{0.0, Vec2::Zero()});
    plume.set_field_params(FieldParams{0.0, Vec2::Zero()});
    std::mt19937_64 rng(4);
    std::normal_distribution<double> n01;
    for (int k = 0; k < 20; ++k) {
      std::vector<double> yn, yp;
      for (const Vec2& q : kPos) {
        yn.push_back(kSigma * n01(rng));
        yp.push_back(blob(static_cast<int>(q.x()), static_cast<int>(q.y())) + kSigma * n01(rng));
      }
      noise.add(k, kPos, yn);
      plume.add(k, kPos, yp);
    }
    CHECK(noise.favours_empty());
    CHECK(noise.log_likelihood_empty() > noise.log_marginal_likelihood());
    CHECK_FALSE(plume.favours_empty());
    CHECK(plume.log_marginal_likelihood() > plume.log_likelihood_empty() + 100.0);
  }
}

TEST_CASE("the sd's amplitude floor is the variance under that amplitude, the mean unchanged", "[recon][smoother]") {
  // Four robots at rest for 12 steps of noise under a drift: the fitted amplitude 1 says "nothing
  // here, +- 1"; a floor of 4 reports the sd a prior of amplitude 4 gives (a smoother made with it,
  // which the dense direct test checks), far from the robots 4 times as wide, at their cells
  // still the noise's, and leaves the mean as it was. A floor at or below the amplitude changes
  // nothing.
  const Grid g{30, 30, 1.0};
  const FieldParams fp{0.5, Vec2(0.3, -0.2)};
  auto prior = [](double amplitude, double floor) {
    SmootherParams sp = fixed_prior(amplitude);
    sp.length = 3.0;  // the corner, 9 cells from the nearest robot, is beyond the data's reach
    sp.sd_floor_fraction = floor / amplitude;
    sp.sd_plume_gain = 0.0;  // the floor alone
    return sp;
  };
  Smoother base(g, 0.1, kSigma, prior(1.0, 0.0)), with_floor(g, 0.1, kSigma, prior(1.0, 4.0)),
      at_floor(g, 0.1, kSigma, prior(4.0, 0.0)), below(g, 0.1, kSigma, prior(1.0, 1.0));
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n01;
  for (Smoother* sm : {&base, &with_floor, &at_floor, &below}) sm->set_field_params(fp);
  for (int k = 0; k < 12; ++k) {
    std::vector<double> y;
    for (size_t i = 0; i < kPos.size(); ++i) y.push_back(kSigma * n01(rng));
    for (Smoother* sm : {&base, &with_floor, &at_floor, &below}) sm->add(k, kPos, y);
  }
  const int k = 11;
  const Frame v0 = base.variance_exact(k), vf = with_floor.variance_exact(k), v4 = at_floor.variance_exact(k);
  CHECK((vf - v4).abs().maxCoeff() < 1e-9 * 16.0);
  CHECK((with_floor.variance(k) - at_floor.variance(k)).abs().maxCoeff() < 1e-9 * 16.0);
  CHECK((with_floor.mean(k) == base.mean(k)).all());
  CHECK((below.variance(k) == base.variance(k)).all());
  CHECK((with_floor.variance(k, false) == base.variance(k)).all());  // as the planners read it
  // Far from the robots (a corner cell) the prior's variance, 16 times; at a robot's cell the
  // data's, within a factor 2 of the fitted amplitude's (not 16 times).
  CHECK(vf(2, 27) / v0(2, 27) == Approx(16.0).epsilon(0.05));
  const int r = static_cast<int>(kPos[0].x()), c = static_cast<int>(kPos[0].y());
  CHECK(vf(r, c) < 2.0 * v0(r, c));
  CHECK(vf(r, c) < kSigma * kSigma);
}

TEST_CASE("the map's memory cap is the map of a prior with that memory, and lifting it restores the map",
          "[recon][smoother]") {
  // A prior that never forgets under a cap of 5 steps: the map (mean, variance, likelihood) is the
  // one a prior with a memory of 5 makes; the prior itself, which the fits use, is unchanged. A
  // shorter memory of the prior's own is kept, and a cap of 0 gives back the map without one.
  const Grid g{24, 24, 1.0};
  const FieldParams fp{0.4, Vec2(0.2, 0.1)};
  auto prior = [](double memory) {
    SmootherParams sp = fixed_prior(2.0);
    sp.memory = memory;
    return sp;
  };
  Smoother capped(g, 0.1, kSigma, prior(0.0)), five(g, 0.1, kSigma, prior(5.0)), never(g, 0.1, kSigma, prior(0.0)),
      short_own(g, 0.1, kSigma, prior(3.0)), three(g, 0.1, kSigma, prior(3.0));
  capped.set_map_memory_cap(5.0);
  short_own.set_map_memory_cap(5.0);
  std::mt19937_64 rng(6);
  std::normal_distribution<double> n01;
  for (int k = 0; k < 15; ++k) {
    std::vector<double> y;
    for (size_t i = 0; i < kPos.size(); ++i) y.push_back(1.0 + kSigma * n01(rng));
    for (Smoother* sm : {&capped, &five, &never, &short_own, &three}) {
      sm->set_field_params(fp);
      sm->add(k, kPos, y);
    }
  }
  const int k = 14;
  CHECK(capped.map_memory() == 5.0);
  CHECK(capped.prior().memory == 0.0);
  CHECK((capped.mean(k) - five.mean(k)).abs().maxCoeff() < 1e-12);
  CHECK((capped.variance(k) - five.variance(k)).abs().maxCoeff() < 1e-12);
  CHECK(capped.log_marginal_likelihood() == Approx(five.log_marginal_likelihood()).epsilon(1e-12));
  CHECK((capped.mean(k) - never.mean(k)).abs().maxCoeff() > 1e-3);  // the check is not blind to it
  CHECK(short_own.map_memory() == 3.0);
  CHECK((short_own.mean(k) == three.mean(k)).all());
  capped.set_map_memory_cap(0.0);
  CHECK(capped.map_memory() == 0.0);
  CHECK((capped.mean(k) - never.mean(k)).abs().maxCoeff() < 1e-12);
  CHECK_THROWS_AS(capped.set_map_memory_cap(-1.0), ParameterError);
}

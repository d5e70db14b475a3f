// The smoother's evidence for a field at all (Smoother::favours_empty): the empty field's
// likelihood against the prior's marginal likelihood, each checked against a direct computation.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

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

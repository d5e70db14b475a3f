// The smoother's estimation of theta and v (recon/smoother_estimation.cpp, recon/marginal.cpp):
// the marginal likelihood's fit from far and from near, its Laplace covariance, the starts, the
// polish, and the Hessians it reuses.
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "recon/smoother.hpp"
#include "sweep.hpp"

using namespace adfield;
using adfield::test::feed_sweep;
using adfield::test::kSweepTruth;

TEST_CASE("the marginal likelihood identifies theta and v from a sweep", "[recon][smoother]") {
  // Exact PDE data from a two-blob field; the fit starts far from the truth and must come back.
  const Grid g{50, 50, 0.8};
  const FieldParams truth = kSweepTruth;
  SmootherParams sp;
  sp.length = 8.0;
  sp.polish_max_measurements = 0;  // no polish (the default's is checked at the end)
  Smoother sm(g, 0.1, 0.1, sp);
  const auto feed = feed_sweep;
  feed(sm);
  // Alternating: the prior at the current parameters, then the parameters under that prior.
  Smoother::ParamFit fit;
  fit.params = FieldParams{0.5, Vec2(0.2, -0.2)};
  for (int round = 0; round < 3; ++round) {
    sm.set_field_params(fit.params);
    sm.fit_prior();
    fit = sm.fit_field_params(fit.params, 20.0, 5.0, 300);
    UNSCOPED_INFO("round " << round << ": theta " << fit.params.theta << ", v " << fit.params.v.transpose()
                           << ", prior " << sm.prior().length << ", " << sm.prior().amplitude);
  }
  INFO("theta " << fit.params.theta << ", v " << fit.params.v.transpose() << " after " << fit.evaluations
                << " evaluations; lml/m " << fit.lml_start << " -> " << fit.lml);
  CHECK(fit.converged);
  CHECK(fit.lml > fit.lml_start);
  CHECK(std::abs(fit.params.theta - truth.theta) < 0.1 * truth.theta);
  CHECK((fit.params.v - truth.v).norm() < 0.05);
  // The smoother's own parameters are untouched by the fit.
  CHECK(sm.field_params().theta != fit.params.theta);
  // Laplace: the truth lies within a few standard deviations of the estimate, and the map's
  // variance from the parameters is positive inside and zero on the ring.
  const Eigen::Matrix3d cov = sm.parameter_covariance(fit.params);
  const Eigen::Vector3d sd = cov.diagonal().cwiseSqrt();
  INFO("sd theta " << sd(0) << ", vx " << sd(1) << ", vy " << sd(2));
  CHECK(sd.maxCoeff() < 0.05);
  CHECK(sd.minCoeff() > 0.0);
  CHECK(std::abs(fit.params.theta - truth.theta) < 4 * sd(0));
  CHECK(std::abs(fit.params.v.x() - truth.v.x()) < 4 * sd(1));
  CHECK(std::abs(fit.params.v.y() - truth.v.y()) < 4 * sd(2));
  const Frame pv = sm.parameter_variance(150, fit.params, cov);
  CHECK(pv.minCoeff() >= 0.0);
  CHECK(pv.maxCoeff() > 0.0);
  CHECK(pv.row(0).abs().maxCoeff() == 0.0);
  // Where to start: best_start is the argmax of the subset likelihood over the candidates within
  // the bounds (theta 30 > 20 and |v| 6 > 5 are skipped however they score).
  const std::vector<FieldParams> starts{{0.001, Vec2::Zero()},  {1.5, Vec2(-0.6, 0.0)}, {30.0, truth.v},
                                        {1.1, Vec2(0.5, -0.7)}, {1.0, Vec2(6.0, 0.0)},  {0.5, Vec2::Zero()}};
  const int best = sm.best_start(starts, 20.0, 5.0);
  CHECK(best == 3);
  for (int i : {0, 1, 5})
    CHECK(sm.subset_log_likelihood(starts[3]) > sm.subset_log_likelihood(starts[static_cast<size_t>(i)]));
  // Nelder-Mead with the episode's budget (120 evaluations) from theta ~ 0, where the marginal
  // estimator started before any identification, and from the best start.
  const Smoother::ParamFit from_zero = sm.fit_field_params(starts[0], 20.0, 5.0, 120);
  const Smoother::ParamFit from_best = sm.fit_field_params(starts[static_cast<size_t>(best)], 20.0, 5.0, 120);
  INFO("from theta 0.001: theta " << from_zero.params.theta << ", v " << from_zero.params.v.transpose() << ", lml "
                                  << from_zero.lml << "; from the best start: theta " << from_best.params.theta
                                  << ", v " << from_best.params.v.transpose() << ", lml " << from_best.lml);
  CHECK((from_best.params.v - truth.v).norm() < 0.05);
  CHECK(from_best.lml > from_zero.lml);
  // Polishing: off with 0; with at most 600 (the default) measurements (every 2nd step of 604, against the
  // fit's every 3rd) Newton steps from the fit climb that subset's likelihood to where Nelder-Mead
  // on the same subset (a smoother whose fit subset it is) ends.
  CHECK(sm.polish_field_params(fit.params, 20.0, 5.0).evaluations == 0);
  SmootherParams pp = sp;
  pp.polish_max_measurements = 300;  // every 3rd step too: nothing to polish on
  Smoother same(g, 0.1, 0.1, pp);
  feed(same);
  same.set_prior(sm.prior());
  CHECK(same.polish_field_params(fit.params, 20.0, 5.0).evaluations == 0);
  pp.polish_max_measurements = SmootherParams{}.polish_max_measurements;
  REQUIRE(pp.polish_max_measurements == 600);
  Smoother polisher(g, 0.1, 0.1, pp);
  feed(polisher);
  polisher.set_prior(sm.prior());
  const Smoother::ParamFit pol = polisher.polish_field_params(fit.params, 20.0, 5.0);
  SmootherParams wide = sp;
  wide.fit_max_measurements = 600;
  Smoother nm(g, 0.1, 0.1, wide);
  feed(nm);
  nm.set_prior(sm.prior());
  const Smoother::ParamFit nm_fit = nm.fit_field_params(fit.params, 20.0, 5.0, 300, 0.33);
  INFO("polished: theta " << pol.params.theta << ", v " << pol.params.v.transpose() << " (" << pol.evaluations
                          << " evaluations, " << pol.measurements << " measurements); Nelder-Mead there: theta "
                          << nm_fit.params.theta << ", v " << nm_fit.params.v.transpose());
  CHECK(pol.evaluations > 0);
  CHECK(pol.measurements == 304);
  CHECK(pol.measurements == nm_fit.measurements);
  CHECK(pol.lml > pol.lml_start);
  CHECK(pol.lml >= nm_fit.lml - 0.01 / pol.measurements);
  CHECK((pol.params.v - nm_fit.params.v).norm() < 0.01);
  CHECK(std::abs(pol.params.theta / nm_fit.params.theta - 1.0) < 0.02);
  CHECK((pol.params.v - truth.v).norm() < 0.05);
  // The last step's polish: at most final_polish_max_measurements (900), every step of these 604;
  // none where polishing is off.
  const Smoother::ParamFit fin = polisher.polish_field_params(fit.params, 20.0, 5.0, true);
  CHECK(fin.measurements == 604);
  CHECK(fin.lml > fin.lml_start);
  CHECK((fin.params.v - truth.v).norm() < 0.05);
  CHECK(sm.polish_field_params(fit.params, 20.0, 5.0, true).evaluations == 0);
}

TEST_CASE("Newton steps from a nearby estimate end where Nelder-Mead does, in fewer evaluations", "[recon][smoother]") {
  // As the episode re-estimates from an accepted estimate: the sweep's fitted prior, and a start
  // about one step of the data's resolution off the optimum.
  const Grid g{50, 50, 0.8};
  SmootherParams sp;
  sp.length = 8.0;
  Smoother sm(g, 0.1, 0.1, sp);
  feed_sweep(sm);
  sm.set_field_params(kSweepTruth);
  sm.fit_prior();
  const FieldParams start{1.1, kSweepTruth.v + Vec2(0.04, -0.03)};
  const Smoother::ParamFit nm = sm.fit_field_params(start, 20.0, 5.0, 120, 0.33);
  const Smoother::ParamFit newton = sm.newton_field_params(start, 20.0, 5.0, 6);
  INFO("Nelder-Mead: theta " << nm.params.theta << ", v " << nm.params.v.transpose() << ", lml " << nm.lml << " in "
                             << nm.evaluations << " evaluations; Newton: theta " << newton.params.theta << ", v "
                             << newton.params.v.transpose() << ", lml " << newton.lml << " in " << newton.evaluations);
  REQUIRE(nm.converged);
  CHECK(newton.converged);
  CHECK(newton.measurements == nm.measurements);
  CHECK(newton.lml > newton.lml_start);
  CHECK(newton.lml >= nm.lml - 0.01 / nm.measurements);
  CHECK((newton.params.v - nm.params.v).norm() < 0.005);
  CHECK(std::abs(newton.params.theta / nm.params.theta - 1.0) < 0.02);
  CHECK(newton.evaluations < nm.evaluations);
  // One step is not enough from there: not converged, so the episode goes on with the simplex.
  const Smoother::ParamFit one = sm.newton_field_params(start, 20.0, 5.0, 1);
  CHECK(!one.converged);
  CHECK(one.lml > one.lml_start);
}

TEST_CASE("the covariance at a converged search's optimum reuses its last Hessian, bit for bit", "[recon][smoother]") {
  const Grid g{50, 50, 0.8};
  SmootherParams sp;
  sp.length = 8.0;
  auto fed = [&] {
    Smoother sm(g, 0.1, 0.1, sp);
    feed_sweep(sm);
    sm.set_field_params(kSweepTruth);
    sm.fit_prior();
    return sm;
  };
  Smoother searched = fed(), fresh = fed();
  const FieldParams start{1.1, kSweepTruth.v + Vec2(0.04, -0.03)};
  const Smoother::ParamFit fit = searched.newton_field_params(start, 20.0, 5.0, 6);
  REQUIRE(fit.converged);
  REQUIRE(fit.last.at.theta == fit.params.theta);
  const Eigen::Matrix3d reused = searched.parameter_covariance(fit.params);
  CHECK(searched.hessians_reused() == 1);
  const Eigen::Matrix3d made = fresh.parameter_covariance(fit.params);
  CHECK(fresh.hessians_reused() == 0);
  CHECK(reused == made);
  // Elsewhere it is made; asked again there, the one just made is reused.
  const FieldParams other{fit.params.theta * 1.1, fit.params.v};
  const Eigen::Matrix3d at_other = searched.parameter_covariance(other);
  CHECK(searched.hessians_reused() == 1);
  CHECK(searched.parameter_covariance(other) == at_other);
  CHECK(searched.hessians_reused() == 2);
  // Not once the measurements or the prior have changed: made again, as a fresh smoother makes it.
  // (Three steps more, so that the fit subset, every 3rd step, holds one of them.)
  const std::vector<Vec2> pos{Vec2(20, 20), Vec2(20, 30), Vec2(30, 20), Vec2(30, 30)};
  for (Smoother* s : {&searched, &fresh})
    for (int k = 151; k <= 153; ++k) s->add(k, pos, {1.0, 2.0, 3.0, 4.0});
  const Eigen::Matrix3d after_add = searched.parameter_covariance(fit.params);
  CHECK(searched.hessians_reused() == 2);
  CHECK(after_add == fresh.parameter_covariance(fit.params));
  CHECK(after_add != reused);
  SmootherPrior wider = searched.prior();
  wider.length *= 1.5;
  for (Smoother* s : {&searched, &fresh}) s->set_prior(wider);
  const Eigen::Matrix3d after_prior = searched.parameter_covariance(fit.params);
  CHECK(searched.hessians_reused() == 2);
  CHECK(after_prior == fresh.parameter_covariance(fit.params));
  CHECK(after_prior != after_add);
}

TEST_CASE("the polish steps with the fit subset's Hessian, scaled, where a search left one", "[recon][smoother]") {
  const Grid g{50, 50, 0.8};
  auto fed = [&](bool scaled) {
    SmootherParams sp;
    sp.length = 8.0;
    sp.polish_scaled_hessian = scaled;
    Smoother sm(g, 0.1, 0.1, sp);
    feed_sweep(sm);
    sm.set_field_params(kSweepTruth);
    sm.fit_prior();
    return sm;
  };
  Smoother scaled = fed(true), stencil = fed(false);
  const FieldParams start{1.1, kSweepTruth.v + Vec2(0.04, -0.03)};
  const Smoother::ParamFit fit = scaled.newton_field_params(start, 20.0, 5.0, 6);
  REQUIRE(fit.converged);
  REQUIRE(stencil.newton_field_params(start, 20.0, 5.0, 6).params.v == fit.params.v);
  const Smoother::ParamFit a = scaled.polish_field_params(fit.params, 20.0, 5.0);
  const Smoother::ParamFit b = stencil.polish_field_params(fit.params, 20.0, 5.0);
  INFO("scaled: theta " << a.params.theta << ", v " << a.params.v.transpose() << " in " << a.evaluations
                        << "; own stencil: theta " << b.params.theta << ", v " << b.params.v.transpose() << " in "
                        << b.evaluations);
  CHECK(a.measurements == b.measurements);
  CHECK(a.lml_start == b.lml_start);
  CHECK(a.evaluations <= 6);
  CHECK(b.evaluations >= 11);
  CHECK(a.lml >= a.lml_start);
  CHECK((a.params.v - b.params.v).norm() < 0.003);
  CHECK(std::abs(a.params.theta / b.params.theta - 1.0) < 0.01);
  CHECK(std::abs(a.lml - b.lml) * a.measurements < 0.05);
  // The last step's polish (the final map's estimate) keeps its own stencil: the same as without.
  const Smoother::ParamFit last_a = scaled.polish_field_params(fit.params, 20.0, 5.0, true);
  const Smoother::ParamFit last_b = stencil.polish_field_params(fit.params, 20.0, 5.0, true);
  CHECK(last_a.evaluations >= 11);
  CHECK(last_a.params.v == last_b.params.v);
  CHECK(last_a.params.theta == last_b.params.theta);
  // Without a Hessian at the estimate (another point), the polish makes its own, as before.
  const FieldParams other{fit.params.theta, fit.params.v + Vec2(0.01, 0.0)};
  const Smoother::ParamFit c = scaled.polish_field_params(other, 20.0, 5.0);
  const Smoother::ParamFit d = stencil.polish_field_params(other, 20.0, 5.0);
  CHECK(c.evaluations == d.evaluations);
  CHECK(c.params.v == d.params.v);
}

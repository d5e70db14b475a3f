#include "rl/env.hpp"

#include <sstream>

#include "common/errors.hpp"

namespace adfield {

void EnvParams::validate(const char* where) const {
  formation.validate(where);
  filter.validate(where);
  require_finite_nonnegative(where, "sigma", sigma);
  require_finite_nonnegative(where, "reward_a", reward_a);
  require_finite_nonnegative(where, "r_max", r_max);
}

std::string EnvParams::describe() const {
  std::ostringstream s;
  s.precision(17);
  s << "h_cells=" << formation.h_cells << " sigma=" << sigma << " reward_a=" << reward_a << " r_max=" << r_max
    << " steps=" << steps << " random_start_frame=" << random_start_frame << " filter=" << filter.sigma << ","
    << filter.q_value << "," << filter.q_gradient << "," << filter.q_hessian << "," << filter.q_hessian_move << ","
    << filter.p0_value << "," << filter.p0_gradient << "," << filter.p0_hessian;
  return s.str();
}

Obs make_obs(const CooperativeKF& kf, const ObsScale& s) {
  return {static_cast<float>(kf.value()) * s.scale[0], static_cast<float>(kf.gradient().x()) * s.scale[1],
          static_cast<float>(kf.gradient().y()) * s.scale[2]};
}

FormationEnv::FormationEnv(std::vector<const FieldSeries*> fields, const EnvParams& params, const ObsScale& scale,
                           std::uint64_t seed)
    : fields_(std::move(fields)),
      params_(params),
      scale_(scale),
      rng_(seed),
      kf_([&] {
        FilterParams fp = params.filter;
        fp.sigma = params.sigma;
        return CooperativeKF(fp, params.formation, fields_.empty() ? 1.0 : fields_.front()->grid.dx);
      }()),
      sensor_(params.sigma, seed ^ 0x5DEECE66DULL) {
  params.validate("FormationEnv");
  if (fields_.empty()) throw ParameterError("FormationEnv: no field");
  for (const FieldSeries* f : fields_)
    if (!f->grid.same_as(fields_.front()->grid))
      throw InputError("fields '" + fields_.front()->name + "' (" + std::to_string(fields_.front()->grid.rows) + "x" +
                       std::to_string(fields_.front()->grid.cols) + ") and '" + f->name + "' (" +
                       std::to_string(f->grid.rows) + "x" + std::to_string(f->grid.cols) +
                       ") have different grids; train on fields of one grid");
  const Grid& g = grid();
  if (g.rows < 2 * params.formation.h_cells + 1 || g.cols < 2 * params.formation.h_cells + 1)
    throw ParameterError("--h: the formation (" + std::to_string(params.formation.view_size()) +
                         " cells wide) does not fit the " + std::to_string(fields_.front()->grid.rows) + "x" +
                         std::to_string(fields_.front()->grid.cols) + " grid");
}

Obs FormationEnv::observe() { return make_obs(kf_, scale_); }

Obs FormationEnv::reset() {
  std::uniform_int_distribution<size_t> pick(0, fields_.size() - 1);
  field_ = fields_[pick(rng_)];
  const int h = params_.formation.h_cells;
  const Grid& g = grid();
  std::uniform_int_distribution<int> row(h, g.rows - 1 - h), col(h, g.cols - 1 - h);
  const int r = row(rng_);
  centre_ = Cell{r, col(rng_)};
  k_ = 0;
  T_ = params_.steps < 0 ? field_->steps : std::min(params_.steps, field_->steps);
  if (params_.random_start_frame && params_.steps > 0) {
    k_ = std::uniform_int_distribution<int>(0, field_->steps - T_)(rng_);
    T_ += k_;
  }
  kf_.init(sensor_.measure(field_->frame(k_), robot_cells(params_.formation, centre_)));
  return observe();
}

StepResult FormationEnv::step(int action) {
  const Cell d = action_delta(action);
  const Cell next{centre_.row + d.row, centre_.col + d.col};
  if (!formation_inside(grid(), params_.formation, next)) return StepResult{observe(), -params_.r_max, true, true};
  centre_ = next;
  ++k_;
  const auto p = sensor_.measure(field_->frame(k_), robot_cells(params_.formation, centre_));
  // The filter assumes no dynamics here (theta = 0, v = 0): nothing is identified during training.
  kf_.predict(Vec2(d.row, d.col) * grid().dx, field_->ts, 0.0, Vec2::Zero());
  kf_.update(p);
  double reward = params_.reward_a * view_sum(field_->frame(k_), params_.formation, centre_);
  const bool done = k_ >= T_;
  if (done) reward += params_.r_max;
  return StepResult{observe(), reward, done, false};
}

std::string FormationEnv::rng_state() const {
  std::ostringstream s;
  s << rng_;
  return s.str() + "\n" + sensor_.state();
}

void FormationEnv::set_rng_state(const std::string& text) {
  const auto nl = text.find('\n');
  if (nl == std::string::npos) throw InputError("checkpoint: corrupt environment generator state");
  std::istringstream s(text.substr(0, nl));
  s >> rng_;
  if (!s) throw InputError("checkpoint: corrupt environment generator state");
  sensor_.set_state(text.substr(nl + 1));
}

}  // namespace adfield

#include "sensing/formation.hpp"

#include <algorithm>
#include <sstream>
#include <string>

#include "common/errors.hpp"

namespace adfield {

namespace {
constexpr Cell kDelta[kNumActions] = {{0, 0}, {-1, 0}, {1, 0}, {0, -1}, {0, 1}, {-1, -1}, {-1, 1}, {1, -1}, {1, 1}};
constexpr const char* kNames[kNumActions] = {"stay",    "up",       "down",      "left",      "right",
                                             "up_left", "up_right", "down_left", "down_right"};
}  // namespace

Cell action_delta(int action) {
  if (action < 0 || action >= kNumActions) throw ParameterError("action_delta: no action " + std::to_string(action));
  return kDelta[action];
}

const char* action_name(int action) {
  if (action < 0 || action >= kNumActions) return "none";
  return kNames[action];
}

void FormationParams::validate(const char* where) const {
  require_at_least(where, "h", h_cells, 1);  // the formation half side, cells
}

std::array<Cell, 4> robot_cells(const FormationParams& f, Cell c) {
  const int h = f.h_cells;
  return {Cell{c.row - h, c.col - h}, Cell{c.row - h, c.col + h}, Cell{c.row + h, c.col - h},
          Cell{c.row + h, c.col + h}};
}

std::array<Vec2, 4> robot_offsets(const FormationParams& f, double dx) {
  const double a = f.h_cells * dx;
  return {Vec2(-a, -a), Vec2(-a, a), Vec2(a, -a), Vec2(a, a)};
}

bool formation_inside(const Grid& g, const FormationParams& f, Cell c) {
  const int h = f.h_cells;
  return c.row - h >= 0 && c.row + h < g.rows && c.col - h >= 0 && c.col + h < g.cols;
}

Sensor::Sensor(double sigma, std::uint64_t seed) : sigma_(sigma), rng_(seed), normal_(0.0, 1.0) {
  require_finite_nonnegative("Sensor", "sigma", sigma);
}

std::array<double, 4> Sensor::measure_at(const Eigen::Ref<const Frame>& z, const std::array<Vec2, 4>& positions) {
  std::array<double, 4> p{};
  for (size_t i = 0; i < 4; ++i) {
    const Vec2& raw = positions[i];
    if (!raw.allFinite())
      throw ParameterError("Sensor::measure: robot " + std::to_string(i) + " has no finite position");
    // The field is zero on and beyond the boundary ring (Dirichlet): a robot off the grid (high
    // fidelity, steering by drifting odometry) reads the nearest edge cell, which is 0.
    const double rmax = static_cast<double>(z.rows() - 1), cmax = static_cast<double>(z.cols() - 1);
    const Vec2 q(std::clamp(raw.x(), 0.0, rmax), std::clamp(raw.y(), 0.0, cmax));
    const Eigen::Index r0 = std::min<Eigen::Index>(static_cast<Eigen::Index>(q.x()), z.rows() - 1),
                       c0 = std::min<Eigen::Index>(static_cast<Eigen::Index>(q.y()), z.cols() - 1);
    const double fr = q.x() - static_cast<double>(r0), fc = q.y() - static_cast<double>(c0);
    double v = z(r0, c0);
    if (fr > 0 || fc > 0) {
      const Eigen::Index r1 = std::min<Eigen::Index>(r0 + 1, z.rows() - 1),
                         c1 = std::min<Eigen::Index>(c0 + 1, z.cols() - 1);
      v = (1 - fr) * ((1 - fc) * z(r0, c0) + fc * z(r0, c1)) + fr * ((1 - fc) * z(r1, c0) + fc * z(r1, c1));
    }
    p[i] = v + sigma_ * normal_(rng_);
  }
  return p;
}

std::string Sensor::state() const {
  std::ostringstream s;
  s << rng_ << ' ' << normal_;
  return s.str();
}

void Sensor::set_state(const std::string& text) {
  std::istringstream s(text);
  s >> rng_ >> normal_;
  if (!s) throw InputError("Sensor: corrupt generator state");
}

std::array<double, 4> Sensor::measure(const Eigen::Ref<const Frame>& z, const std::array<Cell, 4>& robots) {
  std::array<double, 4> p{};
  for (int i = 0; i < 4; ++i) {
    const Cell& r = robots[static_cast<size_t>(i)];
    if (r.row < 0 || r.row >= z.rows() || r.col < 0 || r.col >= z.cols())
      throw ParameterError("Sensor::measure: robot " + std::to_string(i) + " at cell (" + std::to_string(r.row) + ", " +
                           std::to_string(r.col) + ") is outside the grid");
    p[static_cast<size_t>(i)] = z(r.row, r.col) + sigma_ * normal_(rng_);
  }
  return p;
}

}  // namespace adfield

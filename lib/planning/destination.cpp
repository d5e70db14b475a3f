#include "planning/destination.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "common/errors.hpp"

namespace adfield {

void DestinationParams::validate(const char* where) const {
  require_at_least(where, "destination-distance", distance_cells, 1);
  require_at_least(where, "destination-candidates", candidates, 1);
  require_finite_positive(where, "destination-temperature", temperature);
  require_finite_positive(where, "destination uncertainty_temperature", uncertainty_temperature);
}

int default_destination_distance(DestinationRule r) { return r == DestinationRule::uncertainty ? 55 : 35; }

const char* destination_rule_name(DestinationRule r) {
  switch (r) {
    case DestinationRule::source:
      return "source";
    case DestinationRule::toward:
      return "toward";
    case DestinationRule::uncertainty:
      return "uncertainty";
  }
  return "?";
}

DestinationRule parse_destination_rule(const std::string& option, const std::string& name) {
  for (DestinationRule r : {DestinationRule::source, DestinationRule::toward, DestinationRule::uncertainty})
    if (name == destination_rule_name(r)) return r;
  throw UsageError(option + ": expected source, toward or uncertainty (got '" + name + "')");
}

void VisitedMap::mark(const FormationParams& f, Cell c) {
  const int h = f.h_cells;
  for (int r = std::max(0, c.row - h); r <= std::min(rows_ - 1, c.row + h); ++r)
    for (int q = std::max(0, c.col - h); q <= std::min(cols_ - 1, c.col + h); ++q)
      v_[static_cast<size_t>(r * cols_ + q)] = 1;
}

bool VisitedMap::unvisited_centroid(Vec2& out) const {
  double sr = 0, sc = 0, n = 0;
  for (int r = 0; r < rows_; ++r)
    for (int c = 0; c < cols_; ++c)
      if (!v_[static_cast<size_t>(r * cols_ + c)]) sr += r, sc += c, n += 1;
  if (n == 0) return false;
  out = Vec2(sr / n, sc / n);
  return true;
}

namespace {
// The candidates of Alg. 2: at distance d in p.candidates directions, where the formation fits
// and that are not visited, without repeats.
std::vector<Cell> candidate_cells(const Grid& g, const FormationParams& f, const VisitedMap& visited, Cell centre,
                                  const DestinationParams& p) {
  std::vector<Cell> out;
  const double kPi = 3.14159265358979323846;
  for (int i = 0; i < p.candidates; ++i) {
    const double a = 2.0 * kPi * i / p.candidates;
    const Cell c{static_cast<int>(std::lround(centre.row + p.distance_cells * std::cos(a))),
                 static_cast<int>(std::lround(centre.col + p.distance_cells * std::sin(a)))};
    if (!formation_inside(g, f, c) || visited.visited(c)) continue;
    if (std::find(out.begin(), out.end(), c) != out.end()) continue;
    out.push_back(c);
  }
  return out;
}
}  // namespace

bool choose_destination(const Grid& g, const FormationParams& f, const VisitedMap& visited, Cell centre,
                        const DestinationParams& p, std::mt19937_64& rng, DestinationChoice& out) {
  out.candidates.clear();
  out.weights.clear();
  Vec2 cu;
  if (!visited.unvisited_centroid(cu)) return false;
  const Vec2 rc(centre.row, centre.col);
  out.candidates = candidate_cells(g, f, visited, centre, p);
  for (const Cell& c : out.candidates) {
    const Vec2 ci(c.row, c.col);
    // Eq. (22): the angle term, then the distance along the ray from c_i to r_c to the first
    // visited cell (r_c itself is visited, so the walk ends).
    const Vec2 u = p.rule == DestinationRule::source ? Vec2(rc - cu) : Vec2(cu - rc);
    const Vec2 w = p.rule == DestinationRule::source ? Vec2(ci - cu) : Vec2(ci - rc);
    const double cosang = u.norm() > 0 && w.norm() > 0 ? u.dot(w) / (u.norm() * w.norm()) : 0.0;
    const Vec2 dir = (rc - ci) / (rc - ci).norm();
    double dist = (rc - ci).norm();
    for (double s = 0; s <= (rc - ci).norm(); s += 0.5) {
      const Vec2 q = ci + s * dir;
      const Cell qc{static_cast<int>(std::lround(q.x())), static_cast<int>(std::lround(q.y()))};
      if (qc.row >= 0 && qc.row < g.rows && qc.col >= 0 && qc.col < g.cols && visited.visited(qc)) {
        dist = (Vec2(qc.row, qc.col) - ci).norm();
        break;
      }
    }
    out.weights.push_back(cosang * dist);
  }
  if (out.candidates.empty()) return false;
  // Eq. (23): draw with probability proportional to exp(w / temperature) (shifted by the largest
  // weight, which leaves the probabilities unchanged and keeps exp finite).
  const double wmax = *std::max_element(out.weights.begin(), out.weights.end());
  std::vector<double> prob;
  for (double w : out.weights) prob.push_back(std::exp((w - wmax) / p.temperature));
  std::discrete_distribution<size_t> draw(prob.begin(), prob.end());
  out.chosen = out.candidates[draw(rng)];
  return true;
}

bool choose_destination_uncertainty(const Grid& g, const FormationParams& f, const VisitedMap& visited, Cell centre,
                                    const DestinationParams& p, const Frame& mean, const Frame& sd,
                                    std::mt19937_64& rng, DestinationChoice& out) {
  out.candidates = candidate_cells(g, f, visited, centre, p);
  out.weights.clear();
  if (out.candidates.empty()) return false;
  const int h = f.h_cells;
  double wmax = 0;
  for (const Cell& c : out.candidates) {
    double score = 0;
    for (int r = c.row - h; r <= c.row + h; ++r)
      for (int q = c.col - h; q <= c.col + h; ++q) {
        const double s = sd(r, q), m = mean(r, q);
        if (!(s > 0)) continue;
        const double u = m / s;
        const double pos = m * 0.5 * std::erfc(-u / std::sqrt(2.0)) +
                           s * std::exp(-0.5 * u * u) / std::sqrt(2.0 * 3.14159265358979323846);
        score += s * s * pos;
      }
    out.weights.push_back(score);
    wmax = std::max(wmax, score);
  }
  std::vector<double> prob;
  for (double& w : out.weights) {
    w = wmax > 0 ? w / wmax : 1.0;
    prob.push_back(std::exp((w - 1.0) / p.uncertainty_temperature));
  }
  std::discrete_distribution<size_t> draw(prob.begin(), prob.end());
  out.chosen = out.candidates[draw(rng)];
  return true;
}

}  // namespace adfield

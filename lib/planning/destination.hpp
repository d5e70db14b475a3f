#pragma once
// Destination selection (the source's Alg. 2, eqs. 22-23): candidates at distance d from the
// centre, pruned to those where the formation fits and that are not yet visited; weight
//   w_i = cos angle(r_c - C_u, c_i - C_u) * |c_i - r_v,i|
// with C_u the centroid of the unvisited cells and r_v,i the first visited cell on the ray from
// c_i towards r_c; one is drawn with probability proportional to exp(w_i / temperature).
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "planning/planner.hpp"

namespace adfield {

/// source: the weight above. toward: cos angle(C_u - r_c, c_i - r_c) instead, preferring
/// candidates in the direction of the unvisited centroid (an option beside the source's rule).
/// uncertainty: the candidate whose view scope holds the most posterior variance weighted by the
/// expected concentration, sum over the scope of sd^2 E[z+] with E[z+] = mu Phi(mu/sd) + sd phi(mu/sd)
/// (the mean of the positive part under the smoother's Gaussian posterior); weights are scores
/// divided by the largest, drawn with exp(w / uncertainty_temperature). Needs the smoother.
enum class DestinationRule { source, toward, uncertainty };

/// The candidates' distance d a rule uses by default, cells: the source's 35 for source and toward;
/// 55 for uncertainty, chosen on the tune suite (docs/experiments.md): farther destinations find the
/// blobs a nearer one leaves unseen.
int default_destination_distance(DestinationRule r);

struct DestinationParams {
  int distance_cells = 35;   ///< d
  int candidates = 72;       ///< directions tried, evenly spaced over the circle
  double temperature = 1.0;  ///< cells; exp(w / temperature)
  DestinationRule rule = DestinationRule::toward;
  double uncertainty_temperature = 0.1;  ///< rule uncertainty: on weights scaled to [0, 1]

  void validate(const char* where) const;
};

/// Cells covered by any view scope so far.
class VisitedMap {
 public:
  explicit VisitedMap(const Grid& g) : rows_(g.rows), cols_(g.cols), v_(static_cast<size_t>(g.rows * g.cols), 0) {}
  void mark(const FormationParams& f, Cell centre);
  bool visited(Cell c) const { return v_[static_cast<size_t>(c.row * cols_ + c.col)] != 0; }
  /// Centroid of the unvisited cells (row, col); false when every cell is visited.
  bool unvisited_centroid(Vec2& out) const;

 private:
  int rows_, cols_;
  std::vector<char> v_;
};

/// Candidates and weights, and the chosen one; chosen.k is left to the caller. Returns false when
/// no candidate survives the pruning.
bool choose_destination(const Grid& g, const FormationParams& f, const VisitedMap& visited, Cell centre,
                        const DestinationParams& p, std::mt19937_64& rng, DestinationChoice& out);
/// Rule uncertainty: the same candidates, weighted by the posterior (mean, sd over the grid).
bool choose_destination_uncertainty(const Grid& g, const FormationParams& f, const VisitedMap& visited, Cell centre,
                                    const DestinationParams& p, const Frame& mean, const Frame& sd,
                                    std::mt19937_64& rng, DestinationChoice& out);
/// "source", "toward", "uncertainty"; parse throws UsageError naming the option.
const char* destination_rule_name(DestinationRule r);
DestinationRule parse_destination_rule(const std::string& option, const std::string& name);

}  // namespace adfield

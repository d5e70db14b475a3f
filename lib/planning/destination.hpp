#pragma once
// Destination selection (the source's Alg. 2, eqs. 22-23): candidates at distance d from the
// centre, pruned to those where the formation fits and that are not yet visited; weight
//   w_i = cos angle(r_c - C_u, c_i - C_u) * |c_i - r_v,i|
// with C_u the centroid of the unvisited cells and r_v,i the first visited cell on the ray from
// c_i towards r_c; one is drawn with probability proportional to exp(w_i / temperature).
#include <cstdint>
#include <random>
#include <vector>

#include "planning/planner.hpp"

namespace adfield {

/// source: the weight above. toward: cos angle(C_u - r_c, c_i - r_c) instead, preferring
/// candidates in the direction of the unvisited centroid (an option beside the source's rule).
enum class DestinationRule { source, toward };

struct DestinationParams {
  int distance_cells = 35;   ///< d
  int candidates = 72;       ///< directions tried, evenly spaced over the circle
  double temperature = 1.0;  ///< cells; exp(w / temperature)
  DestinationRule rule = DestinationRule::toward;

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

}  // namespace adfield

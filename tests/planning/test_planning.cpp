#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>

#include "common/errors.hpp"
#include "planning/destination.hpp"
#include "planning/detector.hpp"
#include "planning/full_planner.hpp"

using namespace adfield;

TEST_CASE("the detector fires after W stationary states and not before", "[planning]") {
  StationaryDetector d(DetectorParams{30, 13.0, 0.3});
  for (int i = 0; i < 29; ++i) CHECK_FALSE(d.add(15.0, Vec2(0.1, -0.1)));
  CHECK(d.add(15.0, Vec2(0.1, -0.1)));
  // One large gradient moves the mean past epsilon (30 * 0.3 = 9 in the sum).
  CHECK_FALSE(d.add(15.0, Vec2(12.0, 0.0)));
  d.reset();
  for (int i = 0; i < 40; ++i) CHECK_FALSE(d.add(12.9, Vec2::Zero()));  // below z_min
  CHECK_THROWS_AS(StationaryDetector(DetectorParams{0, 13.0, 0.3}), ParameterError);
}

TEST_CASE("the detector tells a plume too weak to detect from a detection and from nothing", "[planning]") {
  StationaryDetector d(DetectorParams{30, 13.0, 0.3});  // z_lost 1
  for (int i = 0; i < 29; ++i) {
    d.add(8.0, Vec2(0.1, -0.1));
    CHECK_FALSE(d.settled());  // the window is not full yet
  }
  CHECK_FALSE(d.add(8.0, Vec2(0.1, -0.1)));  // below z_min: no detection ...
  CHECK(d.settled());                        // ... but stationary
  CHECK_FALSE(d.lost());
  CHECK_FALSE(d.add(8.0, Vec2(12.0, 0.0)));  // a large gradient: still climbing
  CHECK_FALSE(d.settled());
  d.reset();
  for (int i = 0; i < 30; ++i) d.add(15.0, Vec2::Zero());
  CHECK_FALSE(d.settled());  // a detection, not a weak plume
  d.reset();
  for (int i = 0; i < 30; ++i) d.add(0.5, Vec2::Zero());
  CHECK_FALSE(d.settled());  // nothing in view: lost
  CHECK(d.lost());
}

TEST_CASE("destination candidates are at distance d, inside and unvisited", "[planning]") {
  const Grid g{100, 100, 0.8};
  const FormationParams f{5};
  VisitedMap visited(g);
  const Cell centre{30, 30};
  visited.mark(f, centre);
  DestinationParams p;
  p.rule = DestinationRule::source;
  std::mt19937_64 rng(1);
  DestinationChoice d;
  REQUIRE(choose_destination(g, f, visited, centre, p, rng, d));
  REQUIRE(d.candidates.size() == d.weights.size());
  CHECK(d.candidates.size() < 72u);  // those that would take a robot off the grid are pruned
  for (const Cell& c : d.candidates) {
    CHECK(formation_inside(g, f, c));
    CHECK(std::hypot(c.row - centre.row, c.col - centre.col) == Approx(35.0).margin(0.71));
  }
  CHECK(std::find(d.candidates.begin(), d.candidates.end(), d.chosen) != d.candidates.end());
  // Eq. (22) by hand for one candidate: only the centre's view scope is visited, so the ray from
  // c to r_c first meets it h cells (rounded onto the grid) before r_c.
  Vec2 cu;
  REQUIRE(visited.unvisited_centroid(cu));
  const Cell c0 = d.candidates.front();
  const Vec2 rc(centre.row, centre.col), ci(c0.row, c0.col);
  const double cosang = (rc - cu).dot(ci - cu) / ((rc - cu).norm() * (ci - cu).norm());
  CHECK(d.weights.front() / cosang == Approx(35.0 - 5.0).margin(1.5));
  // Everything visited: no destination.
  VisitedMap all(g);
  for (int r = 0; r < 100; r += 5)
    for (int c = 0; c < 100; c += 5) all.mark(f, Cell{r, c});
  CHECK_FALSE(choose_destination(g, f, all, centre, p, rng, d));
}

TEST_CASE("the toward rule heads for the unvisited part of the field", "[planning]") {
  const Grid g{100, 100, 0.8};
  const FormationParams f{5};
  VisitedMap visited(g);
  for (int r = 0; r < 100; r += 5)
    for (int c = 0; c < 50; c += 5) visited.mark(f, Cell{r, c});  // the left half is mapped
  DestinationParams p;
  p.rule = DestinationRule::toward;
  std::mt19937_64 rng(3);
  DestinationChoice d;
  for (int i = 0; i < 20; ++i) {
    REQUIRE(choose_destination(g, f, visited, Cell{50, 40}, p, rng, d));
    CHECK(d.chosen.col > 55);
  }
}

TEST_CASE("the uncertainty rule goes where variance meets expected concentration", "[planning]") {
  const Grid g{100, 100, 0.8};
  const FormationParams f{5};
  VisitedMap visited(g);
  visited.mark(f, Cell{50, 50});
  DestinationParams p;
  p.rule = DestinationRule::uncertainty;
  // Uncertain everywhere (sd 1) with mean 0, except: north (row 15) uncertain and likely
  // concentrated (mean 5, sd 3); south (row 85) as uncertain but surely empty (mean -20, so
  // E[z+] ~ 0); east (col 85) certain (sd 0.01) and concentrated.
  Frame mean = Frame::Zero(g.rows, g.cols), sd = Frame::Constant(g.rows, g.cols, 1.0);
  mean.block(5, 40, 20, 20) = 5.0;
  sd.block(5, 40, 20, 20) = 3.0;
  mean.block(75, 40, 20, 20) = -20.0;
  sd.block(75, 40, 20, 20) = 3.0;
  mean.block(40, 75, 20, 20) = 8.0;
  sd.block(40, 75, 20, 20) = 0.01;
  std::mt19937_64 rng(5);
  DestinationChoice d;
  int north = 0;
  for (int i = 0; i < 50; ++i) {
    REQUIRE(choose_destination_uncertainty(g, f, visited, Cell{50, 50}, p, mean, sd, rng, d));
    north += d.chosen.row < 25;
    // Weights are scaled to the best candidate.
    CHECK(*std::max_element(d.weights.begin(), d.weights.end()) == 1.0);
  }
  CHECK(north >= 45);
  // No candidate left: false, as the other rules.
  VisitedMap all(g);
  for (int r = 0; r < 100; r += 5)
    for (int c = 0; c < 100; c += 5) all.mark(f, Cell{r, c});
  CHECK_FALSE(choose_destination_uncertainty(g, f, all, Cell{50, 50}, p, mean, sd, rng, d));
  CHECK(parse_destination_rule("--destination-rule", "uncertainty") == DestinationRule::uncertainty);
  CHECK_THROWS_AS(parse_destination_rule("--destination-rule", "nearest"), UsageError);
}

namespace {
// A controller that climbs to a fixed cell and stays there, reading nothing from the filter.
class ClimbTo : public Planner {
 public:
  explicit ClimbTo(Cell goal) : goal_(goal) {}
  int act(const PlannerInput& in) override { return step_towards(in.centre, goal_); }
  std::string name() const override { return "climb"; }

 private:
  Cell goal_;
};
}  // namespace

TEST_CASE("the full planner leaves a plume too weak to detect unless told to stay", "[planning]") {
  const Grid g{100, 100, 0.8};
  const FormationParams f{5};
  FilterParams fp;
  CooperativeKF kf(fp, f, g.dx);
  kf.init({8.0, 8.0, 8.0, 8.0});  // a flat z of 8 everywhere: stationary, below z_min = 13
  for (bool search : {true, false}) {
    FullPlannerParams p;
    p.detector = DetectorParams{10, 13.0, 0.3};
    p.detector.search_when_settled = search;
    FullPlanner planner(std::make_unique<ClimbTo>(Cell{50, 50}), p, 7, "full");
    Cell c{50, 50};
    int transit = 0;
    for (int k = 0; k < 60; ++k) {
      const int a = planner.act(PlannerInput{k, c, kf, g, f});
      transit += planner.mode() == Mode::transit;
      const Cell d = action_delta(a);
      c = Cell{c.row + d.row, c.col + d.col};
    }
    const PlannerLog& log = *planner.log();
    INFO("search " << search);
    CHECK(log.detections.empty());
    if (search) {
      REQUIRE(!log.destinations.empty());
      CHECK(log.destinations.front().k == 10);  // settled after W = 10 states, chosen at the next step
      CHECK(transit > 0);
    } else {
      CHECK(log.destinations.empty());
      CHECK(transit == 0);
    }
  }
}

TEST_CASE("the full planner cycles control, identification and transit", "[planning]") {
  const Grid g{100, 100, 0.8};
  const FormationParams f{5};
  FullPlannerParams p;
  p.detector = DetectorParams{10, 13.0, 0.3};
  p.identify_steps = 20;
  FullPlanner planner(std::make_unique<ClimbTo>(Cell{50, 50}), p, 7, "full");
  // The filter sees a peak everywhere (z 20, zero gradient): a constant state.
  FilterParams fp;
  CooperativeKF kf(fp, f, g.dx);
  kf.init({20.0, 20.0, 20.0, 20.0});
  Cell c{50, 50};
  const IdentifySchedule s;
  std::vector<Mode> modes;
  int window = -1, window_at = -1;
  for (int k = 0; k < 120; ++k) {
    const int w = planner.identify_window(k, s);
    if (w >= 0 && window < 0) window = w, window_at = k;
    const int a = planner.act(PlannerInput{k, c, kf, g, f});
    modes.push_back(planner.mode());
    const Cell d = action_delta(a);
    c = Cell{c.row + d.row, c.col + d.col};
  }
  const PlannerLog& log = *planner.log();
  // The detector needs W = 10 states: it fires at k = 9; identification runs M = 20 steps.
  REQUIRE(log.detections.size() >= 1);
  CHECK(log.detections.front() == 9);
  CHECK(modes[10] == Mode::identify);
  CHECK(window == 9);
  CHECK(window_at == 29);
  REQUIRE(log.destinations.size() >= 1);
  CHECK(log.destinations.front().k == 29);
  CHECK(modes[29] == Mode::transit);
  // Transit: straight to the destination, then control (the controller walks back to 50, 50).
  const Cell dest = log.destinations.front().chosen;
  const int transit_steps = std::max(std::abs(dest.row - 50), std::abs(dest.col - 50));
  CHECK(modes[static_cast<size_t>(29 + transit_steps - 1)] == Mode::transit);
  CHECK(modes[static_cast<size_t>(29 + transit_steps)] == Mode::control);
  // A planner without an identification phase offers the schedule's windows.
  ClimbTo plain(Cell{50, 50});
  CHECK(plain.identify_window(50, s) == -1);  // fewer than 60 steps recorded
  CHECK(plain.identify_window(75, s) == 16);  // every 25 steps, the last 60
  CHECK(plain.identify_window(76, s) == -1);
}

TEST_CASE("after its identification phases the full planner goes straight to new destinations", "[planning]") {
  const Grid g{100, 100, 0.8};
  const FormationParams f{5};
  FilterParams fp;
  CooperativeKF kf(fp, f, g.dx);
  kf.init({20.0, 20.0, 20.0, 20.0});  // a peak everywhere: the detector fires after every W states
  for (int phases : {0, 1, 2}) {
    FullPlannerParams p;
    p.detector = DetectorParams{10, 13.0, 0.3};
    p.identify_steps = 20;
    p.identify_phases = phases;
    FullPlanner planner(std::make_unique<ClimbTo>(Cell{50, 50}), p, 7, "full");
    Cell c{50, 50};
    int windows = 0, identify_steps = 0;
    for (int k = 0; k < 400; ++k) {
      windows += planner.identify_window(k, IdentifySchedule{}) >= 0;
      const int a = planner.act(PlannerInput{k, c, kf, g, f});
      identify_steps += planner.mode() == Mode::identify;
      const Cell d = action_delta(a);
      c = Cell{c.row + d.row, c.col + d.col};
    }
    const size_t detections = planner.log()->detections.size();
    INFO("phases " << phases << ": " << detections << " detections, " << windows << " windows");
    REQUIRE(detections >= 3);
    if (phases == 0)
      CHECK(windows >= static_cast<int>(detections) - 1);  // every detection (the last may be cut off)
    else
      CHECK(windows == phases);
    CHECK(identify_steps >= 20 * windows);
  }
  FullPlannerParams bad;
  bad.identify_phases = -1;
  CHECK_THROWS_AS(bad.validate("test"), ParameterError);
}

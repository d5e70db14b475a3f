#include <catch2/catch.hpp>
#include <cmath>

#include "common/errors.hpp"
#include "sensing/formation.hpp"

using namespace adfield;

TEST_CASE("the formation's robots sit at the corners of the view scope", "[sensing]") {
  const FormationParams f{5};
  CHECK(f.view_size() == 11);
  const auto r = robot_cells(f, Cell{20, 30});
  CHECK(r[0] == Cell{15, 25});
  CHECK(r[1] == Cell{15, 35});
  CHECK(r[2] == Cell{25, 25});
  CHECK(r[3] == Cell{25, 35});
  const auto d = robot_offsets(f, 0.8);
  CHECK(d[3].x() == Approx(4.0));
  CHECK(d[1].x() == Approx(-4.0));
  CHECK(d[1].y() == Approx(4.0));
  const Grid g{100, 100, 0.8};
  CHECK(formation_inside(g, f, Cell{5, 94}));
  CHECK_FALSE(formation_inside(g, f, Cell{4, 50}));
  CHECK_FALSE(formation_inside(g, f, Cell{50, 95}));
  CHECK_THROWS_AS(FormationParams{0}.validate("t"), ParameterError);
}

TEST_CASE("actions move by at most one cell per axis", "[sensing]") {
  CHECK(action_delta(static_cast<int>(Action::up)) == Cell{-1, 0});
  CHECK(action_delta(static_cast<int>(Action::down_left)) == Cell{1, -1});
  for (int a = 0; a < kNumActions; ++a) {
    const Cell d = action_delta(a);
    CHECK(std::abs(d.row) <= 1);
    CHECK(std::abs(d.col) <= 1);
  }
  CHECK_THROWS_AS(action_delta(9), ParameterError);
}

TEST_CASE("measurements are the field plus seeded Gaussian noise", "[sensing]") {
  const Frame z = Frame::Constant(20, 20, 3.0);
  const auto cells = robot_cells(FormationParams{5}, Cell{10, 10});
  Sensor a(0.1, 42), b(0.1, 42), c(0.1, 43);
  double sum = 0, sum2 = 0;
  const int n = 20000;
  bool differs = false;
  for (int i = 0; i < n; ++i) {
    const auto pa = a.measure(z, cells), pb = b.measure(z, cells), pc = c.measure(z, cells);
    REQUIRE(pa == pb);  // same seed, same values
    differs = differs || pa != pc;
    for (double p : pa) {
      sum += p - 3.0;
      sum2 += (p - 3.0) * (p - 3.0);
    }
  }
  CHECK(differs);
  const double m = sum / (4 * n), sd = std::sqrt(sum2 / (4 * n) - m * m);
  // 80000 samples: the mean's standard error is 0.1/283 = 3.5e-4 (bound: 4 of them); the std's
  // relative standard error is 1/sqrt(2n) = 0.25 % (bound: 1 %).
  CHECK(std::abs(m) < 1.5e-3);
  CHECK(sd == Approx(0.1).epsilon(0.01));
  Sensor exact(0.0, 1);
  CHECK(exact.measure(z, cells)[2] == 3.0);
  CHECK_THROWS_AS(exact.measure(z, robot_cells(FormationParams{5}, Cell{2, 10})), ParameterError);
  CHECK_THROWS_AS(Sensor(-0.1, 1), ParameterError);
}

TEST_CASE("measure_at equals measure on the cells and is bilinear between them", "[sensing]") {
  Frame z(20, 30);
  for (int r = 0; r < 20; ++r)
    for (int c = 0; c < 30; ++c) z(r, c) = std::sin(0.3 * r) + 0.1 * c * c;
  FormationParams f;
  f.h_cells = 3;
  const Cell centre{8, 12};
  const auto cells = robot_cells(f, centre);
  std::array<Vec2, 4> pos;
  for (size_t i = 0; i < 4; ++i) pos[i] = Vec2(cells[i].row, cells[i].col);
  Sensor a(0.1, 42), b(0.1, 42);
  for (int k = 0; k < 5; ++k) CHECK(a.measure(z, cells) == b.measure_at(z, pos));
  // Exact for a bilinear field; off the grid the edge cell.
  Frame lin(20, 30);
  for (int r = 0; r < 20; ++r)
    for (int c = 0; c < 30; ++c) lin(r, c) = 2.0 + 0.5 * r - 0.25 * c + 0.01 * r * c;
  Sensor exact(0.0, 1);
  const std::array<Vec2, 4> q{Vec2(3.25, 4.5), Vec2(10.9, 0.1), Vec2(18.5, 28.75), Vec2(-3.0, 40.0)};
  const auto m = exact.measure_at(lin, q);
  for (size_t i = 0; i < 3; ++i) {
    const double r = q[i].x(), c = q[i].y();
    CHECK(m[i] == Approx(2.0 + 0.5 * r - 0.25 * c + 0.01 * r * c).epsilon(1e-12));
  }
  CHECK(m[3] == lin(0, 29));
}

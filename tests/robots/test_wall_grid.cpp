// The wall grid against testing every wall (nearest wall, ray-casts, the crossing-number rule) on
// random walls, and the arena checks it carries: large arenas accepted, every kind of crossing
// found and reported with its file line, the vertex limit checked first.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <random>
#include <string>

#include "common/errors.hpp"
#include "robots/arena.hpp"
#include "robots/wall_grid.hpp"

using namespace adfield;
using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;
using V = Eigen::Vector2d;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// The ray-cast of Arena before the grid: every wall tested.
double brute_raycast(const std::vector<Segment>& walls, const V& o, const V& d, double max_range) {
  double best = kInf;
  for (const Segment& s : walls) {
    const V e = s.b - s.a;
    const double den = cross(d, e);
    if (std::abs(den) < 1e-15) continue;
    const V w = s.a - o;
    const double t = cross(w, e) / den, u = cross(w, d) / den;
    if (t >= 0 && u >= 0 && u <= 1 && t < best) best = t;
  }
  return best <= max_range ? best : kInf;
}

/// A star-shaped polygon of n vertices (simple: the vertices in angle order), closed: a wavy
/// circle with a little noise, the way an outline traced from an occupancy grid looks.
std::vector<V> star(int n, double radius, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> jitter(0.999, 1.0);
  std::vector<V> p;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n, r = radius * (1 + 0.2 * std::sin(5 * a)) * jitter(rng);
    p.emplace_back(r * std::cos(a), r * std::sin(a));
  }
  p.push_back(p.front());
  return p;
}

std::vector<V> box(double x0, double y0, double x1, double y1) {
  return {V(x0, y0), V(x1, y0), V(x1, y1), V(x0, y1), V(x0, y0)};
}

}  // namespace

TEST_CASE("the wall grid finds what testing every wall finds", "[robots]") {
  std::mt19937_64 rng(41);
  std::uniform_real_distribution<double> u(-10, 10), ang(-M_PI, M_PI), len(0.01, 3);
  for (int walls : {1, 5, 60, 800}) {
    std::vector<Segment> segs;
    for (int i = 0; i < walls; ++i) {
      const V a(u(rng), u(rng));
      const double t = ang(rng), l = walls > 100 ? len(rng) : 4 * len(rng);
      segs.push_back({a, a + l * V(std::cos(t), std::sin(t))});
    }
    if (walls == 60) segs.push_back({V(-3, 2), V(4, 2)});  // an axis-parallel wall, and rays along it
    const WallGrid g(segs);
    INFO(walls << " walls in " << g.columns() << " x " << g.rows() << " cells");
    for (int q = 0; q < 2000; ++q) {
      const V p(1.3 * u(rng), 1.3 * u(rng));  // some outside the walls' box
      const double r = q % 3 ? 0.3 : 6.0;
      int bi = -1;
      double bd = kInf;
      for (size_t i = 0; i < segs.size(); ++i) {
        const double d = segment_distance(p, segs[i]);
        if (d < bd) bd = d, bi = static_cast<int>(i);
      }
      const auto [gi, gd] = g.nearest(p, r);
      if (bd <= r) {
        REQUIRE(gi == bi);
        REQUIRE(gd == bd);
      } else {
        REQUIRE(gi == -1);
      }
      const double t = q % 50 == 0 ? 0.0 : ang(rng);  // some along the axes
      const V d(std::cos(t), std::sin(t));
      for (double range : {2.0, 40.0}) REQUIRE(g.raycast(p, d, range) == brute_raycast(segs, p, d, range));
      int crossings = 0, once = 0;
      for (const Segment& s : segs)
        if ((s.a.y() > p.y()) != (s.b.y() > p.y()) &&
            p.x() < s.a.x() + (p.y() - s.a.y()) * (s.b.x() - s.a.x()) / (s.b.y() - s.a.y()))
          ++crossings;
      g.crossings_right(p, 0, static_cast<uint32_t>(segs.size()), [&](uint32_t) { ++once; });
      REQUIRE(once == crossings);
    }
  }
}

TEST_CASE("the grid stays small for any extent", "[robots]") {
  // A 1000 km room: a handful of cells, not 1 cm samples of 4000 km of wall.
  const WallGrid huge({{V(0, 0), V(1e6, 0)}, {V(1e6, 0), V(1e6, 1e6)}, {V(1e6, 1e6), V(0, 1e6)}, {V(0, 1e6), V(0, 0)}});
  CHECK(huge.columns() * huge.rows() <= 64);
  CHECK(huge.raycast(V(5e5, 5e5), V(1, 0), 1e7) == 5e5);
  CHECK(huge.nearest(V(3, 5e5), 10).first == 3);
  std::mt19937_64 rng(3);
  const auto s = star(200000, 50, rng);
  std::vector<Segment> walls;
  for (size_t i = 0; i + 1 < s.size(); ++i) walls.push_back({s[i], s[i + 1]});
  const WallGrid g(walls);
  CHECK(g.columns() * g.rows() <= 8.1 * 200000);
  CHECK(g.cell_pairs() < 40 * 200000);  // an outline of 200k edges: a few dozen pairs per edge
}

TEST_CASE("large arenas are accepted and their crossings found", "[robots]") {
  std::mt19937_64 rng(7);
  auto outline = star(200000, 50, rng);
  const Arena big(outline, {box(-1, -1, 1, 1)}, 0.05, "big", "test");
  CHECK(big.walls().size() == 200004u);
  CHECK(big.free(V(2, 0), 0.1));
  CHECK_FALSE(big.free(V(0, 0), 0.0));  // inside the obstacle
  CHECK_FALSE(big.free(V(60, 0), 0.0));
  // A vertex moved across the room, just outside the far wall: its edges cross that wall.
  outline[1000] = 1.1 * outline[101000];
  CHECK_THROWS_WITH(Arena(outline, {}, 0.05, "big", "test"), Contains("outline: edges") && Contains("cross"));
  // One vertex more than the limit: refused before any other check (this outline is not even closed).
  std::vector<V> many(kMaxArenaVertices + 1, V(0, 0));
  CHECK_THROWS_WITH(Arena(many, {}, 0.05, "many", "test"), Contains("1000001 vertices, more than the 1000000"));
  // A comb of 30 000 teeth 0.1 mm apart: simple, but a grid cell holds thousands of edges. Refused
  // with the reason instead of testing 10^9 pairs.
  std::vector<V> comb;
  const double d = 1e-4;
  for (int i = 0; i < 30000; ++i) {
    const double x = i * d;
    comb.insert(comb.end(), {V(x, 0), V(x, 1), V(x + d / 2, 1), V(x + d / 2, 0)});
  }
  comb.insert(comb.end(), {V(30000 * d, 0), V(30000 * d, -1), V(0, -1), V(0, 0)});
  CHECK_THROWS_WITH(Arena(comb, {}, 0.05, "comb", "test"), Contains("too crowded to check"));
}

TEST_CASE("obstacles must not meet the outline or each other", "[robots]") {
  // The notch arena: the obstacle's vertices all inside the outline, its edges across the notch.
  const std::vector<V> notch = {V(-0.6, -0.5), V(5.6, -0.6), V(5.5, 2.0),  V(3.6, 2.3),  V(3.7, 3.1),
                                V(5.5, 3.2),   V(5.5, 5.5),  V(-0.5, 5.6), V(-0.6, -0.5)};
  CHECK_NOTHROW(Arena(notch, {box(1, 1, 2, 2)}, 0.05, "ok", "t"));
  CHECK_THROWS_WITH(Arena(notch, {{V(3.0, 2.0), V(5.3, 1.8), V(5.3, 3.5), V(3.0, 3.5), V(3.0, 2.0)}}, 0.05, "n", "t"),
                    Contains("obstacle 1: edge") && Contains("of the outline"));
  CHECK_THROWS_WITH(Arena(notch, {box(1, 1, 2, 2), box(1.5, 1.5, 2.5, 2.5)}, 0.05, "n", "t"),
                    Contains("obstacle 2: edge") && Contains("of obstacle 1"));
  CHECK_THROWS_WITH(Arena(notch, {box(4.0, 2.5, 4.5, 2.9)}, 0.05, "n", "t"),
                    Contains("obstacle 1: lies outside the outline"));  // inside the notch
}

TEST_CASE("arena polygon errors name the file and line", "[robots]") {
  const std::string crossing =
      "name = \"x\"\n"
      "outline = [\n"
      "  [0, 0],\n"
      "  [1, 1],\n"
      "  [1, 0],\n"
      "  [0, 1],\n"
      "  [0, 0]]\n";
  CHECK_THROWS_WITH(parse_arena(crossing, "x.toml"), StartsWith("x.toml:5: outline: edges 1 and 3 cross"));
  CHECK_THROWS_WITH(parse_arena("outline = [[0, 0], [1, 0], [1, 0], [0, 1], [0, 0]]", "r.toml"),
                    StartsWith("r.toml:1: outline: vertex 3 repeats the one before"));
  const std::string obstacle =
      "outline = [[0, 0], [4, 0], [4, 4], [0, 4], [0, 0]]\n"
      "[[obstacle]]\n"
      "points = [[1, 1], [2, 1],\n"
      "          [2, 5], [1, 2], [1, 1]]\n";
  // Its edges 2 (from line 3) and 3 (from line 4) both cross the outline's edge 3.
  CHECK_THROWS_WITH(parse_arena(obstacle, "o.toml"),
                    StartsWith("o.toml:3: obstacle 1: edge 2 meets edge 3 of the outline") ||
                        StartsWith("o.toml:4: obstacle 1: edge 3 meets edge 3 of the outline"));
  CHECK_THROWS_WITH(parse_arena("outline = [[0, 0], [1, 0], [2e7, 1], [0, 0]]", "b.toml"),
                    StartsWith("b.toml:1: outline: vertex 3 lies beyond"));
}

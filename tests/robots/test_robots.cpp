// The robot models against closed forms: exact arcs, speed and acceleration limits, the
// controller reaching its goals, odometry exact without noise and with the variance of its
// stated model, ray-casts against a square room.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

#include "common/errors.hpp"
#include "robots/arena.hpp"
#include "robots/diffdrive.hpp"
#include "robots/lidar.hpp"

using namespace adfield;
using Catch::Matchers::WithinAbs;
using V = Eigen::Vector2d;

namespace {
Arena square_room(double half) {
  return Arena({V(-half, -half), V(half, -half), V(half, half), V(-half, half), V(-half, -half)}, {}, 0.05, "square",
               "test");
}
}  // namespace

TEST_CASE("poses compose and invert", "[robots]") {
  const Pose2 a{1.0, -2.0, 0.7}, b{0.3, 0.4, -2.9};
  const Pose2 i = (a * b) * b.inverse();
  CHECK_THAT(i.x, WithinAbs(a.x, 1e-12));
  CHECK_THAT(i.y, WithinAbs(a.y, 1e-12));
  CHECK_THAT(i.yaw, WithinAbs(a.yaw, 1e-12));
  const Pose2 e = a.inverse() * a;
  CHECK_THAT(e.x, WithinAbs(0, 1e-12));
  CHECK_THAT(e.yaw, WithinAbs(0, 1e-12));
  CHECK_THAT(wrap_angle(3 * M_PI), WithinAbs(M_PI, 1e-12));
}

TEST_CASE("arena polygons are checked", "[robots]") {
  CHECK_THROWS_WITH(Arena({V(0, 0), V(1, 0), V(1, 1), V(0, 1)}, {}, 0.05, "a", "f"),
                    Catch::Matchers::Contains("not a closed polygon"));
  CHECK_THROWS_WITH(Arena({V(0, 0), V(1, 1), V(1, 0), V(0, 1), V(0, 0)}, {}, 0.05, "a", "f"),
                    Catch::Matchers::Contains("cross"));
  CHECK_THROWS_AS(Arena({V(0, 0), V(1, 0), V(0, 0)}, {}, 0.05, "a", "f"), ParameterError);
  CHECK_THROWS_WITH(parse_arena("outline = [[0, 0], [1, 0], [1, 1], [0, 1]]", "x.toml"),
                    Catch::Matchers::StartsWith("x.toml") && Catch::Matchers::Contains("closed"));
  CHECK_THROWS_AS(parse_arena("outline = [[0, 0], [1, 0], [1, 1], [0, 0]]\nwalls = 3", "x.toml"), InputError);
  const Arena a = read_arena_file(ADFIELD_SOURCE_DIR "/configs/arena-default.toml");
  const Arena b = parse_arena(a.to_toml(), "round trip");
  CHECK(b.walls().size() == a.walls().size());
  CHECK(b.outline() == a.outline());
  // The whole field (0.05 m cells, 100 x 100) is free with a robot's clearance.
  for (int r = 0; r < 100; r += 3)
    for (int c = 0; c < 100; c += 3) REQUIRE(a.free(V(r * 0.05, c * 0.05), 0.105));
  CHECK_FALSE(a.free(V(5.4, 3.1), 0.0));  // inside the obstacle
  CHECK_FALSE(a.free(V(7, 7), 0.0));
}

TEST_CASE("ray-casts in a square room match the closed form", "[robots]") {
  const Arena room = square_room(2.0);
  const V o(0.5, -0.25);
  for (double ang : {0.0, 0.3, 1.2, 2.5, -2.0, -0.7}) {
    const double c = std::cos(ang), s = std::sin(ang);
    const double inf = std::numeric_limits<double>::infinity();
    const double tx = c > 0 ? (2 - o.x()) / c : c < 0 ? (-2 - o.x()) / c : inf;
    const double ty = s > 0 ? (2 - o.y()) / s : s < 0 ? (-2 - o.y()) / s : inf;
    CHECK_THAT(room.raycast(o, ang, 10), WithinAbs(std::min(tx, ty), 1e-12));
  }
  CHECK(std::isinf(room.raycast(o, 0.0, 1.0)));
  CHECK_THAT(room.distance_to_walls(o), WithinAbs(1.5, 1e-12));
  LidarParams lp;
  lp.range_sd = 0;
  lp.range_max = 2.9;
  Lidar lidar(lp, 1);
  const auto r = lidar.scan(room, Pose2{0, 0, 0.5});
  REQUIRE(r.size() == 720u);
  int inf = 0;
  for (double d : r) inf += std::isinf(d) && d > 0;
  CHECK(inf == 0);  // a centred 4 m room at 2 m range: every beam hits (the corners are 2.83 m away)
  for (double d : r) CHECK(d >= 2.0 - 1e-12);
  lp.range_max = 1.9;
  Lidar short_lidar(lp, 1);
  for (double d : short_lidar.scan(room, Pose2{0, 0, 0})) CHECK(std::isinf(d));
}

TEST_CASE("diff drive follows exact arcs within its limits", "[robots]") {
  DiffDriveParams p;
  p.max_wheel_accel = 1e9;  // reach the commanded speeds at once
  DiffDrive straight(p, Pose2{});
  for (int i = 0; i < 50; ++i) straight.step(3.0, 3.0, 0.02);
  CHECK_THAT(straight.pose().x, WithinAbs(3.0 * p.wheel_radius * 1.0, 1e-8));
  CHECK_THAT(straight.pose().y, WithinAbs(0.0, 1e-12));
  // Constant unequal speeds: a circle of radius R = b/2 (wr + wl)/(wr - wl).
  DiffDrive arc(p, Pose2{});
  const double wl = 2.0, wr = 4.0, T = 1.3;
  for (int i = 0; i < 130; ++i) arc.step(wl, wr, 0.01);
  const double omega = (wr - wl) * p.wheel_radius / p.wheel_base, R = 0.5 * p.wheel_base * (wr + wl) / (wr - wl);
  CHECK_THAT(arc.pose().x, WithinAbs(R * std::sin(omega * T), 1e-9));
  CHECK_THAT(arc.pose().y, WithinAbs(R * (1 - std::cos(omega * T)), 1e-9));
  CHECK_THAT(arc.pose().yaw, WithinAbs(omega * T, 1e-8));
  // Limits: the speed saturates, the acceleration is bounded.
  DiffDriveParams q;
  DiffDrive limited(q, Pose2{});
  limited.step(100, 100, 0.1);
  CHECK_THAT(limited.left_speed(), WithinAbs(q.max_wheel_accel * 0.1, 1e-12));
  for (int i = 0; i < 20; ++i) limited.step(100, -100, 0.1);
  CHECK_THAT(limited.left_speed(), WithinAbs(q.max_wheel_speed, 1e-12));
  CHECK_THAT(limited.right_speed(), WithinAbs(-q.max_wheel_speed, 1e-12));
}

TEST_CASE("the go-to-goal controller reaches goals in every direction", "[robots]") {
  DiffDriveParams d;
  GoToGoalParams g;
  for (double ang = -3.0; ang < 3.2; ang += 0.5) {
    DiffDrive robot(d, Pose2{1.0, 1.0, 0.4});
    const V goal(1.0 + 0.3 * std::cos(ang), 1.0 + 0.3 * std::sin(ang));
    bool at = false;
    for (int i = 0; i < 100 && !at; ++i) {
      const WheelCommand c = go_to_goal(robot.pose(), goal, g, d);
      at = c.at_goal;
      robot.step(c.left, c.right, 0.1);
    }
    CHECK(at);
    CHECK((robot.pose().position() - goal).norm() < 2 * g.position_tolerance);
  }
}

TEST_CASE("odometry is exact without errors and drifts with the stated variance", "[robots]") {
  DiffDriveParams d;
  OdometryParams exact;
  exact.alpha1 = exact.alpha2 = exact.alpha3 = exact.alpha4 = 0;
  exact.left_scale = exact.right_scale = 1;
  DiffDrive robot(d, Pose2{});
  Odometry odo(exact, 3);
  for (int i = 0; i < 200; ++i) odo.update(robot.step(std::sin(0.05 * i) * 5, 4.0, 0.05), d.wheel_base);
  CHECK_THAT(odo.pose().x, WithinAbs(robot.pose().x, 1e-12));
  CHECK_THAT(odo.pose().y, WithinAbs(robot.pose().y, 1e-12));
  CHECK_THAT(odo.pose().yaw, WithinAbs(robot.pose().yaw, 1e-12));
  // One straight move of 0.1 m repeated from the origin: the reported translation has variance
  // alpha3 trans^2 and the final heading alpha1 * 0 + 2 alpha2 trans^2 (rot1 and rot2).
  OdometryParams noisy = exact;
  noisy.alpha2 = 0.01;
  noisy.alpha3 = 0.04;
  const int n = 4000;
  double sx = 0, sxx = 0, syy = 0;
  Odometry o(noisy, 11);
  for (int i = 0; i < n; ++i) {
    Odometry one(noisy, 1000 + static_cast<std::uint64_t>(i));
    const Pose2 p = one.update(WheelTravel{0.1, 0.1}, d.wheel_base);
    const double t = std::hypot(p.x, p.y);
    sx += t;
    sxx += t * t;
    syy += p.yaw * p.yaw;
  }
  const double mean = sx / n, var = sxx / n - mean * mean;
  CHECK_THAT(mean, WithinAbs(0.1, 0.002));
  CHECK_THAT(var / (0.04 * 0.01), WithinAbs(1.0, 0.1));
  CHECK_THAT(syy / n / (2 * 0.01 * 0.01), WithinAbs(1.0, 0.1));
}

TEST_CASE("rays meet discs where the closed form says", "[robots]") {
  const Disc d{V(3.0, 1.0), 0.5};
  CHECK_THAT(ray_disc(V(0, 1), 0.0, d), WithinAbs(2.5, 1e-12));
  // A ray at angle a from the origin towards a disc centred on the x axis at distance c.
  const double c = 4.0, r = 1.0, a = 0.1;
  const double expect = c * std::cos(a) - std::sqrt(r * r - c * c * std::sin(a) * std::sin(a));
  CHECK_THAT(ray_disc(V(0, 0), a, Disc{V(c, 0), r}), WithinAbs(expect, 1e-12));
  CHECK(std::isinf(ray_disc(V(0, 0), 0.5, Disc{V(c, 0), r})));   // misses
  CHECK(std::isinf(ray_disc(V(0, 0), M_PI, Disc{V(c, 0), r})));  // behind
  CHECK(std::isinf(ray_disc(V(3.2, 1.0), 0.0, d)));              // from inside
}

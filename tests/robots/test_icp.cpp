// Scan-to-map ICP against the true pose of simulated scans: accuracy from perturbed guesses, a
// covariance that matches the spread of repeated estimates, and each failure reported as such.
#include <catch2/catch.hpp>

#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "localization/icp.hpp"
#include "robots/lidar.hpp"

using namespace adfield;
using V = Eigen::Vector2d;

namespace {
const Arena& arena() {
  static const Arena a = read_arena_file(ADFIELD_SOURCE_DIR "/configs/arena-default.toml");
  return a;
}
std::vector<V> points_of(const std::vector<double>& r, const LidarParams& p) {
  return scan_points(r, p.angle_min, p.increment(), p.range_min, p.range_max);
}
}  // namespace

TEST_CASE("ICP recovers the pose from perturbed guesses", "[localization]") {
  LidarParams lp;
  Lidar lidar(lp, 5);
  ScanMatcher m(arena(), IcpParams{});
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-1, 1);
  double worst_pos = 0, worst_yaw = 0;
  for (int i = 0; i < 40; ++i) {
    const Pose2 truth{2.5 + 2.0 * u(rng), 2.5 + 2.0 * u(rng), M_PI * u(rng)};
    const Pose2 guess{truth.x + 0.1 * u(rng), truth.y + 0.1 * u(rng), truth.yaw + 0.08 * u(rng)};
    const IcpResult r = m.match(points_of(lidar.scan(arena(), truth), lp), guess);
    REQUIRE(r.status == IcpStatus::converged);
    worst_pos = std::max(worst_pos, std::hypot(r.pose.x - truth.x, r.pose.y - truth.y));
    worst_yaw = std::max(worst_yaw, std::abs(wrap_angle(r.pose.yaw - truth.yaw)));
    CHECK(r.iterations < IcpParams{}.max_iterations);
    CHECK(r.inliers > 600);
    CHECK(r.rmse < 0.015);  // the range noise is 0.01 m
  }
  CHECK(worst_pos < 0.005);
  CHECK(worst_yaw < 0.2 * M_PI / 180);
  // Without noise the lines are met exactly.
  lp.range_sd = 0;
  Lidar exact(lp, 5);
  const Pose2 truth{1.2, 3.1, 0.3};
  const IcpResult r = m.match(points_of(exact.scan(arena(), truth), lp), Pose2{1.25, 3.05, 0.35});
  REQUIRE(r.ok());
  CHECK_THAT(r.pose.x, Catch::Matchers::WithinAbs(truth.x, 1e-6));
  CHECK_THAT(r.pose.yaw, Catch::Matchers::WithinAbs(truth.yaw, 1e-6));
}

TEST_CASE("ICP's covariance matches the spread of its estimates", "[localization]") {
  LidarParams lp;
  ScanMatcher m(arena(), IcpParams{});
  const Pose2 truth{3.0, 1.0, 1.0};
  const int n = 300;
  Eigen::Matrix3d emp = Eigen::Matrix3d::Zero(), pred = Eigen::Matrix3d::Zero();
  for (int i = 0; i < n; ++i) {
    Lidar lidar(lp, 100 + static_cast<std::uint64_t>(i));
    const IcpResult r = m.match(points_of(lidar.scan(arena(), truth), lp), Pose2{3.02, 0.98, 1.01});
    REQUIRE(r.ok());
    const Eigen::Vector3d e(r.pose.x - truth.x, r.pose.y - truth.y, wrap_angle(r.pose.yaw - truth.yaw));
    emp += e * e.transpose() / n;
    pred += r.covariance / n;
  }
  for (int i = 0; i < 3; ++i) {
    INFO("axis " << i << ": empirical " << emp(i, i) << ", predicted " << pred(i, i));
    CHECK(emp(i, i) / pred(i, i) > 0.6);
    CHECK(emp(i, i) / pred(i, i) < 1.6);
  }
}

TEST_CASE("ICP reports its failures", "[localization]") {
  LidarParams lp;
  Lidar lidar(lp, 5);
  const Pose2 truth{2.0, 2.0, 0.0}, guess{2.03, 1.98, 0.02};
  const auto pts = points_of(lidar.scan(arena(), truth), lp);
  {
    ScanMatcher m(arena(), IcpParams{});
    const IcpResult r = m.match({}, guess);
    CHECK(r.status == IcpStatus::too_few_points);
    CHECK(r.pose.x == guess.x);
    CHECK_FALSE(r.ok());
  }
  {
    IcpParams p;
    p.max_iterations = 1;  // one step cannot be confirmed as converged
    ScanMatcher m(arena(), p);
    CHECK(m.match(pts, guess).status == IcpStatus::max_iterations);
  }
  {
    ScanMatcher m(arena(), IcpParams{});
    const IcpResult far = m.match(pts, Pose2{4.0, 4.5, 2.0});  // nothing within the gate
    CHECK_FALSE(far.ok());
  }
  {
    // A long corridor: two parallel walls in range, the ends beyond it.
    const Arena corridor({V(-50, -1), V(50, -1), V(50, 1), V(-50, 1), V(-50, -1)}, {}, 0.05, "corridor", "test");
    Lidar l(lp, 2);
    ScanMatcher m(corridor, IcpParams{});
    const IcpResult r = m.match(points_of(l.scan(corridor, Pose2{0, 0.2, 0.1}), lp), Pose2{0.05, 0.22, 0.12});
    CHECK(r.status == IcpStatus::degenerate);
    CHECK(r.constraint < 0.01);
    CHECK(r.covariance(0, 0) > 100 * r.covariance(1, 1));  // along the corridor undetermined
  }
}

TEST_CASE("ICP's final status: a step that is not finite is degenerate", "[localization]") {
  // converged, singular step, smallest eigenvalue of mean(n n^T), its floor
  CHECK(final_icp_status(false, true, 0.5, 0.02) == IcpStatus::degenerate);  // once reported as max_iterations
  CHECK(final_icp_status(true, true, 0.5, 0.02) == IcpStatus::degenerate);
  CHECK(final_icp_status(true, false, 0.5, 0.02) == IcpStatus::converged);
  CHECK(final_icp_status(true, false, 0.01, 0.02) == IcpStatus::degenerate);  // a corridor
  CHECK(final_icp_status(false, false, 0.5, 0.02) == IcpStatus::max_iterations);
  CHECK(final_icp_status(false, false, 0.01, 0.02) == IcpStatus::max_iterations);  // never converged
}

TEST_CASE("ICP rejects the other robots' returns as outliers", "[localization]") {
  LidarParams lp;
  Lidar lidar(lp, 8);
  ScanMatcher m(arena(), IcpParams{});
  // Three robots 0.5 m around the one localising (the formation), each a disc of 0.105 m.
  const Pose2 truth{2.0, 2.5, 0.4};
  const std::vector<Disc> others{{V(2.5, 2.5), 0.105}, {V(2.0, 3.0), 0.105}, {V(2.5, 3.0), 0.105}};
  const auto ranges = lidar.scan(arena(), truth, others);
  int on_robots = 0;
  for (int i = 0; i < lp.beams; ++i) on_robots += ranges[static_cast<size_t>(i)] < 0.8;
  CHECK(on_robots > 40);
  const IcpResult r = m.match(points_of(ranges, lp), Pose2{2.03, 2.47, 0.43});
  REQUIRE(r.ok());
  CHECK(std::hypot(r.pose.x - truth.x, r.pose.y - truth.y) < 0.005);
  CHECK(r.inliers <= r.points - on_robots + 5);
}

TEST_CASE("a scan matched against the wrong map fits it poorly", "[localization]") {
  // The notch arena differs from the default only on the east side; a scan from the default arena
  // converges against it, off by centimetres, with a low share of beams near a wall.
  const Arena notch = read_arena_file(ADFIELD_SOURCE_DIR "/configs/arena-notch.toml");
  LidarParams lp;
  Lidar lidar(lp, 12);
  const Pose2 truth{3.2, 2.6, 0.3};
  const auto pts = points_of(lidar.scan(arena(), truth), lp);
  const Pose2 guess{3.22, 2.58, 0.31};
  const IcpResult right = ScanMatcher(arena(), IcpParams{}).match(pts, guess);
  REQUIRE(right.ok());
  CHECK(right.fit_share > 0.95);  // alone, every beam is a wall's
  const IcpResult wrong = ScanMatcher(notch, IcpParams{}).match(pts, guess);
  CHECK(wrong.status == IcpStatus::poor_fit);
  CHECK(wrong.fit_share < IcpParams{}.min_fit_share);
  CHECK_FALSE(wrong.ok());
  IcpParams lenient;
  lenient.min_fit_share = 0;  // the check off: the wrong map's match passes as converged
  CHECK(ScanMatcher(notch, lenient).match(pts, guess).status == IcpStatus::converged);
  // The other robots' returns lower the share without making it poor (the formation: 3 neighbours).
  const std::vector<Disc> others{{V(3.7, 2.6), 0.105}, {V(3.2, 3.1), 0.105}, {V(3.7, 3.1), 0.105}};
  const IcpResult crowded =
      ScanMatcher(arena(), IcpParams{}).match(points_of(lidar.scan(arena(), truth, others), lp), guess);
  REQUIRE(crowded.ok());
  CHECK(crowded.fit_share < right.fit_share - 0.05);
}

TEST_CASE("a scan that swung between two corner poses converges, and the cap keeps the best iterate",
          "[localization]") {
  // At this pose a beam near a corner has its nearest wall flip between the two walls from one
  // iterate to the next: the steps alternated (7.6e-6, -1.07e-4, -4.8e-5) and back for 30
  // iterations, each just above the 1e-4 threshold, and the scan fell back to a guess 37 mm off.
  std::ifstream in(ADFIELD_SOURCE_DIR "/tests/robots/corner-cycle.txt");
  REQUIRE(in);
  std::string line;
  std::vector<double> v;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream row(line);
    double a = 0;
    while (row >> a) v.push_back(a);
  }
  REQUIRE(v.size() == 6 + 2 * 655);
  const Pose2 truth{v[0], v[1], v[2]}, guess{v[3], v[4], v[5]};
  std::vector<V> pts;
  for (size_t i = 6; i + 1 < v.size(); i += 2) pts.emplace_back(v[i], v[i + 1]);
  const IcpResult r = ScanMatcher(arena(), IcpParams{}).match(pts, guess);
  CHECK(r.status == IcpStatus::converged);
  CHECK(r.iterations < 10);
  CHECK(std::hypot(r.pose.x - truth.x, r.pose.y - truth.y) < 0.002);
  // At a cap of 2 the match has not settled: reported as max_iterations, yet its best iterate is
  // kept (it fits the map) and is far better than the guess.
  IcpParams capped;
  capped.max_iterations = 2;
  const IcpResult c = ScanMatcher(arena(), capped).match(pts, guess);
  CHECK(c.status == IcpStatus::max_iterations);
  CHECK(c.usable);
  CHECK(std::hypot(c.pose.x - truth.x, c.pose.y - truth.y) < 0.01);
  CHECK(std::hypot(guess.x - truth.x, guess.y - truth.y) > 0.03);
}
